"""Photo uploads, skeleton JSON, stored transfers and reports through the real app (TestClient)."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from pose2robot.cli.main import main as cli_main
from pose2robot.mapping.retarget import map_skeleton
from pose2robot.service.app import create_app
from pose2robot.service.config import ServiceConfig
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

from .helpers import AUTH, assert_error, encode, fake_skeleton_m, make_client


def upload(client, data: bytes, name: str = "photo.jpg", field: str = "image", **params):  # noqa: ANN001
    return client.post("/api/transfers", files={field: (name, data, "application/octet-stream")}, params=params)


def png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width x height`` RGB pixels, with one tiny IDAT (a decompression bomb's
    shape: a few bytes that would decode into gigabytes)."""

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def test_upload_answers_skeleton_twin_robot_accuracy_timings(client, estimator, photo_jpg):
    r = upload(client, photo_jpg)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["source"] == "image" and len(out["id"]) >= 8
    sk = out["skeleton"]
    assert set(sk["joints"]) == set(sk["keypoints_2d"]) == set(sk["confidence"]) == set(JOINT_NAMES)
    np.testing.assert_allclose([sk["joints"][n] for n in JOINT_NAMES], estimator.p_body_m, atol=1e-5)
    assert sk["backend"] == "fake" and 0 <= sk["person_score"] <= 1
    # the robot joints are exactly what the Python API maps from the same skeleton
    p = np.array([sk["joints"][n] for n in JOINT_NAMES])
    expected = map_skeleton(estimator.p_body_m).robot_joints()
    assert list(out["robot"]["joints"]) == list(URDF_JOINT_NAMES)
    np.testing.assert_allclose(list(out["robot"]["joints"].values()), list(expected.values()), atol=1e-12)
    np.testing.assert_allclose(p, estimator.p_body_m, atol=1e-5)
    acc = out["accuracy"]["type_ii"]
    assert 0 <= acc["left"] <= 100 and 0 <= acc["right"] <= 100
    assert acc["mean"] == pytest.approx((acc["left"] + acc["right"]) / 2)
    t = out["timings_ms"]
    assert {"decode", "estimate", "map", "total"} <= set(t)
    assert t["total"] == pytest.approx(t["decode"] + t["estimate"] + t["map"], abs=0.01)
    twin = out["human_twin"]
    assert set(twin["joints"]) == set(twin["euler_deg"]) == set(JOINT_NAMES)
    assert set(out["view"]["robot"]["arms_yumi_body_m"]) == {"left", "right"}
    assert estimator.calls == 1


def test_stored_transfer_json_and_report(client, photo_jpg):
    out = upload(client, photo_jpg).json()
    again = client.get(f"/api/transfers/{out['id']}")
    assert again.status_code == 200 and again.json()["robot"] == out["robot"]
    report = client.get(out["report_url"])
    assert report.status_code == 200 and report.headers["content-type"].startswith("text/html")
    assert out["id"] in report.text and f"{out['accuracy']['type_ii']['mean']:.2f}" in report.text
    assert "input image with estimated 2D keypoints" in report.text  # the upload is kept for its report
    doc = client.get(out["report_url"] + ".json").json()
    assert doc["transfer"]["id"] == out["id"] and doc["input"]["source"] == "image"
    assert doc["accuracy"]["type_ii"]["mean"] == pytest.approx(out["accuracy"]["type_ii"]["mean"], abs=1e-4)
    twin = client.get("/api/twin").json()["transfer"]
    twin_report = client.get(twin["report_url"])
    assert twin_report.status_code == 200 and "input image" not in twin_report.text
    assert_error(client.get("/api/transfers/0123456789ab"), 404, "NotFound", "no transfer", "0123456789ab")
    assert_error(client.get("/api/transfers/0123456789ab/report"), 404, "NotFound", "no transfer")


def test_session_keeps_input_images_within_a_pixel_budget():
    from pose2robot.service.session import Session

    session = Session(max_kept_pixels=3 * 100 * 100)
    for i in range(5):
        session.keep_image(f"t{i}", np.zeros((100, 100, 3), np.uint8))
    assert [session.image(f"t{i}") is not None for i in range(5)] == [False, False, True, True, True]
    session.keep_image("huge", np.zeros((1000, 1000, 3), np.uint8))  # alone above the budget: still kept
    assert session.image("huge") is not None and session.image("t4") is None


def test_upload_makes_the_recognised_pose_the_semi_automatic_twin(client, photo_jpg):
    assert client.get("/api/twin").json()["has_recognised"] is False
    out = upload(client, photo_jpg).json()
    twin = client.get("/api/twin").json()
    assert twin["has_recognised"] is True
    assert twin["twin"]["joints"] == out["human_twin"]["joints"]
    assert twin["transfer"]["robot"]["joints"] == out["robot"]["joints"]


