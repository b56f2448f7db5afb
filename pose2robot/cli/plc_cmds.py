"""``pose2robot plc-sim`` (PLC + YuMi emulator), ``pose2robot send`` (deliver one joint set to a PLC) and
``pose2robot stop`` (controlled stop)."""

from __future__ import annotations

import argparse
import json
import logging
import math
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput, PlcError, PlcErrorKind
from pose2robot.plc.client import PlcClient
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.plc.registers import FaultCode, RegisterMap
from pose2robot.plc.safety import SafetyConfig
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    sim = sub.add_parser("plc-sim", help="run a Modbus TCP PLC + simulated YuMi (docs/plc.md)")
    sim.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    sim.add_argument("--port", type=int, default=5020, help="TCP port, 0 = any free one (default 5020)")
    sim.add_argument("--unit-id", type=int, default=1, help="Modbus unit id (default 1)")
    sim.add_argument("--scan-ms", type=float, default=4.0, help="scan cycle period in ms (default 4)")
    sim.add_argument("--step-limit-deg", type=float, default=30.0, help="max |target-actual| per command")
    sim.add_argument("--watchdog-hold-ms", type=float, default=200.0, help="stale PC heartbeat -> hold")
    sim.add_argument("--watchdog-fault-ms", type=float, default=1000.0, help="stale PC heartbeat -> fault")
    sim.add_argument(
        "--speed-scale",
        type=float,
        default=1.0,
        help="speed override, fraction 0.001..1 of ABB's max axis speeds (published in IR32)",
    )
    inj = sim.add_argument_group("fault injection (tests)")
    inj.add_argument("--ack-delay-ms", type=float, default=0.0, help="process each new cmd_seq this late")
    inj.add_argument("--never-ack", action="store_true", help="never acknowledge a command")
    inj.add_argument("--reject", choices=[c.name for c in FaultCode if c], help="refuse every enable command")
    inj.add_argument("--stall-heartbeat", action="store_true", help="freeze the PLC heartbeat (IR30)")
    sim.set_defaults(func=_plc_sim)

    send = sub.add_parser("send", help="send one YuMi joint set to the PLC and print the read-back")
    send.add_argument("--joints", required=True, type=Path, help='JSON {"joints": {urdf_name: rad}} or map output')
    send.add_argument("--plc", required=True, help="HOST:PORT of the PLC's Modbus TCP server")
    send.add_argument("--unit-id", type=int, default=1, help="Modbus unit id (default 1)")
    send.add_argument("--timeout", type=float, default=None, help="seconds for the whole move (default: auto)")
    send.add_argument("--connect-timeout", type=float, default=2.0, help="seconds to keep trying to connect")
    send.add_argument("--reset", action="store_true", help="clear a latched PLC fault before sending")
    send.add_argument("--no-wait", action="store_true", help="return once delivered, not at target")
    send.add_argument("--json", action="store_true", help="print the result as JSON")
    send.set_defaults(func=_send)

    stop = sub.add_parser("stop", help="controlled stop of the robot (the PLC discards its target and holds)")
    stop.add_argument("--plc", required=True, help="HOST:PORT of the PLC's Modbus TCP server")
    stop.add_argument("--unit-id", type=int, default=1, help="Modbus unit id (default 1)")
    stop.add_argument("--timeout", type=float, default=0.5, help="seconds to wait for the acknowledgement")
    stop.add_argument("--connect-timeout", type=float, default=2.0, help="seconds to keep trying to connect")
    stop.add_argument("--json", action="store_true", help="print the read-back as JSON")
    stop.set_defaults(func=_stop)


