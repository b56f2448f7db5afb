"""The service's configuration: a typed, inert dataclass checked on construction, and token loading.

Nothing heavy is built here: the composition root (``pose2robot serve`` or a test) builds the estimator and
hands it to :func:`pose2robot.service.app.create_app` together with a :class:`ServiceConfig`.
"""

from __future__ import annotations

import ipaddress
import logging
import os
from dataclasses import dataclass
from pathlib import Path

from pose2robot.errors import InvalidInput

log = logging.getLogger(__name__)

#: Environment variable holding the bearer token for robot-moving endpoints.
TOKEN_ENV = "POSE2ROBOT_TOKEN"
MIN_TOKEN_CHARS = 16


@dataclass(frozen=True)
class ServiceConfig:
    """Service settings.

    ``plc``: (host, port) of the PLC's Modbus TCP server, None = no robot (robot endpoints answer 503).
    ``token``: bearer token required by every endpoint that can move the robot, None = robot control off.
    ``max_upload_bytes``: limit on a request body, counted while it streams in (413 above it).
    ``plc_connect_timeout_s``: how long one request keeps trying to reach the PLC before 503.
    ``plc_ack_timeout_s``: per command; ``max_transfers``: how many transfers are kept for GET/report.
    ``mirror``: map the person's left arm to the robot's right (operator facing the robot).
    ``robot``: the cell's robot (``robots.ROBOTS``), the one ``plc`` addresses (YuMi: its PLC; InMoov, NAO:
    the robot PC of the line protocol) and the page's first choice; the page may map onto another robot to
    compare, but only the cell's robot can be sent to.
    """

    host: str = "127.0.0.1"
    port: int = 8000
    plc: tuple[str, int] | None = None
    token: str | None = None
    max_upload_bytes: int = 20 * 1024 * 1024
    plc_connect_timeout_s: float = 1.0
    plc_ack_timeout_s: float = 0.5
    max_transfers: int = 256
    mirror: bool = False
    robot: str = "yumi"

    def __post_init__(self) -> None:
        from pose2robot.robots import ROBOTS

        if self.robot not in ROBOTS:
            raise InvalidInput(f"robot must be one of {list(ROBOTS)}, got {self.robot!r}")
        if not 0 <= self.port < 65536:
            raise InvalidInput(f"port must be 0..65535, got {self.port}")
        if self.plc is not None:
            host, port = self.plc
            if not host or not 0 < int(port) < 65536:
                raise InvalidInput(f"plc must be (host, port 1..65535), got {self.plc!r}")
        if self.token is not None and not self.token.strip():
            raise InvalidInput("the token is empty; give a non-empty token or none (robot control off)")
        if self.max_upload_bytes < 1024:
            raise InvalidInput(f"max_upload_bytes must be at least 1024, got {self.max_upload_bytes}")
        for name in ("plc_connect_timeout_s", "plc_ack_timeout_s"):
            if not getattr(self, name) > 0:
                raise InvalidInput(f"{name} must be positive, got {getattr(self, name)}")
        if self.max_transfers < 1:
            raise InvalidInput(f"max_transfers must be at least 1, got {self.max_transfers}")

    @property
    def is_loopback(self) -> bool:
        """True when ``host`` only accepts connections from this machine."""
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False


def load_token(token_file: str | Path | None = None, environ: dict[str, str] | None = None) -> str | None:
    """The bearer token from ``token_file`` (first line, stripped) or else ``$POSE2ROBOT_TOKEN``; None if
    neither is set. A token file that cannot be read or is empty is an :class:`InvalidInput`."""
    env = os.environ if environ is None else environ
    if token_file is not None:
        path = Path(token_file)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InvalidInput(f"cannot read the token file {path}: {exc}") from None
        token = text.strip().splitlines()[0].strip() if text.strip() else ""
        if not token:
            raise InvalidInput(f"the token file {path} is empty; put the token on its first line")
    else:
        token = env.get(TOKEN_ENV, "").strip()
        if not token:
            return None
    if len(token) < MIN_TOKEN_CHARS:
        log.warning(
            "the robot token has only %d characters; use at least %d random ones "
            "(e.g. `python -c 'import secrets; print(secrets.token_urlsafe(24))'`)",
            len(token),
            MIN_TOKEN_CHARS,
        )
    return token
