"""Live stream from the service: start/stop a BVH stream receiver, optionally drive the robot with it.

``POST /api/stream/start`` (token) opens a receiver for the BVH line protocol (docs/motion.md) on
``listen_host:listen_port`` and runs the pipelined live loop (``motion.live.run_live_pipelined``) in a
background thread, for the robot chosen on the page (``PUT /api/robots/selected``, at first the cell's):
that robot's warm-started sequence mapping (``motion.robot_mapping.sequence_mapper``; YuMi: ``bezier`` or
paper 000's ``euler``, InMoov / NAO: their profile's mapping), One-Euro filter, rate limit, and online
jerk-limited motion within its limits (``motion.limits.motion_limits``). With ``"robot": true`` the online
motion goes to the cell's robot (YuMi through the PLC link, InMoov / NAO through their robot PC's line
protocol; ``service/robot.py``: the stream holds the robot for its whole run, starting from the robot's
actual read-back pose; single moves meanwhile answer 409 ``RobotBusy``); the chosen robot must be the
cell's (409 ``RobotMismatch`` naming both). Without it the commands go to a sink that keeps only the newest
one. ``POST /api/stream/stop`` (token) ends it. ``GET /api/stream/status`` gives the state, the robot (its
name, whether the stream drives it), frame rate over the last second, frames, missed deadlines, lost and
superseded frames, latency, and the newest human twin (pelvis frame) and robot arms (YuMi: ``yumi_body``;
InMoov / NAO: their chest-equivalent frame) for the page ``/static/stream.html``.

Stopping: the loop watches one stop hook (the stream's stop event, or the robot hold's ``cancelled``) that
the stop call and page button, ``POST /api/robot/stop``, a send with ``take_over`` and the service's
shutdown all set; nothing is written after it, and the hold ends with a controlled stop (the robot holds).
A robot PC is sent a heartbeat (PING) while the BVH sender stalls, so its watchdog does not fault.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any, Literal

import numpy as np
from fastapi import APIRouter, Depends, Request
from pydantic import BaseModel, Field

from pose2robot.mapping.retarget import robot_arm_bones
from pose2robot.motion.limits import motion_limits
from pose2robot.motion.live import DeadlineCounter, run_live_pipelined
from pose2robot.motion.robot_mapping import sequence_mapper
from pose2robot.robots import LABELS, get_profile
from pose2robot.sequences.bvh_stream import BvhStreamSource, StreamError
from pose2robot.sequences.frames import Frame
from pose2robot.sequences.temporal import SequenceMapper
from pose2robot.service.api_transfers import ERRORS, service_of
from pose2robot.service.auth import require_token
from pose2robot.service.errors import ServiceError
from pose2robot.service.robot import RobotLink, StreamHold
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import HumanJoint

router = APIRouter(prefix="/api/stream", tags=["live stream"])
_ERRORS: dict[int | str, dict[str, Any]] = {code: dict(v) for code, v in (*ERRORS.items(), (409, ERRORS[400]))}


class StreamStart(BaseModel):
    listen_host: str = Field("127.0.0.1", description="address to listen on (the mocap PC connects to it)")
    listen_port: int = Field(7001, ge=0, le=65535, description="TCP port (0 = any free one, see status)")
    mapping: Literal["bezier", "euler"] | None = Field(
        None, description="YuMi only: bezier (default) or euler; InMoov and NAO use their profile's mapping"
    )
    mirror: bool = False
    robot: bool = Field(
        False, description="drive the cell's robot with the stream (YuMi through the PLC, InMoov / NAO their robot PC)"
    )


class _NewestSink:
    """Keeps the newest command; with a robot hold, every command also goes to the robot (``StreamHold.send``)."""

    def __init__(self, hold: StreamHold | None = None) -> None:
        self.q_rad: np.ndarray | None = None
        self.hold = hold

    def send(self, q_rad: np.ndarray) -> None:
        if self.hold is not None:
            self.hold.send(q_rad)
        self.q_rad = np.array(q_rad)


class _HeartbeatSink(_NewestSink):
    """A robot PC's sink: the live loop's sender calls ``idle()`` every ``heartbeat_period_s`` it has
    nothing to send (``StreamHold.idle``: PING), so the robot PC's watchdog stays fed while the source stalls."""

    def __init__(self, hold: StreamHold) -> None:
        super().__init__(hold)
        self.hold: StreamHold = hold
        assert hold.heartbeat_period_s is not None
        self.heartbeat_period_s: float = hold.heartbeat_period_s

    def idle(self) -> None:
        self.hold.idle()


