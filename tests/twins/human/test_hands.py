"""Optional hand points: JSON validation, the hand frame on hand-computed cases, mirroring, the twin's frame.

Hand points are built from a chosen frame (:func:`hand_points`): index and pinky either side of the hand
direction, the thumb on the thumb side, so the frame ``hands.hand_frame`` must recover is known.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.hands import hand_frame
from pose2robot.twins.human.joints import ARM_JOINTS, SIDES
from pose2robot.twins.human.model import HumanTwin, mirror_twin
from pose2robot.twins.human.skeleton import Skeleton, parse_skeleton_json

REST = HumanTwin.default().rest_positions_m
#: Anatomical position: hand down (-z), palm forward (+x); thumb side = the person's outside.
ANATOMICAL = {
    "left": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # columns x, y, z
    "right": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
}


def hand_points(side: str, wrist: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(3, 3) index, pinky, thumb of a hand with ``frame`` (columns x, y, z) at ``wrist`` (metres)."""
    x, y, _ = frame.T
    thumb_side = y if side == "left" else -y
    return np.array([wrist + 0.15 * x + 0.03 * thumb_side, wrist + 0.14 * x - 0.03 * thumb_side,
                     wrist + 0.06 * x + 0.05 * thumb_side])  # fmt: skip


def wrist(p: np.ndarray, side: str) -> np.ndarray:
    return p[ARM_JOINTS[side][2]]


def doc_with_hands(p: np.ndarray, hands: dict[str, np.ndarray], units: str = "m", k: float = 1.0) -> dict:
    names = ("index", "pinky", "thumb")
    return {
        **Skeleton(p).to_json(),
        "joints": {n: [c * k for c in v] for n, v in Skeleton(p).to_json()["joints"].items()},
        "units": units,
        "hands": {s: {n: list(h[i] * k) for i, n in enumerate(names)} for s, h in hands.items()},
    }


def test_anatomical_hand_frames_hand_computed() -> None:
    # x = down, palm normal z = forward for both hands; y = z × x: the left thumb side (+y), the right pinky side (+y)
    for side in SIDES:
        w = wrist(REST, side)
        out = np.array([0.0, 1.0 if side == "left" else -1.0, 0.0])  # thumb side: the person's outside
        pts = np.array(
            [w + [0, 0, -0.15] + 0.03 * out, w + [0, 0, -0.14] - 0.03 * out, w + [0.02, 0, -0.06] + 0.05 * out]
        )
        np.testing.assert_allclose(hand_frame(side, w, pts), ANATOMICAL[side], atol=1e-12)


def test_hand_frame_right_handed_and_recovered_under_rotation() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        frame = Rotation.random(random_state=rng).as_matrix()
        for side in SIDES:
            w = rng.normal(size=3)
            h = hand_frame(side, w, hand_points(side, w, frame))
            np.testing.assert_allclose(h, frame, atol=1e-12)
            assert np.linalg.det(h) == pytest.approx(1.0)


def test_thumb_decides_when_index_and_pinky_are_in_line() -> None:
    side, w = "left", np.zeros(3)
    pts = np.array([[0, 0, -0.15], [0, 0, -0.12], [0.0, 0.05, -0.06]])  # index, pinky on the hand axis
    np.testing.assert_allclose(hand_frame(side, w, pts), ANATOMICAL[side], atol=1e-12)
    with pytest.raises(InvalidSkeleton, match="palm's plane is undefined"):
        hand_frame(side, w, np.array([[0, 0, -0.15], [0, 0, -0.12], [0, 0, -0.06]]))


