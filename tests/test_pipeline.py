"""The composition root of one transfer (``pipeline.py``): image / skeleton / twin -> Transfer, and delivery.

A stand-in estimator (the ``vision.backend.Estimator`` protocol) and a stand-in mover (``move_to`` as
``PlcClient`` has it) keep these tests free of torch and of a PLC; ``tests/test_run_cli.py`` runs the real
estimator and the PLC emulator end to end.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidSkeleton, NoPersonDetected
from pose2robot.mapping.retarget import MappingConfig, map_skeleton, map_twin
from pose2robot.pipeline import Pipeline, Transfer, deliver
from pose2robot.plc.client import SendResult
from pose2robot.plc.registers import PlcState
from pose2robot.twins.human import skeleton as skeleton_module
from pose2robot.twins.human.manual import set_joints
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.vision.result import PoseEstimate


def _skeleton_m(seed: int) -> np.ndarray:
    """A pose of the twin (seeded random joint rotations) in a random rigid frame, metres."""
    rng = np.random.default_rng(seed)
    r_local = Rotation.from_rotvec(rng.normal(0.0, 0.3, (15, 3))).as_matrix()
    p = HumanTwin.default().forward_kinematics(r_local)[0]
    return p @ Rotation.random(random_state=seed).as_matrix().T + rng.normal(0, 1, 3)


class FakeEstimator:
    """Answers one fixed skeleton for any image with content; records the boxes it was given."""

    name = "fake"

    def __init__(self, p_body_m: np.ndarray) -> None:
        self.p_body_m = p_body_m
        self.boxes: list[Sequence[float] | None] = []

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate:
        self.boxes.append(box)
        if int(rgb.max()) == int(rgb.min()):
            raise NoPersonDetected("blank image")
        kp = self.p_body_m[:, 1:] * 100.0 + 200.0
        return PoseEstimate(self.p_body_m, kp, np.full(15, 0.9), 0.95, self.p_body_m, self.name)

    def close(self) -> None:
        pass


class FakeMover:
    """``move_to`` of a PLC whose robot ends ``offset_rad`` away from the target on every joint."""

    def __init__(self, offset_rad: float = 0.0) -> None:
        self.offset_rad = offset_rad
        self.calls: list[tuple[np.ndarray, float | None, bool]] = []

    def move_to(self, q_rad: np.ndarray, timeout_s: float | None = None, wait: bool = True) -> SendResult:
        self.calls.append((np.array(q_rad), timeout_s, wait))
        q_actual = np.asarray(q_rad) + self.offset_rad
        return SendResult(7, 7, np.asarray(q_rad), q_actual, PlcState.AT_TARGET, 42, 0.004)


RGB = np.random.default_rng(0).integers(0, 255, (64, 48, 3), dtype=np.uint8)


@pytest.mark.parametrize("seed", range(3))
def test_from_skeleton_maps_like_map_skeleton_and_keeps_the_skeleton(seed: int) -> None:
    skeleton = Skeleton(_skeleton_m(seed))
    transfer = Pipeline().from_skeleton(skeleton)
    assert transfer.source == "skeleton" and transfer.skeleton is skeleton and transfer.estimate is None
    np.testing.assert_array_equal(transfer.mapping.q_rad, map_skeleton(skeleton).q_rad)
    assert set(transfer.timings_ms) == {"map", "total"} and transfer.timings_ms["total"] >= 0.0
    doc = transfer.to_json()
    assert doc["id"] == transfer.id and doc["source"] == "skeleton"
    assert doc["skeleton"] == skeleton.to_json()
    assert doc["robot"]["joints"] == transfer.mapping.robot_joints()


def test_from_skeleton_takes_a_bare_array_and_rejects_a_bad_one() -> None:
    p = _skeleton_m(4)
    transfer = Pipeline().from_skeleton(p)
    assert isinstance(transfer.skeleton, Skeleton) and np.array_equal(transfer.skeleton.p_m, p)
    bad = p.copy()
    bad[9] = bad[12]  # left hip on the right hip
    with pytest.raises(InvalidSkeleton, match="left_hip and right_hip coincide"):
        Pipeline().from_skeleton(bad)


def test_the_call_config_overrides_the_pipeline_config() -> None:
    p = _skeleton_m(5)
    mirrored = Pipeline(config=MappingConfig(mirror=True))
    np.testing.assert_array_equal(
        mirrored.from_skeleton(p).mapping.q_rad, map_skeleton(p, MappingConfig(mirror=True)).q_rad
    )
    np.testing.assert_array_equal(mirrored.from_skeleton(p, MappingConfig()).mapping.q_rad, map_skeleton(p).q_rad)


def test_transfer_ids_are_distinct() -> None:
    pipeline = Pipeline()
    ids = {pipeline.from_skeleton(_skeleton_m(6)).id for _ in range(20)}
    assert len(ids) == 20 and all(len(i) == 12 and int(i, 16) >= 0 for i in ids)


def test_from_image_maps_the_estimate_validated_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = [0]
    real = skeleton_module.validate_positions

    def counted(p: np.ndarray) -> None:
        calls[0] += 1
        real(p)

    monkeypatch.setattr(skeleton_module, "validate_positions", counted)
    estimator = FakeEstimator(_skeleton_m(7))
    transfer = Pipeline(estimator).from_image(RGB)
    assert calls[0] == 1  # the estimate's skeleton, when the estimator made it; nothing downstream again
    assert transfer.source == "image" and transfer.estimate is not None
    assert transfer.skeleton is transfer.estimate.skeleton
    np.testing.assert_array_equal(transfer.mapping.q_rad, map_skeleton(estimator.p_body_m).q_rad)
    assert set(transfer.timings_ms) == {"estimate", "map", "total"}
    assert transfer.timings_ms["total"] == pytest.approx(transfer.timings_ms["estimate"] + transfer.timings_ms["map"])
    assert transfer.to_json()["skeleton"] == transfer.estimate.to_json()  # with keypoints and confidence


def test_from_image_passes_the_box_and_the_estimators_errors() -> None:
    estimator = FakeEstimator(_skeleton_m(8))
    pipeline = Pipeline(estimator)
    pipeline.from_image(RGB)
    pipeline.from_image(RGB, box=(1.0, 2.0, 30.0, 60.0))
    assert estimator.boxes == [None, (1.0, 2.0, 30.0, 60.0)]
    with pytest.raises(NoPersonDetected):
        pipeline.from_image(np.zeros((64, 48, 3), dtype=np.uint8))


def test_from_image_without_an_estimator_says_so() -> None:
    with pytest.raises(RuntimeError, match="without an estimator"):
        Pipeline().from_image(RGB)


def test_from_twin_maps_the_hand_set_twin() -> None:
    pose = set_joints(HumanTwin.default().rest_pose(), {"left_elbow": {"euler_deg": [0, -70, 0]}})
    transfer = Pipeline().from_twin(pose)
    assert transfer.source == "twin" and transfer.skeleton is None and transfer.estimate is None
    np.testing.assert_array_equal(transfer.mapping.q_rad, map_twin(pose).q_rad)
    assert "skeleton" not in transfer.to_json()


def test_deliver_sends_the_targets_and_scores_the_read_back() -> None:
    transfer = Pipeline().from_skeleton(_skeleton_m(9))
    exact = FakeMover()
    delivered = deliver(transfer, exact, timeout_s=3.0, wait=True)
    [(q, timeout_s, wait)] = exact.calls
    np.testing.assert_array_equal(q, transfer.mapping.q_rad)
    assert (timeout_s, wait) == (3.0, True)
    assert delivered.delivery is not None and delivered.id == transfer.id and transfer.delivery is None
    # the robot holds exactly the target: its accuracy type II equals the mapping's own
    assert delivered.robot_accuracy is not None
    assert delivered.robot_accuracy.mean_pct == pytest.approx(transfer.mapping.accuracy.mean_pct, abs=1e-9)
    t = delivered.timings_ms
    assert t["total"] == pytest.approx(transfer.timings_ms["total"] + t["plc"])
    doc = delivered.to_json()
    assert doc["plc"]["delivered"] and doc["plc"]["state"] == "AT_TARGET"
    assert doc["accuracy"]["type_ii_robot_actual"] == delivered.robot_accuracy.to_json()


def test_a_robot_off_target_scores_lower() -> None:
    transfer = Pipeline().from_skeleton(_skeleton_m(10))
    off = deliver(transfer, FakeMover(offset_rad=0.2))
    assert off.robot_accuracy is not None and off.robot_accuracy.mean_pct < transfer.mapping.accuracy.mean_pct - 1.0


def test_transfer_is_frozen() -> None:
    transfer: Transfer = Pipeline().from_skeleton(_skeleton_m(11))
    with pytest.raises(AttributeError):
        transfer.source = "image"  # type: ignore[misc]
