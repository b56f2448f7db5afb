"""The YuMi digital twin: joint table and forward kinematics read from models/yumi/yumi.urdf.

Pure numpy at run time (the URDF is parsed once by :mod:`pose2robot.twins.urdf`). Frames follow the URDF: every
revolute joint ``i`` has an origin ``T_parent_joint`` (4x4, parent link frame -> joint frame at q = 0)
and a unit axis ``a`` in that frame; its child link frame is::

    T_body_child = T_body_parent @ T_parent_joint @ Rot(a, q_i)
    Rot(a, q) = I + sin(q) [a]x + (1 - cos(q)) [a]x^2        (Rodrigues; [a]x = cross-product matrix)

so the child frame's origin lies on the joint axis. All poses are ``T_yumi_body_<frame>`` in metres, with
``yumi_body`` = robot base (x forward, y left, z up). Angles are radians, equal to ABB axis angles.

Joint order is :class:`~pose2robot.twins.yumi.joints.YumiJoint` (left arm ABB axes 1, 2, 7, 3, 4, 5, 6,
then the right arm); one arm's 7-vector ``q7`` is that arm's slice in the same chain order.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.errors import InvalidInput
from pose2robot.resources import asset_path
from pose2robot.twins.urdf import parse_urdf
from pose2robot.twins.yumi.joints import ARM_SIDES, URDF_JOINT_NAMES, arm_slice, check_joint_limits

ROOT_LINK = "yumi_body"
#: Link that carries the tool flange (ABB tool0 orientation) of each arm.
FLANGE_LINK = {"left": "gripper_l_base", "right": "gripper_r_base"}
N_ARM = 7


@dataclass(frozen=True, eq=False)
class JointSpec:
    """One revolute arm joint as written in the URDF (eq=False: identity comparison, arrays inside).

    origin: (4, 4) T_parent_joint; axis: (3,) unit axis in the joint frame; lower/upper in rad;
    velocity in rad/s.
    """

    name: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float

    def __post_init__(self) -> None:
        if self.origin.shape != (4, 4) or self.axis.shape != (3,):
            raise InvalidInput(f"joint {self.name}: origin must be 4x4 and axis a 3-vector")
        if abs(np.linalg.norm(self.axis) - 1.0) > 1e-6:
            raise InvalidInput(f"joint {self.name}: axis {self.axis} is not a unit vector")
        if not (self.lower < self.upper and self.velocity > 0):
            raise InvalidInput(f"joint {self.name}: need lower < upper and velocity > 0")
        self.origin.setflags(write=False)
        self.axis.setflags(write=False)


def _parse_urdf(path: Path) -> tuple[dict[str, JointSpec], list[tuple[str, str, np.ndarray]]]:
    """Revolute joints by name and fixed joints as (parent, child, T_parent_child), from the shared reader."""
    urdf = parse_urdf(path, what="YuMi URDF")
    revolute: dict[str, JointSpec] = {}
    fixed: list[tuple[str, str, np.ndarray]] = []
    for j in urdf.joints:
        if j.type == "fixed":
            fixed.append((j.parent, j.child, j.origin))
        elif j.type == "revolute":
            if j.lower is None and j.upper is None and j.velocity is None:
                raise InvalidInput(f"{path}: revolute joint {j.name} has no <limit>")
            revolute[j.name] = JointSpec(
                name=j.name,
                parent=j.parent,
                child=j.child,
                origin=j.origin,
                axis=j.axis,
                lower=float("nan") if j.lower is None else j.lower,
                upper=float("nan") if j.upper is None else j.upper,
                velocity=float("nan") if j.velocity is None else j.velocity,
            )
        else:
            raise InvalidInput(
                f"{path}: joint {j.name} has type {j.type!r}; the YuMi twin supports only revolute and fixed joints"
            )
    missing = [n for n in URDF_JOINT_NAMES if n not in revolute]
    extra = [n for n in revolute if n not in URDF_JOINT_NAMES]
    if missing or extra:
        raise InvalidInput(
            f"{path}: revolute joints must be exactly {list(URDF_JOINT_NAMES)}; missing {missing}, unexpected {extra}"
        )
    return revolute, fixed


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@dataclass(frozen=True, eq=False)
class _ArmChain:
    """Precomputed constants of one arm: origins (7,4,4), [a]x and [a]x^2 (7,3,3), the origins' first two
    columns (7,4) for the +z fast path, whether every axis is +z, and T_link7_flange (4,4)."""

    origins: np.ndarray
    K: np.ndarray
    K2: np.ndarray
    col0: np.ndarray
    col1: np.ndarray
    z_axes: bool
    flange: np.ndarray

    @classmethod
    def from_specs(cls, specs: tuple[JointSpec, ...], flange: np.ndarray) -> _ArmChain:
        origins = np.stack([s.origin for s in specs])
        K = np.stack([_skew(s.axis) for s in specs])
        z_axes = all(np.array_equal(s.axis, [0.0, 0.0, 1.0]) for s in specs)
        return cls(
            origins,
            K,
            K @ K,
            np.ascontiguousarray(origins[:, :, 0]),
            np.ascontiguousarray(origins[:, :, 1]),
            z_axes,
            flange,
        )


def _as_angles(q: ArrayLike, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{what} must be numeric joint angles in radians: {exc}") from exc
    batch = shape[0] == -1
    ok = arr.ndim == len(shape) and arr.shape[1:] == shape[1:] if batch else arr.shape == shape
    if not ok:
        wanted = "(N, " + ", ".join(map(str, shape[1:])) + ")" if batch else str(shape)
        raise InvalidInput(
            f"{what} must have shape {wanted} (joint angles in rad, order {_order_text(shape)}), got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise InvalidInput(f"{what} contains non-finite values (NaN/inf); every joint angle must be finite")
    return arr


def _order_text(shape: tuple[int, ...]) -> str:
    names = URDF_JOINT_NAMES if shape[-1] == 14 else tuple(n[:-2] + "_<l|r>" for n in URDF_JOINT_NAMES[:7])
    return "[" + ", ".join(names) + "]"


class YumiModel:
    """Kinematic twin of the dual-arm YuMi. Build with :meth:`load` (or the cached :meth:`default`)."""

    def __init__(self, joints: dict[str, JointSpec], fixed: list[tuple[str, str, np.ndarray]]) -> None:
        self.joints: tuple[JointSpec, ...] = tuple(joints[n] for n in URDF_JOINT_NAMES)
        self.lower = np.array([j.lower for j in self.joints])
        self.upper = np.array([j.upper for j in self.joints])
        self.velocity = np.array([j.velocity for j in self.joints])
        for a in (self.lower, self.upper, self.velocity):
            a.setflags(write=False)
        self._fixed = _topological(fixed, {j.child for j in self.joints} | {ROOT_LINK})
        fixed_T = {child: (parent, T) for parent, child, T in self._fixed}
        self.flange: dict[str, np.ndarray] = {}
        self._chains: dict[str, _ArmChain] = {}
        for side in ARM_SIDES:
            chain = self.joints[arm_slice(side)]
            expected_parent = ROOT_LINK
            for spec in chain:
                if spec.parent != expected_parent:
                    raise InvalidInput(
                        f"joint {spec.name} hangs from {spec.parent}, expected {expected_parent} "
                        "(arm joints must form one chain in order 1, 2, 7, 3, 4, 5, 6)"
                    )
                expected_parent = spec.child
            flange = _fixed_path(fixed_T, FLANGE_LINK[side], chain[-1].child)
            flange.setflags(write=False)
            self.flange[side] = flange
            self._chains[side] = _ArmChain.from_specs(chain, flange)

    @classmethod
    def load(cls, urdf_path: str | Path | None = None) -> YumiModel:
        """Read a YuMi URDF (default: the shipped models/yumi/yumi.urdf)."""
        path = Path(urdf_path) if urdf_path is not None else asset_path("models", "yumi", "yumi.urdf")
        return cls(*_parse_urdf(path))

    @classmethod
    def default(cls) -> YumiModel:
        """The shipped model, loaded once per process."""
        return _default_model()

    # ---- forward kinematics -------------------------------------------------------------------------
    def arm_frames_batch(self, side: str, Q: ArrayLike) -> np.ndarray:
        """(N, 8, 4, 4) T_yumi_body_frame for the 7 joint (child link) frames and the flange, per row of
        ``Q`` (N, 7), chain order 1, 2, 7, 3, 4, 5, 6."""
        chain = self._chain(side)
        Q = _as_angles(Q, (-1, N_ARM), f"{side} arm joint batch Q")
        return _arm_frames_batch(chain, Q)

    def arm_frames(self, side: str, q7: ArrayLike) -> np.ndarray:
        """(8, 4, 4) T_yumi_body_frame of one arm's 7 joint frames then its flange (gripper base)."""
        chain = self._chain(side)
        q = _as_angles(q7, (N_ARM,), f"{side} arm joint vector q7")
        return _arm_frames(chain, q)

    def fk(self, q14: ArrayLike) -> dict[str, np.ndarray]:
        """T_yumi_body_link (4, 4) of every link in the URDF, for a (14,) canonical joint vector."""
        q = _as_angles(q14, (14,), "joint vector q14")
        poses = {ROOT_LINK: np.eye(4)}
        for side in ARM_SIDES:
            frames = _arm_frames(self._chains[side], q[arm_slice(side)])
            for spec, T in zip(self.joints[arm_slice(side)], frames[:N_ARM], strict=True):
                poses[spec.child] = T
        for parent, child, T in self._fixed:
            poses[child] = poses[parent] @ T
        return poses

    def joint_positions(self, q14: ArrayLike) -> np.ndarray:
        """(14, 3) position (m, yumi_body) of each joint frame origin, a point on that joint's axis."""
        return self._joint_frames(q14)[:, :3, 3]

    def joint_axes(self, q14: ArrayLike) -> np.ndarray:
        """(14, 3) unit joint axes in yumi_body."""
        frames = self._joint_frames(q14)
        axes = np.stack([j.axis for j in self.joints])
        axes_body: np.ndarray = np.einsum("nij,nj->ni", frames[:, :3, :3], axes)
        return axes_body

    def check_limits(self, q14: ArrayLike, tol_rad: float = 0.0) -> None:
        """Raise :class:`JointLimitError` naming every joint outside ABB's range (fields: the first one), or
        InvalidInput if a value is non-finite."""
        q = _as_angles(q14, (14,), "joint vector q14")
        check_joint_limits(q, tol_rad, "YuMi joint limits violated")

    # ---- helpers ----------------------------------------------------------------------------------------
    def _joint_frames(self, q14: ArrayLike) -> np.ndarray:
        q = _as_angles(q14, (14,), "joint vector q14")
        return np.concatenate([_arm_frames(self._chains[s], q[arm_slice(s)])[:N_ARM] for s in ARM_SIDES])

    def _chain(self, side: str) -> _ArmChain:
        try:
            return self._chains[side]
        except (KeyError, TypeError):
            raise InvalidInput(f"side must be one of {ARM_SIDES}, got {side!r}") from None


