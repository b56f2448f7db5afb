"""Motion-capture takes (BVH) -> sequences of the project's 15-joint skeletons.

A :class:`RigMap` names, for one family of BVH rigs, the BVH joints behind each of the 15 joints; the rig is
auto-detected from the joint names (:data:`RIGS`). Definitions (as for every skeleton of the project):

* ``pelvis`` = midpoint of the two hip joints (UpperLeg / Thigh origins), not the rig's Hips root;
  ``neck`` = origin of the rig's neck joint (base of the neck); shoulders = UpperArm origins (not the
  clavicle); elbow / wrist = LowerArm / Hand origins; hip / knee / ankle = UpperLeg / LowerLeg / Foot origins.
* ``head`` = top of the head (vertex). Rigs whose Head End Site marks the vertex use it. Others (Bandai-Namco:
  the End Site is 0 cm in 331 of its 342 files and a 10 cm stub in 11; CMU iClone: no End Site) extrapolate
  along the head's own bone axis ``u_head = R_world_head · unit(OFFSET_head)`` (the neck direction carried
  by the head's rotation): ``head = p_head_joint + d · u_head`` with one ``d`` per take,
  ``d = HEAD_TOP_PER_TORSO · median|s − p| − median((p_head_joint − s) · unit(s − p))``, where ``s`` is the
  shoulder midpoint and ``p`` the pelvis. ``HEAD_TOP_PER_TORSO = 0.182 / 0.288``: in Winter's anthropometric
  table (Biomechanics and Motor Control of Human Movement, fig. 4.1) the vertex is 0.182 H above the
  shoulders and the shoulders 0.288 H above the hip joints. So in an upright pose the vertex sits 0.632 torso
  lengths above the shoulder line.

Units: the file's length unit is chosen among m, cm, mm and inch as the one that makes the median leg
length (hip->knee + knee->ankle) closest to :data:`TYPICAL_LEG_M` on a log scale; a take whose leg length
is not within a factor 1.6 of it in any unit is refused. Axes: the up axis is the world axis (with sign) that
the median pelvis->neck vector points along most (BVH files are usually +Y up); positions are rotated by the
proper rotation (det +1) taking it to +z, which keeps left and right (a cyclic permutation for +Y:
``(x, y, z)_bvh -> (z, x, y)``). The horizontal heading and origin are the file's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.sequences.bvh import END_SITE_SUFFIX, BvhSkeleton, bvh_world_pose, load_bvh
from pose2robot.twins.human.joints import ARM_JOINTS, PARENT, HumanJoint
from pose2robot.twins.human.skeleton import UNIT_TO_M
from pose2robot.vecmath import unit

log = logging.getLogger(__name__)
J = HumanJoint

HEAD_TOP_PER_TORSO = 0.182 / 0.288
TYPICAL_LEG_M = 0.85
_DIRECT = (
    J.NECK,
    J.LEFT_SHOULDER,
    J.LEFT_ELBOW,
    J.LEFT_WRIST,
    J.RIGHT_SHOULDER,
    J.RIGHT_ELBOW,
    J.RIGHT_WRIST,
    J.LEFT_HIP,
    J.LEFT_KNEE,
    J.LEFT_ANKLE,
    J.RIGHT_HIP,
    J.RIGHT_KNEE,
    J.RIGHT_ANKLE,
)


@dataclass(frozen=True)
class RigMap:
    """BVH joint names of one rig family: ``joints`` maps the 13 joints other than pelvis and head to BVH
    joints; ``head_joint`` is the skull joint; ``head_end_site_is_top`` says whether its End Site is the
    vertex."""

    name: str
    joints: dict[HumanJoint, str]
    head_joint: str
    head_end_site_is_top: bool

    def __post_init__(self) -> None:
        missing = [j.key for j in _DIRECT if j not in self.joints]
        if missing:
            raise InvalidInput(f"rig {self.name!r} does not map {missing}")

    def matches(self, skeleton: BvhSkeleton) -> bool:
        return all(n in skeleton.names for n in [*self.joints.values(), self.head_joint])


_LIMB = ("SHOULDER", "ELBOW", "WRIST", "HIP", "KNEE", "ANKLE")


def _rig_joints(neck: str, limbs: tuple[str, ...], left: str, right: str) -> dict[HumanJoint, str]:
    """Joint map from a neck name and six per-side templates ({s} = side token) in :data:`_LIMB` order."""
    out = {J.NECK: neck}
    for side, token in (("LEFT", left), ("RIGHT", right)):
        for part, template in zip(_LIMB, limbs, strict=True):
            out[HumanJoint[f"{side}_{part}"]] = template.format(s=token)
    return out


RIGS: tuple[RigMap, ...] = (
    RigMap(
        "bandai_namco",
        _rig_joints(
            "Neck",
            ("UpperArm_{s}", "LowerArm_{s}", "Hand_{s}", "UpperLeg_{s}", "LowerLeg_{s}", "Foot_{s}"),
            "L",
            "R",
        ),
        head_joint="Head",
        head_end_site_is_top=False,
    ),
    RigMap(
        "cmu_iclone_cc",
        _rig_joints(
            "CC_Base_NeckTwist01",
            (
                "CC_Base_{s}_Upperarm",
                "CC_Base_{s}_Forearm",
                "CC_Base_{s}_Hand",
                "CC_Base_{s}_Thigh",
                "CC_Base_{s}_Calf",
                "CC_Base_{s}_Foot",
            ),
            "L",
            "R",
        ),
        head_joint="CC_Base_Head",
        head_end_site_is_top=False,
    ),
    # Classic CMU / MotionBuilder naming (LeftUpLeg, LeftArm, ...); its Head End Site is the vertex.
    RigMap(
        "cmu_classic",
        _rig_joints("Neck", ("{s}Arm", "{s}ForeArm", "{s}Hand", "{s}UpLeg", "{s}Leg", "{s}Foot"), "Left", "Right"),
        head_joint="Head",
        head_end_site_is_top=True,
    ),
)


def detect_rig(skeleton: BvhSkeleton) -> RigMap:
    """The first rig of :data:`RIGS` whose joint names all occur in ``skeleton``."""
    for rig in RIGS:
        if rig.matches(skeleton):
            return rig
    raise InvalidInput(
        f"BVH joint names match no known rig (known: {[r.name for r in RIGS]}); first names: {skeleton.names[:10]}"
    )


@dataclass(frozen=True, eq=False)
class MocapSkeletons:
    """One take as 15-joint skeletons: ``positions_m`` (F, 15, 3), metres, z-up right-handed world frame,
    joints in :class:`HumanJoint` order; ``fps`` frames per second (after subsampling)."""

    positions_m: np.ndarray
    fps: float
    source: str
    take: str
    rig: str

    def __post_init__(self) -> None:
        p = np.asarray(self.positions_m, dtype=float)
        if p.ndim != 3 or p.shape[1:] != (len(HumanJoint), 3) or not np.all(np.isfinite(p)):
            raise InvalidInput(f"positions_m must be finite (F, {len(HumanJoint)}, 3), got {p.shape}")
        p.setflags(write=False)
        object.__setattr__(self, "positions_m", p)

    def __len__(self) -> int:
        return len(self.positions_m)

    def segment_lengths_m(self) -> dict[str, np.ndarray]:
        """Per-frame length (F,) of every segment parent->child, keyed ``"<parent>-<child>"``."""
        p = self.positions_m
        return {
            f"{par.key}-{j.key}": np.linalg.norm(p[:, j] - p[:, par], axis=1)
            for j, par in PARENT.items()
            if par is not None
        }


def rotation_to_z_up(up_axis: int, up_sign: float) -> np.ndarray:
    """Proper rotation (3, 3) mapping world axis ``up_axis`` (0/1/2) with sign ``up_sign`` onto +z."""
    perm = np.roll(np.eye(3), shift=2 - up_axis, axis=0)  # cyclic permutation, new z = old up axis
    flip = np.diag([1.0, -1.0, -1.0]) if up_sign < 0 else np.eye(3)  # 180 deg about x
    return flip @ perm


def _head_end_site(skeleton: BvhSkeleton, rig: RigMap) -> int | None:
    """Index of the Head End Site when the rig marks the vertex with it (non-zero offset), else None."""
    name = rig.head_joint + END_SITE_SUFFIX
    if (
        rig.head_end_site_is_top
        and name in skeleton.names
        and np.linalg.norm(skeleton.offsets[skeleton.index(name)]) > 0
    ):
        return skeleton.index(name)
    return None


def _head_axis(skeleton: BvhSkeleton, rig: RigMap, rot: np.ndarray) -> np.ndarray:
    """(F, 3) unit head bone axis ``u_head = R_world_head · unit(OFFSET_head)``."""
    head = skeleton.index(rig.head_joint)
    return unit(np.einsum("fab,b->fa", rot[:, head], unit(skeleton.offsets[head])))


def _head_top_distance(p_head: np.ndarray, shoulder_mid: np.ndarray, pelvis: np.ndarray) -> float:
    """The take's ``d`` (file units, >= 0) of the module doc from (F, 3) head joint, shoulder mid, pelvis."""
    torso = shoulder_mid - pelvis
    above_shoulders = np.einsum("fa,fa->f", p_head - shoulder_mid, unit(torso))
    d = HEAD_TOP_PER_TORSO * np.median(np.linalg.norm(torso, axis=1)) - np.median(above_shoulders)
    return max(float(d), 0.0)


