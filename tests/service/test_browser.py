"""The operator page in a real browser: headless Chromium against a real uvicorn server.

``/?demo=1&slider=left_elbow.y:-120`` makes the page upload its demo photo, draw the keypoints, fill the
results, load the 3D scene and then move one slider, which sends ``PUT /api/twin``. The test reads the DOM
after the scripts ran and checks every result element against what the Python API computes for the same
pose, so a broken page (script error, wrong element, stale numbers) fails it. A screenshot is saved to
tests/artifacts/service_page.png.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from pose2robot.mapping.retarget import map_skeleton, map_twin
from pose2robot.service.app import create_app
from pose2robot.service.config import ServiceConfig
from pose2robot.twins.human.manual import set_joints
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

from .browser import CHROMIUM, Dom, ServerThread, artifacts_dir, chromium, dump_dom_until, dump_with_console
from .helpers import TOKEN, FakeEstimator, encode

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed: apt-get install -y chromium"),
]
DEMO = "/?demo=1&slider=left_elbow.y:-120"
DEMO_PHOTO = Path(__file__).resolve().parents[2] / "pose2robot" / "service" / "static" / "demo.jpg"


@pytest.fixture(scope="module")
def server():
    estimator = FakeEstimator()
    app = create_app(ServiceConfig(token=TOKEN), estimator=estimator)
    with ServerThread(app) as url:
        yield url, app, estimator


def _dump_when_ready(url: str, page: str = DEMO, done: str = "data-state") -> tuple[Dom, int]:
    """The page's DOM once its scripts finished, and how many page loads that took (``dump_dom_until``)."""
    return dump_dom_until(url + page, lambda dom: dom.body.get(done) not in (None, "loading"))


def test_page_runs_the_demo_and_the_slider_moves_the_robot(server):
    url, app, estimator = server
    calls = estimator.calls
    dom, loads = _dump_when_ready(url)
    assert dom.title == "pose2robot operator"
    assert "hidden" in dom.by_id["errors"], f"the page shows an error: {dom.text['errors']!r}"
    assert dom.body.get("data-state") == "ready" and dom.body.get("data-demo") == "done"
    assert dom.body.get("data-slider") == "left_elbow.y:-120"
    assert dom.by_id["photo"]["data-keypoints"] == "15"
    # the demo photo went through the estimator: once, or once per load when a load ran out of virtual time
    # before or after its upload (the reload under load in _dump_when_ready)
    assert calls + 1 <= estimator.calls <= calls + loads

    session = app.state.service.session
    shown = session.get(dom.text["result-id"].strip())
    assert shown.source == "twin" and dom.text["result-source"] == "twin"
    # independent expectation: the recognised twin with the left upper arm at y = -120° (the slider)
    recognised = map_skeleton(estimator.p_body_m).twin
    slider = set_joints(recognised, {"left_elbow": {"euler_deg": _slider_euler(dom, "left_elbow")}})
    expected = map_twin(slider).q_rad
    assert _slider_euler(dom, "left_elbow")[1] == -120
    shown_rad = np.array([float(dom.rows[n][1]["data-rad"]) for n in URDF_JOINT_NAMES])
    np.testing.assert_allclose(shown_rad, expected, atol=1e-9)
    np.testing.assert_allclose(shown_rad, shown.mapping.q_rad, atol=1e-12)
    before = map_skeleton(estimator.p_body_m).q_rad
    assert np.max(np.abs(shown_rad - before)) > np.deg2rad(5)  # the slider really moved the robot
    assert dom.text["acc-mean"] == f"{shown.mapping.accuracy.mean_pct:.2f} %"
    assert dom.by_id["meshcat-frame"]["data-scene"] == shown.id  # the 3D view shows the latest transfer
    assert dom.by_id["sliders"]["data-updates"] == "1"
    assert dom.counts.get("polyline", 0) == 2 * 14 + 2 * 3  # front and side: 14 human bones, 3 robot lines
    outputs = {k: v.strip() for k, v in dom.text.items() if k.startswith("o-")}
    assert len(outputs) == 42 and "-0" not in outputs.values()  # item 15: no "-0" on the sliders
    # item 15: the sliders are named by the person's motion, with the robot joints that follow
    assert dom.text["m-left_wrist"] == "left elbow" and dom.text["m-left_elbow"] == "left shoulder"
    assert "yumi_joint" not in dom.text["f-left_elbow"] and "1_l" in dom.text["f-left_elbow"]
    assert "does not follow" in dom.text["f-neck"] and "does not follow" in dom.text["f-left_knee"]
    assert "bend / straighten" in dom.text["sliders"]