def _local_transforms(chain: _ArmChain, Q: np.ndarray) -> np.ndarray:
    """T_parent_child = O @ Rot(a, q) for all 7 joints, Q (..., 7) -> (..., 7, 4, 4).

    With every axis = +z (the shipped URDF), O @ Rz(q) only mixes O's first two columns:
    col0 = cos q * O[:, 0] + sin q * O[:, 1], col1 = cos q * O[:, 1] - sin q * O[:, 0]; otherwise Rodrigues.
    """
    local = chain.origins.copy() if Q.ndim == 1 else np.broadcast_to(chain.origins, Q.shape + (4, 4)).copy()
    if chain.z_axes:
        s, c = np.sin(Q)[..., None], np.cos(Q)[..., None]
        local[..., 0] = c * chain.col0 + s * chain.col1
        local[..., 1] = c * chain.col1 - s * chain.col0
    else:
        s, c = np.sin(Q)[..., None, None], np.cos(Q)[..., None, None]
        R = np.eye(3) + s * chain.K + (1.0 - c) * chain.K2  # (..., 7, 3, 3)
        local[..., :3, :3] = chain.origins[:, :3, :3] @ R
    return local


def _arm_frames(chain: _ArmChain, q: np.ndarray) -> np.ndarray:
    """Core FK of one configuration: q (7,) rad -> (8, 4, 4), 7 chained products then the flange."""
    local = _local_transforms(chain, q)
    out = np.empty((N_ARM + 1, 4, 4))
    out[0] = local[0]
    for i in range(1, N_ARM):
        np.matmul(out[i - 1], local[i], out=out[i])
    np.matmul(out[N_ARM - 1], chain.flange, out=out[N_ARM])
    return out