def _unit_scale(p15: np.ndarray) -> float:
    leg = np.median(
        np.linalg.norm(p15[:, J.LEFT_KNEE] - p15[:, J.LEFT_HIP], axis=1)
        + np.linalg.norm(p15[:, J.LEFT_ANKLE] - p15[:, J.LEFT_KNEE], axis=1)
    )
    name, scale = min(UNIT_TO_M.items(), key=lambda kv: abs(np.log(leg * kv[1] / TYPICAL_LEG_M)))
    if abs(np.log(leg * scale / TYPICAL_LEG_M)) > np.log(1.6):
        raise InvalidInput(
            f"leg length {leg:.4g} (file units) fits no unit of {sorted(UNIT_TO_M)} (expected about {TYPICAL_LEG_M} m)"
        )
    log.debug("BVH unit %s (leg %.4g file units)", name, leg)
    return scale


def is_tpose(positions_m: np.ndarray, tol_deg: float = 20.0) -> np.ndarray:
    """(F,) bool: both arms straight and horizontal, pointing away from each other (a rig's T-pose)."""
    p = positions_m
    ok = np.ones(len(p), dtype=bool)
    dirs = []
    for s, e, w in ARM_JOINTS.values():
        upper, fore = unit(p[:, e] - p[:, s]), unit(p[:, w] - p[:, e])
        straight = np.einsum("fa,fa->f", upper, fore) > np.cos(np.radians(tol_deg))
        horizontal = np.abs(upper[:, 2]) < np.sin(np.radians(tol_deg))
        ok &= straight & horizontal
        dirs.append(upper)
    return ok & (np.einsum("fa,fa->f", dirs[0], dirs[1]) < -np.cos(np.radians(2 * tol_deg)))


