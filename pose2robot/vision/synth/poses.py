"""Poses for synthetic images: motion-capture frames or random poses within the twin's range of motion,
re-proportioned to a randomised twin.

Re-proportioning keeps a source skeleton's segment *directions* and takes the lengths from the twin:
``p[root] = 0``, ``p[j] = p[parent] + L[j] · unit(src[j] - src[parent])`` in parent-first order.

Mocap split (deterministic, by take): a take is held out for validation when
``zlib.crc32(take_name) % 10 == 0`` (about 10 % of the takes; whole takes, never single frames).
"""

from __future__ import annotations

import logging
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput, Pose2RobotError
from pose2robot.sequences.mocap import load_mocap
from pose2robot.twins.human.anthropometry import DEFAULT_STATURE_M
from pose2robot.twins.human.joints import PARENT_INDEX, HumanJoint
from pose2robot.twins.human.limits import RANGE_OF_MOTION
from pose2robot.twins.human.model import HumanTwin

log = logging.getLogger(__name__)
SPLITS = ("train", "val")


def take_is_validation(take: str) -> bool:
    """True for the ~10 % of takes held out for validation (by CRC-32 of the take name)."""
    return zlib.crc32(take.encode("utf-8")) % 10 == 0


def retarget(src: np.ndarray, lengths_m: np.ndarray) -> np.ndarray:
    """(15, 3) skeleton with ``src``'s segment directions and ``lengths_m`` (15,), pelvis at the origin."""
    out = np.zeros((len(HumanJoint), 3))
    for j, parent in enumerate(PARENT_INDEX):
        if parent >= 0:
            d = src[j] - src[parent]
            n = np.linalg.norm(d)
            if n < 1e-9:
                raise InvalidInput(f"segment ending at {HumanJoint(j).key} has zero length in the source pose")
            out[j] = out[parent] + lengths_m[j] * d / n
    return out


@dataclass(frozen=True)
class Proportions:
    """A randomised body: ``stature_m`` and segment lengths (15,) (0 for the root)."""

    stature_m: float
    lengths_m: np.ndarray


def random_proportions(rng: np.random.Generator, stature_range_m=(1.50, 1.95), jitter: float = 0.05) -> Proportions:
    """Twin lengths scaled to a uniform stature, times ``1 + N(0, jitter)`` per segment kind (left and
    right share it) and ``1 + N(0, jitter / 5)`` per segment (small asymmetry)."""
    stature = float(rng.uniform(*stature_range_m))
    base = HumanTwin.default().segment_lengths_m * (stature / DEFAULT_STATURE_M)
    kind = np.array([HumanJoint(j).name.replace("LEFT_", "").replace("RIGHT_", "") for j in range(len(base))])
    kinds = sorted(set(kind))
    per_kind = dict(zip(kinds, np.clip(1 + rng.normal(0, jitter, len(kinds)), 0.8, 1.2), strict=True))
    factor = np.array([per_kind[k] for k in kind]) * np.clip(1 + rng.normal(0, jitter / 5, len(base)), 0.95, 1.05)
    return Proportions(stature, base * factor)


def _rom_rotation(rng: np.random.Generator, joint: HumanJoint, amplitude: float) -> np.ndarray:
    lim = RANGE_OF_MOTION[joint]
    rest, a, b = (np.asarray(v, dtype=float) for v in (lim.rest_dir, lim.axis_a, lim.axis_b))
    azimuth = rng.uniform(-180, 180)
    swing = np.radians(amplitude * rng.uniform(0, 1) * lim.swing_limit_deg(azimuth))
    toward = np.cos(np.radians(azimuth)) * a + np.sin(np.radians(azimuth)) * b
    twist = np.radians(amplitude * rng.uniform(lim.twist_min, lim.twist_max))
    swing_r = Rotation.from_rotvec(swing * np.cross(rest, toward))
    return (swing_r * Rotation.from_rotvec(twist * rest)).as_matrix()


def sample_rom_rotations(rng: np.random.Generator, amplitude: float = 0.7) -> np.ndarray:
    """(15, 3, 3) twin local rotations, each drawn inside its range of motion (root: identity): uniform
    swing azimuth, swing angle ``U(0, amplitude x cone limit)``, twist ``amplitude x U(twist range)``."""
    r_local = np.broadcast_to(np.eye(3), (len(HumanJoint), 3, 3)).copy()
    for joint in RANGE_OF_MOTION:
        r_local[joint] = _rom_rotation(rng, joint, amplitude)
    return r_local


def sample_rom_pose(rng: np.random.Generator, amplitude: float = 0.7) -> np.ndarray:
    """(15, 3) default-twin pose (body frame, pelvis at the origin) of :func:`sample_rom_rotations`."""
    return HumanTwin.default().forward_kinematics(sample_rom_rotations(rng, amplitude))[0]


@dataclass(frozen=True, eq=False)
class MocapPool:
    """Mocap frames of one split: ``positions_m`` (N, 15, 3) z-up world, ``take_of`` (N,) index into
    ``takes``, ``frame_of`` (N,) frame number in the take (after subsampling)."""

    positions_m: np.ndarray
    take_of: np.ndarray
    frame_of: np.ndarray
    takes: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.positions_m)

    @classmethod
    def load(cls, mocap_dir: str | Path, split: str = "train", target_fps: float = 10.0) -> MocapPool:
        """All ``.bvh(.gz)`` takes under ``mocap_dir`` of ``split`` ("train" / "val"), subsampled to about
        ``target_fps``. Takes that fail to load are skipped with a warning."""
        if split not in SPLITS:
            raise InvalidInput(f"split must be one of {SPLITS}, got {split!r}")
        paths = sorted(p for p in Path(mocap_dir).rglob("*") if p.name.endswith((".bvh", ".bvh.gz")))
        chunks: list[np.ndarray] = []
        take_of: list[np.ndarray] = []
        frame_of: list[np.ndarray] = []
        takes: list[str] = []
        for path in paths:
            take = path.name.removesuffix(".gz").removesuffix(".bvh")
            if take_is_validation(take) != (split == "val"):
                continue
            try:
                m = load_mocap(path)
            except Pose2RobotError as exc:
                log.warning("skipping %s: %s", path, exc)
                continue
            stride = max(1, int(round(m.fps / target_fps)))
            pos = m.positions_m[::stride]
            chunks.append(pos)
            take_of.append(np.full(len(pos), len(takes)))
            frame_of.append(np.arange(len(pos)) * stride)
            takes.append(f"{path.parent.name}/{take}")
        if not chunks:
            raise InvalidInput(f"no loadable BVH takes of split {split!r} under {str(mocap_dir)!r}")
        return cls(np.concatenate(chunks), np.concatenate(take_of), np.concatenate(frame_of), tuple(takes))