def _jpeg(rng_seed: int = 0) -> bytes:
    return encode(np.random.default_rng(rng_seed).integers(0, 255, (64, 64, 3), dtype=np.uint8))


BAD_UPLOADS = {
    "not an image": (b"GIF? no, just some text\n" * 20, "InvalidImage", ["not an image"]),
    "truncated JPEG": (_jpeg()[:600], "InvalidImage", ["corrupt"]),
    "empty file": (b"", "InvalidImage", ["empty"]),
    "tiny 8x8": (encode(np.full((8, 8, 3), 7, np.uint8), ".png"), "InvalidImage", ["8x8", "too small"]),
    "0x0 header": (png_header_only(0, 0), "InvalidImage", ["image"]),
    "decompression bomb 50000x50000": (png_header_only(50000, 50000), "InvalidImage", ["pixels"]),
}


@pytest.mark.parametrize("case", list(BAD_UPLOADS))
def test_bad_upload_is_a_4xx_json_error_naming_the_problem(client, estimator, case):
    data, type_, words = BAD_UPLOADS[case]
    message = assert_error(upload(client, data), 400, type_, *words)
    assert "JPEG, PNG" in message  # says what would be valid
    assert estimator.calls == 0


def test_wrong_field_name_and_wrong_content_type(client, estimator, photo_jpg):
    assert_error(upload(client, photo_jpg, field="file"), 400, "InvalidInput", 'field "image"', "fields sent: file")
    raw = client.post("/api/transfers", content=photo_jpg, headers={"content-type": "image/jpeg"})
    assert_error(raw, 400, "InvalidInput", "image/jpeg", "multipart/form-data", "-F image=@")
    assert estimator.calls == 0


def test_blank_image_is_422_no_person(client, blank_png):
    assert_error(upload(client, blank_png, "blank.png"), 422, "NoPersonDetected", "no person", "160x120")


def test_body_limit_is_checked_from_the_header_and_while_streaming(estimator):
    big = b"\xff" * (80 * 1024)
    with make_client(estimator, max_upload_bytes=64 * 1024) as c:
        assert_error(upload(c, big), 413, "PayloadTooLarge", "larger than", "65536 bytes")

        def chunks():  # no Content-Length: the limit must trip while the body streams in
            head = b'--b\r\nContent-Disposition: form-data; name="image"; filename="x.jpg"\r\n\r\n'
            yield head
            for _ in range(10):
                yield b"\xff" * (16 * 1024)

        r = c.post("/api/transfers", content=chunks(), headers={"content-type": "multipart/form-data; boundary=b"})
        assert "content-length" not in {k.lower() for k in r.request.headers}
        assert_error(r, 413, "PayloadTooLarge", "larger than")
        assert upload(c, _jpeg()).status_code == 200  # small uploads still pass
    assert estimator.calls == 1


def test_send_without_token_is_refused_before_any_work(client, estimator, photo_jpg):
    assert_error(upload(client, photo_jpg, send="true"), 401, "Unauthorized", "Authorization: Bearer")
    r = client.post(
        "/api/transfers?send=true",
        files={"image": ("p.jpg", photo_jpg)},
        headers={"Authorization": "Bearer wrong"},
    )
    assert_error(r, 401, "Unauthorized", "token is wrong")
    assert r.headers["www-authenticate"].startswith("Bearer")
    assert estimator.calls == 0
    # with the token but no PLC configured: computed, then 503 saying how to configure one
    r = client.post("/api/transfers?send=true", files={"image": ("p.jpg", photo_jpg)}, headers=AUTH)
    assert_error(r, 503, "ServiceUnavailable", "--plc HOST:PORT")


def test_no_estimator_answers_503_but_semi_automatic_mode_works(photo_jpg):
    with make_client(None) as c:
        assert_error(upload(c, photo_jpg), 503, "ServiceUnavailable", "no pose estimator", "/api/twin")
        assert c.get("/api/twin").status_code == 200
        assert c.get("/api/health").json()["estimator"]["loaded"] is False


def test_same_pose_through_api_cli_and_python_gives_identical_joints(client, tmp_path, capsys):
    p_m = fake_skeleton_m() + np.array([0.3, -0.2, 0.9])  # any rigid frame: shifted
    skeleton = {
        "joints": {n: [float(v) * 100 for v in p_m[i]] for i, n in enumerate(JOINT_NAMES)},
        "units": "cm",
    }
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(skeleton))
    for mirror in (False, True):
        api = client.post("/api/map", json=skeleton, params={"mirror": str(mirror).lower()})
        assert api.status_code == 200, api.text
        capsys.readouterr()
        assert cli_main(["map", "--skeleton", str(path), "--json"] + (["--mirror"] if mirror else [])) == 0
        cli = json.loads(capsys.readouterr().out)
        from pose2robot.mapping.retarget import MappingConfig
        from pose2robot.twins.human.skeleton import parse_skeleton_json

        python = map_skeleton(parse_skeleton_json(skeleton), MappingConfig(mirror=mirror)).robot_joints()
        assert api.json()["robot"]["joints"] == cli["robot"]["joints"] == python  # bit-identical floats
        assert api.json()["human_twin"]["joints"] == cli["human_twin"]["joints"]
        assert api.json()["accuracy"]["type_ii"] == cli["accuracy"]["type_ii"]