@dataclass(frozen=True, eq=False)
class MocapCalibration:
    """What turns one BVH rig's world positions into 15-joint skeletons (module doc): the rig, the proper
    rotation ``R_zup_file`` (3, 3) taking the file's up axis to +z, ``m_per_unit`` and the head-top distance
    ``head_top_d`` (file units; None when the rig's End Site marks the vertex). A whole take decides them
    from all its frames (:func:`mocap_from_bvh`); a live stream from its first frame(s)."""

    rig: RigMap
    R_zup_file: np.ndarray
    m_per_unit: float
    head_top_d: float | None

    @classmethod
    def of(cls, skeleton: BvhSkeleton, motion: np.ndarray) -> MocapCalibration:
        """Decide the calibration from the frames ``motion`` (F, C), F >= 1."""
        if len(motion) == 0:
            raise InvalidInput("a BVH take needs at least one frame to decide its units and up axis")
        rig = detect_rig(skeleton)
        pos, rot = bvh_world_pose(skeleton, motion)
        p15 = _direct_joints(skeleton, rig, pos)
        d = None
        if _head_end_site(skeleton, rig) is None:
            shoulder_mid = 0.5 * (p15[:, J.LEFT_SHOULDER] + p15[:, J.RIGHT_SHOULDER])
            d = _head_top_distance(pos[:, skeleton.index(rig.head_joint)], shoulder_mid, p15[:, J.PELVIS])
        up = np.median(p15[:, J.NECK] - p15[:, J.PELVIS], axis=0)
        axis = int(np.argmax(np.abs(up)))
        return cls(rig, rotation_to_z_up(axis, np.sign(up[axis])), _unit_scale(p15), d)

    def skeletons_m(self, skeleton: BvhSkeleton, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """(F, 15, 3) metres, z up, from world positions (F, N, 3) and rotations (F, N, 3, 3) of the rig."""
        p15 = _direct_joints(skeleton, self.rig, pos)
        end = _head_end_site(skeleton, self.rig)
        if end is not None:
            p15[:, J.HEAD] = pos[:, end]
        else:
            assert self.head_top_d is not None
            u_head = _head_axis(skeleton, self.rig, rot)
            p15[:, J.HEAD] = pos[:, skeleton.index(self.rig.head_joint)] + self.head_top_d * u_head
        return p15 @ self.R_zup_file.T * self.m_per_unit

    def nodes(self, skeleton: BvhSkeleton) -> tuple[int, ...]:
        """The BVH nodes these skeletons read (with their ancestors: all forward kinematics needs)."""
        names = [*self.rig.joints.values(), self.rig.head_joint]
        end = _head_end_site(skeleton, self.rig)
        wanted = {skeleton.index(n) for n in names} | ({end} if end is not None else set())
        closed = set()
        for i in wanted:
            while i >= 0 and i not in closed:
                closed.add(i)
                i = skeleton.parents[i]
        return tuple(sorted(closed))


def _direct_joints(skeleton: BvhSkeleton, rig: RigMap, pos: np.ndarray) -> np.ndarray:
    """(F, 15, 3) file units: the 13 directly mapped joints and the pelvis (head left at 0)."""
    p15 = np.zeros((len(pos), len(HumanJoint), 3))
    for joint in _DIRECT:
        p15[:, joint] = pos[:, skeleton.index(rig.joints[joint])]
    p15[:, J.PELVIS] = 0.5 * (p15[:, J.LEFT_HIP] + p15[:, J.RIGHT_HIP])
    return p15


def mocap_from_bvh(
    skeleton: BvhSkeleton,
    motion: np.ndarray,
    frame_time_s: float,
    *,
    take: str = "",
    source: str = "",
    stride: int = 1,
    skip_tpose: bool = True,
    max_tpose_frames: int = 5,
) -> MocapSkeletons:
    """Convert one parsed BVH take to :class:`MocapSkeletons` (see the module doc for every definition).

    ``stride`` keeps every stride-th frame; ``skip_tpose`` drops up to ``max_tpose_frames`` leading frames
    that are T-poses (converters put one first), detected by :func:`is_tpose`.
    """
    if stride < 1:
        raise InvalidInput(f"stride must be a positive integer, got {stride}")
    if len(motion) == 0:
        raise InvalidInput(f"take {take!r} has no frames")
    calibration = MocapCalibration.of(skeleton, motion)
    pos, rot = bvh_world_pose(skeleton, motion)
    p15 = calibration.skeletons_m(skeleton, pos, rot)
    if skip_tpose:
        lead = is_tpose(p15[:max_tpose_frames])
        n_skip = int(np.argmin(lead)) if not lead.all() else len(lead)
        if n_skip and n_skip < len(p15):
            log.info("take %s: dropping %d leading T-pose frame(s)", take, n_skip)
            p15 = p15[n_skip:]
    return MocapSkeletons(
        p15[::stride], fps=1.0 / (frame_time_s * stride), source=source, take=take, rig=calibration.rig.name
    )


def load_mocap(path: str | Path, *, source: str = "", stride: int = 1, skip_tpose: bool = True) -> MocapSkeletons:
    """Load a ``.bvh`` / ``.bvh.gz`` take as :class:`MocapSkeletons` (take = file name without suffixes)."""
    path = Path(path)
    skeleton, motion, frame_time = load_bvh(path)
    take = path.name.removesuffix(".gz").removesuffix(".bvh")
    try:
        return mocap_from_bvh(
            skeleton,
            motion,
            frame_time,
            take=take,
            source=source or path.parent.name,
            stride=stride,
            skip_tpose=skip_tpose,
        )
    except InvalidInput as exc:
        raise InvalidInput(f"{path.name}: {exc}") from None
