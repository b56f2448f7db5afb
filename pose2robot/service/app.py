"""The FastAPI application: ``create_app(config, estimator=...)`` builds it; ``pose2robot serve`` runs it.

::

    app = create_app(ServiceConfig(plc=("127.0.0.1", 5020), token="..."), estimator=PoseEstimator())
    uvicorn.run(app, host="127.0.0.1", port=8000)

Endpoints (OpenAPI at ``/docs``, details in docs/service.md): ``/`` the operator page, ``/api/health``,
``/api/transfers`` (photo upload), ``/api/map`` (skeleton JSON), ``/api/transfers/{id}[/report]``,
``/api/twin`` (semi-automatic mode), ``/api/robot/{state,stop,send,reset}``, ``/api/robots`` (the robot
the page maps onto: YuMi, InMoov, NAO). CPU-bound work runs in the
threadpool; the estimator and each PLC operation are used under locks (core.py, robot.py). Token and
same-origin checks run before any body is read, and every answer carries security headers (guard.py).
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from pose2robot import __version__
from pose2robot.service import api_profiles, api_robot, api_stream, api_transfers, api_twin, api_viewer
from pose2robot.service.config import ServiceConfig
from pose2robot.service.core import Service
from pose2robot.service.errors import BodySizeLimit, install_error_handlers
from pose2robot.service.guard import RequestGuard, SecurityHeaders
from pose2robot.service.robot import RobotLink
from pose2robot.service.schemas import HealthOut
from pose2robot.service.views import robot_followers, slider_ranges_deg

if TYPE_CHECKING:
    from pose2robot.vision.backend import Estimator

log = logging.getLogger(__name__)
STATIC_DIR = Path(str(resources.files("pose2robot.service") / "static"))


def _fastapi(**kwargs: Any) -> FastAPI:
    """FastAPI whose /docs and /redoc use local copies of Swagger UI and ReDoc (``fastapi-offline``), so
    the API reference works without internet; plain FastAPI (assets from a CDN) if it is not installed."""
    try:
        from fastapi_offline import FastAPIOffline
    except ImportError:  # pragma: no cover - optional
        log.info("fastapi-offline not installed: /docs loads Swagger UI from a CDN")
        return FastAPI(**kwargs)
    return FastAPIOffline(**kwargs)


def create_app(
    config: ServiceConfig | None = None,
    estimator: Estimator | None = None,
    estimator_error: str | None = None,
    robot: RobotLink | None = None,
) -> FastAPI:
    """The application. ``estimator``: a ``vision.estimator.Estimator`` (None: uploads
    answer 503 with ``estimator_error``). The caller owns the estimator's lifecycle (close it)."""
    config = config or ServiceConfig()
    service = Service(config, estimator, estimator_error, robot)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        await run_in_threadpool(slider_ranges_deg)  # warm the caches before the first page load
        await run_in_threadpool(robot_followers, config.mirror, config.robot)
        yield
        await run_in_threadpool(api_stream.shutdown, _app)  # a stream's motion stops, the robot holds

    app = _fastapi(
        title="pose2robot",
        version=__version__,
        lifespan=lifespan,
        description="Teach an ABB YuMi from a photo of a person: photo -> 3D skeleton -> human twin "
        "-> YuMi joint targets -> PLC. Robot-moving endpoints need the bearer token.",
    )
    app.state.service = service
    install_error_handlers(app)
    # outermost last: security headers on every answer; token and same-origin checks before the body is read
    app.add_middleware(BodySizeLimit, max_bytes=config.max_upload_bytes)
    app.add_middleware(RequestGuard, openapi=app.openapi, token=lambda: service.config.token)
    app.add_middleware(SecurityHeaders)
    app.include_router(api_transfers.router)
    app.include_router(api_twin.router)
    app.include_router(api_robot.router)
    app.include_router(api_profiles.router)
    app.include_router(api_viewer.router)
    app.include_router(api_stream.router)

    @app.get("/api/health", response_model=HealthOut, tags=["service"], summary="Liveness and configuration")
    def health(request: Request) -> dict[str, Any]:
        """Always 200 while the process serves: whether the estimator is loaded, which PLC is configured
        and how the last exchange with it went (no PLC traffic here), and whether robot control is on."""
        return request.app.state.service.health()

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    return app
