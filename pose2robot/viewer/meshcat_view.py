"""The meshcat adapter: a :class:`~pose2robot.viewer.scene.Scene` lowered to meshcat commands, sent to
a loopback meshcat server (:class:`MeshcatView`) or packed into a self-contained HTML page
(:func:`static_html`).

Lowering (:func:`lower_scene`) turns every node into meshcat's own command dicts (``meshcat.geometry`` /
``meshcat.commands`` objects, ``.lower()``-ed) under ``/meshcat/<node path>``, with UUIDs derived from the
path (uuid5), so one scene always lowers to the same bytes and meshcat's server-side cache skips meshes
that did not change. meshcat's orbit controls look at the world origin whatever ``/Cameras/default``'s
transform (checked in headless Chromium), so the camera view is lowered as a shift of ``/meshcat`` and
``/Grid`` by −target plus the ``position`` property of ``/Cameras/default/rotated/<object>`` = eye − target
in three.js's y-up axes (world (x, y, z) -> (x, z, −y)).

:func:`static_html` builds the page the meshcat server's ``get_scene`` builds (viewer script inline,
every command a ``data:`` URL), without a server; ``tests/viewer`` checks that it equals
``Visualizer.static_html()`` of a real server showing the same scene.

Usage::

    with MeshcatView(port=7000) as view:     # starts meshcat's server on 127.0.0.1
        view.show(build_scene(transfer))      # again for every new transfer: only changes are sent
        print(view.url())
"""

from __future__ import annotations

import base64
import contextlib
import io
import logging
import os
import selectors
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import umsgpack
import zmq
from meshcat.commands import Delete, SetObject, SetProperty, SetTransform
from meshcat.path import Path as MeshcatPath
from meshcat.servers.tree import SceneTree, find_node, walk

from pose2robot.errors import Pose2RobotError
from pose2robot.viewer.scene import LineNode, MeshNode, PointsNode, Scene

log = logging.getLogger(__name__)
ROOT = "/meshcat"
CAMERA = "/Cameras/default"
CAMERA_OBJECT = "/Cameras/default/rotated/<object>"
_UUID_NS = uuid.UUID("6f1b7c52-4c1e-4d0c-9a53-0c2d8f0a7e11")
VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


class ViewerError(Pose2RobotError):
    """The meshcat server could not be started or stopped answering (exit code 2)."""


def _hex(rgb: tuple[float, float, float]) -> int:
    r, g, b = (int(round(255 * c)) for c in rgb)
    return (r << 16) | (g << 8) | b


def _path(node_path: str) -> MeshcatPath:
    return _meshcat_path(f"{ROOT}/{node_path}")


def _fix_uuids(obj: mg.Object, key: str) -> mg.Object:
    for part, suffix in ((obj, "object"), (obj.geometry, "geometry"), (obj.material, "material")):
        part.uuid = str(uuid.uuid5(_UUID_NS, f"{key}#{suffix}"))
    return obj


def _object(node: MeshNode | LineNode | PointsNode) -> mg.Object:
    color = _hex(node.rgb)
    if isinstance(node, MeshNode):
        geometry = mg.TriangularMeshGeometry(node.vertices, node.faces)
        material = mg.MeshPhongMaterial(color=color, opacity=node.opacity)
        return _fix_uuids(mg.Mesh(geometry, material), node.path)
    position = np.asarray(node.points, dtype=np.float32).T
    if isinstance(node, PointsNode):
        colors = np.repeat(np.array(node.rgb, dtype=np.float32)[:, None], position.shape[1], axis=1)
        obj = mg.Points(mg.PointsGeometry(position, colors), mg.PointsMaterial(size=node.size_m, color=color))
        return _fix_uuids(obj, node.path)
    kind = mg.Line if node.strip else mg.LineSegments
    material = mg.LineBasicMaterial(color=color, linewidth=node.width_px)
    return _fix_uuids(kind(mg.PointsGeometry(position), material), node.path)


