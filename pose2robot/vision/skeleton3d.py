"""3D skeleton conventions of the vision stage: nominal stature and the camera -> body frame change.

The network predicts root-relative joints in the *camera-aligned* frame (OpenCV camera axes: x right,
y down, z away from the camera), scaled so that the person's *stature chain* equals
:data:`NOMINAL_STATURE_CHAIN_M`. The stature chain is
``|head - neck| + |neck - pelvis| + mean over sides (|hip - knee| + |knee - ankle|)``, i.e. head top to
ankle along the bones (a pose-independent size; 1.60 m is about a 1.70 m tall adult).

The product returns joints in the person's *body frame* (docs/conventions.md): origin at the pelvis,
``z`` along pelvis -> neck, ``y`` towards the person's left (from the hip and shoulder left-right lines,
orthogonalised against z), ``x = y x z`` forward.
"""

from __future__ import annotations

import numpy as np

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.joints import HumanJoint as J

NOMINAL_STATURE_CHAIN_M = 1.60


def stature_chain(joints: np.ndarray) -> np.ndarray:
    """(..., 15, 3) joints -> (...) head-to-ankle bone-chain length (same unit as the input)."""

    def seg(a: J, b: J) -> np.ndarray:
        return np.linalg.norm(joints[..., a, :] - joints[..., b, :], axis=-1)

    legs = 0.5 * (
        seg(J.LEFT_HIP, J.LEFT_KNEE) + seg(J.LEFT_KNEE, J.LEFT_ANKLE)
        + seg(J.RIGHT_HIP, J.RIGHT_KNEE) + seg(J.RIGHT_KNEE, J.RIGHT_ANKLE)
    )  # fmt: skip
    return seg(J.HEAD, J.NECK) + seg(J.NECK, J.PELVIS) + legs


def normalise_root_relative(joints_m: np.ndarray) -> np.ndarray:
    """(..., 15, 3) joints -> pelvis at the origin, scaled to the nominal stature chain."""
    rel = joints_m - joints_m[..., J.PELVIS : J.PELVIS + 1, :]
    chain = stature_chain(rel)[..., None, None]
    return rel * (NOMINAL_STATURE_CHAIN_M / np.maximum(chain, 1e-6))


def body_rotation(joints: np.ndarray) -> np.ndarray:
    """(15, 3) joints in any frame F -> 3x3 ``R_F_body`` whose columns are the body axes x, y, z in F."""
    z = joints[J.NECK] - joints[J.PELVIS]
    left = (joints[J.LEFT_HIP] - joints[J.RIGHT_HIP]) + (joints[J.LEFT_SHOULDER] - joints[J.RIGHT_SHOULDER])
    nz = np.linalg.norm(z)
    if nz < 1e-6:
        raise InvalidSkeleton("pelvis and neck coincide: the body frame (z = pelvis -> neck) is undefined")
    z = z / nz
    y = left - np.dot(left, z) * z
    ny = np.linalg.norm(y)
    if ny < 1e-6:
        raise InvalidSkeleton("left-right direction (hips, shoulders) is parallel to the spine: no body frame")
    y = y / ny
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


def camera_to_body(joints_cam: np.ndarray) -> np.ndarray:
    """(15, 3) camera-frame joints -> (15, 3) body-frame joints (pelvis origin, body_rotation axes)."""
    r_cam_body = body_rotation(joints_cam)
    return (joints_cam - joints_cam[J.PELVIS]) @ r_cam_body
