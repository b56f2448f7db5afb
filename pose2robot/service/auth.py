"""Bearer-token check for every endpoint that can move the robot.

The token comes from ``$POSE2ROBOT_TOKEN`` or ``--token-file`` (:func:`config.load_token`); requests send
``Authorization: Bearer <token>``. Comparison is constant-time (``hmac.compare_digest``). Without a
configured token robot control is off (403), so a service started without one can never move the robot.
The check runs twice: in ``guard.RequestGuard``, before the request body is read, and in these route
dependencies (which also put the scheme into the OpenAPI document).
"""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Query, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from pose2robot.service.errors import ServiceError

bearer = HTTPBearer(auto_error=False, description="the robot token (POSE2ROBOT_TOKEN or --token-file)")
_CHALLENGE = {"WWW-Authenticate": 'Bearer realm="pose2robot robot control"'}


def check_token(expected: str | None, credentials: str | None) -> None:
    """Raise 403 when robot control is off, 401 when the token (``credentials``) is missing or wrong."""
    if expected is None:
        raise ServiceError(
            403,
            "RobotControlDisabled",
            "robot control is off: the service was started without a token (set POSE2ROBOT_TOKEN or use --token-file)",
        )
    if credentials is None:
        raise ServiceError(
            401,
            "Unauthorized",
            "this endpoint can move the robot and needs the robot token: "
            "send the header 'Authorization: Bearer <token>'",
            _CHALLENGE,
        )
    if not hmac.compare_digest(credentials.encode(), expected.encode()):
        raise ServiceError(
            401,
            "Unauthorized",
            "the robot token is wrong; use the token the service was started with (POSE2ROBOT_TOKEN or --token-file)",
            _CHALLENGE,
        )


Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]


def _token_of(credentials: HTTPAuthorizationCredentials | None) -> str | None:
    return None if credentials is None else credentials.credentials


def require_token(request: Request, credentials: Credentials) -> None:
    """Dependency: the request must carry the robot token."""
    check_token(request.app.state.service.config.token, _token_of(credentials))


def send_requested(
    request: Request,
    credentials: Credentials,
    send: Annotated[bool, Query(description="also send the result to the robot (needs the token)")] = False,
) -> bool:
    """Dependency for ``?send=true``: checks the token only when sending was asked for."""
    if send:
        check_token(request.app.state.service.config.token, _token_of(credentials))
    return send