def lower_node(node: MeshNode | LineNode | PointsNode) -> list[dict[str, Any]]:
    """meshcat command dicts of one node: ``set_object`` (and ``set_transform`` for meshes)."""
    path = _path(node.path)
    out = [SetObject(_object(node), path=path).lower()]
    if isinstance(node, MeshNode):
        out.append(SetTransform(node.T_world_node, path).lower())
    return out


def _meshcat_path(path: str) -> MeshcatPath:
    return MeshcatPath(tuple(p for p in path.split("/") if p))


def view_commands(scene: Scene) -> list[dict[str, Any]]:
    """The camera view: meshcat's orbit controls always look at the world origin, so the scene (and the
    floor grid) are shifted by −target and the camera is put at eye − target (in three.js's y-up axes of
    ``/Cameras/default/rotated``: world (x, y, z) -> (x, z, −y)). Then meshcat's axes triad is hidden."""
    shift = np.eye(4)
    shift[:3, 3] = -scene.camera.target
    d = scene.camera.eye - scene.camera.target
    return [
        SetTransform(shift, _meshcat_path(ROOT)).lower(),
        SetTransform(shift, _meshcat_path("/Grid")).lower(),
        SetTransform(np.eye(4), _meshcat_path(CAMERA)).lower(),
        SetProperty("position", [float(d[0]), float(d[2]), float(-d[1])], _meshcat_path(CAMERA_OBJECT)).lower(),
        SetProperty("visible", False, _meshcat_path("/Axes")).lower(),
    ]


def lower_scene(scene: Scene) -> list[dict[str, Any]]:
    """All commands of a scene, in order: nodes, then the camera view."""
    return [c for node in scene.nodes for c in lower_node(node)] + view_commands(scene)


def _data_url_command(data: bytes) -> str:
    return """
fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
    """.format(base64.b64encode(data).decode("utf-8"))


_PAGE = """
                <!DOCTYPE html>
                <html>
                    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
                    <body>
                        <div id="meshcat-pane">
                        </div>
                        <script>
                            {mainminjs}
                        </script>
                        <script>
                            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
                            {commands}
                        </script>
                         <style>
                            body {{margin: 0; }}
                            #meshcat-pane {{
                                width: 100vw;
                                height: 100vh;
                                overflow: hidden;
                            }}
                        </style>
                        <script id="embedded-json"></script>
                    </body>
                </html>
            """


def static_html(scene: Scene) -> str:
    """Self-contained HTML page of the scene (meshcat's viewer script inline, ~0.9 MB + the meshes):
    the commands are stored per tree node and replayed in tree order, as meshcat's server does."""
    tree = SceneTree()
    for cmd in lower_scene(scene):
        node = find_node(tree, [p for p in cmd["path"].split("/") if p])
        data = umsgpack.packb(cmd)
        if cmd["type"] == "set_object":
            node.object, node.properties = data, []
        elif cmd["type"] == "set_transform":
            node.transform = data
        else:
            node.properties.append(data)
    commands = ""
    for node in walk(tree):
        for data in (
            ([node.object] if node.object is not None else [])
            + node.properties
            + ([node.transform] if node.transform is not None else [])
        ):
            commands += _data_url_command(data)
    return _PAGE.format(mainminjs=VIEWER_JS.read_text(encoding="utf-8"), commands=commands)


class _Lowered:
    """A pre-lowered command dict in the shape ``ViewerWindow.send`` expects (an object with ``lower()``)."""

    def __init__(self, cmd: dict[str, Any]) -> None:
        self.cmd = cmd

    def lower(self) -> dict[str, Any]:
        return self.cmd


