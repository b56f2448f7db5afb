"""One synthetic training sample, an in-process generator for training loops, and shard files.

A sample: pose (mocap frame or range-of-motion sample) -> randomised proportions (:mod:`.poses`) ->
capsule body (:mod:`.body`) -> random camera around the person -> rasterised (:mod:`.raster`), dressed,
composited on a background, occluded and degraded (:mod:`.appearance`). Labels come from the same camera:

* ``kp2d`` (15, 2) px = projection of ``kp3d_cam``; ``kp3d_cam`` (15, 3) m in the OpenCV camera frame;
  ``kp3d_body`` (15, 3) m in the body frame of :func:`pose2robot.vision.skeleton3d.camera_to_body`.
* ``vis`` (15,) uint8, COCO-style: 0 outside the image (or behind the camera), 1 inside but hidden (by
  another body part, or by an occluder box), 2 visible. A joint is self-visible when, within one pixel of
  its projection, the rendered surface belongs to one of the parts touching it (the body's part -> joints
  table).
* Bodies (``SynthConfig.body``): ``"twin"``, the human twin's shipped part meshes (:mod:`.twin_body`), or
  ``"capsules"``, the stand-alone capsule body (:mod:`.body`).
* ``bbox`` (4,) float32 ``x0, y0, x1, y1`` px of the rendered silhouette (before occluders).

Sample ``i`` of a run with seed ``s`` is drawn from ``numpy.random.default_rng([s, i])``: reproducible and
independent of how samples are split over shards or workers.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.twins.human.frames import facing_axes
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.skeleton3d import camera_to_body
from pose2robot.vision.synth.appearance import (
    BackgroundBank,
    add_occluders,
    degrade,
    pattern,
    procedural_background,
    skin_colour,
)
from pose2robot.vision.synth.body import PART_JOINTS, capsule_body
from pose2robot.vision.synth.camera import PinholeCamera, intrinsics, look_at
from pose2robot.vision.synth.poses import MocapPool, random_proportions, retarget, sample_rom_pose
from pose2robot.vision.synth.raster import Mesh, rasterise
from pose2robot.vision.synth.twin_body import twin_body, twin_part_joints

N_JOINTS = len(J)
#: body model name -> (mesh function, part -> joints table)
BODIES = {"twin": (twin_body, twin_part_joints), "capsules": (capsule_body, lambda: PART_JOINTS)}
MAX_TRIES = 20


@dataclass(frozen=True)
class SynthConfig:
    """Randomisation ranges (uniform unless stated). Lengths in metres, angles in degrees."""

    size: int = 128
    body: str = "twin"  # a key of BODIES
    p_sampled_pose: float = 0.25  # share of range-of-motion poses (1.0 when there is no mocap pool)
    rom_amplitude: float = 0.7
    distance_m: tuple[float, float] = (2.0, 6.0)
    camera_height_m: tuple[float, float] = (0.4, 2.4)
    fill: tuple[float, float] = (0.55, 0.95)  # projected person extent / image side
    p_frontal: float = 0.6  # share of cameras within +-60 deg of the person's front; rest all around
    target_jitter_m: float = 0.1
    roll_deg: float = 5.0
    tilt_deg: float = 10.0  # std of the body tilt added to sampled poses
    thickness: tuple[float, float] = (0.85, 1.2)
    part_jitter: float = 0.08
    ambient: tuple[float, float] = (0.25, 0.6)
    p_real_background: float = 0.5
    p_occluder: float = 0.3
    min_joints_in_image: int = 10

    def __post_init__(self) -> None:
        if not 16 <= self.size <= 1024:
            raise InvalidInput(f"size must be 16..1024 px, got {self.size}")
        for name in ("p_sampled_pose", "p_frontal", "p_real_background", "p_occluder"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InvalidInput(f"{name} must be a probability in [0, 1], got {getattr(self, name)}")
        for name in ("distance_m", "camera_height_m", "fill", "thickness", "ambient"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise InvalidInput(f"{name} must be a range 0 <= lo <= hi, got {(lo, hi)}")
        if self.body not in BODIES:
            raise InvalidInput(f"body must be one of {sorted(BODIES)}, got {self.body!r}")
        if not 0 <= self.min_joints_in_image <= N_JOINTS:
            raise InvalidInput(f"min_joints_in_image must be 0..{N_JOINTS}")


@dataclass(frozen=True, eq=False)
class SynthSample:
    """One image and its labels (see the module doc for frames and flags)."""

    image: np.ndarray
    kp2d: np.ndarray
    kp3d_cam: np.ndarray
    kp3d_body: np.ndarray
    vis: np.ndarray
    bbox: np.ndarray
    K: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)


def _dress(rng: np.random.Generator, names: list[str], size: int) -> dict[int, np.ndarray]:
    """Texture (size, size, 3) per part index: skin, top, bottom and shoes, with random sleeve/leg length."""
    skin, top, bottom, shoes = skin_colour(rng), pattern(rng, size, size), pattern(rng, size, size), None
    shoes = pattern(rng, size, size) * 0.6
    long_sleeves, long_legs = rng.uniform() < 0.5, rng.uniform() < 0.75
    out = {}
    for i, name in enumerate(names):
        if name in ("head", "neck") or name.endswith("hand") or (name.endswith("forearm") and not long_sleeves):
            out[i] = np.broadcast_to(skin, (size, size, 3))
        elif name.endswith("foot"):
            out[i] = shoes
        elif name.endswith(("pelvis", "thigh")) or (name.endswith("shank") and long_legs):
            out[i] = bottom
        elif name.endswith("shank"):
            out[i] = np.broadcast_to(skin, (size, size, 3))
        else:
            out[i] = top
    return out


def random_rom_pose(rng: np.random.Generator, cfg: SynthConfig) -> np.ndarray:
    """(15, 3) world-frame pose drawn inside the twin's range of motion (amplitude ``cfg.rom_amplitude``),
    tilted by ``N(0, cfg.tilt_deg)`` about the horizontal axes and turned to a uniform heading."""
    tilt = Rotation.from_rotvec(np.r_[rng.normal(0, np.radians(cfg.tilt_deg), 2), rng.uniform(-np.pi, np.pi)])
    return tilt.apply(sample_rom_pose(rng, cfg.rom_amplitude))


def random_camera(rng: np.random.Generator, cfg: SynthConfig, p_world: np.ndarray) -> PinholeCamera:
    """A camera of the renderer's distribution looking at the world-frame pose ``p_world`` (15, 3)."""
    fwd, _, _ = facing_axes(p_world)
    facing = np.arctan2(fwd[1], fwd[0])
    if rng.uniform() < cfg.p_frontal:
        azimuth = facing + np.radians(rng.uniform(-60, 60))
    else:
        azimuth = rng.uniform(-np.pi, np.pi)
    floor = p_world[:, 2].min() - 0.07
    centre = 0.5 * (p_world.min(axis=0) + p_world.max(axis=0))
    target = centre + rng.normal(0, cfg.target_jitter_m, 3)
    d = rng.uniform(*cfg.distance_m)
    eye = np.array(
        [
            centre[0] + d * np.cos(azimuth),
            centre[1] + d * np.sin(azimuth),
            floor + rng.uniform(*cfg.camera_height_m),
        ]
    )
    T = look_at(eye, target, roll_rad=np.radians(rng.normal(0, cfg.roll_deg)))
    unit = PinholeCamera(intrinsics(1.0, cfg.size, cfg.size), T, cfg.size, cfg.size)
    p_cam = unit.world_to_camera(p_world)
    xy = p_cam[:, :2] / np.maximum(p_cam[:, 2:3], 1e-3)
    extent = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1e-3)
    focal = rng.uniform(*cfg.fill) * cfg.size / extent
    return PinholeCamera(intrinsics(focal, cfg.size, cfg.size), T, cfg.size, cfg.size)


