"""Per-joint range of motion of the human twin (swing-twist limits), against anatomical motions.

Motions are built here from anatomy (rest frame: x forward, y left, z up; arms and legs hang down), not
from the limit table: e.g. shoulder flexion swings the upper arm from straight down towards +x.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.twins.human.joints import HumanJoint
from pose2robot.twins.human.limits import RANGE_OF_MOTION, rom_violations

J = HumanJoint
DOWN, UP = np.array([0, 0, -1.0]), np.array([0, 0, 1.0])
FWD, BACK = np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])


def _lateral(side: str) -> np.ndarray:
    return np.array([0.0, 1.0 if side == "left" else -1.0, 0.0])


def _swing(rest: np.ndarray, towards: np.ndarray, deg: float) -> np.ndarray:
    """Rotation that swings ``rest`` by ``deg`` towards the perpendicular direction ``towards``."""
    axis = np.cross(rest, towards)
    return Rotation.from_rotvec(np.radians(deg) * axis / np.linalg.norm(axis)).as_matrix()


def _twist(rest: np.ndarray, deg: float) -> np.ndarray:
    return Rotation.from_rotvec(np.radians(deg) * rest).as_matrix()


def _pose_with(joint: HumanJoint, r: np.ndarray) -> np.ndarray:
    local = np.broadcast_to(np.eye(3), (15, 3, 3)).copy()
    local[joint] = r
    return local


def _motions(side: str) -> list[tuple[str, HumanJoint, np.ndarray, np.ndarray, float]]:
    """(name, joint whose segment moves, rest direction, swing direction, AAOS / documented limit in deg)."""
    s = side.upper()
    lat = _lateral(side)
    return [
        ("shoulder extension", J[f"{s}_ELBOW"], DOWN, BACK, 60),
        ("shoulder adduction across the body", J[f"{s}_ELBOW"], DOWN, -lat, 45),
        ("elbow flexion", J[f"{s}_WRIST"], DOWN, FWD, 150),
        ("elbow hyperextension", J[f"{s}_WRIST"], DOWN, BACK, 10),
        ("hip flexion", J[f"{s}_KNEE"], DOWN, FWD, 120),
        ("hip extension", J[f"{s}_KNEE"], DOWN, BACK, 30),
        ("hip abduction", J[f"{s}_KNEE"], DOWN, lat, 45),
        ("hip adduction", J[f"{s}_KNEE"], DOWN, -lat, 30),
        ("knee flexion", J[f"{s}_ANKLE"], DOWN, BACK, 135),
        ("knee hyperextension", J[f"{s}_ANKLE"], DOWN, FWD, 10),
    ]


SPINE_MOTIONS = [
    ("thoracolumbar flexion", J.NECK, UP, FWD, 80),
    ("thoracolumbar extension", J.NECK, UP, BACK, 25),
    ("thoracolumbar lateral flexion", J.NECK, UP, np.array([0, 1.0, 0]), 35),
    ("cervical flexion", J.HEAD, UP, FWD, 45),
    ("cervical extension", J.HEAD, UP, BACK, 45),
    ("cervical lateral flexion", J.HEAD, UP, np.array([0, -1.0, 0]), 45),
]
MOTIONS = [(side, *m) for side in ("left", "right") for m in _motions(side)]
MOTIONS += [("-", *m) for m in SPINE_MOTIONS]


def test_every_non_root_joint_has_a_limit() -> None:
    assert set(RANGE_OF_MOTION) == set(HumanJoint) - {J.PELVIS}


def test_rest_pose_is_within_the_range_of_motion() -> None:
    assert rom_violations(np.broadcast_to(np.eye(3), (15, 3, 3)).copy()) == {}


@pytest.mark.parametrize(
    ("side", "motion", "joint", "rest", "towards", "limit"), MOTIONS, ids=[f"{m[0]}-{m[1]}" for m in MOTIONS]
)
def test_anatomical_motion_limits(side, motion, joint, rest, towards, limit) -> None:
    inside = rom_violations(_pose_with(joint, _swing(rest, towards, limit - 2.0)))
    assert inside == {}, f"{side} {motion} of {limit - 2}° must be allowed"
    outside = rom_violations(_pose_with(joint, _swing(rest, towards, limit + 2.0)))
    assert list(outside) == [joint.key], f"{side} {motion} of {limit + 2}° must be refused"
    assert "swing" in outside[joint.key][0]


@pytest.mark.parametrize("side", ["left", "right"])
def test_full_shoulder_flexion_and_abduction_are_allowed(side: str) -> None:
    """AAOS: shoulder flexion 180°, abduction 180° (arm straight up), for both arms."""
    elbow = J[f"{side.upper()}_ELBOW"]
    for towards in (FWD, _lateral(side)):
        for deg in (90.0, 170.0, 179.0):
            assert rom_violations(_pose_with(elbow, _swing(DOWN, towards, deg))) == {}


@pytest.mark.parametrize(
    ("joint", "rest", "limit"),
    [
        (J.LEFT_ELBOW, DOWN, 90),
        (J.RIGHT_ELBOW, DOWN, 90),  # humeral rotation (documented ±90)
        (J.LEFT_KNEE, DOWN, 45),
        (J.RIGHT_KNEE, DOWN, 45),  # hip rotation 45/45
        (J.NECK, UP, 45),
        (J.HEAD, UP, 60),  # thoracolumbar 45, cervical rotation 60
    ],
)
def test_twist_limits(joint: HumanJoint, rest: np.ndarray, limit: float) -> None:
    for sign in (1.0, -1.0):
        assert rom_violations(_pose_with(joint, _twist(rest, sign * (limit - 2.0)))) == {}
        outside = rom_violations(_pose_with(joint, _twist(rest, sign * (limit + 2.0))))
        assert list(outside) == [joint.key] and "twist" in outside[joint.key][0]


@pytest.mark.parametrize("seed", range(4))
def test_swing_twist_decomposition_recovers_its_parts(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for joint, limit in RANGE_OF_MOTION.items():
        rest = np.asarray(limit.rest_dir)
        swing_deg = rng.uniform(1.0, 170.0)
        twist_deg = rng.uniform(-170.0, 170.0)
        azimuth = rng.uniform(-np.pi, np.pi)
        towards = np.cos(azimuth) * np.asarray(limit.axis_a) + np.sin(azimuth) * np.asarray(limit.axis_b)
        r = _swing(rest, towards, swing_deg) @ _twist(rest, twist_deg)
        swing, az, twist = limit.swing_twist_deg(r)
        assert swing == pytest.approx(swing_deg, abs=1e-6), joint.key
        assert az == pytest.approx(np.degrees(azimuth), abs=1e-6), joint.key
        assert twist == pytest.approx(twist_deg, abs=1e-6), joint.key


def test_violations_name_only_the_offending_joints() -> None:
    local = np.broadcast_to(np.eye(3), (15, 3, 3)).copy()
    local[J.LEFT_WRIST] = _swing(DOWN, FWD, 170)  # elbow flexion beyond 150
    local[J.RIGHT_ANKLE] = _swing(DOWN, FWD, 40)  # knee hyperextension beyond 10
    assert sorted(rom_violations(local)) == ["left_wrist", "right_ankle"]
    assert rom_violations(local, tol_deg=40.0) == {}


def test_twin_json_reports_range_of_motion() -> None:
    """The twin follows an implausible skeleton but says which joints are out of range."""
    from pose2robot.twins.human.correction import correct_twin
    from pose2robot.twins.human.model import HumanTwin

    p = HumanTwin.default().rest_positions_m.copy()
    assert correct_twin(p).to_json()["range_of_motion_ok"] is True
    # left forearm bent backwards by 60 degrees (elbow hyperextension; the limit is 10)
    J = HumanJoint
    elbow = p[J.LEFT_ELBOW]
    length = np.linalg.norm(p[J.LEFT_WRIST] - elbow)
    p[J.LEFT_WRIST] = elbow + length * np.array([-np.sin(np.radians(60)), 0.0, -np.cos(np.radians(60))])
    out = correct_twin(p).to_json()
    assert out["range_of_motion_ok"] is False
    # read as flexion with the upper arm twisted 180° (correction.py: flexion first) or as hyperextension:
    # either way the left arm is reported, and nothing else
    assert set(out["range_of_motion_violations"]) and set(out["range_of_motion_violations"]) <= {
        "left_elbow",
        "left_wrist",
    }
