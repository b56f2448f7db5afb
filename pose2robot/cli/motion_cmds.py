"""Motion commands (docs/motion.md): ``bvh-send``, ``stream``, ``record``, ``fit``, ``optimise``, ``play``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from pose2robot.cli.backend_arg import add_backend_argument
from pose2robot.errors import InvalidInput
from pose2robot.robots import ROBOTS

_LINK_EXIT = (
    "  4  robot link: the robot's controller (YuMi's PLC, InMoov's / NAO's robot PC) is unreachable,\n"
    "     did not acknowledge or is faulted"
)
DESCRIPTIONS = {
    "bvh-send": """\
Play a motion-capture take (a BVH file) over TCP in the BVH line protocol (docs/motion.md), frame by
frame at the file's frame rate, as a live motion-capture system would send it: the sender side of
`pose2robot stream --listen` (paper 000).

exit codes:
  0  sent
  2  bad input (the file is not a readable BVH take, --to is not HOST:PORT), or the receiver is
     unreachable or closed the connection""",
    "stream": f"""\
Live teaching: every frame of the source (a BVH file, a live BVH stream, or a video) is mapped onto the
robot twin (--robot yumi|inmoov|nao, docs/robots.md), filtered, and turned into jerk-limited motion within
that robot's speed, acceleration and joint limits; with --plc (= --robot-address) the motion is streamed to
the robot's controller (YuMi: the PLC over Modbus TCP; InMoov / NAO: the robot PC's line protocol), without
it the pipeline runs without a robot. Prints a summary (frames, latency, missed deadlines, lost frames).

exit codes:
  0  the source ended (or Ctrl-C) and the robot holds
  2  bad input (a file, --listen or --plc is wrong), or the BVH stream failed
  3  video: no person found
{_LINK_EXIT}""",
    "record": """\
Record a demonstration: the robot joint angles over time (a time series JSON naming its robot) that the
source's motion maps to, at a reduced teaching speed (--teach-speed of the joint limits). `pose2robot fit`
reads it.

exit codes:
  0  recorded
  2  bad input: a file or option is wrong, or the window is empty
  3  video: no person found""",
    "fit": """\
