"""Checks that run before a request reaches its route, and the security headers of every answer.

:class:`RequestGuard` (ASGI middleware) refuses, before one byte of the body is read or parsed:

1. a robot-moving request without the right token (401 / 403, :func:`auth.check_token`). Which requests
   those are is read from the app's OpenAPI document, i.e. from the routes' own token dependencies (one
   definition): an operation with the bearer scheme always, or, when it has a ``send`` query parameter,
   when the query asks to send (any ``send`` value but a false one: ``false``, ``0``, ``no``, ``off``,
   ``f``, ``n``). The dependencies still check again when the route runs.
2. a state-changing request (POST, PUT, PATCH, DELETE) that a browser sent from another origin (403
   ``CrossOriginRefused``): ``Sec-Fetch-Site`` other than ``same-origin`` / ``none``, or an ``Origin``
   whose host:port is not this server's ``Host``. Clients that are not browsers send neither header and
   pass; a page of another site cannot forge them (docs/service.md, "Security", says why this is enough).

:class:`SecurityHeaders` adds ``Content-Security-Policy``, ``X-Frame-Options``, ``X-Content-Type-Options``
and ``Referrer-Policy`` to every answer (:func:`content_security_policy`).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qsl, urlsplit

from fastapi.responses import JSONResponse
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from pose2robot.service.auth import check_token
from pose2robot.service.errors import ServiceError, error_body

#: Methods that change state; the same-origin rule applies to them.
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
#: ``send`` query values read as "do not send" (pydantic's false strings); anything else asks for the token.
FALSE_VALUES = frozenset({"0", "off", "f", "false", "n", "no"})
#: Fetch-metadata sites allowed to change state: the page itself, or the user typing/bookmarking a URL.
ALLOWED_SITES = frozenset({"same-origin", "none"})

#: The operator page (``/``, ``/static/*``): its own scripts and styles only. ``style-src 'unsafe-inline'``
#: because meshcat's viewer (dat.GUI) injects its CSS as ``<style>`` elements; scripts stay external.
PAGE_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self'; worker-src 'self' blob:; object-src 'none'; base-uri 'none'; form-action 'self'; "
    "frame-ancestors 'self'"
)
#: Self-contained pages (reports, the meshcat snapshot, /docs): inline scripts and styles of the page
#: itself, data: images, nothing from another origin.
SELF_CONTAINED_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self' data: blob:; object-src 'none'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'self'"
)
_COMMON_HEADERS = (
    (b"x-frame-options", b"SAMEORIGIN"),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
)


def content_security_policy(path: str) -> str:
    """The CSP of the answer to ``path``: :data:`PAGE_CSP` for the operator page, else the self-contained."""
    return PAGE_CSP if path == "/" or path.startswith("/static/") else SELF_CONTAINED_CSP


@dataclass(frozen=True)
class TokenRule:
    """Requests ``method`` to paths matching ``path`` need the token (always, or when ``send`` is asked)."""

    method: str
    path: re.Pattern[str]
    only_when_sending: bool

    def applies(self, method: str, path: str, query_string: bytes) -> bool:
        if method != self.method or self.path.fullmatch(path) is None:
            return False
        return not self.only_when_sending or send_asked(query_string)


def send_asked(query_string: bytes) -> bool:
    """Whether the query asks to send (``send`` with any value but a false one)."""
    query = parse_qsl(query_string.decode("latin-1"), keep_blank_values=True)
    return any(k == "send" and v.strip().lower() not in FALSE_VALUES for k, v in query)


def _path_pattern(template: str) -> re.Pattern[str]:
    """``/api/transfers/{transfer_id}`` -> a regex matching that path (``{x:path}`` spans slashes)."""
    parts = re.split(r"(\{[^}]+\})", template)
    return re.compile("".join((".+" if p.endswith(":path}") else "[^/]+") if p.startswith("{") else re.escape(p)
                              for p in parts))  # fmt: skip


def token_rules(openapi: dict[str, Any]) -> list[TokenRule]:
    """The rules of every operation of an OpenAPI document that carries a security requirement."""
    rules = []
    for template, operations in openapi.get("paths", {}).items():
        for method, op in operations.items():
            if not isinstance(op, dict) or not op.get("security"):
                continue
            sends = any(p.get("in") == "query" and p.get("name") == "send" for p in op.get("parameters", []))
            rules.append(TokenRule(method.upper(), _path_pattern(template), sends))
    return rules


def bearer_token(headers: Headers) -> str | None:
    """The credentials of ``Authorization: Bearer <token>`` (as ``fastapi.security.HTTPBearer`` reads it)."""
    scheme, _, credentials = headers.get("authorization", "").partition(" ")
    return credentials if scheme.lower() == "bearer" and credentials else None


def cross_origin(headers: Headers) -> str | None:
    """Why a browser sent this request from another origin, or None (same origin, or not a browser)."""
    site = headers.get("sec-fetch-site")
    if site is not None and site.lower() not in ALLOWED_SITES:
        return f"Sec-Fetch-Site: {site}"
    origin = headers.get("origin")
    if origin is None:
        return None
    if origin.strip().lower() == "null" or urlsplit(origin).netloc.lower() != headers.get("host", "").lower():
        return f"Origin: {origin}"
    return None


def _refusal(exc: ServiceError, has_body: bool) -> JSONResponse:
    headers = dict(exc.headers or {})
    if has_body:  # the body is not read: the connection cannot carry another request
        headers["Connection"] = "close"
    return JSONResponse(error_body(exc.type, str(exc.detail)), status_code=exc.status_code, headers=headers)


class RequestGuard:
    """ASGI middleware (module docstring). ``openapi``: the app's ``openapi`` method (called on the first
    request, when every route is included); ``token``: gives the configured token (None: control off)."""

    def __init__(self, app: ASGIApp, openapi: Callable[[], dict[str, Any]], token: Callable[[], str | None]) -> None:
        self.app, self._openapi, self._token = app, openapi, token
        self._rules: list[TokenRule] | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        has_body = headers.get("content-length", "0") != "0" or "transfer-encoding" in headers
        try:
            self._check(scope, headers)
        except ServiceError as exc:
            await _refusal(exc, has_body)(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _check(self, scope: Scope, headers: Headers) -> None:
        if self._rules is None:
            self._rules = token_rules(self._openapi())
        method = scope["method"].upper()
        if any(rule.applies(method, scope["path"], scope.get("query_string", b"")) for rule in self._rules):
            check_token(self._token(), bearer_token(headers))
        reason = cross_origin(headers) if method in UNSAFE_METHODS else None
        if reason is not None:
            raise ServiceError(
                403,
                "CrossOriginRefused",
                f"refused {method} {scope['path']} sent by a page of another site ({reason}; this server is "
                f"{headers.get('host', '?')}): state changes come from this server's own page or from a "
                "client that is not a browser (curl, scripts)",
            )


class SecurityHeaders:
    """ASGI middleware: the security headers (module docstring) on every answer that lacks them."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        csp = content_security_policy(scope["path"]).encode()

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                present = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(k, v) for k, v in (*_COMMON_HEADERS, (b"content-security-policy", csp)) if k not in present]
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, with_headers)
