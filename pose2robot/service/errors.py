"""Every error the service answers is JSON ``{"error": {"type": ..., "message": ...}}`` with a message a
person can act on: the project's exceptions, FastAPI's request validation, 404/405, oversized bodies and
unexpected bugs (logged with their traceback, answered without it).

Status codes: InvalidInput (InvalidImage, InvalidSkeleton, ...) 400; JointLimitError and NoPersonDetected
422; UncertainPose (an uncertain transfer sent without confirmation) 409; request validation 422;
missing/wrong token 401; robot control disabled 403; body too large 413; PlcError, RobotLinkError (InMoov /
NAO robot PC) and an unavailable estimator or PLC 503; anything else 500.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.datastructures import Headers
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from pose2robot.errors import (
    InvalidInput,
    JointLimitError,
    NoPersonDetected,
    PlcError,
    Pose2RobotError,
    UncertainPose,
)

log = logging.getLogger(__name__)


class ServiceError(HTTPException):
    """An HTTP error with a named type; raised by the service's own checks."""

    def __init__(self, status: int, type_: str, message: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(status_code=status, detail=message, headers=headers)
        self.type = type_


class BodyTooLarge(ServiceError):
    def __init__(self, limit: int) -> None:
        super().__init__(
            413,
            "PayloadTooLarge",
            f"the request body is larger than the {limit / 2**20:.0f} MiB "
            f"limit ({limit} bytes); send a smaller image (e.g. a JPEG)",
        )


def unavailable(what: str) -> ServiceError:
    return ServiceError(503, "ServiceUnavailable", what)


def error_body(type_: str, message: str, details: dict[str, Any] | None = None) -> dict[str, Any]:
    """``{"error": {"type", "message"}}``, plus ``"details"`` (the error's fields) for errors that carry them
    (``Pose2RobotError.details()``: JointLimitError's violations, PlcError's kind and address, ...)."""
    error: dict[str, Any] = {"type": type_, "message": message}
    if details:
        error["details"] = details
    return {"error": error}


def _status_of(exc: Pose2RobotError) -> int:
    from pose2robot.robots.link.client import RobotLinkError

    if isinstance(exc, PlcError | RobotLinkError):
        return 503
    if isinstance(exc, JointLimitError | NoPersonDetected):
        return 422
    if isinstance(exc, UncertainPose):
        return 409
    if isinstance(exc, InvalidInput):
        return 400
    return 500


def _location(loc: Sequence[Any]) -> str:
    parts = [str(p) for p in loc if p not in ("body",)]
    return ".".join(parts) if parts else "body"


def validation_message(errors: Sequence[dict[str, Any]]) -> str:
    """One readable line from pydantic/FastAPI validation errors, e.g. ``query.send: Input should be ...``."""
    out = []
    for err in errors[:5]:
        where = _location(err.get("loc", ()))
        msg = err.get("msg", "invalid")
        if err.get("type") == "json_invalid":
            msg = f"not valid JSON ({err.get('ctx', {}).get('error', 'decode error')})"
            where = "body"
        out.append(f"{where}: {msg}")
    more = f" (and {len(errors) - 5} more)" if len(errors) > 5 else ""
    return "; ".join(out) + more


def install_error_handlers(app: FastAPI) -> None:
    """Register the JSON error handlers on ``app``."""

    @app.exception_handler(Pose2RobotError)
    async def _project_error(_request: Request, exc: Pose2RobotError) -> JSONResponse:
        status = _status_of(exc)
        if status >= 500:
            log.error("%s: %s", type(exc).__name__, exc)
        return JSONResponse(error_body(type(exc).__name__, str(exc), exc.details()), status_code=status)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(error_body("ValidationError", validation_message(exc.errors())), status_code=422)

    @app.exception_handler(HTTPException)
    async def _http_error(request: Request, exc: HTTPException) -> JSONResponse:
        type_ = getattr(exc, "type", None) or HTTPStatus(exc.status_code).phrase.title().replace(" ", "")
        message = str(exc.detail)
        if exc.status_code == 404 and not isinstance(exc, ServiceError):
            message = f"no such endpoint {request.url.path}; the API is listed at /docs"
        elif exc.status_code == 405:
            message = f"{request.method} is not allowed on {request.url.path}; see /docs for its methods"
        return JSONResponse(error_body(type_, message), status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(Exception)
    async def _bug(_request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error while serving a request", exc_info=exc)
        return JSONResponse(
            error_body(
                "InternalError",
                "internal error (logged on the server); please report it with the request that caused it",
            ),
            status_code=500,
        )


class BodySizeLimit:
    """ASGI middleware: refuse request bodies above ``max_bytes`` (413), from Content-Length when given and
    by counting the bytes as they stream in otherwise, so an oversized upload is never held in memory."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = Headers(scope=scope).get("content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            exc = BodyTooLarge(self.max_bytes)
            response = JSONResponse(error_body(exc.type, exc.detail), status_code=413, headers={"Connection": "close"})
            await response(scope, receive, send)
            return
        received = 0

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise BodyTooLarge(self.max_bytes)
            return message

        await self.app(scope, limited_receive, send)
