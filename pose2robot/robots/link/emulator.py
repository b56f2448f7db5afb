"""Robot-PC emulator for the line protocol: limits enforced, actual joints reported, watchdog (InMoov, NAO).

::

    with RobotEmulator(get_profile("inmoov"), port=0) as sim:   # background threads, free port
        client = get_profile("inmoov").client("127.0.0.1", sim.port)

A motion loop at ``rate_hz`` moves every actual joint toward its target at no more than its velocity limit
(``profile.velocity_rad_s``). A SET with any joint outside the limits (or non-finite, or the wrong count)
is refused whole and changes nothing. Watchdog: once a client has sent a SET, silence longer than
``watchdog_s`` latches ``FAULT:watchdog``: the robot holds (target := actual) and refuses SETs until RESET.
Fault injection for tests (:class:`Injection`): drop the connection on the next SET, or stop answering.
"""

from __future__ import annotations

import logging
import socket
import socketserver
import threading
import time
from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.robots.link.protocol import MAX_LINE, VERSION, LinkedRobot, Message, decode, encode

log = logging.getLogger(__name__)


@dataclass
class Injection:
    """Faults to inject: ``drop_next_set`` closes the connection instead of handling the next SET;
    ``mute`` reads requests and never answers (a hung robot PC)."""

    drop_next_set: bool = False
    mute: bool = False


class RobotEmulator:
    def __init__(
        self,
        profile: LinkedRobot,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        rate_hz: float = 100.0,
        watchdog_s: float = 0.5,
    ) -> None:
        if not (rate_hz > 0 and watchdog_s > 0):
            raise InvalidInput(f"rate_hz and watchdog_s must be positive, got {rate_hz}, {watchdog_s}")
        self.profile = profile
        self.rate_hz, self.watchdog_s = rate_hz, watchdog_s
        self.injection = Injection()
        self.q_actual = np.array(profile.home_rad, dtype=float)
        self.q_target = self.q_actual.copy()
        self.fault = ""
        self.accepted_sets = 0  #: SETs that passed the checks
        self.refused_sets = 0
        self._armed = False
        self._last_rx = time.monotonic()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        emulator = self

        class Handler(socketserver.StreamRequestHandler):
            def handle(self) -> None:
                self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                emulator._serve(self)

        class Server(socketserver.ThreadingTCPServer):
            daemon_threads = True
            allow_reuse_address = True

        self._server = Server((host, port), Handler)
        address = self._server.server_address
        self.host, self.port = str(address[0]), int(address[1])
        self._threads: list[threading.Thread] = []

    # ---- lifecycle ----------------------------------------------------------------------------------
    def start(self) -> RobotEmulator:
        for target in (lambda: self._server.serve_forever(poll_interval=0.05), self._motion_loop):
            t = threading.Thread(target=target, daemon=True, name=f"robot-sim-{self.profile.name}")
            t.start()
            self._threads.append(t)
        return self

    def serve_forever(self) -> None:
        self.start()
        try:
            while not self._stop.wait(0.5):
                pass
        finally:
            self.close()

    def close(self) -> None:
        self._stop.set()
        self._server.shutdown()
        self._server.server_close()

    def __enter__(self) -> RobotEmulator:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # ---- robot --------------------------------------------------------------------------------------
    def _motion_loop(self) -> None:
        period = 1.0 / self.rate_hz
        max_step = self.profile.velocity_rad_s * period
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                if self._armed and not self.fault and time.monotonic() - self._last_rx > self.watchdog_s:
                    self.fault = "watchdog"
                    self.q_target = self.q_actual.copy()
                    log.warning(
                        "%s emulator: watchdog (no message for %.3f s): holding", self.profile.name, self.watchdog_s
                    )
                step = np.clip(self.q_target - self.q_actual, -max_step, max_step)
                self.q_actual = np.clip(self.q_actual + step, self.profile.lower_rad, self.profile.upper_rad)
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def _serve(self, h: socketserver.StreamRequestHandler) -> None:
        n = len(self.profile.joint_names)
        while not self._stop.is_set():
            line = h.rfile.readline(MAX_LINE)
            if not line:
                return
            with self._lock:
                self._last_rx = time.monotonic()
            if self.injection.mute:
                continue
            try:
                msg = decode(line, n)
            except InvalidInput as exc:
                h.wfile.write(encode("ERR", -1, text=f"FORMAT {exc}"))
                continue
            if msg.kind == "SET" and self.injection.drop_next_set:
                self.injection.drop_next_set = False
                return  # the connection closes without an answer
            h.wfile.write(self._answer(msg))

    def _answer(self, msg: Message) -> bytes:
        p = self.profile
        if msg.kind == "HELLO":
            words = msg.text.split()
            if not words or words[0] != p.name or words[1:2] != [str(VERSION)]:
                return encode("ERR", -1, text=f"ROBOT this is a {p.name} (protocol {VERSION}), got HELLO {msg.text!r}")
            return encode("READY", text=f"{p.name} {len(p.joint_names)} {','.join(p.joint_names)}")
        with self._lock:
            if msg.kind == "SET":
                if self.fault:
                    self.refused_sets += 1
                    return encode("ERR", msg.seq, text=f"FAULT {self.fault}: send RESET first")
                problems = p.limit_violations(msg.values) if msg.values is not None else ["no joint values"]
                if problems:
                    self.refused_sets += 1
                    return encode("ERR", msg.seq, text="LIMIT " + "; ".join(problems))
                self.q_target = np.array(msg.values)
                self._armed = True
                self.accepted_sets += 1
                return encode("ACK", msg.seq)
            if msg.kind == "GET":
                return encode("STATE", msg.seq, self.q_actual, text="FAULT:" + self.fault if self.fault else "OK")
            if msg.kind == "PING":
                return encode("PONG", msg.seq)
            if msg.kind == "STOP":
                self.q_target = self.q_actual.copy()
                self._armed = False
                return encode("ACK", msg.seq)
            if msg.kind == "RESET":
                self.fault, self._armed = "", False
                self.q_target = self.q_actual.copy()
                return encode("ACK", msg.seq)
        return encode("ERR", msg.seq, text=f"FORMAT {msg.kind} is an answer, not a request")
