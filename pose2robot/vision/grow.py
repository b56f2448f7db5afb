"""Grow a trained PoseNet into a larger one that computes the same function (a warm start with more capacity).

Training a bigger network from scratch costs hours on these CPUs; growing keeps what the trained one knows
and adds capacity that starts silent:

* **wider blocks** (larger ``expand``): each inverted-residual block gets extra hidden channels. Their
  expand and depthwise filters are freshly initialised, their columns of the 1x1 *projection* are zero,
  so the block's output is unchanged; the projection's gradient is not zero (the new hidden activations
  are not), so they start learning at the first step.
* **deeper stages** (more ``blocks``): new stride-1 residual blocks are appended at the end of a stage with
  the scale (gamma) and shift of their last BatchNorm zero, i.e. the residual branch outputs 0 and the
  block is the identity ("zero-init residual").

Everything else (stem, channel widths between blocks, decoder, heads) must be equal: those cannot be grown
without changing the function. The input size may change freely: no parameter depends on it (the network
is fully convolutional; the person head pools globally), which is how a network is fine-tuned to another
crop size. The result equals the original network in eval mode to
float rounding (tested); in training mode BatchNorm's batch statistics differ only for the new channels.
"""

from __future__ import annotations

import re

import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.model import PoseNet, PoseNetConfig

_PROJECT = 6  # index of the projection conv in InvertedResidual.body; 7 is its BatchNorm
#: ``<stage>.<block>.body.<layer>.<tensor>`` of an inverted-residual block's parameter or buffer
_BLOCK_KEY = re.compile(r"^(stage4|stage8|stage16\.[01])\.(\d+)\.body\.(\d+)\.(\w+)$")


def check_growable(old: PoseNetConfig, new: PoseNetConfig) -> None:
    """Raise Pose2RobotError unless ``new`` differs from ``old`` only by larger ``expand`` / ``blocks`` (and
    any ``input_size``)."""
    fixed = ("width", "decoder_width", "num_joints")
    changed = [f for f in fixed if getattr(old, f) != getattr(new, f)]
    if changed:
        raise Pose2RobotError(
            f"cannot grow PoseNet: {', '.join(changed)} differ ({[getattr(old, f) for f in changed]} -> "
            f"{[getattr(new, f) for f in changed]}); only expand and blocks may grow, input_size may change"
        )
    if new.expand < old.expand or any(n < o for n, o in zip(new.blocks, old.blocks, strict=True)):
        raise Pose2RobotError(
            f"cannot grow PoseNet: expand {old.expand} -> {new.expand} and blocks {old.blocks} -> {new.blocks} "
            "must not shrink"
        )


def grow_state(state: dict[str, torch.Tensor], old: PoseNetConfig, new: PoseNetConfig, seed: int = 0) -> dict:
    """The state dict of a PoseNet(``new``) that computes what PoseNet(``old``) with ``state`` computes."""
    check_growable(old, new)
    with torch.random.fork_rng(devices=[]):  # seeded fresh initialisation, the caller's RNG untouched
        torch.manual_seed(seed)
        grown = PoseNet(new).state_dict()
    for key, fresh in grown.items():
        if key not in state:
            m = _BLOCK_KEY.match(key)
            if m is None:
                raise Pose2RobotError(f"cannot grow PoseNet: new parameter {key} is not inside a block")
            if int(m.group(3)) == _PROJECT + 1 and m.group(4) in ("weight", "bias"):
                fresh.zero_()  # appended block: last BatchNorm silent -> identity residual
            continue
        value = state[key]
        if value.shape == fresh.shape:
            grown[key] = value.clone()
            continue
        # a widened hidden layer: old channels first, new ones fresh (projection columns zero)
        m = _BLOCK_KEY.match(key)
        if m is None:
            raise Pose2RobotError(f"cannot grow PoseNet: {key} changes shape outside a block")
        out = fresh.clone()
        if int(m.group(3)) == _PROJECT:  # (c_out, hidden, 1, 1): new input columns silent
            out.zero_()
            out[:, : value.shape[1]] = value
        else:  # expand conv / depthwise conv / their BatchNorms: leading dimension is the hidden width
            out[: value.shape[0]] = value
        grown[key] = out
    return grown


def grow_posenet(model: PoseNet, new: PoseNetConfig, seed: int = 0) -> PoseNet:
    """A new PoseNet(``new``) computing what ``model`` computes (module docstring)."""
    out = PoseNet(new)
    out.load_state_dict(grow_state(model.state_dict(), model.config, new, seed))
    return out
