"""PLC + robot emulator: a real Modbus TCP server (pymodbus) running :class:`PlcLogic` as its scan cycle.

Lifecycle::

    with PlcEmulator(port=0) as sim:          # background thread, free port on 127.0.0.1
        client = PlcClient("127.0.0.1", sim.port)
        sim.injection.ack_delay_s = math.inf  # fault injection (see Injection)
        sim.drop_connections()

or blocking in the foreground (``pose2robot plc-sim``): ``PlcEmulator(...).serve_forever()``.

The scan runs every ``scan_period_s`` and also right after each holding-register write (an event-triggered
scan, like a PLC hardware-interrupt task), so the acknowledgement does not wait for the next cycle. Writes to
the holding block must be one FC16 covering all 32 registers (anything else is answered with exception 0x03,
ILLEGAL_VALUE); requests for another unit id get exception 0x0B (gateway target failed to respond).
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from typing import Any

import numpy as np
from pymodbus.constants import ExcCodes
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from pose2robot.errors import PlcError, PlcErrorKind
from pose2robot.plc.plc_logic import Injection, PlcLogic
from pose2robot.plc.registers import HR_WORDS, IR_WORDS, RegisterMap
from pose2robot.plc.robot_sim import SimulatedYumi
from pose2robot.plc.safety import SafetyConfig

log = logging.getLogger(__name__)

FC_READ_HOLDING, FC_READ_INPUT, FC_WRITE_MULTIPLE = 3, 4, 16


class PlcEmulator:
    """Emulated PLC on ``host:port`` (``port=0`` picks a free one; read :attr:`port` after start)."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        register_map: RegisterMap | None = None,
        safety: SafetyConfig | None = None,
        scan_period_s: float = 0.004,
        q_initial_rad: np.ndarray | None = None,
        speed_scale: float = 1.0,
    ) -> None:
        self.host, self.port = host, port
        self.map = register_map or RegisterMap()
        self.scan_period_s = scan_period_s
        self.logic = PlcLogic(SimulatedYumi(q_initial_rad, speed_scale), safety)
        self.writes = 0  #: accepted FC16 writes to the holding block
        self._lock = threading.Lock()
        self._server: Any = None  # ModbusTcpServer; Any: pymodbus' server is only partly annotated
        self._loop: asyncio.AbstractEventLoop | None = None
        self._wake: asyncio.Event | None = None
        self._stop: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._in_scan = False

    @property
    def injection(self) -> Injection:
        return self.logic.injection

    # ---- the pymodbus data model ---------------------------------------------------------------------
    def _devices(self) -> list[SimDevice]:
        def block(base: int, words: int) -> list[SimData]:
            return [SimData(base, count=words, values=0, datatype=DataType.REGISTERS)]

        def simdata() -> tuple[list[SimData], list[SimData], list[SimData], list[SimData]]:
            bits = [SimData(0, values=False, datatype=DataType.BITS)]
            return bits, bits, block(self.map.hr_base, HR_WORDS), block(self.map.ir_base, IR_WORDS)

        plc = SimDevice(self.map.unit_id, simdata=simdata(), action=self._on_request)
        other = SimDevice(0, simdata=simdata(), action=self._wrong_unit)
        return [plc] if self.map.unit_id == 0 else [plc, other]

    async def _on_request(
        self,
        func_code: int,
        _start: int,
        address: int,
        count: int,
        _registers: object,
        set_values: list[int] | list[bool] | None,
    ) -> ExcCodes | None:
        if self._in_scan or set_values is None:
            return None
        if func_code != FC_WRITE_MULTIPLE or address != self.map.hr_base or count != HR_WORDS:
            log.warning(
                "refused write FC%d at %d x%d: the holding block is written by one FC16 of %d words",
                func_code,
                address,
                count,
                HR_WORDS,
            )
            return ExcCodes.ILLEGAL_VALUE
        self.writes += 1
        assert self._wake is not None
        self._wake.set()
        return None

    async def _wrong_unit(self, *_args: object) -> ExcCodes:
        return ExcCodes.GATEWAY_NO_RESPONSE

    # ---- scan cycle ----------------------------------------------------------------------------------
    async def _scan_once(self) -> None:
        assert self._server is not None
        unit = self.map.unit_id
        self._in_scan = True
        try:
            hr = await self._server.async_getValues(unit, FC_READ_HOLDING, self.map.hr_base, HR_WORDS)
            with self._lock:
                ir = self.logic.scan(hr, time.monotonic())
            await self._server.async_setValues(unit, FC_READ_INPUT, self.map.ir_base, ir)
        finally:
            self._in_scan = False

    async def _scan_forever(self) -> None:
        assert self._wake is not None
        while True:
            try:
                await asyncio.wait_for(self._wake.wait(), timeout=self.scan_period_s)
            except TimeoutError:
                pass
            self._wake.clear()
            await self._scan_once()

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._wake, self._stop = asyncio.Event(), asyncio.Event()
        self._server = ModbusTcpServer(self._devices(), address=(self.host, self.port))
        try:
            await self._server.serve_forever(background=True)
        except RuntimeError as exc:
            raise PlcError(
                PlcErrorKind.LISTEN,
                f"{self.host}:{self.port}",
                f"cannot listen on {self.host}:{self.port} ({exc}); is the port in use?",
            ) from exc
        self.port = self._server.transport.sockets[0].getsockname()[1]
        await self._scan_once()  # the input block is published before anyone can connect to a started emulator
        scan = asyncio.create_task(self._scan_forever())
        self._started.set()
        log.info("PLC emulator listening on %s:%d (unit %d)", self.host, self.port, self.map.unit_id)
        try:
            await self._stop.wait()
        finally:
            scan.cancel()
            await self._server.shutdown()

    # ---- lifecycle -----------------------------------------------------------------------------------
    def serve_forever(self) -> None:
        """Run in the calling thread until :meth:`stop` (or KeyboardInterrupt)."""
        asyncio.run(self._main())

    def _run_thread(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # noqa: BLE001 - handed to the starting thread
            self._error = exc
            self._started.set()

    def start(self, timeout_s: float = 5.0) -> PlcEmulator:
        """Start in a daemon thread; return once it listens (raises PlcError if it cannot)."""
        self._thread = threading.Thread(target=self._run_thread, name="plc-emulator", daemon=True)
        self._thread.start()
        if not self._started.wait(timeout_s):
            raise PlcError(
                PlcErrorKind.LISTEN,
                f"{self.host}:{self.port}",
                f"PLC emulator did not start listening within {timeout_s} s",
            )
        if self._error is not None:
            raise self._error
        return self

    def stop(self) -> None:
        """Stop serving (closes every client connection) and join the thread."""
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def is_running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def __enter__(self) -> PlcEmulator:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    # ---- fault injection and inspection --------------------------------------------------------------
    def drop_connections(self) -> None:
        """Close every client connection now (the listener stays open, like a cable pulled and replugged)."""
        assert self._loop is not None and self._server is not None
        server = self._server

        def _drop() -> None:
            for conn in list(server.active_connections.values()):
                conn.close()

        self._loop.call_soon_threadsafe(_drop)

    def connection_count(self) -> int:
        """Client connections open right now."""
        return 0 if self._server is None else len(self._server.active_connections)

    def q_actual_rad(self) -> np.ndarray:
        with self._lock:
            return self.logic.robot.q_rad

    def set_speed_scale(self, speed_scale: float) -> None:
        """Turn the robot's speed override (as an operator would); the next scan publishes it in IR32."""
        with self._lock:
            self.logic.robot.speed_scale = speed_scale