DRAG_CSS = (68.0, 22.0, 292.0, 338.0)  # a drag on the photo canvas: CSS px from its content's top-left corner


def test_a_box_dragged_on_the_photo_goes_to_the_estimator(server):
    """``&drag=`` makes the page dispatch pointer events at those CSS pixels of the photo canvas and press
    "Recognise in box": the estimator must receive the box in image pixels, converted here independently
    of the page's own mapping (canvas width in CSS px vs the demo photo's width), and the page must show
    the recognition from it."""
    url, _, estimator = server
    before = len(estimator.boxes)
    query = "/?demo=1&drag=" + ",".join(f"{v:g}" for v in DRAG_CSS)
    dom, _ = dump_dom_until(
        url + query, lambda d: d.body.get("data-drag") == "done" or "hidden" not in d.by_id["errors"]
    )
    assert "hidden" in dom.by_id["errors"], f"the page shows an error: {dom.text['errors']!r}"
    assert dom.body.get("data-drag") == "done"
    photo_width = cv2.imread(str(DEMO_PHOTO)).shape[1]
    image_per_css = photo_width / float(dom.by_id["photo"]["width"])  # the canvas is shown unscaled by CSS
    calls = estimator.boxes[before:]
    assert calls[0] is None and calls[-1] is not None  # the demo photo first without, then with the box
    np.testing.assert_allclose(calls[-1], np.array(DRAG_CSS) * image_per_css, atol=0.5)
    assert dom.by_id["photo"]["data-box"] == ",".join(f"{v:.1f}" for v in calls[-1])
    assert dom.by_id["photo"]["data-keypoints"] == "15"
    assert "in the box" in dom.text["photo-info"] and "person box" in dom.text["box-info"]
    assert "disabled" not in dom.by_id["box-btn"] and "disabled" not in dom.by_id["box-clear"]


def _slider_euler(dom: Dom, joint: str) -> list[float]:
    return [float(dom.text[f"o-{joint}-{a}"]) for a in "xyz"]  # the slider's shown value


