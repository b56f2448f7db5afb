"""The plane/line rotation theorem (paper 001, §3.2, Eqs. 10–17), on numpy vectors.

Line rotation (Eqs. 10–11): the rotation that turns a line direction ``a`` onto ``b`` about the axis
``a × b / |a × b|`` by ``θ = arccos(a·b / |a||b|)``. Plane rotation (Eqs. 12–15): the same construction on
the planes' normals (``n = (q - r) × (s - r)``). The theorem composes the two: first the plane rotation
brings one plane onto the other, then a line rotation *about the common normal* turns the line inside the
plane, so plane and line match at once.

Errata (implemented here the correct way): Eq. 16–17 as printed are not a rotation matrix. They mix
``R_A`` and an undefined ``R_B`` (it must be ``R_A`` throughout) and two ``sin θ`` terms have the wrong
sign: entry (2,1) must be ``R_y R_x (1 - cos θ) + R_z sin θ`` and entry (3,2) ``R_z R_y (1 - cos θ) +
R_x sin θ`` (as printed the matrix is not orthogonal). We use
the Rodrigues formula ``R = I + sin θ [k]_× + (1 - cos θ) [k]_×²`` with the unit axis ``k``, which is the
matrix Eqs. 16–17 intend. Antiparallel inputs (θ = π, axis undefined by Eq. 10) use any axis
perpendicular to ``a``, parallel inputs give the identity.
"""

from __future__ import annotations

import numpy as np

from pose2robot.vecmath import cross3, norm3, unit


def _any_perpendicular(a: np.ndarray) -> np.ndarray:
    trial = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return unit(cross3(a, trial))


def rodrigues(axis: np.ndarray, theta: float) -> np.ndarray:
    """3x3 rotation by ``theta`` (rad) about the unit ``axis`` (corrected Eqs. 16–17)."""
    kx, ky, kz = axis
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    R: np.ndarray = np.eye(3) + np.sin(theta) * k + (1.0 - np.cos(theta)) * (k @ k)
    return R


def line_rotation(a: np.ndarray, b: np.ndarray, axis_if_opposite: np.ndarray | None = None) -> np.ndarray:
    """Smallest rotation turning direction ``a`` onto direction ``b`` (Eqs. 10–11).

    With unit ``a, b``, ``k sin θ = a × b`` and ``cos θ = a · b``. For ``cos θ >= 0`` Rodrigues' formula is
    evaluated without trigonometry, ``R = cos θ I + [a × b]_× + (a × b)(a × b)^T / (1 + cos θ)``; for
    ``cos θ < 0`` (where ``1 + cos θ`` loses precision) with the unit axis and ``θ = atan2(|a × b|, a · b)``.
    Exactly opposite directions (``|a × b|`` below 1e-15) turn by π about ``axis_if_opposite`` (projected
    perpendicular to ``a``) or, if none is given, about any axis perpendicular to ``a``.
    """
    a = unit(np.asarray(a, float))
    b = unit(np.asarray(b, float))
    v = cross3(a, b)
    c = float(a @ b)
    if c >= 0.0:
        vx, vy, vz = v
        k = np.array(((0.0, -vz, vy), (vz, 0.0, -vx), (-vy, vx, 0.0)))
        R: np.ndarray = c * np.eye(3) + k + np.outer(v, v) / (1.0 + c)
        return R
    s = norm3(v)
    if s > 1e-15:
        return rodrigues(v / s, float(np.arctan2(s, c)))
    axis = None
    if axis_if_opposite is not None:
        hint = np.asarray(axis_if_opposite, float)
        hint = hint - a * float(hint @ a)
        if norm3(hint) > 1e-9:
            axis = hint / norm3(hint)
    return rodrigues(axis if axis is not None else _any_perpendicular(a), np.pi)


def plane_line_rotation(
    line_from: np.ndarray, in_plane_from: np.ndarray, line_to: np.ndarray, in_plane_to: np.ndarray
) -> np.ndarray:
    """Rotation that brings a plane and a line in it onto another plane and line (the theorem).

    Each plane is given by its line direction and a second, non-parallel direction in the plane (the
    normal is their cross product, Eqs. 12–13). Step 1 (Eqs. 14–15): rotate the normals onto each
    other. Step 2 (Eqs. 10–11): rotate the (already rotated) line onto the target line about the now
    shared normal. (The paper rotates the target plane onto the twin's; we rotate the twin onto the
    target, the inverse of the same rotation, because the twin's joint rotation is what we store.)

    The composition maps ``line_from`` exactly onto ``line_to`` and the normal onto the normal, so it
    equals ``F_to @ F_from.T`` with the orthonormal frames (line, normal × line, normal) of both planes;
    that closed form is what is computed (:func:`plane_line_rotation_two_step` is the literal two-step
    construction, kept for the tests that show both agree).
    """
    return plane_line_rotation_from_frame(frame_from_line_and_plane(line_from, in_plane_from), line_to, in_plane_to)


def plane_line_rotation_from_frame(frame_from: np.ndarray, line_to: np.ndarray, in_plane_to: np.ndarray) -> np.ndarray:
    """:func:`plane_line_rotation` with the source plane given by its frame ``F_from``
    (:func:`frame_from_line_and_plane`), e.g. computed once for a rest pose: ``F_to @ F_from.T``."""
    R: np.ndarray = frame_from_line_and_plane(line_to, in_plane_to) @ frame_from.T
    return R


def plane_line_rotation_two_step(
    line_from: np.ndarray, in_plane_from: np.ndarray, line_to: np.ndarray, in_plane_to: np.ndarray
) -> np.ndarray:
    """The theorem step by step: plane rotation (Eqs. 12–15), then line rotation (Eqs. 10–11)."""
    n_from = cross3(line_from, in_plane_from)
    n_to = cross3(line_to, in_plane_to)
    r_plane = line_rotation(n_from, n_to)
    r_line = line_rotation(r_plane @ np.asarray(line_from, float), line_to, axis_if_opposite=n_to)
    R: np.ndarray = r_line @ r_plane
    return R


def frame_from_line_and_plane(line: np.ndarray, in_plane: np.ndarray) -> np.ndarray:
    """Right-handed frame (columns) whose first axis is ``line`` and second lies in the plane."""
    e1 = unit(np.asarray(line, float))
    e3 = unit(cross3(e1, in_plane))
    return np.array((e1, cross3(e3, e1), e3)).T