def joint_visibility(
    uv: np.ndarray,
    z: np.ndarray,
    part: np.ndarray,
    names: list[str],
    occluded: np.ndarray | None = None,
    part_joints: dict[str, tuple[J, ...]] = PART_JOINTS,
) -> np.ndarray:
    """(15,) uint8 flags 0/1/2 (module doc) from pixels ``uv`` (15, 2), depths ``z`` (15,), the part-index
    image (indices into ``names``), an optional occluder mask and the part -> joints table."""
    h, w = part.shape
    vis = np.zeros(N_JOINTS, dtype=np.uint8)
    for j in J:
        u, v = np.round(uv[j]).astype(int)
        if z[j] <= 0 or not (0 <= u < w and 0 <= v < h):
            continue
        own = [i for i, n in enumerate(names) if j in part_joints[n]]
        window = part[max(v - 1, 0) : v + 2, max(u - 1, 0) : u + 2]
        hidden = not np.isin(window, own).any() or (occluded is not None and occluded[v, u])
        vis[j] = 1 if hidden else 2
    return vis


def render_sample(
    rng: np.random.Generator,
    cfg: SynthConfig,
    source_pose: np.ndarray,
    backgrounds: BackgroundBank | None = None,
    meta: dict[str, Any] | None = None,
) -> SynthSample | None:
    """Render ``source_pose`` (15, 3, z up; its segment directions are kept) once; None when the random
    camera saw fewer than ``cfg.min_joints_in_image`` joints (the caller draws again)."""
    size = cfg.size
    props = random_proportions(rng)
    p = retarget(source_pose, props.lengths_m)
    thickness = rng.uniform(*cfg.thickness)
    make_body, part_joints = BODIES[cfg.body]
    table = part_joints()
    jitter = {n: float(np.clip(1 + rng.normal(0, cfg.part_jitter), 0.7, 1.4)) for n in table}
    parts = make_body(p, props.stature_m, thickness, jitter)
    cam = random_camera(rng, cfg, p)
    kp3d_cam = cam.world_to_camera(p)
    kp2d = cam.project_camera(kp3d_cam)
    if int((cam.in_image(kp2d) & (kp3d_cam[:, 2] > 0)).sum()) < cfg.min_joints_in_image:
        return None
    light = np.array([rng.uniform(-1, 1), rng.uniform(-0.2, 1), rng.uniform(0.2, 1.5)])
    names = [n for n, _, _ in parts]
    raster = rasterise(
        [Mesh(cam.world_to_camera(v), f) for _, v, f in parts],
        cam.K,
        size,
        size,
        light,
        ambient=rng.uniform(*cfg.ambient),
    )
    if not raster.mask.any():
        return None
    if backgrounds is not None and len(backgrounds) and rng.uniform() < cfg.p_real_background:
        use_real, background = True, backgrounds.sample(rng)
    else:
        use_real, background = False, procedural_background(rng, size)
    image = background.astype(np.float32)
    tint = rng.uniform(0.8, 1.2, 3)
    for i, tex in _dress(rng, names, size).items():
        m = raster.part == i
        image[m] = np.clip(tex[m] * (raster.shade[m, None] * tint), 0, 255)
    image = image.astype(np.uint8)
    occ = add_occluders(rng, image, int(rng.integers(1, 3))) if rng.uniform() < cfg.p_occluder else None
    vis = joint_visibility(kp2d, kp3d_cam[:, 2], raster.part, names, occ, table)
    ys, xs = np.nonzero(raster.mask)
    bbox = np.array([xs.min(), ys.min(), xs.max(), ys.max()], dtype=np.float32)
    info = dict(
        meta or {},
        stature_m=props.stature_m,
        thickness=thickness,
        real_background=bool(use_real),
        occluders=occ is not None,
        camera_position_world=cam.position_world.round(4).tolist(),
        T_camera_world=cam.T_camera_world.round(6).tolist(),
    )
    return SynthSample(
        degrade(rng, image),
        kp2d.astype(np.float32),
        kp3d_cam.astype(np.float32),
        camera_to_body(kp3d_cam).astype(np.float32),
        vis,
        bbox,
        cam.K.astype(np.float32),
        info,
    )