Fit one polynomial time function per joint to a recorded demonstration (paper 002), choosing each order
from --orders by held-out error; writes the time functions as JSON (with the demonstration's robot) and
prints the fit errors per joint.

exit codes:
  0  fitted
  2  bad input: the demonstration is unreadable, too short, for another robot than --robot, or --orders
     is wrong""",
    "optimise": """\
Make a taught motion faster: shorten its execution time within the robot's speed and acceleration limits
(the time function's robot) by (a) paper 002's Algorithm 1, (b) our optimiser and (c) time-optimal path
parametrisation (TOPP). Writes a report JSON with each method's trajectory (`pose2robot play` plays one)
and prints their times.

exit codes:
  0  optimised
  2  bad input: the time function JSON is unreadable or for another robot than --robot, or an option is
     out of range""",
    "play": f"""\
Play one trajectory of an optimise report on the robot: stream its joint targets to the robot's
controller (the report's robot: YuMi's PLC, InMoov's / NAO's robot PC) at the report's time step and time
the execution; prints how long it took and how far the robot ended from the trajectory's end.

exit codes:
  0  played, and the robot ended within 0.05 rad of the trajectory's end
  2  bad input: not an optimise report with that --method, or a report for another robot than --robot
{_LINK_EXIT}, or the robot ended farther than 0.05 rad from the end""",
}


def register(sub: argparse._SubParsersAction) -> None:
    send = sub.add_parser("bvh-send", description=DESCRIPTIONS["bvh-send"])
    send.add_argument("file", type=Path, help=".bvh or .bvh.gz")
    send.add_argument("--to", required=True, help="HOST:PORT of the receiver (pose2robot stream --listen)")
    send.add_argument("--rate", type=float, default=None, help="frames per second (default: the file's)")
    send.add_argument("--duration", type=float, default=None, help="loop the take for this many seconds")
    send.set_defaults(func=_bvh_send)

    stream = sub.add_parser("stream", description=DESCRIPTIONS["stream"])
    _source_args(stream)
    _robot_arg(stream, "yumi")
    _address_arg(stream, "omit: run the pipeline without a robot")
    stream.add_argument("--unit-id", type=int, default=1, help="Modbus unit id of the YuMi's PLC (default 1)")
    stream.add_argument("--json", action="store_true", help="print the summary as JSON")
    stream.add_argument("--serial", action="store_true", help="one thread: map, send, wait for the ack per frame")
    stream.set_defaults(func=_stream)

    rec = sub.add_parser("record", description=DESCRIPTIONS["record"])
    _source_args(rec)
    _robot_arg(rec, "yumi")
    rec.add_argument("--out", required=True, type=Path, help="demonstration JSON to write")
    rec.add_argument("--start", type=float, default=0.0, help="window start, s of the source's time")
    rec.add_argument("--end", type=float, default=None, help="window end, s (default: the whole source)")
    rec.add_argument("--teach-speed", type=float, default=0.5, help="fraction of the joint limits while teaching")
    rec.set_defaults(func=_record)

    fit = sub.add_parser("fit", description=DESCRIPTIONS["fit"])
    fit.add_argument("demo", type=Path, help="demonstration JSON (pose2robot record)")
    fit.add_argument("--out", required=True, type=Path, help="time function JSON to write")
    _robot_arg(fit, None)
    fit.add_argument("--orders", default="9-13", help="candidate orders, e.g. 9-13 (widened if the data say so)")
    fit.add_argument("--json", action="store_true", help="print the fit report as JSON")
    fit.set_defaults(func=_fit)

    opt = sub.add_parser("optimise", description=DESCRIPTIONS["optimise"])
    opt.add_argument("timefn", type=Path, help="time function JSON (pose2robot fit)")
    opt.add_argument("--out", required=True, type=Path, help="report JSON (with the optimised reference)")
    _robot_arg(opt, None)
    opt.add_argument("--budget", type=int, default=600, help="evaluations for (b) (default 600)")
    opt.add_argument("--outer", type=int, default=300, help="Algorithm 1 outer iterations (default 300)")
    opt.add_argument("--inner", type=int, default=20, help="Algorithm 1 inner evaluations (default 20)")
    opt.add_argument("--sigma", type=float, default=1e-3, help="Algorithm 1 relative coefficient noise")
    opt.add_argument("--skip-a", action="store_true", help="do not run Algorithm 1 (slow: 6000 evaluations)")
    opt.add_argument("--plots", type=Path, default=None, help="folder for the matplotlib figures")
    opt.add_argument("--seed", type=int, default=0, help="random seed of (a) and (b) (default 0)")
    opt.set_defaults(func=_optimise)

    play = sub.add_parser("play", description=DESCRIPTIONS["play"])
    play.add_argument("report", type=Path, help="report JSON of pose2robot optimise")
    _robot_arg(play, None)
    _address_arg(play, None)
    play.add_argument("--unit-id", type=int, default=1, help="Modbus unit id of the YuMi's PLC (default 1)")
    play.add_argument(
        "--method",
        choices=["ours", "topp", "algorithm1", "taught"],
        default="ours",
        help="which trajectory of the report to play (default ours)",
    )
    play.set_defaults(func=_play)


def _source_args(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--bvh", type=Path, help="BVH file, replayed at its own frame time")
    src.add_argument("--listen", help="HOST:PORT to receive a BVH stream on (pose2robot bvh-send)")
    src.add_argument("--video", type=Path, help="video file or image folder (vision stage, tracking)")
    p.add_argument("--fast", action="store_true", help="BVH file: do not wait for the frame times")
    p.add_argument("--no-tracking", action="store_true", help="video: run the person finder on every frame")
    add_backend_argument(p, extra_help=" (video)")
    p.add_argument("--fps", type=float, default=30.0, help="image folder frame rate (default 30)")
    p.add_argument("--mirror", action="store_true", help="operator faces the robot (left drives right)")
    p.add_argument(
        "--mapping",
        choices=["bezier", "euler"],
        default=None,
        help="YuMi only: bezier (default): twin + Bezier mapping (paper 001); euler: direct Euler-angle mapping "
        "(paper 000). InMoov and NAO use their profile's mapping (docs/robots.md)",
    )


def _robot_arg(p: argparse.ArgumentParser, default: str | None) -> None:
    if default is None:
        what = "default: the robot the file names; a different --robot is refused"
    else:
        what = f"default {default}"
    p.add_argument("--robot", choices=ROBOTS, default=default, help=f"robot profile ({what}; docs/robots.md)")


def _address_arg(p: argparse.ArgumentParser, omitted: str | None) -> None:
    text = "HOST:PORT of the robot's controller: YuMi's PLC, InMoov's / NAO's robot PC (as `pose2robot run`)"
    p.add_argument(
        "--plc",
        "--robot-address",
        dest="plc",
        required=omitted is None,
        metavar="HOST:PORT",
        help=f"{text}; {omitted}" if omitted else text,
    )


def _host_port(text: str, flag: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise InvalidInput(f"{flag} must be HOST:PORT, e.g. 127.0.0.1:7001; got {text!r}")
    return host, int(port)


def _open_source(args: argparse.Namespace):  # noqa: ANN202 - a sequences FrameSource
    if args.bvh is not None:
        from pose2robot.sequences.bvh_stream import BvhFileSource

        return BvhFileSource(args.bvh, realtime=not args.fast)
    if args.listen is not None:
        from pose2robot.sequences.bvh_stream import BvhStreamSource

        host, port = _host_port(args.listen, "--listen")
        source = BvhStreamSource(host, port)
        print(f"listening for a BVH stream on {host}:{source.port}", file=sys.stderr, flush=True)
        return source
    from pose2robot.sequences.video import VideoSource
    from pose2robot.vision.estimator import make_estimator

    return VideoSource(args.video, make_estimator(args.backend), fps=args.fps, tracking=not args.no_tracking)


def _mapper(args: argparse.Namespace, q_initial: np.ndarray | None = None):  # noqa: ANN202
    from pose2robot.motion.robot_mapping import sequence_mapper

    if args.robot != "yumi" and args.mapping is not None:
        raise InvalidInput(
            f"--mapping chooses the YuMi's mapping; the {args.robot} uses its profile's mapping "
            "(InMoov: paper 000's Euler mapping, NAO: arm aiming; docs/robots.md): drop --mapping"
        )
    return sequence_mapper(args.robot, mirror=args.mirror, mode=args.mapping, q_initial_rad=q_initial)


def _bar(desc: str, total: int | None = None):  # noqa: ANN202
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="frame", file=sys.stderr, leave=False)


def _bvh_send(args: argparse.Namespace) -> int:
    from pose2robot.sequences.bvh_stream import send_bvh

    host, port = _host_port(args.to, "--to")
    report = send_bvh(args.file, host, port, rate_hz=args.rate, duration_s=args.duration, progress=True)
    print(f"sent {report.sent} frames in {report.duration_s:.2f} s ({report.late} more than a period late)")
    return 0


def _connect(args: argparse.Namespace, robot: str):  # noqa: ANN202 - a live.PlcSink or live.LinkSink
    """The robot's sink on ``--plc``: YuMi's PLC client, or the InMoov / NAO robot PC's line client."""
    import contextlib
    import logging

    from pose2robot.cli.plc_cmds import parse_host_port
    from pose2robot.motion.live import LinkSink, PlcSink

    host, port = parse_host_port(args.plc)

    @contextlib.contextmanager
    def connected():  # noqa: ANN202
        if robot == "yumi":
            from pose2robot.plc.client import PlcClient
            from pose2robot.plc.registers import RegisterMap

            if not args.verbose:
                logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
            with PlcClient(host, port, register_map=RegisterMap(unit_id=args.unit_id)) as client:
                yield PlcSink(client)
        else:
            from pose2robot.robots import get_profile

            with get_profile(robot).client(host, port) as client:
                yield LinkSink(client)

    return connected()


def _stream(args: argparse.Namespace) -> int:
    from pose2robot.motion.limits import motion_limits
    from pose2robot.motion.live import NullSink, run_live, run_live_pipelined

    loop = run_live if args.serial else run_live_pipelined
    limits = motion_limits(args.robot)
    _mapper(args)  # a wrong --mapping is refused before the source or the robot is opened
    with _open_source(args) as source:
        bar = _bar("stream")
        on_frame = lambda _f, _q: bar.update(1)  # noqa: E731
        if args.plc:
            with _connect(args, args.robot) as sink:
                q0 = sink.q_actual_rad()
                result = loop(source, lambda: source.frame_time_s, _mapper(args, q0), sink, q0, limits,
                              on_frame=on_frame)  # fmt: skip
                step_limited = int(sink.step_limited)  # commands sent step-limited toward a far target
        else:
            step_limited = 0
            q0 = _home(args.robot)
            result = loop(source, lambda: source.frame_time_s, _mapper(args, None), NullSink(), q0, limits,
                          on_frame=on_frame)  # fmt: skip
        bar.close()
        summary = {**result.summary(), "step_limited": step_limited}
        stats = getattr(source, "stats", None)
        if stats is not None:
            summary["lost_frames"] = max(summary["lost_frames"], stats.lost)
    if args.robot != "yumi":
        summary = {"robot": args.robot, **summary}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(", ".join(f"{k} {v}" for k, v in summary.items()))
    return 0


def _home(robot: str) -> np.ndarray:
    if robot == "yumi":
        return np.zeros(14)
    from pose2robot.robots import get_profile

    return np.array(get_profile(robot).home_rad, dtype=float)


def _record(args: argparse.Namespace) -> int:
    from pose2robot.motion.limits import motion_limits
    from pose2robot.motion.record import record

    mapper = _mapper(args)
    with _open_source(args) as source:
        bar = _bar("record")
        limits = motion_limits(args.robot).scaled(args.teach_speed)
        demo = record(source, lambda: source.frame_time_s, mapper, source=source.name, start_s=args.start,
                      end_s=args.end, limits=limits, on_frame=lambda _f: bar.update(1))  # fmt: skip
        bar.close()
    demo.save(args.out)
    robot = "" if demo.robot == "yumi" else f" ({demo.robot})"
    print(f"recorded {len(demo.t_s)} samples, {demo.duration_s:.2f} s{robot} -> {args.out}")
    return 0


def _parse_orders(text: str) -> range:
    lo, sep, hi = text.partition("-")
    if not lo.isdigit() or (sep and not hi.isdigit()) or (sep and int(hi) < int(lo)):
        raise InvalidInput(f"--orders must be N or N-M with N <= M, e.g. 9-13; got {text!r}")
    return range(int(lo), int(hi or lo) + 1)


def _fit(args: argparse.Namespace) -> int:
    from pose2robot.motion.demo import load_demonstration
    from pose2robot.motion.timefn import fit_time_function

    demo = load_demonstration(args.demo, robot=args.robot)
    tf, fits = fit_time_function(demo, _parse_orders(args.orders))
    _check_in_range(tf, args.demo)
    out = tf.to_json()
    out["fit"] = {
        n: {"order": f.order, "rms_deg": round(float(np.degrees(f.rms_rad)), 4),
            "max_deg": round(float(np.degrees(f.max_rad)), 4),
            "holdout_rms_deg": {str(k): round(float(np.degrees(v)), 4) for k, v in f.holdout_rms_rad.items()}}
        for n, f in zip(demo.joint_names, fits, strict=True)
    }  # fmt: skip
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    if args.json:
        print(json.dumps(out["fit"], indent=2))
    else:
        width = max(16, *map(len, demo.joint_names))
        for n, f in out["fit"].items():
            print(f"  {n:<{width}} order {f['order']:>2}  rms {f['rms_deg']:.3f}°  max {f['max_deg']:.3f}°")
    return 0


def _check_in_range(tf, demo: Path) -> None:  # noqa: ANN001 - motion.timefn.TimeFunction
    """Refuse a time function that leaves the robot's range between or at its samples (optimise would find
    every candidate infeasible): name the joint and say what to change."""
    from pose2robot.motion.limits import motion_limits

    limits = motion_limits(tf.robot)
    q = tf(np.linspace(tf.t0_s, tf.t1_s, 2001))
    over = np.maximum(limits.lower_rad - q, q - limits.upper_rad).max(axis=0)
    if np.any(over > 1e-9):
        j = int(np.argmax(over))
        raise InvalidInput(
            f"{demo}: the fitted time function leaves the {tf.robot} joint limits ({limits.joint_names[j]} by "
            f"{np.degrees(over[j]):.2f} deg; {int(np.sum(over > 1e-9))} joint(s)): the motion is too fast or "
            "sharp for these orders; try a shorter window (record --start/--end), a lower record --teach-speed "
            "or other --orders (default 9-13)"
        )


def _optimise(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pose2robot.motion.demo import resolve_robot
    from pose2robot.motion.limits import motion_limits
    from pose2robot.motion.optimise import DEFAULT_EXECUTION, algorithm1, ours, run_taught
    from pose2robot.motion.report import optimisation_report
    from pose2robot.motion.timefn import TimeFunction
    from pose2robot.motion.topp import time_optimal

    try:
        tf = TimeFunction.from_json(json.loads(args.timefn.read_text()))
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInput(f"cannot read time function {args.timefn}: {exc}") from None
    resolve_robot(tf.robot, args.robot, f"time function {args.timefn}")
    if args.budget < 20 or args.outer < 1 or args.inner < 1:
        raise InvalidInput("--budget must be >= 20 and --outer/--inner >= 1")
    limits = motion_limits(tf.robot)
    q_taught, ex = run_taught(tf, DEFAULT_EXECUTION, limits)
    t_taught = float(ex.time_s[0])
    results = {}
    with tqdm(total=args.budget, desc="(b) ours", unit="eval", file=sys.stderr, leave=False) as bar:
        results["ours"] = ours(tf, t_taught, budget=args.budget, seed=args.seed, limits=limits,
                               progress=lambda n: bar.update(n - bar.n))  # fmt: skip
    if not args.skip_a:
        with tqdm(total=args.outer, desc="(a) algorithm 1", unit="iter", file=sys.stderr, leave=False) as bar:
            results["algorithm1"] = algorithm1(tf, t_taught, outer=args.outer, inner=args.inner, sigma_rel=args.sigma,
                                               seed=args.seed, limits=limits,
                                               progress=lambda _j: bar.update(1))  # fmt: skip
    topp = time_optimal(tf, DEFAULT_EXECUTION.dt_s, limits)
    report = optimisation_report(tf, q_taught, ex, results, topp, args.plots, limits)
    args.out.write_text(json.dumps(report) + "\n")
    for name, row in report["summary"].items():
        print(f"  {name:<11} {row['time_s']:8.3f} s  {row.get('shortening_pct', 0):6.1f} %  "
              f"evaluations {row.get('evaluations', '-')}")  # fmt: skip
    return 0


def _play(args: argparse.Namespace) -> int:
    from pose2robot.motion.demo import resolve_robot, robot_joint_names
    from pose2robot.motion.limits import motion_limits
    from pose2robot.motion.play import play_reference

    try:
        report = json.loads(args.report.read_text())
        q_ref = np.array(report["references"][args.method]["q_rad"], dtype=float)
        dt = float(report["dt_s"])
        robot = str(report.get("robot", "yumi"))  # a report without a robot is a YuMi report
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise InvalidInput(f"{args.report}: not an optimise report with a {args.method!r} reference ({exc})") from None
    names = robot_joint_names(robot)
    robot = resolve_robot(robot, args.robot, f"optimise report {args.report}")
    if q_ref.ndim != 2 or q_ref.shape[1] != len(names) or not dt > 0:
        raise InvalidInput(
            f"{args.report}: the {args.method!r} reference must be rows of {len(names)} {robot} joints (rad) "
            f"and dt_s > 0; got {q_ref.shape}, dt_s {dt}"
        )
    limits = motion_limits(robot)
    with _connect(args, robot) as sink:
        t0 = time.perf_counter()
        result = play_reference(sink, q_ref, dt, limits=limits)
        if result["final_error_rad"] > 0.05:
            raise sink.timeout_error(f"robot ended {result['final_error_rad']:.3f} rad from the trajectory's end")
    print(f"played {len(q_ref)} targets in {time.perf_counter() - t0:.3f} s; {json.dumps(result)}")
    return 0
