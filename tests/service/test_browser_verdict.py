"""The verdict on the operator page, in headless Chromium against a real uvicorn server with the shipped
estimator and the PLC emulator on loopback.

``&crop=top`` makes the page upload the top half of its demo photo (half a person: the shipped estimator
finds one with low joint confidences, a genuinely uncertain estimate); ``&token=...&send=1`` types the
token and presses "Send to robot"; ``&confirm=1`` then presses the separate confirmation button. The page
must show the verdict's reasons, send nothing on the first click, and send only after the confirmation.
"""

from __future__ import annotations

import pytest

from pose2robot.errors import Pose2RobotError
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.service.app import create_app
from pose2robot.service.config import ServiceConfig
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

from .browser import CHROMIUM, Dom, ServerThread, dump_dom_until
from .helpers import TOKEN

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed: apt-get install -y chromium"),
]
UNCERTAIN = f"/?demo=1&crop=top&token={TOKEN}&send=1"


@pytest.fixture
def cell():
    from pose2robot.vision.estimator import PoseEstimator

    try:
        estimator = PoseEstimator()
    except Pose2RobotError as exc:
        pytest.skip(f"shipped estimator not available: {exc}")
    with PlcEmulator(port=0) as sim:
        app = create_app(ServiceConfig(token=TOKEN, plc=("127.0.0.1", sim.port)), estimator=estimator)
        with ServerThread(app) as url:
            yield url, app, sim
    estimator.close()


def _page(url: str, page: str, done: str) -> Dom:
    """The DOM once the page set ``done`` on its body (``dump_dom_until``)."""
    return dump_dom_until(url + page, lambda dom: bool(dom.body.get(done)) or "hidden" not in dom.by_id["errors"])[0]


def test_an_uncertain_pose_shows_its_reasons_and_a_click_on_send_sends_nothing(cell):
    url, app, sim = cell
    dom = _page(url, UNCERTAIN, "data-send")
    assert "hidden" in dom.by_id["errors"], f"the page shows an error: {dom.text['errors']!r}"
    shown = app.state.service.session.get(dom.text["result-id"].strip())
    assert shown.source == "image" and not shown.verdict.ok  # the service judged the half photo uncertain
    assert dom.by_id["verdict"]["data-status"] == "uncertain" and dom.text["verdict-status"] == "uncertain"
    for reason in shown.verdict.reasons:  # every reason is on the page, worded as the API gives it
        assert reason.message in dom.text["verdict-reasons"]
        assert reason.message in dom.text["confirm-reasons"]
    assert "mean confidence" in dom.text["verdict-reasons"]
    assert dom.body.get("data-send") == "needs-confirm" and "hidden" not in dom.by_id["confirm-box"]
    assert "not sent" in dom.text["robot-status"]
    assert sim.writes == 0 and shown.delivery is None  # the first click sent nothing


def test_the_separate_confirmation_click_sends_the_uncertain_pose(cell):
    url, app, sim = cell
    dom = _page(url, UNCERTAIN + "&confirm=1", "data-confirm")
    assert "hidden" in dom.by_id["errors"], f"the page shows an error: {dom.text['errors']!r}"
    assert dom.body.get("data-confirm") == "done" and "hidden" in dom.by_id["confirm-box"]
    delivered = app.state.service.session.get(dom.text["result-id"].strip())
    assert delivered.delivery is not None and not delivered.verdict.ok
    assert sim.writes >= 1 and "AT_TARGET" in dom.text["robot-status"]
    assert set(dom.rows) == set(URDF_JOINT_NAMES)
    assert "–" not in dom.text["robot-joints"]  # the read-back is shown next to every target
    assert dom.text["verdict-status"] == "uncertain"  # still said after sending


def test_an_ok_pose_is_sent_with_one_click(cell):
    url, app, sim = cell
    dom = _page(url, f"/?demo=1&token={TOKEN}&send=1", "data-send")
    assert "hidden" in dom.by_id["errors"], f"the page shows an error: {dom.text['errors']!r}"
    assert dom.by_id["verdict"]["data-status"] == "ok" and dom.text["verdict-reasons"].strip() == ""
    assert dom.body.get("data-send") == "sent" and "hidden" in dom.by_id["confirm-box"]
    assert sim.writes >= 1 and "AT_TARGET" in dom.text["robot-status"]