class SynthGenerator:
    """Endless, reproducible stream of :class:`SynthSample` for a training loop.

    >>> gen = SynthGenerator(SynthConfig(size=128), pool, backgrounds, seed=0)   # doctest: +SKIP
    >>> batch = gen.batch(64)          # dict of stacked arrays, the same keys as a shard
    """

    def __init__(
        self,
        cfg: SynthConfig,
        pool: MocapPool | None = None,
        backgrounds: BackgroundBank | None = None,
        seed: int = 0,
    ) -> None:
        self.cfg, self.pool, self.backgrounds, self.seed = cfg, pool, backgrounds, int(seed)
        self._next = 0

    def sample_at(self, index: int) -> SynthSample:
        """Sample number ``index`` of this seed (the same whatever was drawn before)."""
        rng = np.random.default_rng([self.seed, index])
        for _ in range(MAX_TRIES):
            pose, meta = self._pose(rng)
            sample = render_sample(rng, self.cfg, pose, self.backgrounds, dict(meta, index=index, seed=self.seed))
            if sample is not None:
                return sample
        raise InvalidInput(f"no usable view in {MAX_TRIES} tries; check SynthConfig ranges ({self.cfg})")

    def _pose(self, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
        if self.pool is None or rng.uniform() < self.cfg.p_sampled_pose:
            return random_rom_pose(rng, self.cfg), {"pose": "range_of_motion"}
        k = int(rng.integers(len(self.pool)))
        return self.pool.positions_m[k], {
            "pose": "mocap",
            "take": self.pool.takes[self.pool.take_of[k]],
            "frame": int(self.pool.frame_of[k]),
        }

    def __iter__(self) -> Iterator[SynthSample]:
        while True:
            yield self.sample_at(self._next)
            self._next += 1

    def batch(self, n: int, start: int | None = None) -> dict[str, np.ndarray]:
        """Samples ``start .. start + n - 1`` (default: continue the stream) stacked like a shard."""
        first = self._next if start is None else start
        samples = [self.sample_at(first + i) for i in range(n)]
        if start is None:
            self._next += n
        return stack(samples)


def stack(samples: list[SynthSample]) -> dict[str, np.ndarray]:
    """Stack samples into arrays: images (N, H, W, 3) uint8, kp2d, kp3d_cam, kp3d_body, vis, bbox, K, and
    meta (N,) JSON strings."""
    out = {
        key: np.stack([getattr(s, key) for s in samples])
        for key in ("image", "kp2d", "kp3d_cam", "kp3d_body", "vis", "bbox", "K")
    }
    out["images"] = out.pop("image")
    out["meta"] = np.array([json.dumps(s.meta) for s in samples])
    return out


def config_json(cfg: SynthConfig) -> str:
    return json.dumps(asdict(cfg))