def test_json_round_trip_and_units() -> None:
    hands = {s: hand_points(s, wrist(REST, s), ANATOMICAL[s]) for s in SIDES}
    sk = parse_skeleton_json(doc_with_hands(REST, hands, "cm", 100.0))
    for s in SIDES:
        np.testing.assert_allclose(sk.hands_m[s], hands[s], atol=1e-12)
    again = parse_skeleton_json(json.loads(json.dumps(sk.to_json())))
    for s in SIDES:
        np.testing.assert_allclose(again.hands_m[s], hands[s], atol=1e-12)
    assert "hands" not in Skeleton(REST).to_json()
    one = parse_skeleton_json(doc_with_hands(REST, {"right": hands["right"]}))
    assert set(one.hands_m) == {"right"}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.__setitem__("hands", [1, 2]), '"hands" must be an object'),
        (lambda d: d["hands"].__setitem__("middle", d["hands"]["left"]), "unknown side 'middle'"),
        (lambda d: d["hands"]["left"].pop("thumb"), "missing thumb"),
        (lambda d: d["hands"]["left"].__setitem__("ring", [0, 0, 0]), "unknown ring"),
        (lambda d: d["hands"]["left"].__setitem__("index", [0, 0]), "must be a list of 3 numbers"),
        (lambda d: d["hands"]["left"].__setitem__("index", [0, "a", 0]), "must be a list of 3 numbers"),
        (lambda d: d["hands"]["left"].__setitem__("index", [0, 1e400, 0]), "non-finite"),
        (lambda d: d["hands"]["right"].__setitem__("pinky", d["joints"]["right_wrist"]), "pinky coincides with"),
        (lambda d: d["hands"]["right"].__setitem__("thumb", [5.0, 0.0, 0.0]), "thumb lies .* from the right wrist"),
        (
            lambda d: d["hands"].__setitem__("left", {"index": [0, 0, 0], "pinky": [0, 0, 0], "thumb": [0, 0, 0]}),
            "left hand: index, pinky and thumb are in line",
        ),  # fmt: skip
    ],
)
def test_bad_hand_json_is_named(change: object, message: str) -> None:
    doc = doc_with_hands(REST, {s: hand_points(s, wrist(REST, s), ANATOMICAL[s]) for s in SIDES})
    change(doc)  # type: ignore[operator]
    with pytest.raises(InvalidSkeleton, match=message):
        parse_skeleton_json(doc)


def test_degenerate_hand_refused_on_construction() -> None:
    w = wrist(REST, "left")
    in_line = np.array([w + [0, 0, -0.15], w + [0, 0, -0.14], w + [0, 0, -0.06]])
    with pytest.raises(InvalidSkeleton, match="left hand: .*palm's plane"):
        Skeleton(REST, {"left": in_line})


def test_mirrored_skeleton_mirrors_hand_frames() -> None:
    rng = np.random.default_rng(5)
    m = np.diag([-1.0, 1.0, 1.0])  # mirror_skeleton reflects x
    flip_y = np.diag([1.0, -1.0, 1.0])
    for _ in range(20):
        frames = {s: Rotation.random(random_state=rng).as_matrix() for s in SIDES}
        sk = Skeleton(REST, {s: hand_points(s, wrist(REST, s), frames[s]) for s in SIDES})
        mir = sk.mirrored()
        for s, o in (("left", "right"), ("right", "left")):
            got = hand_frame(o, wrist(mir.p_m, o), mir.hands_m[o])
            np.testing.assert_allclose(got, m @ frames[s] @ flip_y, atol=1e-12)


def test_twin_hand_frame_is_the_skeletons_and_moves_with_it() -> None:
    rng = np.random.default_rng(7)
    frames = {s: Rotation.random(random_state=rng).as_matrix() for s in SIDES}
    sk = Skeleton(REST, {s: hand_points(s, wrist(REST, s), frames[s]) for s in SIDES})
    twin = correct_twin(sk)
    for s in SIDES:
        np.testing.assert_allclose(twin.hand_frames[s], frames[s], atol=1e-12)
        # expressed like a joint rotation: relative to the forearm segment frame
        np.testing.assert_allclose(twin.g[ARM_JOINTS[s][2]] @ twin.hand_local[s], frames[s], atol=1e-12)
    r = Rotation.random(random_state=rng).as_matrix()
    moved = Skeleton(REST @ r.T * 3.0 + 1.0, {s: h @ r.T * 3.0 + 1.0 for s, h in sk.hands_m.items()})
    for s in SIDES:
        np.testing.assert_allclose(correct_twin(moved).hand_frames[s], r @ frames[s], atol=1e-9)
    doc = twin.to_json()["hands"]
    np.testing.assert_allclose(doc["left"]["direction"], frames["left"][:, 0], atol=1e-12)
    np.testing.assert_allclose(doc["right"]["palm_normal"], frames["right"][:, 2], atol=1e-12)
    # mirror_twin agrees with correcting the mirrored skeleton
    a, b = mirror_twin(twin), correct_twin(sk.mirrored())
    for s in SIDES:
        np.testing.assert_allclose(a.hand_frames[s], b.hand_frames[s], atol=1e-9)


def test_no_hands_no_hand_frame() -> None:
    twin = correct_twin(Skeleton(REST))
    assert twin.hand_local == {} and twin.hand_frames == {}
    assert "hands" not in twin.to_json()
