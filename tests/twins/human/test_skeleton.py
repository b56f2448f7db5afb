"""The skeleton type: validated once where it is made, read-only, array-like, mirrored, JSON round trip.

Skeletons here are poses of the twin itself (random seeded joint rotations) moved to random rigid frames and
scales, so every one is valid; invalid ones are built from them by one targeted change.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidSkeleton
from pose2robot.mapping.retarget import MappingConfig, map_skeleton
from pose2robot.twins.human import skeleton as skeleton_module
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import ARM_JOINTS, JOINT_NAMES, MIRROR_OF, PARENT_INDEX, SIDES, HumanJoint
from pose2robot.twins.human.model import N_JOINTS, HumanTwin
from pose2robot.twins.human.skeleton import (
    UNIT_TO_M,
    Skeleton,
    mirror_skeleton,
    parse_skeleton_json,
    read_skeleton_file,
)
from pose2robot.twins.yumi.joints import ARM_SIDES

J = HumanJoint
SEGMENTS = [(p, j) for j, p in enumerate(PARENT_INDEX) if p >= 0]


def _posed(seed: int) -> np.ndarray:
    """A (15, 3) pose of the twin in a random rigid frame at a random scale."""
    rng = np.random.default_rng(seed)
    r_local = Rotation.from_rotvec(rng.normal(0.0, 0.3, (N_JOINTS, 3))).as_matrix()
    p = HumanTwin.default().forward_kinematics(r_local)[0]
    return rng.uniform(0.5, 3.0) * p @ Rotation.random(random_state=seed).as_matrix().T + rng.normal(0, 2, 3)


@pytest.fixture
def count_validations(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts calls of ``validate_positions`` (the one check every Skeleton passes when it is made)."""
    calls = [0]
    real = skeleton_module.validate_positions

    def counted(p: np.ndarray) -> None:
        calls[0] += 1
        real(p)

    monkeypatch.setattr(skeleton_module, "validate_positions", counted)
    return calls


@pytest.mark.parametrize("seed", range(3))
def test_a_skeleton_is_a_read_only_copy_of_its_positions(seed: int) -> None:
    p = _posed(seed)
    s = Skeleton(p)
    p[J.NECK] += 1.0  # the caller's array may change; the skeleton does not
    assert not np.array_equal(s.p_m, p) and np.array_equal(s.p_m, _posed(seed))
    with pytest.raises(ValueError, match="read-only"):
        s.p_m[0, 0] = 0.0
    np.testing.assert_array_equal(s[J.LEFT_WRIST], s.p_m[J.LEFT_WRIST])


def test_a_skeleton_is_array_like() -> None:
    s = Skeleton(_posed(0))
    assert np.asarray(s) is s.p_m
    assert np.asarray(s, dtype=np.float32).dtype == np.float32
    copied = np.array(s, copy=True)
    assert copied is not s.p_m and copied.flags.writeable and np.array_equal(copied, s.p_m)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda p: p[:14], r"15 joints with 3 coordinates each, got shape \(14, 3\)"),
        (lambda p: np.where(np.arange(15)[:, None] == J.LEFT_KNEE, np.nan, p), "non-finite .* left_knee"),
        (lambda p: np.zeros_like(p), "all joints are at the same point"),
        (
            lambda p: np.where(np.arange(15)[:, None] == J.RIGHT_WRIST, p[J.RIGHT_ELBOW], p),
            "right_elbow and right_wrist coincide",
        ),
        (lambda p: np.where(np.arange(15)[:, None] == J.LEFT_HIP, p[J.RIGHT_HIP], p), "coincide"),
    ],
    ids=["shape", "nan", "one_point", "zero_segment", "hips"],
)
def test_invalid_positions_raise_invalid_skeleton(change, match: str) -> None:
    with pytest.raises(InvalidSkeleton, match=match):
        Skeleton(change(_posed(1)))


def test_of_passes_a_skeleton_through_and_validates_an_array_once(count_validations: list[int]) -> None:
    s = Skeleton(_posed(2))
    assert count_validations[0] == 1
    assert Skeleton.of(s) is s and count_validations[0] == 1  # already valid: not checked again
    t = Skeleton.of(_posed(2))
    assert isinstance(t, Skeleton) and count_validations[0] == 2
    with pytest.raises(InvalidSkeleton):
        Skeleton.of(np.zeros((15, 3)))


@pytest.mark.parametrize("mirror", [False, True])
def test_mapping_a_skeleton_validates_nothing_again(count_validations: list[int], mirror: bool) -> None:
    """The boundary validated it: correction and mapping take the Skeleton as it is (the mirror image is a
    new skeleton and is made, and so checked, once)."""
    s = Skeleton(_posed(3))
    count_validations[0] = 0
    correct_twin(s)
    assert count_validations[0] == 0
    map_skeleton(s, MappingConfig(mirror=mirror))
    assert count_validations[0] == (1 if mirror else 0)
    map_skeleton(_posed(3), MappingConfig(mirror=mirror))  # a bare array: validated here, once
    assert count_validations[0] == (3 if mirror else 1)


@pytest.mark.parametrize("seed", range(4))
def test_mirror_is_an_involution_that_swaps_sides_and_keeps_lengths(seed: int) -> None:
    p = _posed(seed)
    m = mirror_skeleton(p)
    np.testing.assert_array_equal(mirror_skeleton(m), p)
    for j in J:  # joint j of the mirror image is the reflection of its mirror joint
        np.testing.assert_array_equal(m[j], p[MIRROR_OF[j]] * [-1.0, 1.0, 1.0])
    for a, j in SEGMENTS:  # each segment keeps its length under its mirror segment's name
        ma, mj = MIRROR_OF[J(a)], MIRROR_OF[J(j)]
        assert np.linalg.norm(m[mj] - m[ma]) == pytest.approx(np.linalg.norm(p[j] - p[a]), rel=1e-12)
    mirrored = Skeleton(p).mirrored()
    assert isinstance(mirrored, Skeleton) and np.array_equal(mirrored.p_m, m)


