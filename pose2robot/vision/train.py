"""Training loop of PoseNet: mixed LSPET 2D / synthetic 3D batches, checkpoints, resume, metrics CSV.

``train(TrainConfig(...))`` is what ``pose2robot train`` runs. One *epoch* is ``len(LSPET train split)``
samples. Each batch draws ``synth_fraction`` of its samples from the synthetic bank (when given), the
rest from LSPET; ``p_negative`` of all samples are person-free crops. Every ``checkpoint_minutes`` and at
every epoch end ``last.pt`` is written atomically (temporary file + rename); ``best.pt`` keeps the best
validation PCK@0.2 (quick monitor: tight crops around the labelled person, not the full estimate path).
"""

from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.augment import AugmentConfig, Sample, draw, role_config
from pose2robot.vision.cache import ImageBank, load_lspet_cache
from pose2robot.vision.grow import grow_state
from pose2robot.vision.losses import LossWeights, pose_losses
from pose2robot.vision.model import PoseNet, PoseNetConfig
from pose2robot.vision.monitor import quick_validation
from pose2robot.vision.runtime import read_weights
from pose2robot.vision.training.lspet import split_indices
from pose2robot.vision.weights_io import save_weights

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    lspet_dir: Path
    out_dir: Path
    synth_dir: Path | None = None
    cache_dir: Path = Path("runs/cache")
    epochs: int = 60
    batch_size: int = 32
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 500
    synth_fraction: float = 0.25
    seed: int = 0
    device: str = "cpu"
    threads: int = 1
    checkpoint_minutes: float = 5.0
    resume: bool = False
    init: Path | None = None  # warm start: model weights of this checkpoint (fresh optimiser and schedule)
    select_metric: str = "pck02"  # quick-validation metric that picks best.pt ("pck02_whole" for a finder)
    model: PoseNetConfig = field(default_factory=PoseNetConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    losses: LossWeights = field(default_factory=LossWeights)

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 2 or not 0.0 <= self.synth_fraction < 1.0:
            raise ValueError("epochs >= 1, batch_size >= 2 and 0 <= synth_fraction < 1 are required")
        if self.select_metric not in ("pck02", "pck02_whole"):
            raise ValueError(f"select_metric must be 'pck02' or 'pck02_whole', got {self.select_metric!r}")
        if self.augment.input_size != self.model.input_size:
            raise ValueError("augment.input_size must equal model.input_size")


def role_settings(role: str, input_size: int = 128) -> dict:
    """TrainConfig fields of a ``role`` (``pose2robot train --role``): its augmentation preset
    (:data:`pose2robot.vision.augment.ROLES`) and the quick-validation metric that picks its best.pt (a
    finder is judged on whole images, the other roles on person crops)."""
    return {"augment": role_config(role, input_size), "select_metric": "pck02_whole" if role == "find" else "pck02"}


def checkpoint_config(path: Path) -> PoseNetConfig:
    """The PoseNetConfig stored in a checkpoint or weights file (Pose2RobotError when unreadable)."""
    return _config_of(read_weights(path), path)


def _config_of(state: dict, where: Path) -> PoseNetConfig:
    try:
        return PoseNetConfig.from_dict(state["model_config"])
    except (KeyError, TypeError, ValueError) as exc:
        raise Pose2RobotError(f"{where} holds no valid PoseNet model_config ({exc})") from None


def init_state(path: Path, config: PoseNetConfig, seed: int = 0) -> dict:
    """Model weights of checkpoint ``path`` for a PoseNet(``config``): as stored when the architectures
    agree, else grown function-preservingly (:mod:`pose2robot.vision.grow`; Pose2RobotError if impossible)."""
    state = read_weights(path)
    old = _config_of(state, path)
    if old == config:
        return state["model"]
    log.info("growing %s: %s -> %s", path, old, config)
    return grow_state(state["model"], old, config, seed)


def collate(samples: list[Sample], device: torch.device) -> dict[str, torch.Tensor]:
    """Stack samples into channels-last float images in [0, 1] and label tensors."""
    images = torch.from_numpy(np.stack([s.image for s in samples])).to(device)
    images = images.permute(0, 3, 1, 2).float().div_(255.0).contiguous(memory_format=torch.channels_last)
    return {
        "images": images,
        "coords": torch.from_numpy(np.stack([s.coords for s in samples])).to(device),
        "visible": torch.from_numpy(np.stack([s.visible for s in samples])).to(device),
        "joints_3d": torch.from_numpy(np.stack([s.joints_3d for s in samples])).to(device),
        "has_3d": torch.tensor([s.has_3d for s in samples], device=device),
        "person": torch.tensor([s.person for s in samples], device=device),
    }


def lr_at(step: int, total: int, cfg: TrainConfig) -> float:
    """Linear warm-up then cosine decay to 2 % of ``lr``."""
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    t = min(1.0, (step - cfg.warmup_steps) / max(1, total - cfg.warmup_steps))
    return cfg.lr * (0.02 + 0.98 * 0.5 * (1.0 + math.cos(math.pi * t)))


def save_checkpoint(path: Path, state: dict) -> None:
    """Atomic ``torch.save`` (:func:`~pose2robot.vision.weights_io.save_weights`)."""
    save_weights(state, path)


def _config_dict(cfg: TrainConfig) -> dict:
    d = asdict(cfg)
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in d.items()}


