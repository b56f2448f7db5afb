"""The service's door to the robot cell: one robot controller, one commander at a time, stoppable moves.

The cell's robot is a profile (``robots/``, ``ServiceConfig.robot``): YuMi behind its PLC (below), or
InMoov / NAO behind their robot PC's line protocol (``profile.client``: ``RobotLinkClient``, the same
contract: limits checked before sending, acknowledgement, step-limited ``move_to`` with a cancel hook, STOP
on close so an idle robot PC holds and disarms its watchdog). Locks, generations and stops work the same
for every robot.

``PlcClient`` is not thread-safe and keeps no heartbeat between calls, so every robot operation opens its
own short connection (a few ms on a LAN) and closes it when done; closing releases control (ENABLE off),
so the PLC holds position and disarms its watchdog while the service is idle (docs/plc.md, "Watchdog").

Moves (:meth:`RobotLink.move_to`) are ``PlcClient.move_to`` (the step-limited stream, its target check,
its time budget from the PLC's speed override) with a cancel hook; this module keeps only the locks and a
generation counter: a stop bumps the generation; every move (running or queued) started under an older
generation is cancelled before its next command and ends with :class:`MotionStopped`, and the stop then
sends the PLC a controlled stop (``PlcClient.stop``: STOP, the latched target discarded, the robot holds,
the watchdog disarmed). Reading the state uses its own connection and never waits for a move. Every PLC
failure (including a PLC whose state changed underneath a move) is recorded in ``last_error``.

**One mover at a time.** A live stream that drives the robot (``service/api_stream.py``) holds the link for
its whole run (:meth:`RobotLink.claim_stream` -> :class:`StreamHold`), on every robot (YuMi's PLC: each
command through ``motion.live.PlcSink``; InMoov / NAO: each command through ``motion.live.LinkSink`` on the robot
PC's client, with a heartbeat while the stream has nothing to send): single moves (``move_to``) and
``reset`` are refused with 409 ``RobotBusy`` naming the stream while it holds, and a stream cannot claim
the robot while a move runs or waits (409 naming the moves). The stream watches one stop hook
(``StreamHold.cancelled``) that a stream stop, :meth:`RobotLink.end_stream` (a send that takes over),
:meth:`RobotLink.stop` (the page's STOP and the API's) and service shutdown all set; once set, nothing more
is written, and the hold ends with a controlled stop (STOP: the robot holds, the watchdog disarms) before it
releases the link.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from pose2robot.errors import MotionCancelled, PlcError, PlcErrorKind
from pose2robot.motion.live import LinkSink, PlcSink
from pose2robot.plc.client import PlcClient
from pose2robot.plc.codec import Feedback
from pose2robot.plc.motion import SendResult, checked_targets
from pose2robot.plc.registers import FaultCode
from pose2robot.plc.safety import SafetyConfig
from pose2robot.robots import get_profile
from pose2robot.robots.link.client import LinkMove, LinkState, RobotLinkClient, RobotLinkError
from pose2robot.service.errors import ServiceError

log = logging.getLogger(__name__)
T = TypeVar("T")


class MotionStopped(ServiceError):
    def __init__(self) -> None:
        super().__init__(
            409,
            "MotionStopped",
            "the move was cut short by POST /api/robot/stop; the robot holds where it stopped; send again to continue",
        )


class RobotBusy(ServiceError):
    """409: another commander holds the robot; the message names it and how to free it."""

    def __init__(self, holder: str, remedy: str) -> None:
        super().__init__(409, "RobotBusy", f"{holder} drives the robot; {remedy}")


_STREAM_REMEDY = 'POST /api/stream/stop first (or POST /api/robot/send with "take_over": true)'


class RobotLink:
    """Robot operations on the controller at ``host:port`` of ``robot`` (YuMi: the PLC; InMoov, NAO: the
    robot PC); ``client_factory(host, port, **kw)`` builds a client (default :class:`PlcClient` for YuMi,
    ``profile.client`` for the others). ``last_error`` / ``last_ok_s`` / ``last_state`` (the controller's
    state name in the latest read-back, None after a failure) describe the latest exchange."""

    def __init__(
        self,
        host: str,
        port: int,
        connect_timeout_s: float = 1.0,
        ack_timeout_s: float = 0.5,
        client_factory: Callable[..., Any] | None = None,
        robot: str = "yumi",
    ) -> None:
        self.host, self.port = host, port
        self.ack_timeout_s = ack_timeout_s
        self.profile = get_profile(robot)
        self._connect_timeout_s = connect_timeout_s
        self._factory = client_factory
        self._command_lock = threading.Lock()  # one commander at a time
        self._gen_lock = threading.Lock()
        self._generation = 0
        self._holder_lock = threading.Lock()  # guards _stream and _moves (who holds or waits for the robot)
        self._stream: StreamHold | None = None
        self._moves = 0  # single moves running or waiting for the command lock
        self.last_error: str | None = None
        self.last_ok_s: float | None = None
        self.last_state: str | None = None

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    @property
    def robot(self) -> str:
        return self.profile.name

    @property
    def is_plc(self) -> bool:
        return self.profile.name == "yumi"

    def _client(self) -> Any:
        if self.is_plc:
            return (self._factory or PlcClient)(
                self.host,
                self.port,
                reconnect_timeout_s=self._connect_timeout_s,
                request_timeout_s=max(self.ack_timeout_s, 0.2),
            )
        factory = self._factory or self.profile.client
        return factory(
            self.host, self.port, timeout_s=max(self.ack_timeout_s, 0.2), connect_timeout_s=self._connect_timeout_s
        )

    def _exchange(self, op: Callable[[Any], T]) -> T:
        """Run ``op(client)`` on a fresh connection (closed, releasing control, when done) and record the
        outcome: ``last_error``, ``last_ok_s`` and ``last_state`` from the last read-back of the
        connection (after the release)."""
        plc = self._client()
        try:
            with plc:
                out = op(plc)
        except (PlcError, RobotLinkError) as exc:
            self.last_error, self.last_state = str(exc), None
            raise
        self.last_error, self.last_ok_s = None, time.time()
        if isinstance(out, LinkState | LinkMove):
            self.last_state = out.state
        else:
            fb = getattr(plc, "last_feedback", None)
            self.last_state = fb.state.name if isinstance(fb, Feedback) else None
        return out

    # ---- read ------------------------------------------------------------------------------------
    def state(self) -> Feedback | LinkState:
        """One read-back: the PLC's input block, or the robot PC's state (own connection; never waits for a
        running move)."""
        if not self.is_plc:
            return self._exchange(lambda link: link.read_state())
        return self._exchange(lambda plc: plc.read_feedback())

    # ---- move ------------------------------------------------------------------------------------
    def _generation_now(self) -> int:
        with self._gen_lock:
            return self._generation

    def move_to(self, q_rad: np.ndarray, timeout_s: float | None = None, wait: bool = True) -> SendResult | LinkMove:
        """Drive to a (14,) target (rad, YumiJoint order) and wait until the PLC reports AT_TARGET
        (``PlcClient.move_to``; ``timeout_s`` defaults to its budget at the PLC's speed override). Raises
        PlcError (unreachable, faulted, no ack, timeout, state changed underneath), JointLimitError /
        InvalidInput (unsafe target, nothing written) or MotionStopped. ``wait`` must be True
        (PlcClient's signature): the connection is closed after the move, and releasing control before
        arrival would stop the robot short."""
        if not wait:
            raise ValueError("RobotLink.move_to always waits for arrival (wait=True)")
        with self._holder_lock:
            if self._stream is not None:
                raise RobotBusy(self._stream.label, _STREAM_REMEDY)
            self._moves += 1
        try:
            return self._move(q_rad, timeout_s)
        finally:
            with self._holder_lock:
                self._moves -= 1

    def _move(self, q_rad: np.ndarray, timeout_s: float | None) -> SendResult | LinkMove:
        generation = self._generation_now()
        if not self.is_plc:
            return self._link_move(q_rad, timeout_s, generation)
        q = checked_targets(q_rad, SafetyConfig())  # refused before connecting

        def move(plc: PlcClient) -> SendResult:
            try:
                return plc.move_to(
                    q,
                    timeout_s=timeout_s,
                    ack_timeout_s=self.ack_timeout_s,
                    cancel=lambda: self._generation_now() != generation,
                )
            except MotionCancelled:
                raise MotionStopped() from None
            except PlcError as exc:
                if exc.kind != PlcErrorKind.FAULTED or exc.fault_code is None:
                    raise
                joint = f" ({exc.fault_joint})" if exc.fault_joint else ""  # the API's own remedy:
                raise exc.rephrased(
                    f"PLC {exc.address} is faulted: {FaultCode.describe(exc.fault_code)}{joint}; "
                    "POST /api/robot/reset first"
                ) from None

        with self._command_lock:
            if self._generation_now() != generation:
                raise MotionStopped()
            return self._exchange(move)

    def _link_move(self, q_rad: np.ndarray, timeout_s: float | None, generation: int) -> LinkMove:
        """InMoov / NAO: ``RobotLinkClient.move_to`` with the same cancel hook and locks."""
        q = self.profile.check_limits(np.asarray(q_rad, dtype=float), "refusing to send joint targets")

        def move(link: RobotLinkClient) -> LinkMove:
            try:
                return link.move_to(q, timeout_s=timeout_s, cancel=lambda: self._generation_now() != generation)
            except MotionCancelled:
                raise MotionStopped() from None

        with self._command_lock:
            if self._generation_now() != generation:
                raise MotionStopped()
            return self._exchange(move)

    # ---- stream ------------------------------------------------------------------------------------
    @property
    def holder(self) -> str | None:
        """Who drives the robot now: the stream, single moves, or None."""
        with self._holder_lock:
            if self._stream is not None:
                return self._stream.label
            return f"{self._moves} single move(s)" if self._moves else None

    def claim_stream(self, label: str, on_stop: Callable[[], None]) -> StreamHold:
        """Hold the robot for a live stream until :meth:`StreamHold.release` (YuMi's PLC, or the InMoov /
        NAO robot PC). ``on_stop`` is called (once) when anything stops the stream, to wake its receiver.
        409 ``RobotBusy`` while single moves run or wait, or another stream holds."""
        with self._holder_lock:
            if self._stream is not None:
                raise RobotBusy(self._stream.label, "POST /api/stream/stop first")
            if self._moves:
                raise RobotBusy(
                    f"a single move ({self._moves} running or queued)", "wait for it to end or POST /api/robot/stop"
                )
            if not self._command_lock.acquire(timeout=2.0):  # a stop or reset in progress ends within ~1 s
                raise RobotBusy("a stop or reset of the robot", "try again")
            hold = StreamHold(self, label, on_stop, self._generation_now())
            self._stream = hold
        return hold

    def _release_stream(self, hold: StreamHold) -> None:
        with self._holder_lock:
            if self._stream is hold:
                self._stream = None
                self._command_lock.release()

    def end_stream(self, timeout_s: float = 5.0) -> bool:
        """Stop the stream that holds the robot (if any) and wait until it has released it (True)."""
        with self._holder_lock:
            hold = self._stream
        if hold is None:
            return True
        hold.request_stop()
        return hold.released.wait(timeout_s)

    # ---- stop / reset ------------------------------------------------------------------------------
    def stop(self) -> Feedback | LinkState:
        """Cut short every running or queued move of this service, and a stream that drives the robot, and
        send a controlled stop (STOP: the robot holds, the watchdog disarms). A faulted PLC has stopped the
        robot already and is left as it is."""
        with self._gen_lock:
            self._generation += 1
        with self._holder_lock:
            hold = self._stream
        if hold is not None:
            hold.request_stop()
        with self._command_lock:  # the running move ends within one step (~10 ms), a stream within one frame
            if not self.is_plc:
                return self._exchange(_then_state(RobotLinkClient.stop))
            return self._exchange(lambda plc: plc.stop(timeout_s=self.ack_timeout_s))

    def reset(self) -> Feedback | LinkState:
        """Clear a latched fault (PLC: RESET with a fresh cmd_seq; robot PC: RESET); the robot holds."""
        with self._holder_lock:
            if self._stream is not None:
                raise RobotBusy(self._stream.label, "POST /api/stream/stop first")
        with self._command_lock:
            if not self.is_plc:
                return self._exchange(_then_state(RobotLinkClient.reset))
            return self._exchange(lambda plc: plc.reset(timeout_s=self.ack_timeout_s))


def _then_state(command: Callable[[RobotLinkClient], None]) -> Callable[[RobotLinkClient], LinkState]:
    """A robot-PC command followed by a read-back (the API answers the state after a stop or reset)."""

    def op(link: RobotLinkClient) -> LinkState:
        command(link)
        return link.read_state()

    return op


#: How often a stream to a robot PC reads the actual joints back between its SETs (the stream status's
#: ``q_actual_rad``; the PLC answers every command with its read-back), seconds.
LINK_READBACK_PERIOD_S = 0.2
#: A stream to a robot PC sends a heartbeat (PING) this often while no command is due (the emulator's
#: watchdog: 0.5 s; ``RobotLinkClient.heartbeat_period_s``'s default), seconds.
LINK_HEARTBEAT_PERIOD_S = 0.1


class StreamHold:
    """The robot held by a live stream (:meth:`RobotLink.claim_stream`): one connection to the robot's
    controller, opened at the first command and kept for the stream. YuMi: each command goes through
    ``motion.live.PlcSink`` (``PlcClient.send_toward``: checked against the limits, step-limited toward a
    target beyond the step limit, acknowledged, answered with the read-back). InMoov / NAO: each command
    goes through ``motion.live.LinkSink`` on the robot PC's ``RobotLinkClient`` (checked against the
    profile's limits before a byte is sent, step-limited around the read-back when it is far from the
    previous one, ``ACK``-ed), :meth:`idle` sends the heartbeat (PING) while no command is due, and the
    actual joints are read back every :data:`LINK_READBACK_PERIOD_S`. :meth:`cancelled` is the stream's stop
    hook: true once the stream was asked to stop or the link was stopped; :meth:`send` then refuses to write
    and :meth:`idle` writes nothing."""

    def __init__(self, link: RobotLink, label: str, on_stop: Callable[[], None], generation: int) -> None:
        self.link, self.label = link, label
        self._on_stop, self._generation = on_stop, generation
        self._stop = threading.Event()
        self.released = threading.Event()
        self._plc: Any = None  # PlcClient (YuMi) or RobotLinkClient (InMoov, NAO)
        self._sink: PlcSink | LinkSink | None = None  # the controller's sink, made with the connection
        self._read_back_s = 0.0
        self.commands = 0  #: commands the controller acknowledged
        self.heartbeats = 0  #: robot PC: heartbeats (PING) sent while no command was due
        self._last_seq = 0
        self.q_actual_rad: np.ndarray | None = None  #: the latest read-back (PLC: of the latest command)
        #: how often :meth:`idle` must run while no command is due (robot PC); None for the PLC (no heartbeat:
        #: its watchdog holds the robot when the stream stalls, docs/plc.md)
        self.heartbeat_period_s: float | None = None if link.is_plc else LINK_HEARTBEAT_PERIOD_S

    def cancelled(self) -> bool:
        return self._stop.is_set() or self.link._generation_now() != self._generation

    def request_stop(self) -> None:
        """Set the stop hook (idempotent) and wake the stream's receiver."""
        if not self._stop.is_set():
            self._stop.set()
            try:
                self._on_stop()
            except Exception as exc:  # noqa: BLE001 - the hook is set; waking the receiver is best effort
                log.warning("stream stop hook failed: %s", exc)

    def read_actual(self) -> np.ndarray:
        """The robot's actual joints (rad, the profile's order) on a short connection (the stream's start
        pose); a robot PC holding a latched fault raises RobotLinkError naming it (reset first)."""
        if self.link.is_plc:
            fb = self.link._exchange(lambda plc: plc.read_feedback())
            return np.array(fb.q_actual_rad)
        state = self.link._exchange(lambda robot: robot.read_state())
        if state.fault:
            raise RobotLinkError(
                f"{self.link.robot} robot PC {self.link.address} is holding: FAULT:{state.fault}; "
                "POST /api/robot/reset first"
            )
        return np.array(state.q_actual_rad, dtype=float)

    def _connected(self) -> Any:
        if self._plc is None:
            client = self.link._client()
            client.connect()
            self._plc = client
            self._sink = PlcSink(client, self.link.ack_timeout_s) if self.link.is_plc else LinkSink(client)
        return self._plc

    def send(self, q_rad: np.ndarray) -> None:
        """One command of the stream; MotionCancelled (nothing written) once the hook is set."""
        if self.cancelled():
            raise MotionCancelled(self.link.address, self._last_seq)
        try:
            client = self._connected()
            sink = self._sink
            if isinstance(sink, PlcSink):
                sink.send(q_rad)  # beyond the step limit: sent step-limited toward it, counted
                assert sink.last is not None
                self._last_seq, state = int(sink.last.cmd_seq), sink.last.state.name
                self.q_actual_rad = np.array(sink.last.q_actual_rad)
            else:
                assert sink is not None
                sink.send(q_rad)  # limits checked before sending, step-limited if far, acknowledged
                self._last_seq, state = self.commands + 1, "OK"
                now = time.monotonic()
                if now - self._read_back_s >= LINK_READBACK_PERIOD_S:
                    self._read_back_s = now
                    self.q_actual_rad = np.array(client.read_joints(), dtype=float)  # a latched fault raises
        except (PlcError, RobotLinkError) as exc:
            self.link.last_error, self.link.last_state = str(exc), None
            raise
        self.commands += 1
        self.link.last_error, self.link.last_ok_s, self.link.last_state = None, time.time(), state

    def idle(self) -> None:
        """Robot PC: the heartbeat (PING) while no command is due, so its watchdog does not fault while the
        stream's sender stalls; nothing is written once the stop hook is set or before the first command."""
        if not isinstance(self._sink, LinkSink) or self.cancelled():
            return
        try:
            self._sink.idle()
        except RobotLinkError as exc:
            self.link.last_error, self.link.last_state = str(exc), None
            raise
        self.heartbeats += 1

    @property
    def step_limited(self) -> int:
        """Commands sent step-limited: robot PC, ``LinkSink`` clipped them around the read-back (far from the
        previous one); PLC, ``PlcClient.send_toward`` sent them toward a target beyond the step limit."""
        return 0 if self._sink is None else self._sink.step_limited

    def release(self) -> None:
        """End the hold: a controlled stop if anything was sent (STOP: the robot holds, its watchdog
        disarms), disconnect, free the link."""
        self._stop.set()
        try:
            if self._plc is not None:
                try:
                    if self.link.is_plc:
                        fb = self._plc.stop(timeout_s=self.link.ack_timeout_s)
                        self.link.last_state = fb.state.name
                    else:
                        self.link.last_state = _then_state(RobotLinkClient.stop)(self._plc).state
                except (PlcError, RobotLinkError) as exc:
                    self.link.last_error, self.link.last_state = str(exc), None
                    log.warning("controlled stop after the stream failed: %s", exc)
                finally:
                    if self.link.is_plc:
                        self._plc.close()
                    else:
                        self._plc.close(release=False)  # STOP was tried above; a dead link is not tried twice
                    self._plc = None
        finally:
            self.link._release_stream(self)
            self.released.set()