def test_mirror_works_on_a_stack_of_frames() -> None:
    frames = np.stack([_posed(s) for s in range(5)])
    np.testing.assert_array_equal(mirror_skeleton(frames), np.stack([mirror_skeleton(f) for f in frames]))


def test_sides_are_the_keys_of_the_arm_tables_of_both_twins() -> None:
    assert SIDES == ("left", "right") and tuple(ARM_JOINTS) == SIDES and ARM_SIDES is SIDES
    for side in SIDES:
        assert all(j.key.startswith(side + "_") for j in ARM_JOINTS[side])


@pytest.mark.parametrize("units", sorted(UNIT_TO_M))
def test_json_round_trip_in_every_unit(units: str) -> None:
    p = _posed(4)
    doc = {"joints": {n: (p[i] / UNIT_TO_M[units]).tolist() for i, n in enumerate(JOINT_NAMES)}, "units": units}
    s = parse_skeleton_json(json.loads(json.dumps(doc)))
    assert isinstance(s, Skeleton)
    np.testing.assert_allclose(s.p_m, p, rtol=1e-12, atol=1e-12)
    again = parse_skeleton_json(json.loads(json.dumps(s.to_json())))
    np.testing.assert_array_equal(again.p_m, s.p_m)  # metres JSON: bit-identical floats


def test_bad_json_names_where(tmp_path: Path) -> None:
    with pytest.raises(InvalidSkeleton, match=r"pose\.json: .*valid units are"):
        parse_skeleton_json({"joints": {}, "units": "furlong"}, "pose.json")
    with pytest.raises(InvalidSkeleton, match="^here: joints right_elbow and right_wrist coincide"):
        p = _posed(5)
        p[J.RIGHT_WRIST] = p[J.RIGHT_ELBOW]
        parse_skeleton_json({"joints": {n: p[i].tolist() for i, n in enumerate(JOINT_NAMES)}}, "here")


def test_read_skeleton_file_yields_skeletons_from_json_and_json_lines(tmp_path: Path) -> None:
    poses = [_posed(s) for s in range(3)]
    one = tmp_path / "one.json"
    one.write_text(json.dumps(Skeleton(poses[0]).to_json(), indent=2))
    lines = tmp_path / "many.jsonl"
    lines.write_text("\n".join(json.dumps(Skeleton(p).to_json()) for p in poses) + "\n\n")
    [(where, s)] = list(read_skeleton_file(one))
    assert where == str(one) and isinstance(s, Skeleton) and np.array_equal(s.p_m, poses[0])
    got = list(read_skeleton_file(lines))
    assert [w for w, _ in got] == [f"{lines}:{k}" for k in (1, 2, 3)]
    for (_, s), p in zip(got, poses, strict=True):
        np.testing.assert_array_equal(s.p_m, p)


def test_read_skeleton_file_validates_all_lines_before_yielding(tmp_path: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(Skeleton(_posed(0)).to_json()) + "\n" + '{"joints": {}}\n')
    it = read_skeleton_file(bad)
    with pytest.raises(InvalidSkeleton, match=rf"{bad}:2: missing joint\(s\) pelvis"):
        next(it)


# ---- issue 13 item 10: absurd coordinates get one clear message and no numpy warning ---------------


@pytest.mark.parametrize(
    "joints",
    [("left_wrist",), ("pelvis",), ("left_wrist", "right_wrist"), ("head", "left_wrist", "right_wrist")],
)
@pytest.mark.parametrize("value", [1e308, -1e308, 3e6])
def test_a_coordinate_beyond_the_bound_is_named_once_without_warnings(joints: tuple[str, ...], value: float) -> None:
    """Before: one joint at 1e308 was reported as "pelvis and neck coincide", two of them passed (NaN
    arithmetic behind overflow warnings) and mapping then crashed with a ValueError traceback."""
    p = _posed(0)
    for name in joints:
        p[JOINT_NAMES.index(name)] = [value, 0.0, 0.0]
    with _no_warnings(), pytest.raises(InvalidSkeleton) as caught:
        Skeleton(p)
    message = str(caught.value)
    assert f"joint(s) {', '.join(n for n in JOINT_NAMES if n in joints)}: a coordinate of" in message
    assert "coincide" not in message and "inf" not in message


def test_one_misplaced_joint_is_named_not_a_coincident_pair() -> None:
    """A joint 100 km off (within the coordinate bound) made every other pair "coincide" relative to the
    skeleton's size; now the misplaced joint is named."""
    p = _posed(1)
    p[JOINT_NAMES.index("left_ankle")] += [1e5, 0.0, 0.0]
    with _no_warnings(), pytest.raises(InvalidSkeleton, match=r"joint\(s\) left_ankle lie far outside the body"):
        Skeleton(p)


@pytest.mark.parametrize("scale", [1e-300, 1e-6, 1e5])
def test_tiny_and_large_uniform_scales_stay_valid_without_warnings(scale: float) -> None:
    with _no_warnings():
        Skeleton(_posed(2) * scale)


class _no_warnings:
    """Every warning inside is an error (a numpy RuntimeWarning would otherwise leak to stderr)."""

    def __enter__(self) -> None:
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("error")

    def __exit__(self, *exc: object) -> None:
        self._ctx.__exit__(*exc)
