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
import time
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.plc.client import PlcClient
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.plc.motion import checked_targets
from pose2robot.plc.registers import FaultCode, RegisterMap
from pose2robot.plc.safety import SafetyConfig
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

log = logging.getLogger(__name__)


PLC_SIM_DESCRIPTION = """\
Run a simulated robot cell on this computer: a PLC that speaks Modbus TCP (the register map of
docs/plc.md) with a simulated YuMi behind it that moves at ABB's axis speeds (or --speed-scale of them).
The PLC checks every command as the real one would (joint limits, step limit, CRC, heartbeat watchdog)
and latches a fault on a bad one. Use it to try `send`, `stop`, `reset`, `run`, `serve` and `play`
without hardware: it listens on 127.0.0.1:5020 by default, the port the other commands use by default.
Runs until Ctrl-C or SIGTERM.

exit codes:
  0  stopped with Ctrl-C / SIGTERM
  2  bad option (e.g. the port is in use or not allowed)"""

SEND_DESCRIPTION = """\
Send one set of YuMi joint targets (14 joints, radians) to the PLC, wait until the PLC has acknowledged
it and, unless --no-wait, until the robot has arrived; then print the targets and the robot's actual
joint angles as the PLC reports them. The targets are checked against ABB's joint limits before anything
is sent. FILE is {"joints": {urdf_joint_name: radians}} (examples/yumi_joints.json) or the JSON that
`pose2robot map --json` prints.

exit codes:
  0  delivered (and at the target, unless --no-wait)
  2  bad input: the joints file is unreadable, a joint is missing or unknown, or outside its limits
  4  robot link: the PLC is unreachable, did not acknowledge, is faulted (--reset clears a latched fault)
     or the robot did not arrive in time"""

STOP_DESCRIPTION = """\
Controlled stop: the PLC discards its current target and the robot decelerates and holds where it is (it
stays powered and can take the next command). A faulted PLC has already stopped the robot; then nothing is
written and the fault is printed.

exit codes:
  0  the robot is stopped (stop acknowledged, or already stopped by a fault)
  2  bad option (e.g. --plc is not HOST:PORT)
  4  the PLC is unreachable or did not acknowledge the stop"""

RESET_DESCRIPTION = """\
Clear a latched PLC fault (docs/plc.md lists the fault codes) once its cause is fixed. The robot does not
move: the PLC takes the robot's actual position as its target. A PLC without a fault is left as it is.

exit codes:
  0  the PLC is not faulted (any more)
  2  bad option (e.g. --plc is not HOST:PORT)
  4  the PLC is unreachable, did not acknowledge, or is still faulted (the cause persists)"""

#: Where the PLC listens by default: the simulated PLC's port (a real cell's PLC usually listens on 502).
DEFAULT_PLC_PORT = 5020
DEFAULT_PLC = f"127.0.0.1:{DEFAULT_PLC_PORT}"


