"""Lifter: the estimator's 2D keypoints -> root-relative 3D joints, learnt from motion capture alone.

Why: the CNN's own 3D head (:mod:`.model`) learns depth only from synthetic capsule renders, which are a
small share of its training and look little like photos. The 3D of a pose, given its 2D joints, is a
property of human motion, not of pixels, so a small MLP can learn it from *unlimited* exact pairs: every
mocap frame, re-proportioned to a random body, seen from a random camera (the renderer's camera model,
:func:`pose2robot.vision.synth.generate.random_camera`), projected with the pinhole model. Noise on the 2D
input (Gaussian jitter plus outliers) stands in for the CNN's errors. The idea is the "simple baseline" of
Martinez et al., ICCV 2017 (A simple yet effective baseline for 3d human pose estimation).

Input: 15 keypoints (pixels of any image), *normalised* by :func:`normalise_2d`: pelvis at the origin,
divided by the RMS distance of the joints from the pelvis (similarity-invariant: crop, image size and
focal length drop out). Output: 15 x 3 root-relative joints in the camera-aligned frame at the nominal
stature (:mod:`.skeleton3d`), i.e. the same convention as the CNN's 3D head, so either can feed
:func:`pose2robot.vision.skeleton3d.camera_to_body`.

*Detections* (optional, ``train-lifter --detections FILE --init LIFTER``): the estimator's own 2D
keypoints on training renders (:func:`detection_pairs`, ``scripts/detect_renders.py``) paired with the
renders' exact 3D, a share of every batch; the rest stays synthetic pairs with the noise above. The noise
model is a guess at the CNN's errors; its detections are the real thing (Martinez et al. likewise trained
on a detector's 2D). Best step by the MPJPE on the last 10 % of the detections (renders the training does
not see, though of the same training takes; the held-out renders of ``pose2robot evaluate`` stay unseen).

Network: linear 30 -> W, then ``blocks`` residual blocks of two (linear W -> W, LayerNorm, ReLU, dropout)
layers, linear W -> 45. 0.62 M parameters at W = 384, 1.09 M at W = 512 (shipped); the shipped one runs in
0.30 ms per pose (traced and frozen; median, one CPU thread, this 2-core machine).
"""

from __future__ import annotations

import csv
import logging
import math
import time
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from pose2robot.errors import Pose2RobotError
from pose2robot.metrics import mpjpe
from pose2robot.twins.human.joints import MIRROR_INDEX as SWAP
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.skeleton3d import normalise_root_relative

log = logging.getLogger(__name__)
N_JOINTS = 15


@dataclass(frozen=True)
class LifterConfig:
    width: int = 384
    blocks: int = 2
    dropout: float = 0.1


