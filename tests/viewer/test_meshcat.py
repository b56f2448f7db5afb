"""meshcat adapter: lowering, the self-contained static page, and a real meshcat server on loopback."""

from __future__ import annotations

import base64
import re
import socket
import urllib.request

import numpy as np
import pytest
import umsgpack

from pose2robot.pipeline import Pipeline
from pose2robot.viewer.build import build_scene
from pose2robot.viewer.meshcat_view import MeshcatView, ViewerError, lower_scene, static_html
from pose2robot.viewer.scene import CameraView, MeshNode, PointsNode, Scene

from .conftest import random_skeleton

DATA_CMD = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(Pipeline().from_skeleton(random_skeleton(3)))


def _commands(page: str) -> list[dict]:
    return [umsgpack.unpackb(base64.b64decode(m)) for m in DATA_CMD.findall(page)]


def test_lowering_is_deterministic_and_complete(scene) -> None:
    a, b = lower_scene(scene), lower_scene(scene)
    assert umsgpack.packb(a) == umsgpack.packb(b)  # uuid5 from paths: same scene, same bytes
    objects = {c["path"]: c for c in a if c["type"] == "set_object"}
    assert set(objects) == {f"/meshcat/{n.path}" for n in scene.nodes}
    transforms = {c["path"]: c["matrix"] for c in a if c["type"] == "set_transform"}
    for node in scene.meshes():
        # meshcat matrices are column-major
        matrix = np.reshape(transforms[f"/meshcat/{node.path}"], (4, 4)).T
        np.testing.assert_allclose(matrix, node.T_world_node, atol=1e-12)
    mesh = objects["/meshcat/human/torso"]["object"]
    assert mesh["object"]["type"] == "Mesh" and mesh["materials"][0]["transparent"]


def test_camera_is_lowered_as_scene_shift_and_y_up_offset(scene) -> None:
    cmds = {(c["type"], c["path"]): c for c in lower_scene(scene)}
    shift = np.reshape(cmds[("set_transform", "/meshcat")]["matrix"], (4, 4)).T
    np.testing.assert_allclose(shift[:3, 3], -scene.camera.target)
    d = scene.camera.eye - scene.camera.target
    pos = cmds[("set_property", "/Cameras/default/rotated/<object>")]["value"]
    np.testing.assert_allclose(pos, [d[0], d[2], -d[1]])


def test_static_html_is_self_contained(scene) -> None:
    page = static_html(scene)
    assert "MeshCat.Viewer" in page
    # nothing is loaded from elsewhere: no src/href/url() to any address, every fetch is a data: URL
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page, re.I)
    assert not re.search(r"url\(\s*['\"]?(https?:)?//", page, re.I)
    assert not re.search(r"""fetch\(\s*["'](?!data:)""", page)
    replayed = _commands(page)
    assert len(replayed) == len(lower_scene(scene))
    objects = {c["path"] for c in replayed if c["type"] == "set_object"}
    assert objects == {f"/meshcat/{n.path}" for n in scene.nodes}


def test_meshes_survive_the_round_trip(scene) -> None:
    """Vertices packed into the page decode to the node's vertices (float32)."""
    cmd = next(
        c
        for c in _commands(static_html(scene))
        if c["path"] == "/meshcat/robot/yumi_link_3_l" and c["type"] == "set_object"
    )
    attr = cmd["object"]["geometries"][0]["data"]["attributes"]["position"]
    verts = np.frombuffer(attr["array"].data, dtype=np.float32).reshape(-1, 3)
    node = scene.node("robot/yumi_link_3_l")
    np.testing.assert_allclose(verts, node.vertices, atol=1e-6)


@pytest.fixture(scope="module")
def view():
    try:
        v = MeshcatView()
    except ViewerError as exc:  # e.g. no free port, meshcat's server cannot run here
        pytest.skip(f"meshcat server cannot start: {exc}")
    with v:
        yield v


def test_server_serves_page_and_matches_static_html(view, scene) -> None:
    assert view.url().startswith("http://127.0.0.1:")
    with urllib.request.urlopen(view.url(), timeout=10) as resp:
        assert resp.status == 200
        assert b"meshcat" in resp.read().lower()
    n_first = view.show(scene)
    assert n_first == len(lower_scene(scene))
    # the server's own snapshot is exactly the page static_html builds without a server
    assert " ".join(view.static_html().split()) == " ".join(static_html(scene).split())


def test_show_sends_only_changes(view, scene) -> None:
    view.show(scene)
    n_meshes, n_curves = len(scene.meshes()), len(scene.under("curves"))
    assert view.show(scene) == n_meshes  # mesh transforms only; objects, lines, points, camera unchanged
    smaller = Scene(tuple(n for n in scene.nodes if not n.path.startswith("curves/")), scene.camera)
    assert view.show(smaller) == n_curves + n_meshes  # deletes + transforms
    assert not any(c["path"].startswith("/meshcat/curves") for c in _commands(view.static_html()))
    moved = Scene(scene.nodes, CameraView(scene.camera.eye + 1.0, scene.camera.target))
    assert view.show(moved) == n_curves + n_meshes + 5  # curves back, transforms, the 5 view commands


def test_busy_port_is_a_clear_error() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ViewerError, match="choose a free --port"):
            MeshcatView(port=port, timeout_s=15)


def test_close_stops_the_server() -> None:
    try:
        v = MeshcatView()
    except ViewerError as exc:
        pytest.skip(f"meshcat server cannot start: {exc}")
    proc = v._proc
    v.show(Scene((PointsNode("p", np.zeros((1, 3))),), CameraView([1, 0, 0], [0, 0, 0])))
    v.close()
    assert proc.poll() is not None
    with pytest.raises(OSError):
        urllib.request.urlopen(v.url(), timeout=2)


def test_mesh_node_kinds_lower(scene) -> None:
    node = MeshNode("m", np.eye(3), [[0, 1, 2]], np.eye(4), opacity=1.0)
    cmd = lower_scene(Scene((node,), scene.camera))[0]
    assert cmd["object"]["materials"][0]["transparent"] is False
