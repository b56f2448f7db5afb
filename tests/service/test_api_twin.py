"""Semi-automatic mode through the real app: read, set (Euler / quaternion, some or all), reset."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.mapping.retarget import map_twin
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.manual import set_joints
from pose2robot.twins.human.model import HumanTwin

from .helpers import assert_error


def put(client, joints, start=None, **params):  # noqa: ANN001
    body = {"joints": joints} if start is None else {"joints": joints, "from": start}
    return client.put("/api/twin", json=body, params=params)


def robot(out) -> list[float]:  # noqa: ANN001
    return list(out["transfer"]["robot"]["joints"].values())


def test_get_starts_neutral_with_slider_ranges(client):
    out = client.get("/api/twin").json()
    assert out["has_recognised"] is False
    assert all(q == [1.0, 0.0, 0.0, 0.0] for q in out["twin"]["joints"].values())
    neutral = map_twin(HumanTwin.default().rest_pose()).robot_joints()
    assert out["transfer"]["robot"]["joints"] == neutral
    ranges = out["slider_ranges_deg"]
    assert set(ranges) == set(JOINT_NAMES) - {"pelvis"}
    for axes in ranges.values():
        assert len(axes) == 3 and all(lo <= 0 <= hi for lo, hi in axes)
    lo, hi = ranges["left_elbow"][1]  # upper arm about y: flexion (negative) 180°, extension 60°
    assert (lo, hi) == (-180.0, 60.0)


@pytest.mark.parametrize("spec_kind", ["euler_deg", "quaternion"])
def test_put_matches_the_python_api_and_keeps_other_joints(client, spec_kind):
    euler = {"left_elbow": [10.0, -80.0, 5.0], "left_wrist": [0.0, -60.0, 0.0]}
    if spec_kind == "euler_deg":
        joints = {n: {"euler_deg": e} for n, e in euler.items()}
    else:

        def quat(e):  # noqa: ANN001, ANN202
            x, y, z, w = Rotation.from_euler("XYZ", e, degrees=True).as_quat()
            return [w, x, y, z]

        joints = {n: {"quaternion": quat(e)} for n, e in euler.items()}
    first = put(client, {"right_elbow": {"euler_deg": [-50.0, 0.0, 0.0]}})
    assert first.status_code == 200, first.text
    out = put(client, joints)
    assert out.status_code == 200, out.text
    out = out.json()
    expected_pose = set_joints(HumanTwin.default().rest_pose(), {"right_elbow": {"euler_deg": [-50, 0, 0]}, **joints})
    np.testing.assert_allclose(robot(out), map_twin(expected_pose).q_rad, atol=1e-9)
    for name, e in euler.items():
        np.testing.assert_allclose(out["twin"]["euler_deg"][name], e, atol=1e-3)
    np.testing.assert_allclose(out["twin"]["euler_deg"]["right_elbow"], [-50, 0, 0], atol=1e-3)  # kept
    assert robot(out) != robot(first.json())
    assert out["transfer"]["source"] == "twin"
    assert client.get(out["transfer"]["report_url"]).status_code == 200


def test_put_from_neutral_drops_earlier_edits(client):
    put(client, {"right_elbow": {"euler_deg": [-50.0, 0.0, 0.0]}})
    out = put(client, {"left_elbow": {"euler_deg": [0.0, -30.0, 0.0]}}, start="neutral").json()
    assert out["twin"]["joints"]["right_elbow"] == [1.0, 0.0, 0.0, 0.0]


def test_reset_to_last_recognised_and_neutral(client, photo_jpg):
    assert_error(client.post("/api/twin/reset", json={"from": "last"}), 409, "NoRecognisedPose", "upload a photo")
    recognised = client.post("/api/transfers", files={"image": ("p.jpg", photo_jpg)}).json()
    put(client, {"left_elbow": {"euler_deg": [0.0, -20.0, 0.0]}})
    assert client.get("/api/twin").json()["twin"]["joints"] != recognised["human_twin"]["joints"]
    back = client.post("/api/twin/reset", json={"from": "last"}).json()
    assert back["twin"]["joints"] == recognised["human_twin"]["joints"]
    assert back["transfer"]["robot"]["joints"] == recognised["robot"]["joints"]
    neutral = client.post("/api/twin/reset", json={"from": "neutral"}).json()
    assert all(q == [1.0, 0.0, 0.0, 0.0] for q in neutral["twin"]["joints"].values())
    edited = put(client, {"left_elbow": {"euler_deg": [0.0, -20.0, 0.0]}}, start="last").json()
    assert edited["twin"]["joints"]["right_elbow"] == recognised["human_twin"]["joints"]["right_elbow"]


BAD_TWIN = {
    "out of range": (
        {"left_elbow": {"euler_deg": [0, 0, 170]}},
        422,
        "JointLimitError",
        ["left_elbow", "twist", "range of motion"],
    ),
    "unknown joint": (
        {"left_elbw": {"euler_deg": [0, 0, 0]}},
        400,
        "InvalidInput",
        ["left_elbw", "valid names", "left_elbow"],
    ),
    "two kinds": (
        {"left_elbow": {"euler_deg": [0, 0, 0], "quaternion": [1, 0, 0, 0]}},
        422,
        "ValidationError",
        ["exactly one"],
    ),
    "two angles": ({"left_elbow": {"euler_deg": [0, 0]}}, 422, "ValidationError", ["euler_deg", "3"]),
    "not unit": ({"left_elbow": {"quaternion": [2, 0, 0, 0]}}, 400, "InvalidInput", ["unit quaternion"]),
    "empty": ({}, 400, "InvalidInput", ["non-empty"]),
}


@pytest.mark.parametrize("case", list(BAD_TWIN))
def test_bad_twin_edits_are_refused_and_change_nothing(client, case):
    joints, status, type_, words = BAD_TWIN[case]
    before = client.get("/api/twin").json()["twin"]
    assert_error(put(client, joints), status, type_, *words)
    assert client.get("/api/twin").json()["twin"] == before


def test_bad_start_and_send_without_token(client):
    assert_error(
        put(client, {"left_elbow": {"euler_deg": [0, 0, 0]}}, start="yesterday"),
        422,
        "ValidationError",
        "from",
    )
    r = put(client, {"left_elbow": {"euler_deg": [0, -10, 0]}}, send="true")
    assert_error(r, 401, "Unauthorized", "Bearer")
    assert client.get("/api/twin").json()["twin"]["joints"]["left_elbow"] == [1.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("euler", [[0, -120, 0], [0, -170, 0], [30, -100, 20], [-40, 0, 0], [10, 40, -60]])
def test_euler_angles_round_trip_for_the_sliders(client, euler):
    """What a slider sets comes back as the same three angles (not scipy's other XYZ solution), and the
    angles describe the same rotation as the quaternion."""
    out = put(client, {"left_elbow": {"euler_deg": euler}})
    assert out.status_code == 200, out.text
    twin = out.json()["twin"]
    np.testing.assert_allclose(twin["euler_deg"]["left_elbow"], euler, atol=1e-3)
    for name in JOINT_NAMES:
        w, x, y, z = twin["joints"][name]
        r_q = Rotation.from_quat([x, y, z, w])
        r_e = Rotation.from_euler("XYZ", twin["euler_deg"][name], degrees=True)
        assert (r_q.inv() * r_e).magnitude() < 1e-5


def test_slider_labels_name_the_persons_motion_and_the_robot_joints_that_follow(client):
    """Issue 13 item 15: the slider "left elbow" turned the upper arm (YuMi's shoulder joints follow); the
    labels now name the person's joint that moves and what each axis does, and list the YuMi joints that
    follow, measured with the mapping: an arm's sliders move that side's YuMi arm only, the others none."""
    from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

    out = client.get("/api/twin").json()
    labels = out["slider_labels"]
    assert set(labels) == set(out["slider_ranges_deg"])
    assert labels["left_wrist"]["motion"] == "left elbow" and labels["left_wrist"]["axes"][1] == "bend / straighten"
    assert labels["right_elbow"]["motion"] == "right shoulder"
    for joint, info in labels.items():
        assert len(info["axes"]) == 3 and set(info["robot_joints"]) <= set(URDF_JOINT_NAMES)
        side = joint.split("_")[0] if "_" in joint else None
        if side is not None:
            assert info["motion"].startswith(side)
        if joint.split("_")[-1] in ("shoulder", "elbow", "wrist"):
            assert info["robot_joints"] and all(n.endswith(f"_{side[0]}") for n in info["robot_joints"])
        else:
            assert info["robot_joints"] == []
    assert "yumi_joint_3_l" in labels["left_wrist"]["robot_joints"]  # the elbow bend drives YuMi's elbow


def test_slider_axis_words_match_the_geometry():
    """Where an axis label says "forward / back" the segment's end moves mostly forward or back (body x);
    where it says "sideways" or "out" it moves mostly sideways (body y)."""
    import numpy as np

    from pose2robot.service.views import slider_motion, slider_ranges_deg
    from pose2robot.twins.human.manual import set_joints
    from pose2robot.twins.human.model import HumanTwin

    rest = HumanTwin.default().rest_pose()
    p0 = rest.positions_in_body_frame()
    checked = 0
    for joint, ranges in slider_ranges_deg().items():
        _, axes = slider_motion(joint)
        for axis, words in enumerate(axes):
            lo, hi = ranges[axis]
            angle = min(10.0, hi) if hi > 0 else max(-10.0, lo)
            euler = [0.0, 0.0, 0.0]
            euler[axis] = angle
            d = set_joints(rest, {joint: {"euler_deg": euler}}).positions_in_body_frame() - p0
            dx, dy = np.abs(d[np.argmax(np.linalg.norm(d, axis=1))][:2])
            if "forward / back" in words:
                assert dx > 2 * dy, (joint, words)
                checked += 1
            elif "sideways" in words or " out" in f" {words}":
                assert dy > 2 * dx, (joint, words)
                checked += 1
    assert checked >= 16