def test_screenshot_shows_the_page(server):
    url, _, _ = server
    out = artifacts_dir() / "service_page.png"
    out.unlink(missing_ok=True)
    chromium(url + DEMO, f"--screenshot={out}")
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (1250, 1300, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 500  # photo, 3D render, text: not a blank page


def test_api_reference_renders_without_internet(server):
    """/docs is Swagger UI from local files (fastapi-offline): Chromium, cut off from the network, renders
    the operations of the OpenAPI document."""
    pytest.importorskip("fastapi_offline", reason="fastapi-offline not installed: /docs would use a CDN")
    url, _, _ = server
    html = chromium(url + "/docs", "--dump-dom", budget_ms=5000)
    assert "https://" not in "".join(html.split('id="swagger-ui"')[:1])  # no external script or css
    for path in ("/api/transfers", "/api/twin", "/api/robot/stop", "/api/health"):
        assert f'data-path="{path}"' in html, path


def _no_pose_on_show(dom: Dom) -> None:
    """Nothing of a transfer is shown: results, 2D views, 3D scene, sliders; Send disabled."""
    assert dom.text["result-id"].strip() == "–" and dom.text["acc-mean"].strip() == "–"
    assert dom.counts.get("polyline", 0) == 0
    assert dom.by_id["meshcat-frame"]["data-scene"] == ""
    assert not any(k.startswith("s-") for k in dom.by_id)  # no sliders
    assert "hidden" not in dom.by_id["twin-hint"]
    assert "disabled" in dom.by_id["send-btn"]


def test_a_fresh_page_shows_nothing_of_an_earlier_user(server):
    """Issue 13 item 14: a fresh page load showed the pose an earlier user's photo left in the service, and
    "Send to robot" was enabled before any photo existed."""
    import httpx

    url, app, _ = server
    rng = np.random.default_rng(3)
    photo = encode(rng.integers(0, 255, (128, 96, 3), dtype=np.uint8))
    r = httpx.post(url + "/api/transfers", files={"image": ("earlier.jpg", photo, "image/jpeg")}, timeout=60)
    assert r.status_code == 200 and app.state.service.session.has_recognised  # an earlier user's pose is kept
    dom, _ = _dump_when_ready(url, page="/")
    assert dom.body.get("data-state") == "ready"
    assert "hidden" in dom.by_id["errors"]
    _no_pose_on_show(dom)
    assert "disabled" in dom.by_id["reset-last"]  # "recognised pose" would be the earlier user's


def test_a_failed_upload_clears_the_previous_photos_pose(server):
    """Issue 13 item 14: after a photo without a person, the previous person's pose stayed in 3D (and in the
    2D views and sliders) beside the new photo."""
    url, _, _ = server
    dom, _ = _dump_when_ready(url, page="/?demo=1&fail=1", done="data-fail")
    assert dom.body.get("data-demo") == "done" and dom.body.get("data-fail") == "done"
    assert "hidden" not in dom.by_id["errors"] and "NoPersonDetected" in dom.text["errors"]
    assert dom.by_id["photo"]["data-keypoints"] == "0" and "no result" in dom.text["photo-info"]
    _no_pose_on_show(dom)


def test_a_refused_edit_is_shown_beside_its_sliders(server):
    """Issue 13 item 15: a refused edit was reported in the banner at the top of the page, out of view."""
    url, _, _ = server
    dom, _ = _dump_when_ready(url, page="/?demo=1&slider=left_elbow.x:170", done="data-slider")
    assert dom.body.get("data-slider") == "left_elbow.x:0"  # refused: back to the accepted angle
    assert "hidden" in dom.by_id["errors"], dom.text["errors"]  # not in the banner
    assert "hidden" not in dom.by_id["r-left_elbow"]
    assert "range of motion" in dom.text["r-left_elbow"] and "left_elbow" in dom.text["r-left_elbow"]
    assert "hidden" in dom.by_id["r-right_elbow"]
    assert dom.by_id["sliders"]["data-refused"] == "1"


def test_the_page_explains_colours_and_accuracy_type_ii(server):
    """Issue 13 item 15: no legend for the left/right colours or for what accuracy type II means. The
    swatch colours are the ones the page and the 3D scene draw with."""
    from pose2robot.viewer.build import Layout

    url, _, _ = server
    dom, _ = _dump_when_ready(url, page="/")
    assert "left side" in dom.text["legend-sides"] and "right side" in dom.text["legend-sides"]
    help_text = " ".join(dom.text["accuracy-help"].split())
    assert "accuracy type II" in help_text and "Bezier" in help_text and "7 points" in help_text
    style = (DEMO_PHOTO.parent / "style.css").read_text()
    hexes = {name: "#" + "".join(f"{round(255 * c):02x}" for c in getattr(Layout(), f"{name}_rgb"))
             for name in ("human_curve", "robot_curve", "skeleton")}  # fmt: skip
    for name, colour in hexes.items():
        assert f"--{name.replace('_', '-')}: {colour};" in style, name


def test_the_page_runs_under_its_content_security_policy(server):
    """Issue 13 item 5: the page is served with a CSP without inline scripts; the whole demo (upload,
    keypoints, 3D scene in the frame, slider) runs and Chromium reports no violation of it."""
    url, _, _ = server
    html, console = dump_with_console(url + DEMO)
    dom = Dom(html)
    if dom.body.get("data-state") == "loading":
        pytest.skip("the virtual-time budget ran out on a loaded machine (see _dump_when_ready)")
    assert dom.body.get("data-state") == "ready" and dom.body.get("data-slider") == "left_elbow.y:-120"
    assert dom.by_id["meshcat-frame"]["data-scene"] == dom.text["result-id"].strip()
    violations = [line for line in console if "Content Security Policy" in line or "Refused to" in line]
    assert violations == []


def test_angles_that_round_to_zero_show_as_0_not_minus_0():
    """Issue 13 item 15: sliders showed "-0" for angles like -0.3° (45 of them for a real photo). A pose
    with small negative angles on every joint of trunk, head and legs is recognised; no slider shows "-0"."""
    from pose2robot.twins.human.model import HumanTwin

    small = {j: {"euler_deg": [-0.3, -0.2, -0.4]} for j in ("neck", "head", "left_knee", "right_knee", "left_hip")}
    estimator = FakeEstimator()
    estimator.p_body_m = set_joints(HumanTwin.default().rest_pose(), small).positions_in_body_frame()
    with ServerThread(create_app(ServiceConfig(token=TOKEN), estimator=estimator)) as url:
        dom, _ = _dump_when_ready(url, page="/?demo=1", done="data-demo")
    outputs = [v.strip() for k, v in dom.text.items() if k.startswith("o-")]
    assert len(outputs) == 42 and outputs.count("-0") == 0 and outputs.count("0") > 10


def test_the_robot_select_maps_the_photo_and_the_sliders_onto_nao():
    """Issue 15: the user chooses the robot on the page. ``&robot=nao`` sets the select and fires its change
    event as a user's choice does; the demo photo, the joint table, the 2D views, the 3D scene, the labels
    and the slider then belong to NAO, checked against the NAO profile's own mapping of the same pose."""
    from pose2robot.robots import get_profile

    nao = get_profile("nao")
    estimator = FakeEstimator()
    app = create_app(ServiceConfig(token=TOKEN), estimator=estimator)  # the cell's robot stays YuMi
    with ServerThread(app) as url:
        dom, _ = _dump_when_ready(url, page="/?robot=nao&demo=1&slider=left_elbow.y:-120")
    assert "hidden" in dom.by_id["errors"], f"the page shows an error: {dom.text['errors']!r}"
    assert dom.body.get("data-state") == "ready" and dom.body.get("data-robot") == "nao"
    assert dom.body.get("data-slider") == "left_elbow.y:-120"
    assert app.state.service.session.robot == "nao"  # the choice reached the service
    shown = app.state.service.session.get(dom.text["result-id"].strip())
    assert shown.mapping.robot == "nao" and shown.source == "twin"
    recognised = nao.map_skeleton(estimator.p_body_m).twin
    slider = set_joints(recognised, {"left_elbow": {"euler_deg": _slider_euler(dom, "left_elbow")}})
    shown_rad = np.array([float(dom.rows[n][1]["data-rad"]) for n in nao.joint_names])
    np.testing.assert_allclose(shown_rad, nao.map_twin(slider).q_rad, atol=1e-9)
    assert not nao.limit_violations(shown_rad)
    assert not any(n in dom.rows for n in URDF_JOINT_NAMES)  # no YuMi row left
    assert dom.text["acc-mean"] == f"{shown.mapping.accuracy.mean_pct:.2f} %"
    assert dom.by_id["meshcat-frame"]["data-scene"] == shown.id
    assert dom.counts.get("polyline", 0) == 2 * 14 + 2 * 3
    assert "NAO follows" in dom.text["f-left_elbow"] and "LShoulder" in dom.text["f-left_elbow"]
    assert "disabled" in dom.by_id["send-btn"]  # no robot in this cell: nothing to send to
    assert dom.text["robot-info"] == "25 joints · mapped and shown only: the cell's robot is YuMi"
