"""Forward kinematics of any URDF tree (numpy), for the robot twins that have no closed-form model of their own.

The tree is read once by :mod:`pose2robot.twins.urdf`. Each joint contributes (frames as in the URDF)::

    T_base_child = T_base_parent @ T_parent_joint @ M(q)
    M(q) = Rot(a, q)  (revolute, continuous),  Trans(a q)  (prismatic),  I  (fixed)
    Rot(a, q) = I + sin(q) [a]x + (1 - cos(q)) [a]x^2                      (Rodrigues)

Angles in radians, lengths in metres; poses are ``T_<root>_<link>`` (4x4). A joint with ``<mimic>`` follows
its master: ``q = multiplier * q_master + offset`` (not clipped to its own limits, as in yourdfpy and
pinocchio). The joint vector holds the *actuated* joints (neither fixed nor mimic) in file order.
Position limits are sorted (a file that stores lower > upper still gives ``lower_rad <= upper_rad``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.axis_limits import check_axis_limits, describe_violations
from pose2robot.twins.urdf import UrdfJoint, UrdfRobot, parse_urdf

_MOVING = ("revolute", "continuous", "prismatic")


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@dataclass(frozen=True, eq=False)
class _Step:
    """One joint in evaluation order: parent/child link, origin, axis terms, and where its q comes from."""

    joint: UrdfJoint
    K: np.ndarray
    K2: np.ndarray
    source: int  # index into the actuated vector, -1 for fixed
    multiplier: float
    offset: float


class KinematicTree:
    """FK, joint order and limits of one URDF. Build with :meth:`load` or from a parsed :class:`UrdfRobot`."""

    def __init__(self, urdf: UrdfRobot) -> None:
        self.urdf = urdf
        self.root: str = urdf.root
        for j in urdf.joints:
            if j.type not in _MOVING + ("fixed",):
                raise InvalidInput(
                    f"{urdf.path}: joint {j.name} has type {j.type!r}; "
                    "supported: revolute, continuous, prismatic, fixed"
                )
        self.actuated: tuple[UrdfJoint, ...] = tuple(j for j in urdf.joints if j.type in _MOVING and j.mimic is None)
        self.joint_names: tuple[str, ...] = tuple(j.name for j in self.actuated)
        index = {n: i for i, n in enumerate(self.joint_names)}
        table = np.array([_limits(j) for j in self.actuated], dtype=float).reshape(-1, 3)
        self.lower_rad, self.upper_rad, self.velocity_rad_s = table[:, 0].copy(), table[:, 1].copy(), table[:, 2].copy()
        for arr in (self.lower_rad, self.upper_rad, self.velocity_rad_s):
            arr.setflags(write=False)
        by_parent: dict[str, list[UrdfJoint]] = {}
        for j in urdf.joints:
            by_parent.setdefault(j.parent, []).append(j)
        steps: list[_Step] = []
        todo = [self.root]
        while todo:  # breadth first from the root: every parent pose exists before its children's
            link = todo.pop(0)
            for j in by_parent.get(link, []):
                if j.type == "fixed":
                    source, mult, off = -1, 0.0, 0.0
                elif j.mimic is not None:
                    if j.mimic.joint not in index:
                        raise InvalidInput(
                            f"{urdf.path}: joint {j.name} mimics {j.mimic.joint!r}, not an actuated joint"
                        )
                    source, mult, off = index[j.mimic.joint], j.mimic.multiplier, j.mimic.offset
                else:
                    source, mult, off = index[j.name], 1.0, 0.0
                K = _skew(j.axis)
                steps.append(_Step(j, K, K @ K, source, mult, off))
                todo.append(j.child)
        if len(steps) != len(urdf.joints):
            reached = {s.joint.name for s in steps}
            raise InvalidInput(
                f"{urdf.path}: joints not connected to {self.root}: "
                f"{[j.name for j in urdf.joints if j.name not in reached]}"
            )
        self._steps = tuple(steps)
        self._step_of_child = {s.joint.child: i for i, s in enumerate(steps)}

    @classmethod
    def load(cls, urdf_path: str | Path, what: str = "URDF") -> KinematicTree:
        return cls(parse_urdf(urdf_path, what))

    @property
    def links(self) -> tuple[str, ...]:
        return (self.root,) + tuple(s.joint.child for s in self._steps)

    def index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise InvalidInput(
                f"{name!r} is not an actuated joint; actuated joints: {list(self.joint_names)}"
            ) from None

    def vector(
        self, q: Mapping[str, float] | np.ndarray | Iterable[float], default: np.ndarray | None = None
    ) -> np.ndarray:
        """(n,) joint vector in :attr:`joint_names` order from a vector or a name -> angle mapping (missing
        names take ``default``, else 0)."""
        if isinstance(q, Mapping):
            out = np.zeros(len(self.joint_names)) if default is None else np.array(default, dtype=float)
            for name, v in q.items():
                out[self.index(name)] = float(v)
            return out
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"joint vector must be numbers (rad): {exc}") from exc
        if arr.shape != (len(self.joint_names),):
            raise InvalidInput(
                f"joint vector must have shape ({len(self.joint_names)},) in order {list(self.joint_names)}, "
                f"got {arr.shape}"
            )
        return arr

    def fk(
        self, q: Mapping[str, float] | np.ndarray | Iterable[float], links: Iterable[str] | None = None
    ) -> dict[str, np.ndarray]:
        """``T_root_link`` (4, 4) of every link (or only ``links`` and what they hang from)."""
        qv = self.vector(q)
        if not np.isfinite(qv).all():
            raise InvalidInput("joint vector contains non-finite values; every joint angle must be finite")
        needed = None if links is None else self._ancestors(links)
        poses = {self.root: np.eye(4)}
        for i, s in enumerate(self._steps):
            if needed is not None and i not in needed:
                continue
            j = s.joint
            local = j.origin
            if s.source >= 0:
                v = s.multiplier * qv[s.source] + s.offset
                if j.type == "prismatic":
                    local = local.copy()
                    local[:3, 3] += local[:3, :3] @ (j.axis * v)
                else:
                    R = np.eye(3) + np.sin(v) * s.K + (1.0 - np.cos(v)) * s.K2
                    local = local.copy()
                    local[:3, :3] = j.origin[:3, :3] @ R
            poses[j.child] = poses[j.parent] @ local
        return poses if links is None else {k: poses[k] for k in links}

    def _ancestors(self, links: Iterable[str]) -> set[int]:
        out: set[int] = set()
        for link in links:
            while link != self.root:
                if link not in self._step_of_child:
                    raise InvalidInput(f"{link!r} is not a link of {self.urdf.path}; links: {list(self.links)}")
                i = self._step_of_child[link]
                if i in out:
                    break
                out.add(i)
                link = self._steps[i].joint.parent
        return out

    def limit_violations(self, q: np.ndarray, tol_rad: float = 0.0) -> list[str]:
        """Describe every actuated joint that is non-finite or outside its sorted limits (empty if none)."""
        return describe_violations(self.joint_names, self.vector(q), self.lower_rad, self.upper_rad, tol_rad)

    def check_limits(self, q: np.ndarray, what: str = "robot") -> None:
        """Raise :class:`InvalidInput` / :class:`JointLimitError` (with fields) for a vector out of limits."""
        check_axis_limits(
            self.joint_names, self.vector(q), self.lower_rad, self.upper_rad, 0.0, f"{what} joint limits violated"
        )


def _limits(j: UrdfJoint) -> tuple[float, float, float]:
    """(lower, upper, velocity), sorted; continuous joints get ±inf, a missing velocity NaN."""
    if j.type == "continuous" or j.lower is None or j.upper is None:
        lo, hi = (-np.inf, np.inf) if j.type == "continuous" else (j.lower or 0.0, j.upper or 0.0)
    else:
        lo, hi = min(j.lower, j.upper), max(j.lower, j.upper)
    return lo, hi, np.nan if j.velocity is None else j.velocity