class _Banks:
    """The training sources and their index sets."""

    def __init__(self, cfg: TrainConfig) -> None:
        self.lspet = load_lspet_cache(cfg.lspet_dir, cfg.cache_dir)
        self.lspet_train, self.lspet_val = split_indices(len(self.lspet))
        self.synth: ImageBank | None = None
        self.synth_val: ImageBank | None = None
        if cfg.synth_dir is not None:
            from pose2robot.vision.synth_data import load_synth_banks

            self.synth, self.synth_val = load_synth_banks(cfg.synth_dir)
            log.info("synthetic: %d train, %d held-out renders", len(self.synth), len(self.synth_val))

    def draw_batch(self, rng: np.random.Generator, cfg: TrainConfig) -> list[Sample]:
        synth = self.synth
        n_synth = 0 if synth is None else int(rng.binomial(cfg.batch_size, cfg.synth_fraction))
        out = [draw(rng, cfg.augment, self.lspet, self.lspet_train) for _ in range(cfg.batch_size - n_synth)]
        if synth is not None and n_synth:
            idx = np.arange(len(synth))
            out += [draw(rng, cfg.augment, synth, idx) for _ in range(n_synth)]
        return out


def train(cfg: TrainConfig) -> Path:
    """Run (or resume) training; returns the path of ``last.pt``."""
    torch.set_num_threads(cfg.threads)
    import cv2

    cv2.setNumThreads(1)
    device = torch.device(cfg.device)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    banks = _Banks(cfg)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    # torch's stubs of Module.to omit memory_format, which it takes at run time (documented)
    model = PoseNet(cfg.model).to(device).to(memory_format=torch.channels_last)  # type: ignore[call-overload]
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = max(1, len(banks.lspet_train) // cfg.batch_size)
    total = cfg.epochs * steps_per_epoch
    step, best = 0, -1.0
    last = out / "last.pt"
    if cfg.resume and last.is_file():
        state = torch.load(last, map_location=device, weights_only=False)
        missing, _ = model.load_state_dict(state["model"], strict=False)
        if not missing:
            opt.load_state_dict(state["optimizer"])
        step, best = state["step"], state.get("best_pck", -1.0)
        rng = np.random.default_rng([cfg.seed, step])
        log.info("resumed from %s at step %d (best PCK %.3f)", last, step, best)
    elif cfg.init is not None:
        model.load_state_dict(init_state(cfg.init, cfg.model, cfg.seed))
        log.info("initialised from %s", cfg.init)

    def checkpoint(path: Path) -> None:
        save_checkpoint(
            path,
            {
                "model": model.state_dict(),
                "optimizer": opt.state_dict(),
                "step": step,
                "best_pck": best,
                "model_config": asdict(cfg.model),
                "train_config": _config_dict(cfg),
            },
        )

    metrics_path = out / "metrics.csv"
    new_file = not metrics_path.is_file()
    with metrics_path.open("a", newline="") as fh:
        writer = csv.writer(fh)
        if new_file:
            writer.writerow(
                [
                    "epoch",
                    "step",
                    "wall_s",
                    "lr",
                    "loss",
                    "heatmap",
                    "coords",
                    "joints_3d",
                    "confidence",
                    "person",
                    "val_pck02",
                    "val_pck02_whole",
                    "val_person_acc",
                    "val_mpjpe_root_mm",
                ]
            )
        last_save, t_start = time.monotonic(), time.monotonic()
        while step < total:
            epoch = step // steps_per_epoch
            model.train()
            sums: dict[str, float] = {}
            bar = tqdm(
                range(step % steps_per_epoch, steps_per_epoch),
                desc=f"epoch {epoch + 1}/{cfg.epochs}",
                unit="batch",
                mininterval=30.0,
            )
            for _ in bar:
                for g in opt.param_groups:
                    g["lr"] = lr_at(step, total, cfg)
                batch = collate(banks.draw_batch(rng, cfg), device)
                terms = pose_losses(
                    model(batch["images"]),
                    batch["coords"],
                    batch["visible"],
                    batch["joints_3d"],
                    batch["has_3d"],
                    batch["person"],
                    cfg.losses,
                )
                opt.zero_grad(set_to_none=True)
                terms["total"].backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
                opt.step()
                step += 1
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + v.item()
                bar.set_postfix(loss=f"{terms['total'].item():.3f}", refresh=False)
                if time.monotonic() - last_save > 60.0 * cfg.checkpoint_minutes:
                    checkpoint(last)
                    last_save = time.monotonic()
            n = max(1, steps_per_epoch)
            val = quick_validation(model, banks.lspet, banks.lspet_val, banks.synth_val, device)
            if val[cfg.select_metric] > best:
                best = val[cfg.select_metric]
                checkpoint(out / "best.pt")
            checkpoint(last)
            last_save = time.monotonic()
            writer.writerow(
                [epoch + 1, step, round(time.monotonic() - t_start, 1), f"{lr_at(step, total, cfg):.2e}"]
                + [
                    f"{sums.get(k, 0.0) / n:.4f}"
                    for k in ("total", "heatmap", "coords", "joints_3d", "confidence", "person")
                ]
                + [f"{val[k]:.4f}" for k in ("pck02", "pck02_whole", "person_acc")]
                + [f"{val['mpjpe_root_mm']:.1f}"]
            )
            fh.flush()
            log.info(
                "epoch %d: loss %.3f val PCK@0.2 %.3f (whole image %.3f) person acc %.3f MPJPE %.1f mm",
                epoch + 1,
                sums.get("total", 0.0) / n,
                val["pck02"],
                val["pck02_whole"],
                val["person_acc"],
                val["mpjpe_root_mm"],
            )
    return last
