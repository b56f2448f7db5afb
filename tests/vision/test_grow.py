"""Growing a trained PoseNet: the grown network computes the same function, its new parts learn, and
impossible growths are refused; ``pose2robot train --init --expand/--blocks/--input-size`` uses it."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from pose2robot.cli import vision_cmds
from pose2robot.errors import Pose2RobotError
from pose2robot.vision.grow import grow_posenet, grow_state
from pose2robot.vision.model import PoseNet, PoseNetConfig
from pose2robot.vision.runtime import load_posenet
from pose2robot.vision.train import TrainConfig, train

from .conftest import trained_like


def _outputs(net: PoseNet, x: torch.Tensor) -> list[torch.Tensor]:
    with torch.no_grad():
        o = net.eval()(x)
    return [o.heatmap_logits, o.coords_2d, o.joints_3d, o.confidence_logits, o.person_logit]


@pytest.mark.parametrize(
    "new",
    [
        PoseNetConfig(expand=6),
        PoseNetConfig(blocks=(2, 3, 4, 5)),
        PoseNetConfig(expand=5, blocks=(3, 4, 3, 4)),
        PoseNetConfig(input_size=96),
    ],
    ids=["wider", "deeper", "both", "input96"],
)
def test_grown_network_computes_the_same_function(new: PoseNetConfig) -> None:
    old = trained_like()
    grown = grow_posenet(old, new)
    assert grown.config == new
    x = torch.rand(2, 3, new.input_size, new.input_size)
    reference = PoseNet(replace(old.config, input_size=new.input_size))  # the old weights at the new size
    reference.load_state_dict(old.state_dict())
    for a, b in zip(_outputs(reference, x), _outputs(grown, x), strict=True):
        torch.testing.assert_close(b, a, atol=1e-5, rtol=1e-5)
    if new.expand > 3 or new.blocks != old.config.blocks:
        assert sum(p.numel() for p in grown.parameters()) > sum(p.numel() for p in old.parameters())


def test_a_fresh_network_of_the_new_size_differs() -> None:
    """The equality above is not trivial: an ungrown network of the larger size computes something else."""
    x = torch.rand(1, 3, 128, 128)
    torch.manual_seed(0)
    other = PoseNet(PoseNetConfig(expand=6))
    assert not torch.allclose(_outputs(trained_like(), x)[1], _outputs(other, x)[1], atol=1e-3)


def test_new_capacity_learns() -> None:
    """After one optimiser step the silent parts are no longer silent (they receive gradient)."""
    grown = grow_posenet(trained_like(), PoseNetConfig(expand=6, blocks=(2, 3, 3, 4)))
    project = grown.stage8[0].body[6].weight  # (32, 24*6, 1, 1): columns 72.. start at zero
    new_block_gamma = grown.stage16[1][3].body[7].weight  # the appended block's last BatchNorm
    assert project[:, 72:].abs().max() == 0 and new_block_gamma.abs().max() == 0
    opt = torch.optim.SGD(grown.parameters(), lr=0.1)
    grown.train()
    out = grown(torch.rand(4, 3, 128, 128))
    (out.coords_2d.square().sum() + out.joints_3d.square().sum()).backward()
    opt.step()
    assert project[:, 72:].abs().max() > 0 and new_block_gamma.abs().max() > 0


@pytest.mark.parametrize(
    "new, match",
    [
        (PoseNetConfig(width=(16, 24, 32, 64, 128)), "width differ"),
        (PoseNetConfig(decoder_width=96), "decoder_width differ"),
        (PoseNetConfig(expand=2), "must not shrink"),
        (PoseNetConfig(blocks=(2, 3, 2, 3)), "must not shrink"),
    ],
)
def test_impossible_growth_is_refused(new: PoseNetConfig, match: str) -> None:
    net = PoseNet()
    with pytest.raises(Pose2RobotError, match=match):
        grow_state(net.state_dict(), net.config, new)


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    vision_cmds.register(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


def test_train_cli_grows_the_init_checkpoint(tiny_lspet: Path, tmp_path: Path) -> None:
    cache = str(tmp_path / "cache")
    base = TrainConfig(lspet_dir=tiny_lspet, out_dir=tmp_path / "a", cache_dir=Path(cache), epochs=1,
                       batch_size=3, warmup_steps=1)  # fmt: skip
    train(base)
    init = tmp_path / "a" / "last.pt"
    common = ["train", "--lspet", str(tiny_lspet), "--cache", cache, "--epochs", "1", "--batch-size", "3",
              "--lr", "1e-12", "--init", str(init)]  # fmt: skip
    args = _parse([*common, "--out", str(tmp_path / "b"), "--expand", "4", "--blocks", "2,3,3,4"])
    assert args.func(args) == 0
    grown = load_posenet(tmp_path / "b" / "last.pt")
    assert grown.config == PoseNetConfig(expand=4, blocks=(2, 3, 3, 4))
    # lr 1e-12: still the grown weights: old hidden channels copied, new projection columns zero
    before, after = load_posenet(init).state_dict(), grown.state_dict()
    torch.testing.assert_close(after["stage8.0.body.0.weight"][:72], before["stage8.0.body.0.weight"])
    assert after["stage8.0.body.6.weight"][:, 72:].abs().max() < 1e-9
    assert after["stage16.1.3.body.7.weight"].abs().max() < 1e-9  # the appended block is still the identity
    args = _parse([*common, "--out", str(tmp_path / "c"), "--input-size", "96", "--role", "find"])
    assert args.func(args) == 0
    state = torch.load(tmp_path / "c" / "last.pt", weights_only=False)
    assert state["model_config"]["input_size"] == 96 and state["train_config"]["augment"]["input_size"] == 96
    # without architecture flags the init's architecture is kept (here the grown one)
    args = _parse([*common[:-1], str(tmp_path / "b" / "last.pt"), "--out", str(tmp_path / "d")])
    assert args.func(args) == 0
    assert load_posenet(tmp_path / "d" / "last.pt").config == grown.config


@pytest.mark.parametrize("bad", ["2,3", "2,3,x,3", "2,3,0,3"])
def test_bad_blocks_flag_is_a_usage_error(bad: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        _parse(["train", "--lspet", "x", "--out", "y", "--blocks", bad])
    assert exc.value.code == 2
    assert "expected 4 positive block counts" in capsys.readouterr().err


def test_train_cli_argument_errors_name_the_problem(
    tiny_lspet: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pose2robot.cli.main import main

    base = ["train", "--lspet", str(tiny_lspet), "--cache", str(tmp_path / "cache"), "--epochs", "1",
            "--batch-size", "3", "--out", str(tmp_path / "a")]  # fmt: skip
    for extra, words in [
        (["--init", str(tmp_path / "missing.pt")], "missing.pt"),
        (["--input-size", "100"], "multiple of 16"),
        (["--expand", "0"], "must be >= 1"),
    ]:
        assert main([*base, *extra]) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err
    assert main(base) == 0
    assert main([*base, "--resume", "--expand", "6", "--epochs", "2"]) == 2
    assert "drop --expand" in capsys.readouterr().err
