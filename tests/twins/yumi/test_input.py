"""YumiModel rejects bad input with project errors that say what is valid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import InvalidInput, JointLimitError
from pose2robot.resources import asset_path
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD
from pose2robot.twins.yumi.model import YumiModel

URDF_TEXT = asset_path("models", "yumi", "yumi.urdf").read_text()


@pytest.fixture(scope="module")
def model() -> YumiModel:
    return YumiModel.default()


@pytest.mark.parametrize("q", [np.zeros(6), np.zeros(14), np.zeros((1, 7)), 0.0, [[0.0] * 7]])
def test_arm_frames_wrong_shape(model: YumiModel, q) -> None:
    with pytest.raises(InvalidInput, match=r"must have shape \(7,\).*yumi_joint_1_<l\|r>"):
        model.arm_frames("left", q)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_rejected_everywhere(model: YumiModel, bad: float) -> None:
    q7, q14, Q = np.zeros(7), np.zeros(14), np.zeros((3, 7))
    q7[3] = q14[10] = Q[2, 5] = bad
    for call in (
        lambda: model.arm_frames("right", q7),
        lambda: model.fk(q14),
        lambda: model.joint_positions(q14),
        lambda: model.arm_frames_batch("left", Q),
        lambda: model.check_limits(q14),
    ):
        with pytest.raises(InvalidInput, match="non-finite"):
            call()


def test_non_numeric_and_bad_side(model: YumiModel) -> None:
    with pytest.raises(InvalidInput, match="numeric"):
        model.arm_frames("left", ["a"] * 7)
    for side in ("middle", "l", None):
        with pytest.raises(InvalidInput, match=r"side must be one of \('left', 'right'\)"):
            model.arm_frames(side, np.zeros(7))


@pytest.mark.parametrize("Q", [np.zeros(7), np.zeros((4, 6)), np.zeros((2, 7, 1))])
def test_batch_wrong_shape(model: YumiModel, Q) -> None:
    with pytest.raises(InvalidInput, match=r"must have shape \(N, 7\)"):
        model.arm_frames_batch("left", Q)


def test_fk_wrong_shape_names_the_order(model: YumiModel) -> None:
    with pytest.raises(InvalidInput, match=r"\(14,\).*yumi_joint_1_l, yumi_joint_2_l, yumi_joint_7_l"):
        model.fk(np.zeros(7))


def test_check_limits(model: YumiModel) -> None:
    model.check_limits((LOWER_RAD + UPPER_RAD) / 2)
    model.check_limits(UPPER_RAD)
    q = np.array(UPPER_RAD)
    q[9] += 0.01  # yumi_joint_7_r
    with pytest.raises(JointLimitError, match=r"yumi_joint_7_r = .* is outside"):
        model.check_limits(q)
    model.check_limits(q, tol_rad=0.02)


def test_arrays_are_read_only(model: YumiModel) -> None:
    with pytest.raises(ValueError):
        model.lower[0] = 0.0
    with pytest.raises(ValueError):
        model.joints[0].origin[0, 3] = 1.0
    frames = model.arm_frames("left", np.zeros(7))
    frames[0, 0, 3] = 99.0  # outputs are fresh arrays owned by the caller
    assert model.arm_frames("left", np.zeros(7))[0, 0, 3] != 99.0


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "yumi.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda t: t.replace('name="yumi_joint_5_r" type="revolute"', 'name="yumi_joint_5_r" type="fixed"'),
            r"missing \['yumi_joint_5_r'\]",
        ),
        (
            lambda t: t.replace('name="yumi_joint_5_r" type="revolute"', 'name="yumi_joint_5_r" type="slider"'),
            "supports only revolute and fixed",
        ),
        (lambda t: t.replace('xyz="0.05355 0.0725 0.41492"', 'xyz="0.05355 no 0.41492"'), "not a list of numbers"),
        (lambda t: t.replace("</robot>", ""), "cannot read YuMi URDF"),
        (
            lambda t: t.replace('<parent link="yumi_link_7_l" />', '<parent link="yumi_body" />'),
            "flange link must hang from yumi_link_7_l",
        ),
    ],
)
def test_malformed_urdf(tmp_path: Path, edit, message: str) -> None:
    edited = edit(URDF_TEXT)
    assert edited != URDF_TEXT
    with pytest.raises(InvalidInput, match=message):
        YumiModel.load(_write(tmp_path, edited))


def test_missing_urdf_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="cannot read YuMi URDF"):
        YumiModel.load(tmp_path / "nothing.urdf")
