"""BVH motion as frame sources: a file replayed at its own frame time, and a live TCP stream (receiver and
sender of the line protocol in ``bvh_protocol``; docs/motion.md).

Who connects to whom: the receiver (``pose2robot stream --listen HOST:PORT``) listens, the sender
(``pose2robot bvh-send FILE --to HOST:PORT``, or a mocap suit's software) connects, as in paper 000 where
the motion-capture PC pushes BVH to the robot side.

A live stream has no whole take to decide units and up axis from (``mocap.MocapCalibration``): the first
frame decides them, and every later frame is converted the same way.
"""

from __future__ import annotations

import gzip
import logging
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput, Pose2RobotError
from pose2robot.sequences.bvh import BvhSkeleton, bvh_world_pose, load_bvh
from pose2robot.sequences.bvh_protocol import (
    FrameLine,
    encode_end,
    encode_frame,
    encode_header,
    hierarchy_text,
    parse_line,
    read_header,
)
from pose2robot.sequences.frames import Frame, SourceBase
from pose2robot.sequences.mocap import MocapCalibration, load_mocap
from pose2robot.sequences.pacing import Pacer

log = logging.getLogger(__name__)


class StreamError(Pose2RobotError):
    """The BVH stream's network side failed (cannot listen, nobody connected, connection lost)."""


class BvhSkeletonizer:
    """Per-frame BVH channels (C,) -> 15-joint skeleton (15, 3) m, with a fixed calibration."""

    def __init__(self, skeleton: BvhSkeleton, calibration_motion: np.ndarray) -> None:
        self.skeleton = skeleton
        self.calibration = MocapCalibration.of(skeleton, np.atleast_2d(calibration_motion))
        self._nodes = self.calibration.nodes(skeleton)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        pos, rot = bvh_world_pose(self.skeleton, np.asarray(values, dtype=float)[None], self._nodes)
        return self.calibration.skeletons_m(self.skeleton, pos, rot)[0]


class BvhFileSource(SourceBase):
    """A BVH take replayed at its own frame time (``realtime=False``: as fast as consumed, for record and
    offline runs). Skeletons are those of ``mocap.load_mocap`` (whole-take calibration, leading T-pose
    frames dropped); ``speed`` > 1 replays faster."""

    def __init__(self, path: str | Path, *, realtime: bool = True, speed: float = 1.0, stride: int = 1) -> None:
        if not speed > 0:
            raise InvalidInput(f"speed must be > 0, got {speed}")
        self.take = load_mocap(path, stride=stride)
        self.name = f"bvh:{Path(path).name}"
        self.frame_time_s = 1.0 / self.take.fps / speed
        self.realtime = realtime

    def __len__(self) -> int:
        return len(self.take)

    def __iter__(self) -> Iterator[Frame]:
        t0 = time.perf_counter()
        for k, p in enumerate(self.take.positions_m):
            due = t0 + k * self.frame_time_s
            if self.realtime and (wait := due - time.perf_counter()) > 0:
                time.sleep(wait)
            yield Frame(k, k * self.frame_time_s, p, time.perf_counter())


@dataclass
class StreamStats:
    """Receiver counts: ``received`` frame lines; ``lost`` frames missing by the sender's counter (gaps,
    plus frames announced by ``END n`` that never came); ``announced`` the END count (None if none)."""

    received: int = 0
    lost: int = 0
    announced: int | None = None