class MeshcatView:
    """Owns a meshcat server process on ``host`` (loopback) and a ``meshcat.Visualizer`` connected to it.

    ``port``: the browser port (None: meshcat's first free port from 7000). ``show(scene)`` sends a scene;
    on later calls meshes already shown with the same geometry only get their new transforms, nodes that
    are gone are deleted, lines and points are replaced, the camera is sent only when it changed (so the
    user's own orbiting is kept between transfers). Not thread-safe: one caller at a time.
    """

    def __init__(self, port: int | None = None, host: str = "127.0.0.1", timeout_s: float = 20.0) -> None:
        self._proc, zmq_url, self._url = _start_server(host, port, timeout_s)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
                self._vis = meshcat.Visualizer(zmq_url=zmq_url)
            sock = self._vis.window.zmq_socket
            sock.setsockopt(zmq.RCVTIMEO, int(timeout_s * 1000))
            sock.setsockopt(zmq.SNDTIMEO, int(timeout_s * 1000))
            sock.setsockopt(zmq.LINGER, 0)
        except Exception:
            self._stop()
            raise
        self._shown: dict[str, bytes] = {}  # node path -> packed set_object of what the server holds
        self._view_shown = b""

    def __enter__(self) -> MeshcatView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def url(self) -> str:
        """The page to open in a browser, e.g. ``http://127.0.0.1:7000/static/``."""
        return self._url

    def show(self, scene: Scene) -> int:
        """Send a scene; returns how many commands went to the server."""
        sent = 0
        paths = {n.path for n in scene.nodes}
        for path in [p for p in self._shown if p not in paths]:
            self._send(Delete(_path(path)).lower())
            del self._shown[path]
            sent += 1
        for node in scene.nodes:
            cmds = lower_node(node)
            packed = umsgpack.packb(cmds[0])
            if self._shown.get(node.path) != packed:
                self._send(cmds[0])
                self._shown[node.path] = packed
                sent += 1
            for cmd in cmds[1:]:
                self._send(cmd)
                sent += 1
        view = view_commands(scene)
        packed_view = umsgpack.packb(view)
        if packed_view != self._view_shown:  # meshcat's server appends every property: send on change only
            for cmd in view:
                self._send(cmd)
                sent += 1
            self._view_shown = packed_view
        return sent

    def static_html(self) -> str:
        """The server's own snapshot of what it shows (``Visualizer.static_html()``)."""
        try:
            return self._vis.static_html()
        except zmq.ZMQError as exc:
            raise ViewerError(f"the meshcat server did not answer: {exc}") from None

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._vis.window.zmq_socket.close(linger=0)
        self._stop()

    def _send(self, cmd: dict[str, Any]) -> None:
        try:
            self._vis.window.send(_Lowered(cmd))
        except zmq.ZMQError as exc:
            raise ViewerError(f"the meshcat server at {self._url} did not answer ({exc}); restart the viewer") from None

    def _stop(self) -> None:
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()


def _start_server(host: str, port: int | None, timeout_s: float) -> tuple[subprocess.Popen, str, str]:
    """Start ``meshcat_server`` and read its ``zmq_url=`` and ``web_url=`` lines (ViewerError on failure)."""
    args = [sys.executable, "-u", "-m", "pose2robot.viewer.meshcat_server", "--host", host]
    if port is not None:
        if not 1 <= int(port) <= 65535:
            raise ViewerError(f"port must be in 1..65535, got {port}")
        args += ["--port", str(int(port))]
    stderr = tempfile.TemporaryFile()
    # bufsize=0: readline() on the raw pipe never reads past one line, so select() sees the next one
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=stderr, env=dict(os.environ), start_new_session=True, bufsize=0
    )
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout_s
    stdout = proc.stdout
    assert stdout is not None  # stdout=PIPE
    with selectors.DefaultSelector() as sel:
        sel.register(stdout, selectors.EVENT_READ)
        while len(urls) < 2 and proc.poll() is None and time.monotonic() < deadline:
            if sel.select(timeout=max(0.0, deadline - time.monotonic())):
                key, _, value = stdout.readline().decode("utf-8").strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
    if len(urls) < 2:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        stderr.seek(0)
        detail = stderr.read().decode("utf-8", "replace").strip().splitlines()[-1:] or ["no output"]
        raise ViewerError(
            f"the meshcat server did not start on {host}:{port or '7000+'} ({detail[0]}); choose a free --port"
        )
    stderr.close()
    log.info("meshcat server pid %d at %s", proc.pid, urls["web_url"])
    return proc, urls["zmq_url"], urls["web_url"]
