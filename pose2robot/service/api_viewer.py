"""The 3D view of a transfer with the project's meshcat viewer (``pose2robot.viewer``), for the page.

* ``GET /viewer/meshcat.js``: meshcat's own viewer script, served from the installed meshcat package
  (nothing from a CDN).
* ``GET /api/transfers/{id}/scene?mesh_key=K``: the scene (``viewer.build.build_scene``) lowered to
  meshcat commands (``viewer.meshcat_view``), each msgpack-packed and base64-encoded, as JSON. Mesh
  geometry (~0.2 MB) is sent only when ``K`` differs from the scene's ``mesh_key`` (a digest of every
  mesh's vertices and faces), i.e. on the first load; later scenes send the mesh transforms, lines and
  points (~10 kB), and no camera commands, so the operator's own orbit is kept. ``paths`` lists the scene's
  nodes, so the page deletes nodes that are gone (e.g. the skeleton when switching to a hand-set twin).
* ``GET /api/transfers/{id}/viewer``: a self-contained HTML page of the scene (open or save it).
"""

from __future__ import annotations

import base64
import hashlib
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse
from starlette.concurrency import run_in_threadpool

from pose2robot.service.api_transfers import ERRORS, service_of
from pose2robot.service.errors import unavailable

router = APIRouter(tags=["3D view"])


def _viewer() -> Any:
    try:
        from pose2robot.viewer import build, meshcat_view, scene
    except ImportError as exc:  # pragma: no cover - the viewer ships with the package
        raise unavailable(f"the 3D viewer is not available ({exc})") from None
    return build, meshcat_view, scene


def mesh_key(nodes: list[Any]) -> str:
    """Digest of the geometry (path, vertices, faces) of the scene's mesh nodes."""
    h = hashlib.sha1()
    for node in nodes:
        h.update(node.path.encode())
        h.update(node.vertices.tobytes())
        h.update(node.faces.tobytes())
    return h.hexdigest()[:16]


def scene_commands(transfer: Any, mirror: bool, known_mesh_key: str | None) -> dict[str, Any]:
    """JSON of the lowered scene (module docstring)."""
    import umsgpack

    build, meshcat_view, scene_mod = _viewer()
    scene = build.build_scene(transfer, mirror=mirror)
    meshes = [n for n in scene.nodes if isinstance(n, scene_mod.MeshNode)]
    key = mesh_key(meshes)
    full = key != known_mesh_key
    commands = []
    for node in scene.nodes:
        lowered = meshcat_view.lower_node(node)
        if isinstance(node, scene_mod.MeshNode) and not full:
            lowered = [c for c in lowered if c["type"] != "set_object"]
        commands += lowered
    if full:  # the camera once, on the first load: later scenes keep the operator's view
        n_node_commands = sum(len(meshcat_view.lower_node(n)) for n in scene.nodes)
        commands += meshcat_view.lower_scene(scene)[n_node_commands:]
    packed = [base64.b64encode(umsgpack.packb(c)).decode("ascii") for c in commands]
    return {
        "mesh_key": key,
        "full": full,
        "paths": [f"{meshcat_view.ROOT}/{n.path}" for n in scene.nodes],
        "commands": packed,
        "info": scene.info,
    }


@router.get("/viewer/meshcat.js", include_in_schema=False)
def meshcat_js() -> FileResponse:
    _, meshcat_view, _ = _viewer()
    return FileResponse(meshcat_view.VIEWER_JS, media_type="text/javascript")


@router.get(
    "/api/transfers/{transfer_id}/scene",
    responses=ERRORS,
    summary="The transfer's 3D scene as meshcat commands (for the page)",
)
async def transfer_scene(request: Request, transfer_id: str, mesh_key: str | None = None) -> dict[str, Any]:
    service = service_of(request)
    transfer = service.session.get(transfer_id)
    mirror = service.session.is_mirrored(transfer_id)
    return await run_in_threadpool(scene_commands, transfer, mirror, mesh_key)


@router.get(
    "/api/transfers/{transfer_id}/viewer",
    response_class=HTMLResponse,
    responses=ERRORS,
    summary="The transfer's 3D scene as a self-contained meshcat HTML page",
)
async def transfer_viewer(request: Request, transfer_id: str) -> HTMLResponse:
    service = service_of(request)
    transfer = service.session.get(transfer_id)
    mirror = service.session.is_mirrored(transfer_id)
    build, meshcat_view, _ = _viewer()

    def page() -> str:
        return meshcat_view.static_html(build.build_scene(transfer, mirror=mirror))

    return HTMLResponse(await run_in_threadpool(page))