def _plc_sim(args: argparse.Namespace) -> int:
    safety = SafetyConfig(
        step_limit_rad=np.deg2rad(args.step_limit_deg),
        watchdog_hold_s=args.watchdog_hold_ms / 1e3,
        watchdog_fault_s=args.watchdog_fault_ms / 1e3,
    )
    sim = PlcEmulator(
        args.host,
        args.port,
        register_map=RegisterMap(unit_id=args.unit_id),
        safety=safety,
        scan_period_s=args.scan_ms / 1e3,
        speed_scale=args.speed_scale,
    )
    sim.injection.ack_delay_s = math.inf if args.never_ack else args.ack_delay_ms / 1e3
    sim.injection.reject_code = FaultCode[args.reject] if args.reject else None
    sim.injection.stall_heartbeat = args.stall_heartbeat
    sim.start()
    print(f"plc-sim listening on {args.host}:{sim.port} unit {args.unit_id}", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while sim.is_running() and not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0


def parse_host_port(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InvalidInput(f"--plc must be HOST:PORT with a port 1..65535, e.g. 127.0.0.1:5020; got {text!r}")
    return host, int(port)


def load_joints(path: Path) -> np.ndarray:
    """(14,) rad in YumiJoint order from {"joints": {...}} or a whole ``pose2robot map`` output."""
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise InvalidInput(f"cannot read joints file {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"joints file {path} is not valid JSON: {exc}") from exc
    if isinstance(data, dict) and isinstance(data.get("robot"), dict):
        data = data["robot"]
    joints = data.get("joints") if isinstance(data, dict) else None
    if not isinstance(joints, dict):
        raise InvalidInput(f'{path}: expected {{"joints": {{urdf_joint_name: radians}}}} or map output')
    missing = [n for n in URDF_JOINT_NAMES if n not in joints]
    extra = sorted(set(joints) - set(URDF_JOINT_NAMES))
    if missing or extra:
        raise InvalidInput(
            f"{path}: missing joints {missing}, unknown joints {extra}; valid names: {list(URDF_JOINT_NAMES)}"
        )
    bad = [n for n in URDF_JOINT_NAMES if not _is_finite_number(joints[n])]
    if bad:
        raise InvalidInput(f"{path}: joint values must be finite numbers (radians), not for {bad}")
    return np.array([float(joints[n]) for n in URDF_JOINT_NAMES])


def _is_finite_number(v: object) -> bool:
    """A JSON number that a float holds (not a bool, not NaN/inf, not an integer beyond the float range)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _plc_client(args: argparse.Namespace) -> PlcClient:
    """The client of ``--plc HOST:PORT``, ``--unit-id`` and ``--connect-timeout`` (not yet connected)."""
    host, port = parse_host_port(args.plc)
    if not args.verbose:
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)  # our PlcError says it in one line
    return PlcClient(
        host, port, register_map=RegisterMap(unit_id=args.unit_id), reconnect_timeout_s=args.connect_timeout
    )


def _send(args: argparse.Namespace) -> int:
    q = load_joints(args.joints)
    try:
        with _plc_client(args) as plc:
            if args.reset:
                plc.reset()
            result = plc.move_to(q, timeout_s=args.timeout, wait=not args.no_wait)
    except PlcError as exc:
        if exc.kind != PlcErrorKind.FAULTED or exc.fault_code is None or args.reset:
            raise
        joint = f" ({exc.fault_joint})" if exc.fault_joint else ""  # the CLI's own remedy
        raise exc.rephrased(
            f"PLC {exc.address} is faulted: {FaultCode.describe(exc.fault_code)}{joint} (code {exc.fault_code}); "
            "add --reset to clear the fault before sending"
        ) from None
    if args.json:
        json.dump(result.as_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(
            f"delivered cmd_seq {result.cmd_seq} (ack {result.ack_seq}), state {result.state.name}, "
            f"round trip {result.round_trip_s * 1e3:.2f} ms"
        )
        for name, qt, qa in zip(URDF_JOINT_NAMES, result.q_target_rad, result.q_actual_rad, strict=True):
            print(f"  {name:<14} target {np.rad2deg(qt):9.3f}°  actual {np.rad2deg(qa):9.3f}°")
    return 0


def _stop(args: argparse.Namespace) -> int:
    """Exit 0 once the robot is stopped: the PLC acknowledged the STOP, or it is faulted (a fault has
    stopped the robot already; nothing is written and the fault is printed); 4 when the PLC is
    unreachable or does not acknowledge."""
    with _plc_client(args) as plc:
        fb = plc.stop(timeout_s=args.timeout)
    out = fb.as_dict()
    if args.json:
        json.dump({"stopped": True, **out}, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    how = f"already stopped by its fault: {fb.fault_text}" if out["fault"] else f"stop acknowledged (ack {fb.ack_seq})"
    print(f"robot stopped and holding; {plc.where} {how}, state {out['state']}")
    return 0