def _resolve_mapping(start: StreamStart, robot: str) -> str:
    """The mapping's name in the status: YuMi's ``bezier`` / ``euler``; ``profile`` for InMoov and NAO (an
    explicit ``mapping`` for them is refused: it chooses YuMi's mapping)."""
    if robot == "yumi":
        return start.mapping or "bezier"
    if start.mapping is not None:
        raise ServiceError(
            400,
            "InvalidInput",
            f"mapping chooses the YuMi's mapping (bezier or euler); the stream maps onto {LABELS[robot]}, which uses "
            f"its profile's mapping (InMoov: paper 000's Euler mapping, NAO: arm aiming): leave mapping out",
        )
    return "profile"


class LiveStream:
    """One stream at a time: its thread, source, counter and newest frame, mapped onto ``robot_name``;
    ``link``: the cell's robot link when the stream drives it (its robot must be ``robot_name``)."""

    def __init__(self, start: StreamStart, robot_name: str, link: RobotLink | None = None) -> None:
        self.start, self.robot_name = start, robot_name
        self.mapping = _resolve_mapping(start, robot_name)
        if link is not None and link.robot != robot_name:
            raise ServiceError(
                409,
                "RobotMismatch",
                f"the stream would map onto {LABELS[robot_name]} (the robot chosen on the page), but the cell's robot "
                f"is {LABELS[link.robot]} (pose2robot serve --robot {link.robot}); choose {LABELS[link.robot]} "
                "(PUT /api/robots/selected) or start the stream without robot delivery",
            )
        self.limits = motion_limits(robot_name)
        self.source = BvhStreamSource(start.listen_host, start.listen_port, accept_timeout_s=600.0)
        self.stop_event = threading.Event()
        self.hold: StreamHold | None = None
        self.robot_address = None if link is None else link.address
        if link is not None:
            try:
                label = f"the live stream (listening on {self.source.host}:{self.source.port})"
                self.hold = link.claim_stream(label, self._wake)
            except BaseException:
                self.source.close()
                raise
        self.counter = DeadlineCounter()
        self.sink = _NewestSink(self.hold) if self.hold is None or self.hold.link.is_plc else _HeartbeatSink(self.hold)
        self.state = "waiting"  # waiting -> running -> ended | stopped | failed
        self.error: str | None = None
        self.p_m: np.ndarray | None = None
        self.arrivals: deque[float] = deque(maxlen=4096)
        self.mapper: SequenceMapper | None = None  # built once the start pose is known (warm start)
        self.thread = threading.Thread(target=self._run, name="service-stream", daemon=True)
        self.thread.start()

    def _on_frame(self, frame: Frame, _q: np.ndarray) -> None:
        self.state = "running"
        self.arrivals.append(frame.received_s)
        if frame.p_m is not None:
            self.p_m = frame.p_m

    def _wake(self) -> None:
        """The stop hook was set (by anyone): end the loop and unblock a receiver waiting on its socket."""
        self.stop_event.set()
        self.source.close()

    def _stopped(self) -> bool:
        return self.stop_event.is_set() or (self.hold is not None and self.hold.cancelled())

    def _start_pose(self) -> np.ndarray:
        """Where the motion starts: the robot's actual read-back when driven, else the robot's home."""
        if self.hold is not None:
            return self.hold.read_actual()
        return np.zeros(14) if self.robot_name == "yumi" else np.array(get_profile(self.robot_name).home_rad)

    def _run(self) -> None:
        try:
            q0 = self._start_pose()  # the robot starts where it is
            mode = self.mapping if self.robot_name == "yumi" else None
            self.mapper = sequence_mapper(
                self.robot_name, mirror=self.start.mirror, mode=mode, q_initial_rad=q0 if self.hold else None
            )
            with self.source:
                run_live_pipelined(self.source, lambda: self.source.frame_time_s, self.mapper, self.sink,
                                   q0, self.limits, on_frame=self._on_frame, stop=self._stopped,
                                   counter=self.counter)  # fmt: skip
            self.state = "stopped" if self._stopped() else "ended"
        except Exception as exc:  # noqa: BLE001 - shown in the status, the thread ends
            if self._stopped():
                self.state = "stopped"
            else:
                self.state, self.error = "failed", f"{type(exc).__name__}: {exc}"
        finally:
            self.source.close()
            if self.hold is not None:
                self.hold.release()  # controlled stop (the robot holds), the link is free again

    def stop(self) -> None:
        if self.hold is not None:
            self.hold.request_stop()  # calls _wake
        self._wake()
        self.thread.join(timeout=5.0)

    def status(self) -> dict[str, Any]:
        now = time.perf_counter()
        recent = [t for t in list(self.arrivals) if now - t <= 1.0]
        c = self.counter
        lat = np.array(c.latencies_s[-2000:]) * 1e3 if c.latencies_s else None
        out: dict[str, Any] = {
            "state": self.state,
            "error": self.error,
            "listen": f"{self.source.host}:{self.source.port}",
            "mapping": self.mapping,
            "frame_rate_hz": float(len(recent)),
            "frames": c.frames,
            "missed_deadlines": c.missed,
            "lost_frames": c.lost + self.source.stats.lost,
            "superseded_frames": c.superseded,
            "latency_ms_median": None if lat is None else round(float(np.median(lat)), 3),
            "latency_ms_p99": None if lat is None else round(float(np.percentile(lat, 99)), 3),
            "rate_limited_frames": 0 if self.mapper is None else self.mapper.rate_limited,
            "robot": self._robot_status(),
            "human_twin_m": None,
            "robot_arms_m": None,
            "robot_arms_frame": "yumi_body" if self.robot_name == "yumi" else "chest",
            "joints_rad": None,
        }
        if self.p_m is not None:
            twin = correct_twin(self.p_m)
            pelvis = twin.p_m[HumanJoint.PELVIS]
            out["human_twin_m"] = ((twin.p_m - pelvis) @ twin.g[HumanJoint.PELVIS]).round(4).tolist()
        q = self.sink.q_rad
        if q is not None:
            out["joints_rad"] = dict(zip(self.limits.joint_names, q.round(5).tolist(), strict=True))
            if self.robot_name == "yumi":
                bones = robot_arm_bones(q)
            else:
                bones = get_profile(self.robot_name).arm_bones(q)
            out["robot_arms_m"] = {side: np.asarray(b).round(4).tolist() for side, b in bones.items()}
        return out

    def _robot_status(self) -> dict[str, Any]:
        """``name`` / ``label``: the robot the stream maps onto; ``drives``: the stream holds it now;
        ``commands`` acknowledged by its controller; ``heartbeats`` sent to a robot PC while idle;
        ``step_limited``: commands sent step-limited (``motion.live.LinkSink``, ``PlcClient.send_toward``)."""
        hold = self.hold
        named = {"name": self.robot_name, "label": LABELS[self.robot_name]}
        if hold is None:
            return {**named, "delivery": False, "drives": False, "address": None, "commands": 0, "heartbeats": 0,
                    "step_limited": 0, "q_actual_rad": None}  # fmt: skip
        q = hold.q_actual_rad
        return {**named, "delivery": True, "drives": not hold.released.is_set(), "address": self.robot_address,
                "commands": hold.commands, "heartbeats": hold.heartbeats, "step_limited": hold.step_limited,
                "q_actual_rad": None if q is None else q.round(5).tolist()}  # fmt: skip