class Lifter(nn.Module):
    """MLP from normalised 2D keypoints (B, 15, 2) to root-relative 3D (B, 15, 3) (module docstring)."""

    def __init__(self, config: LifterConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or LifterConfig()
        w = cfg.width
        self.inp = nn.Linear(2 * N_JOINTS, w)
        self.blocks = nn.ModuleList(
            nn.Sequential(
                nn.Linear(w, w), nn.LayerNorm(w), nn.ReLU(), nn.Dropout(cfg.dropout),
                nn.Linear(w, w), nn.LayerNorm(w), nn.ReLU(), nn.Dropout(cfg.dropout),
            )
            for _ in range(cfg.blocks)
        )  # fmt: skip
        self.out = nn.Linear(w, 3 * N_JOINTS)

    def forward(self, kp2d_normalised: torch.Tensor) -> torch.Tensor:
        b = kp2d_normalised.shape[0]
        y = torch.relu(self.inp(kp2d_normalised.reshape(b, 2 * N_JOINTS)))
        for block in self.blocks:
            y = y + block(y)
        return self.out(y).reshape(b, N_JOINTS, 3)


def normalise_2d(kp_px: np.ndarray) -> np.ndarray:
    """(..., 15, 2) keypoints -> pelvis at the origin, unit RMS distance from the pelvis."""
    rel = kp_px - kp_px[..., J.PELVIS : J.PELVIS + 1, :]
    rms = np.sqrt(np.mean(np.sum(rel**2, axis=-1), axis=-1))[..., None, None]
    return rel / np.maximum(rms, 1e-9)


# --- training data: mocap poses x random bodies x random cameras ------------------------------------------


def make_pairs(
    rng: np.random.Generator, poses_world: np.ndarray, n: int, p_rom: float = 0.25
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` exact (2D normalised (n, 15, 2), 3D root-relative camera-axis (n, 15, 3)) pairs.

    Each pair: a random mocap frame of ``poses_world`` (z-up) or, with ``p_rom``, a pose drawn inside the
    twin's range of motion; re-proportioned to a random body; a random camera as the renderer draws them;
    mirrored (x -> -x with left/right swapped) half the time.
    """
    from pose2robot.vision.synth.generate import SynthConfig, random_camera, random_rom_pose
    from pose2robot.vision.synth.poses import random_proportions, retarget

    cfg = SynthConfig()
    kp2, kp3 = np.zeros((n, N_JOINTS, 2)), np.zeros((n, N_JOINTS, 3))
    for k in tqdm(range(n), desc="lifter pairs", unit="pair", mininterval=30.0, disable=n < 20_000):
        src = random_rom_pose(rng, cfg) if rng.uniform() < p_rom else poses_world[int(rng.integers(len(poses_world)))]
        pose = retarget(src, random_proportions(rng).lengths_m) + src[J.PELVIS]
        cam = random_camera(rng, cfg, pose)
        p_cam = cam.world_to_camera(pose)
        uv = cam.project_camera(p_cam)
        if rng.uniform() < 0.5:
            uv, p_cam = (uv * [-1.0, 1.0])[SWAP], (p_cam * [-1.0, 1.0, 1.0])[SWAP]
        kp2[k], kp3[k] = normalise_2d(uv), normalise_root_relative(p_cam)
    return kp2.astype(np.float32), kp3.astype(np.float32)


#: Left/right limb pairs a detector confuses: (left joints, right joints), arms and legs.
LIMB_PAIRS = (
    ((J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST), (J.RIGHT_SHOULDER, J.RIGHT_ELBOW, J.RIGHT_WRIST)),
    ((J.LEFT_HIP, J.LEFT_KNEE, J.LEFT_ANKLE), (J.RIGHT_HIP, J.RIGHT_KNEE, J.RIGHT_ANKLE)),
)


@dataclass(frozen=True)
class NoiseConfig:
    """2D corruption of the training inputs (normalised units: ~ fractions of the body's RMS radius)."""

    sigma_max: float = 0.08  # per-sample Gaussian jitter std ~ U(0, sigma_max)
    p_outlier: float = 0.05  # per joint: a jump of up to +-outlier_max
    outlier_max: float = 0.6
    p_limb_swap: float = 0.0  # per limb pair (arms, legs): left and right 2D exchanged


def corrupt(rng: np.random.Generator, kp2: np.ndarray, noise: NoiseConfig | None = None) -> np.ndarray:
    """2D noise like a detector's (:class:`NoiseConfig`), then re-normalised."""
    nc = noise or NoiseConfig()
    n = len(kp2)
    noisy = kp2.copy()
    for left, right in LIMB_PAIRS:
        swap = rng.uniform(size=n) < nc.p_limb_swap
        left_right, right_left = np.array(left + right), np.array(right + left)
        noisy[np.ix_(swap, left_right)] = noisy[np.ix_(swap, right_left)]
    sigma = rng.uniform(0, nc.sigma_max, (n, 1, 1))
    noisy = noisy + rng.normal(0, 1, kp2.shape) * sigma
    jump = rng.uniform(-nc.outlier_max, nc.outlier_max, kp2.shape) * (rng.uniform(size=(n, N_JOINTS, 1)) < nc.p_outlier)
    return normalise_2d(noisy + jump).astype(np.float32)


# --- training ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LifterTrainConfig:
    mocap_dir: Path
    out_dir: Path
    pairs: int = 150_000
    steps: int = 12_000
    batch_size: int = 256
    lr: float = 1e-3
    seed: int = 0
    threads: int = 1
    model: LifterConfig = LifterConfig()
    noise: NoiseConfig = NoiseConfig()
    detections: Path | None = None  # detection_pairs() file: the estimator's 2D on training renders
    detected_fraction: float = 0.5  # of every batch, when detections are given
    init: Path | None = None  # start from this lifter (a lifter.pt or a weights file with a lifter part)

    def __post_init__(self) -> None:
        if self.pairs < self.batch_size or self.steps < 1 or self.batch_size < 2:
            raise ValueError("pairs >= batch_size >= 2 and steps >= 1 are required")
        if not 0.0 < self.detected_fraction < 1.0:
            raise ValueError(f"detected_fraction must be in (0, 1), got {self.detected_fraction}")


def _config_dict(cfg: LifterTrainConfig) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}


def train_lifter(cfg: LifterTrainConfig) -> Path:
    """Train on ``cfg.pairs`` pairs from the *training* takes (online 2D noise); validate on pairs of the
    held-out takes (clean and noisy 2D) every 1,000 steps; write ``lifter.pt`` and ``metrics.csv``."""
    from pose2robot.vision.synth.poses import MocapPool

    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    train_pool = MocapPool.load(cfg.mocap_dir, "train")
    val_pool = MocapPool.load(cfg.mocap_dir, "val")
    log.info("mocap frames: %d train, %d held-out", len(train_pool), len(val_pool))
    det = _load_detections(cfg.detections) if cfg.detections is not None else None  # bad files fail first
    n_det = int(round(cfg.batch_size * cfg.detected_fraction)) if det is not None else 0
    model = _initial_model(cfg)
    x_tr, y_tr = make_pairs(rng, train_pool.positions_m, cfg.pairs)
    vrng = np.random.default_rng([cfg.seed, 1])
    x_va, y_va = make_pairs(vrng, val_pool.positions_m, 5000)
    x_va_noisy = corrupt(vrng, x_va, cfg.noise)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=1e-4)
    best, path = float("inf"), out / "lifter.pt"
    with (out / "metrics.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["step", "wall_s", "lr", "loss", "val_mpjpe_mm_clean", "val_mpjpe_mm_noisy",
                         "val_mpjpe_mm_detected"])  # fmt: skip
        t0, running = time.monotonic(), []
        for step in tqdm(range(1, cfg.steps + 1), desc="lifter", unit="step", mininterval=30.0):
            lr = cfg.lr * 0.5 * (1 + math.cos(math.pi * step / cfg.steps))
            for g in opt.param_groups:
                g["lr"] = lr
            idx = rng.integers(0, len(x_tr), cfg.batch_size - n_det)
            x, y = corrupt(rng, x_tr[idx], cfg.noise), y_tr[idx]
            if det is not None:
                d = rng.integers(0, len(det["x_train"]), n_det)
                x, y = np.concatenate([x, det["x_train"][d]]), np.concatenate([y, det["y_train"][d]])
            x_t, y_t = torch.from_numpy(x), torch.from_numpy(y)
            model.train()
            loss = (model(x_t) - y_t).abs().sum(dim=-1).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            running.append(loss.item())
            if step % 1000 == 0 or step == cfg.steps:
                clean, noisy = (1000 * evaluate_lifter(model, xv, y_va) for xv in (x_va, x_va_noisy))
                detected = 1000 * evaluate_lifter(model, det["x_val"], det["y_val"]) if det is not None else None
                shown = "" if detected is None else f"{detected:.1f}"
                writer.writerow([step, round(time.monotonic() - t0, 1), f"{lr:.2e}", f"{np.mean(running):.4f}",
                                 f"{clean:.1f}", f"{noisy:.1f}", shown])  # fmt: skip
                fh.flush()
                running = []
                score = noisy if detected is None else detected
                if score < best:
                    best = score
                    saved = {"model": model.state_dict(), "model_config": asdict(model.config), "step": step,
                             "val_mpjpe_mm_noisy": noisy, "val_mpjpe_mm_clean": clean,
                             "val_mpjpe_mm_detected": detected, "train_config": _config_dict(cfg)}  # fmt: skip
                    torch.save(saved, path)
    what = "noisy held-out 2D" if det is None else "the detections' validation part"
    log.info("lifter: best MPJPE %.1f mm (%s)", best, what)
    return path


def _initial_model(cfg: LifterTrainConfig) -> Lifter:
    """A fresh Lifter(cfg.model), or the one of ``cfg.init`` (its own width; Pose2RobotError if unreadable)."""
    if cfg.init is None:
        return Lifter(cfg.model)
    from pose2robot.vision.weights_io import read_weights

    state = read_weights(cfg.init)
    state = state.get("lifter", state)  # a shipped weights file carries the lifter as a part
    try:
        return load_lifter(state).train()
    except (KeyError, RuntimeError, TypeError) as exc:
        raise Pose2RobotError(f"{cfg.init} holds no lifter ({exc})") from None


def _load_detections(path: Path) -> dict[str, np.ndarray]:
    """A :func:`detection_pairs` file split into training and validation (its last 10 %) pairs."""
    try:
        with np.load(path) as z:
            x, y = z["kp2d_normalised"].astype(np.float32), z["kp3d"].astype(np.float32)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise Pose2RobotError(f"{path} is not a detections file of scripts/detect_renders.py ({exc})") from None
    if x.ndim != 3 or x.shape[1:] != (N_JOINTS, 2) or y.shape != (len(x), N_JOINTS, 3) or len(x) < 10:
        raise Pose2RobotError(f"{path}: expected >= 10 pairs of (15, 2) and (15, 3) arrays, got {x.shape}, {y.shape}")
    n_val = max(1, len(x) // 10)
    return {"x_train": x[:-n_val], "y_train": y[:-n_val], "x_val": x[-n_val:], "y_val": y[-n_val:]}


def detection_pairs(estimator, shards: list[Path], limit: int | None = None) -> dict[str, np.ndarray]:  # noqa: ANN001
    """The estimator's keypoints on the renders of ``shards`` (``synth_*.npz``, read one at a time by
    :func:`.synth_data.load_shards`), normalised, with the renders' root-relative 3D labels:
    ``{"kp2d_normalised": (n, 15, 2), "kp3d": (n, 15, 3)}`` (renders where it found nobody are skipped)."""
    from pose2robot.errors import NoPersonDetected
    from pose2robot.vision.synth_data import load_shards

    xs, ys, n = [], [], 0
    for shard in tqdm(shards, desc="detecting renders", unit="shard", disable=len(shards) < 2):
        if limit is not None and n >= limit:
            break
        bank = load_shards([shard], shard.name)
        if bank.joints_3d is None:
            raise Pose2RobotError(f"{shard} has no 3D labels (joints_3d); detection pairs need synthetic renders")
        for img, j3 in zip(bank.images, bank.joints_3d, strict=True):
            if limit is not None and n >= limit:
                break
            n += 1
            try:
                found = estimator.estimate(np.ascontiguousarray(img))
            except NoPersonDetected:
                continue
            xs.append(normalise_2d(found.keypoints_2d_px))
            ys.append(j3)
    x = np.stack(xs) if xs else np.zeros((0, N_JOINTS, 2))
    y = np.stack(ys) if ys else np.zeros((0, N_JOINTS, 3))
    return {"kp2d_normalised": x.astype(np.float32), "kp3d": y.astype(np.float32)}


@torch.inference_mode()
def evaluate_lifter(model: Lifter, kp2_normalised: np.ndarray, kp3: np.ndarray) -> float:
    """MPJPE (m) of the model on normalised 2D inputs against root-relative nominal-stature labels."""
    model.eval()
    pred = model(torch.from_numpy(np.asarray(kp2_normalised, np.float32))).numpy()
    return mpjpe(pred, kp3)


def load_lifter(state: dict) -> Lifter:
    """Lifter in eval mode from a saved dict (``model``, ``model_config``)."""
    model = Lifter(LifterConfig(**state["model_config"]))
    model.load_state_dict(state["model"])
    return model.eval()