def test_bad_skeleton_json_names_the_joint(client):
    joints = {n: [0.0, 0.0, float(i)] for i, n in enumerate(JOINT_NAMES) if n != "left_wrist"}
    assert_error(client.post("/api/map", json={"joints": joints}), 400, "InvalidSkeleton", "missing", "left_wrist")
    r = client.post("/api/map", content=b'{"joints": ', headers={"content-type": "application/json"})
    assert_error(r, 422, "ValidationError", "not valid JSON")


def test_unknown_paths_and_methods_are_json(client):
    assert_error(client.get("/api/nope"), 404, "NotFound", "/api/nope", "/docs")
    assert_error(client.delete("/api/health"), 405, "MethodNotAllowed", "DELETE", "/api/health")
    assert_error(client.get("/api/transfers"), 405, "MethodNotAllowed", "GET")


def test_openapi_lists_the_endpoints(client):
    paths = client.get("/openapi.json").json()["paths"]
    for path in (
        "/api/transfers",
        "/api/map",
        "/api/twin",
        "/api/twin/reset",
        "/api/robot/state",
        "/api/robot/stop",
        "/api/robot/send",
        "/api/health",
        "/api/transfers/{transfer_id}/report",
    ):
        assert path in paths
    assert client.get("/docs").status_code == 200


def test_a_person_box_reaches_the_estimator_and_a_bad_one_is_400(client, estimator, photo_jpg):
    """The box is clipped to the 96x128 photo before it reaches the estimator; a malformed one is refused."""
    assert upload(client, photo_jpg, box="10,12.5,90,120").status_code == 200
    assert upload(client, photo_jpg, box="10,12.5,100,200").status_code == 200
    assert upload(client, photo_jpg).status_code == 200
    assert estimator.boxes == [(10.0, 12.5, 90.0, 120.0), (10.0, 12.5, 96.0, 128.0), None]
    assert_error(upload(client, photo_jpg, box="10,12"), 400, "InvalidInput", "X0,Y0,X1,Y1", "'10,12'")
    assert estimator.calls == 3  # the bad box was refused before any estimation


@pytest.mark.parametrize(
    ("box", "words"),
    [
        ("nan,0,50,50", ["not finite"]),
        ("0,0,inf,50", ["not finite"]),
        ("0,0,1e400,50", ["not finite"]),  # beyond the float range: inf
        ("50,0,10,50", ["wrong order"]),
        ("0,0,0,0", ["wrong order"]),
        ("200,300,400,500", ["outside the image", "96x128"]),
        ("-100,-100,-0.5,50", ["outside the image"]),
        ("92,122,1e308,1e308", ["inside the image", "8 px"]),  # clipped to 4 x 6 px
    ],
)
def test_a_bad_box_is_400_before_the_estimator(client, estimator, photo_jpg, box, words):
    r = upload(client, photo_jpg, box=box)
    assert_error(r, 400, "InvalidInput", "person box", *words)
    assert estimator.calls == 0
    assert client.get("/api/health").status_code == 200  # the service keeps serving


def test_a_huge_box_is_the_whole_photo_on_a_kept_alive_connection(estimator, photo_jpg):
    """Issue 13 item 4: ``?box=0,0,1e308,1e308`` answered 500 (ZeroDivisionError in the crop) and dropped
    the keep-alive connection. Now it is clipped to the photo (0, 0, 96, 128); on a real uvicorn server the
    same connection then serves the next request."""
    import httpx

    from .browser import ServerThread

    app = create_app(ServiceConfig(), estimator=estimator)
    with ServerThread(app) as url, httpx.Client(base_url=url, timeout=30) as http:
        files = {"image": ("p.jpg", photo_jpg, "image/jpeg")}
        r = http.post("/api/transfers", params={"box": "0,0,1e308,1e308"}, files=files)
        assert r.status_code == 200, r.text
        assert r.headers.get("connection") != "close"
        assert estimator.boxes == [(0.0, 0.0, 96.0, 128.0)]
        r = http.post("/api/transfers", params={"box": "0,0,-1,5"}, files=files)
        assert r.status_code == 400 and r.json()["error"]["type"] == "InvalidInput"
        assert http.get("/api/health").status_code == 200