def _arm_frames_batch(chain: _ArmChain, Q: np.ndarray) -> np.ndarray:
    """Core FK of many configurations: Q (N, 7) -> (N, 8, 4, 4) (same products, batched over N)."""
    local = _local_transforms(chain, Q)
    out = np.empty((Q.shape[0], N_ARM + 1, 4, 4))
    out[:, 0] = local[:, 0]
    for i in range(1, N_ARM):
        np.matmul(out[:, i - 1], local[:, i], out=out[:, i])
    np.matmul(out[:, N_ARM - 1], chain.flange, out=out[:, N_ARM])
    return out


_Fixed = tuple[str, str, np.ndarray]


def _topological(fixed: list[_Fixed], known: set[str]) -> list[_Fixed]:
    """Order fixed joints so that every parent pose is computed before its children."""
    ordered, pending, known = [], list(fixed), set(known)
    while pending:
        ready = [f for f in pending if f[0] in known]
        if not ready:
            raise InvalidInput(f"fixed joints not connected to {ROOT_LINK}: {[f[:2] for f in pending]}")
        for f in ready:
            ordered.append(f)
            known.add(f[1])
            pending.remove(f)
    return ordered


def _fixed_path(fixed_T: dict[str, tuple[str, np.ndarray]], link: str, ancestor: str) -> np.ndarray:
    """T_ancestor_link through fixed joints only."""
    T = np.eye(4)
    while link != ancestor:
        if link not in fixed_T:
            raise InvalidInput(f"flange link must hang from {ancestor} through fixed joints; {link} does not")
        link, T_parent_link = fixed_T[link]
        T = T_parent_link @ T
    return T


@cache
def _default_model() -> YumiModel:
    return YumiModel.load()