_lock = threading.Lock()


def shutdown(app: Any) -> None:
    """Stop a running stream (service shutdown): its motion stops, the robot holds."""
    stream: LiveStream | None = getattr(app.state, "live_stream", None)
    if stream is not None:
        stream.stop()


def _current(request: Request) -> LiveStream | None:
    return getattr(request.app.state, "live_stream", None)


@router.post("/start", responses=_ERRORS, dependencies=[Depends(require_token)], summary="Start receiving a BVH stream")
def stream_start(request: Request, body: StreamStart) -> dict[str, Any]:
    """Listen for a BVH sender (``pose2robot bvh-send FILE --to HOST:PORT``) and run the live pipeline on its
    frames, mapped onto the robot chosen on the page; ``"robot": true`` drives the cell's robot with it. 409
    while a stream runs, (``RobotBusy``) while single moves drive the robot, (``RobotMismatch``) when the
    chosen robot is not the cell's; 400 when the address cannot be opened or ``mapping`` is given for
    InMoov / NAO; 503 without a robot controller (``--plc`` / ``--robot-address``)."""
    with _lock:
        current = _current(request)
        if current is not None and current.state in ("waiting", "running"):
            raise ServiceError(409, "StreamRunning", "a stream is running; POST /api/stream/stop first")
        service = service_of(request)
        link = service.require_robot() if body.robot else None
        try:
            stream = LiveStream(body, service.session.robot, link)
        except StreamError as exc:
            raise ServiceError(400, "StreamError", str(exc)) from None
        request.app.state.live_stream = stream
        return stream.status()


@router.post("/stop", responses=_ERRORS, dependencies=[Depends(require_token)], summary="Stop the stream")
def stream_stop(request: Request) -> dict[str, Any]:
    """End the running stream (its receiver closes); the final counts stay readable in the status."""
    with _lock:
        current = _current(request)
        if current is None:
            raise ServiceError(404, "NoStream", "no stream was started; POST /api/stream/start first")
        current.stop()
        return current.status()


@router.get("/status", responses=_ERRORS, summary="The stream's state, rate, misses and live twins")
def stream_status(request: Request) -> dict[str, Any]:
    current = _current(request)
    if current is None:
        return {"state": "idle"}
    return current.status()
