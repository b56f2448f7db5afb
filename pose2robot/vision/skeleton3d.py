"""3D skeleton conventions of the vision stage: nominal stature and the camera -> body frame change.

The network predicts root-relative joints in the *camera-aligned* frame (OpenCV camera axes: x right,
y down, z away from the camera), scaled so that the person's *stature chain* equals
:data:`NOMINAL_STATURE_CHAIN_M`. The stature chain is
``|head - neck| + |neck - pelvis| + mean over sides (|hip - knee| + |knee - ankle|)``, i.e. head top to
ankle along the bones (a pose-independent size; 1.60 m is about a 1.70 m tall adult).

The product returns joints in the person's *body frame* (docs/conventions.md), the one of
:mod:`pose2robot.twins.human.frames`: origin at the pelvis, ``y`` along the hip line to the person's left,
``x`` forward, ``z`` up (the spine orthogonalised against the hip line).
"""

from __future__ import annotations

import numpy as np

from pose2robot.twins.human.frames import to_body_frame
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


def camera_to_body(joints_cam: np.ndarray) -> np.ndarray:
    """(15, 3) camera-frame joints -> (15, 3) body-frame joints: the camera is just the input frame of
    :func:`pose2robot.twins.human.frames.to_body_frame`."""
    return to_body_frame(joints_cam)
