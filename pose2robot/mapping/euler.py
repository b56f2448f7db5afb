"""Euler-angle split of joint rotations, the core of paper 000's mapping (BVH -> InMoov), pure numpy.

Paper 000 (Eq. 1) writes the rotation of a child link in its parent's frame with ZYX Euler angles
``(φ, θ, ψ)``, ``R = Rz(φ) Ry(θ) Rx(ψ)`` (intrinsic: about z, then the new y, then the new x), and maps a
robot joint group whose axes follow the same order angle for angle:

* 3 -> 3 (shoulder, Eq. 3–4): ``α = φ, β = θ, γ = ψ``. The rule needs the Euler order to be the robot's
  own chain order of axes; :func:`euler_from_matrix` gives any intrinsic Tait–Bryan order (``"ZYX"`` for
  the paper's robot, ``"XYZ"`` for the InMoov URDF's shoulder_out (x) -> shoulder_lift (y) ->
  upper_arm_roll (z)).
* 2 -> 1 (elbow, Eq. 5–7): with x along the forearm link, ``Ω = π − arccos(cos φ cos θ)``, the angle
  between the upper arm and the forearm (π = straight); :func:`elbow_omega`.
* 3 -> 2 (neck, Eq. 8): ``α = φ, β = θ``; ψ is abandoned.

Both Tait–Bryan solutions are returned by :func:`euler_solutions` (``(a, b, c)`` and
``(a + π, π − b, c + π)``, wrapped to (−π, π]); at gimbal lock (``|cos b| < 1e-9``) ``c`` is set to 0.
"""

from __future__ import annotations

import math

import numpy as np

_AXIS = {"X": 0, "Y": 1, "Z": 2}
_GIMBAL = 1e-9


def _order(order: str) -> tuple[int, int, int, float]:
    if len(order) != 3 or any(a not in _AXIS for a in order.upper()) or len(set(order.upper())) != 3:
        raise ValueError(f"order must be three distinct axes from X, Y, Z (e.g. 'ZYX'), got {order!r}")
    i, j, k = (_AXIS[a] for a in order.upper())
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # even permutation of (x, y, z): +1
    return i, j, k, sign


def axis_rotation(axis: int, angle: float) -> np.ndarray:
    """Rotation matrix about coordinate axis 0 (x), 1 (y) or 2 (z) by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    R = np.eye(3)
    a, b = [(1, 2), (2, 0), (0, 1)][axis]
    R[a, a], R[a, b], R[b, a], R[b, b] = c, -s, s, c
    return R


def matrix_from_euler(angles: tuple[float, float, float] | np.ndarray, order: str = "ZYX") -> np.ndarray:
    """``R = R_order[0](a) R_order[1](b) R_order[2](c)`` (intrinsic)."""
    i, j, k, _ = _order(order)
    a, b, c = (float(v) for v in angles)
    R: np.ndarray = axis_rotation(i, a) @ axis_rotation(j, b) @ axis_rotation(k, c)
    return R


def euler_from_matrix(R: np.ndarray, order: str = "ZYX") -> tuple[float, float, float]:
    """Angles ``(a, b, c)`` with ``R = R_order[0](a) R_order[1](b) R_order[2](c)``, ``b`` in [−π/2, π/2].

    For ZYX these are paper 000's ``(φ, θ, ψ)``: ``θ = −asin(R31)``, ``φ = atan2(R21, R11)``,
    ``ψ = atan2(R32, R33)``.
    """
    i, j, k, s = _order(order)
    sb = max(-1.0, min(1.0, s * float(R[i, k])))
    b = math.asin(sb)
    if math.sqrt(max(0.0, 1.0 - sb * sb)) < _GIMBAL:  # gimbal lock: only a ± c is defined; take c = 0
        M = R @ axis_rotation(j, b).T  # = R_i(a)
        return math.atan2(s * float(M[k, j]), float(M[j, j])), b, 0.0
    a = math.atan2(-s * float(R[j, k]), float(R[k, k]))
    c = math.atan2(-s * float(R[i, j]), float(R[i, i]))
    return a, b, c


def _wrap(x: float) -> float:
    return math.atan2(math.sin(x), math.cos(x))


def euler_solutions(R: np.ndarray, order: str = "ZYX") -> tuple[tuple[float, float, float], ...]:
    """Both Tait–Bryan solutions of ``R`` for ``order`` (one at gimbal lock)."""
    a, b, c = euler_from_matrix(R, order)
    if abs(math.cos(b)) < _GIMBAL:
        return ((a, b, c),)
    return ((a, b, c), (_wrap(a + math.pi), _wrap(math.pi - b), _wrap(c + math.pi)))


def elbow_omega(R_child_parent: np.ndarray, link_axis: np.ndarray | None = None) -> float:
    """Paper 000 Eq. 7: ``Ω = π − arccos(cos φ cos θ)`` of the child (forearm) rotation in its parent's
    (upper arm's) frame, with ``(φ, θ)`` its ZYX angles in a frame whose x is the link direction.

    ``link_axis`` is the link direction in the twin's segment frames (default +x, as in the paper); the
    rotation is re-expressed in a frame with x along it. ``cos φ cos θ`` is that frame's ``R[0, 0]``.
    """
    R = np.asarray(R_child_parent, dtype=float)
    if link_axis is not None:
        P = _frame_with_x(np.asarray(link_axis, dtype=float))
        R = P.T @ R @ P
    phi, theta, _ = euler_from_matrix(R, "ZYX")
    return math.pi - math.acos(max(-1.0, min(1.0, math.cos(phi) * math.cos(theta))))


def _frame_with_x(x: np.ndarray) -> np.ndarray:
    """A rotation whose first column is the unit vector ``x``."""
    x = x / np.linalg.norm(x)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)