def register(sub: argparse._SubParsersAction) -> None:
    sim = sub.add_parser("plc-sim", description=PLC_SIM_DESCRIPTION)
    sim.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    sim.add_argument("--port", type=int, default=DEFAULT_PLC_PORT, help="TCP port, 0 = any free one (default 5020)")
    sim.add_argument("--unit-id", type=int, default=1, help="Modbus unit id (default 1)")
    sim.add_argument("--scan-ms", type=float, default=4.0, help="PLC scan cycle in ms (default 4)")
    sim.add_argument(
        "--step-limit-deg",
        type=float,
        default=30.0,
        help="largest |target - actual| one command may ask for, per joint (default 30°)",
    )
    sim.add_argument(
        "--watchdog-hold-ms",
        type=float,
        default=200.0,
        help="the robot holds when the PC heartbeat is older than this (default 200 ms)",
    )
    sim.add_argument(
        "--watchdog-fault-ms",
        type=float,
        default=1000.0,
        help="the PLC faults when the PC heartbeat is older than this (default 1000 ms)",
    )
    sim.add_argument(
        "--speed-scale",
        type=float,
        default=1.0,
        help="speed override, fraction 0.001..1 of ABB's max axis speeds (published in IR32)",
    )
    inj = sim.add_argument_group("fault injection (for testing the PC side)")
    inj.add_argument("--ack-delay-ms", type=float, default=0.0, help="acknowledge each new command this late")
    inj.add_argument("--never-ack", action="store_true", help="never acknowledge a command")
    inj.add_argument("--reject", choices=[c.name for c in FaultCode if c], help="fault on every enable command")
    inj.add_argument("--stall-heartbeat", action="store_true", help="freeze the PLC heartbeat (IR30)")
    sim.set_defaults(func=_plc_sim)

    send = sub.add_parser("send", description=SEND_DESCRIPTION)
    send.add_argument(
        "--joints",
        required=True,
        type=Path,
        metavar="FILE",
        help='JSON {"joints": {urdf_joint_name: radians}} or the output of `map --json`',
    )
    _link_args(send, ack_timeout=None)
    send.add_argument("--reset", action="store_true", help="clear a latched PLC fault before sending")
    send.add_argument("--no-wait", action="store_true", help="return once the PLC acknowledged, not at the target")
    send.add_argument("--json", action="store_true", help="print the result as JSON")
    send.set_defaults(func=_send)

    stop = sub.add_parser("stop", description=STOP_DESCRIPTION)
    _link_args(stop, ack_timeout=0.5)
    stop.add_argument("--json", action="store_true", help="print the read-back as JSON")
    stop.set_defaults(func=_stop)

    reset = sub.add_parser("reset", description=RESET_DESCRIPTION)
    _link_args(reset, ack_timeout=0.5)
    reset.add_argument("--json", action="store_true", help="print the read-back as JSON")
    reset.set_defaults(func=_reset)


def _link_args(p: argparse.ArgumentParser, ack_timeout: float | None) -> None:
    """--plc, --unit-id, --timeout and --connect-timeout of the commands that talk to the PLC."""
    p.add_argument(
        "--plc",
        default=DEFAULT_PLC,
        metavar="HOST:PORT",
        help=f"the PLC's Modbus TCP server (default {DEFAULT_PLC}, where `pose2robot plc-sim` listens)",
    )
    p.add_argument("--unit-id", type=int, default=1, help="Modbus unit id (default 1)")
    if ack_timeout is None:
        p.add_argument(
            "--timeout",
            type=float,
            default=None,
            help="seconds for the whole move (default: from the distance and the robot's reported speed)",
        )
    else:
        p.add_argument(
            "--timeout",
            type=float,
            default=ack_timeout,
            help=f"seconds to wait for the acknowledgement (default {ack_timeout:g})",
        )
    p.add_argument("--connect-timeout", type=float, default=2.0, help="seconds to keep trying to connect (default 2)")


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
    checked_targets(q, SafetyConfig())  # bad values and limits fail before any connection
    log.info("send: joints file %s read and checked", args.joints)
    started = time.perf_counter()
    with _plc_client(args) as plc:
        log.info("send: connected to %s in %.2f s", plc.where, time.perf_counter() - started)
        if args.reset:
            plc.reset()
            log.info("send: fault reset")
        result = plc.move_to(q, timeout_s=args.timeout, wait=not args.no_wait)
    log.info(
        "send: delivered cmd_seq %d, %s after %.2f s", result.cmd_seq, result.state.name, time.perf_counter() - started
    )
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


def _reset(args: argparse.Namespace) -> int:
    """Exit 0 once the PLC is not faulted; a PLC without a fault is only read."""
    with _plc_client(args) as plc:
        before = plc.read_feedback()
        fb = plc.reset(timeout_s=args.timeout) if before.faulted else before
    out = fb.as_dict()
    if args.json:
        json.dump({"was_faulted": bool(before.faulted), **out}, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    how = f"fault cleared ({before.fault_text})" if before.faulted else "no fault to clear"
    print(f"{plc.where}: {how}; state {out['state']}")
    return 0