class BvhStreamSource(SourceBase):
    """Receiver: listens on ``host:port`` (port 0 = any free one; read :attr:`port`), accepts one sender,
    yields its frames as they arrive. ``accept_timeout_s``: how long to wait for a sender."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, accept_timeout_s: float = 30.0) -> None:
        self.name = f"bvh-stream:{host}:{port}"
        self.stats = StreamStats()
        self.accept_timeout_s = accept_timeout_s
        self._conn: socket.socket | None = None
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._server.bind((host, port))
        except OSError as exc:
            self._server.close()
            raise StreamError(f"cannot listen on {host}:{port} ({exc.strerror}); is the port in use?") from None
        self._server.listen(1)
        self.host, self.port = host, self._server.getsockname()[1]

    def close(self) -> None:
        """Close both sockets; safe from another thread: a receiver blocked in accept or in a read wakes up
        (``shutdown`` first — on Linux ``close`` alone does not wake a blocked call)."""
        for s in (self._conn, self._server):
            if s is not None:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass  # not connected (a listening socket before accept, or already closed)
                s.close()
        self._conn = None

    def __iter__(self) -> Iterator[Frame]:
        self._server.settimeout(self.accept_timeout_s)
        try:
            conn, peer = self._server.accept()
        except TimeoutError:
            raise StreamError(
                f"no BVH sender connected to {self.host}:{self.port} within {self.accept_timeout_s:.0f} s"
            ) from None
        self._conn = conn
        conn.settimeout(None)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        log.info("BVH sender %s:%d connected", *peer[:2])
        reader = conn.makefile("r", encoding="utf-8", newline="\n")
        header, lines = read_header(reader)
        self.frame_time_s = header.frame_time_s
        yield from self._frames(header.skeleton, lines)

    def _frames(self, skeleton: BvhSkeleton, lines) -> Iterator[Frame]:  # noqa: ANN001 - bvh._Lines
        to_skeleton: BvhSkeletonizer | None = None
        expected = 0
        for line in lines.rest():
            received = time.perf_counter()
            if not line.strip():
                continue
            item = parse_line(line, skeleton.n_channels, lines.number)
            if isinstance(item, int):
                self.stats.announced = item
                self.stats.lost += max(item - expected, 0)
                return
            assert isinstance(item, FrameLine)
            seq = self.stats.received if item.seq is None else item.seq
            if seq < expected:
                raise InvalidInput(f"BVH stream line {lines.number}: frame counter went back ({seq} < {expected})")
            self.stats.lost += seq - expected
            expected = seq + 1
            self.stats.received += 1
            if to_skeleton is None:
                to_skeleton = BvhSkeletonizer(skeleton, item.values)
            yield Frame(seq, seq * self.frame_time_s, to_skeleton(item.values), received)


@dataclass(frozen=True)
class SendReport:
    sent: int
    late: int  # frames sent more than one period after their schedule
    duration_s: float


def send_bvh(
    path: str | Path,
    host: str,
    port: int,
    *,
    rate_hz: float | None = None,
    duration_s: float | None = None,
    connect_timeout_s: float = 5.0,
    progress: bool = False,
) -> SendReport:
    """Stream a BVH file to a receiver at ``rate_hz`` (default: the file's own frame rate) with our frame
    counter; ``duration_s`` loops the take until that much time has been sent (else it is sent once)."""
    path = Path(path)
    skeleton, motion, frame_time = load_bvh(path)
    if len(motion) == 0:
        raise InvalidInput(f"{path.name} has no frames to send")
    rate = 1.0 / frame_time if rate_hz is None else float(rate_hz)
    if not 0 < rate <= 10_000:
        raise InvalidInput(f"--rate must be in (0, 10000] Hz, got {rate_hz}")
    n = len(motion) if duration_s is None else int(round(duration_s * rate))
    with path.open("rb") as raw:
        opener = gzip.open if raw.read(2) == b"\x1f\x8b" else open
    with opener(path, "rt", encoding="utf-8") as text:
        header = encode_header(hierarchy_text(text), n, 1.0 / rate)
    try:
        sock = socket.create_connection((host, port), timeout=connect_timeout_s)
    except OSError as exc:
        raise StreamError(f"cannot connect to the BVH receiver at {host}:{port} ({exc})") from None
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    period = 1.0 / rate
    bar = _progress(n, progress)
    try:
        sock.sendall(header.encode())
        t0 = time.perf_counter()
        pacer = Pacer(n, period)
        for k in pacer:
            sock.sendall(encode_frame(k, motion[k % len(motion)]).encode())
            bar.update(1)
        late = pacer.late
        sock.sendall(encode_end(n).encode())
        sent_s = time.perf_counter() - t0
    except OSError as exc:
        raise StreamError(f"BVH receiver at {host}:{port} closed the connection ({exc})") from None
    finally:
        bar.close()
        sock.close()
    return SendReport(n, late, sent_s)


def _progress(n: int, enabled: bool):  # noqa: ANN202 - tqdm or a no-op with the same two methods
    if enabled:
        from tqdm import tqdm

        return tqdm(total=n, unit="frame", desc="bvh-send")

    class _Quiet:
        def update(self, _k: int) -> None:
            pass

        def close(self) -> None:
            pass

    return _Quiet()
