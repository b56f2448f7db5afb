"""Motion benchmarks (docs/motion.md): live BVH -> PLC emulator, per-frame mapping time, stability, time-function
fit and execution-time optimisation. Measured, not asserted; prints one JSON object.

    python scripts/bench_motion.py --mocap ../shared/data/mocap --part live --seconds 60
    python scripts/bench_motion.py --mocap ../shared/data/mocap --part mapping --every 20
    python scripts/bench_motion.py --mocap ../shared/data/mocap --part compare --every 20
    python scripts/bench_motion.py --mocap ../shared/data/mocap --part video
    python scripts/bench_motion.py --mocap ../shared/data/mocap --part optimise --outer 30 --plots out/

The live part runs the PLC emulator (``pose2robot plc-sim``) and the sender (``pose2robot bvh-send``) as
separate processes, as in a cell (the PLC and the mocap PC are separate devices), so neither shares the
receiver's interpreter lock. Run it under ``chrt -f 10`` to give the three processes real-time priority, as
a cell's control PC would (the figures are printed with the load and the scheduling policy).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pose2robot.sequences.mocap import load_mocap
from pose2robot.sequences.temporal import SequenceMapper, TemporalConfig
from pose2robot.twins.yumi.joints import MAX_SPEED_RAD_S

DEMOS = (  # (file, start s, end s): the five demonstrations of docs/motion.md
    ("bandai_namco_ds1/dataset-1_slash_normal_001.bvh.gz", 0.0, 4.0),  # throwing-like arm swing
    ("bandai_namco_ds2_subset/dataset-2_wave-right-hand_normal_001.bvh.gz", 0.0, 4.0),
    ("bandai_namco_ds2_subset/dataset-2_raise-up-both-hands_elderly_001.bvh.gz", 0.0, 4.0),
    ("bandai_namco_ds1/dataset-1_bye_old_001.bvh.gz", 0.0, 4.0),
    ("bandai_namco_ds1/dataset-1_punch_normal_001.bvh.gz", 0.0, 4.0),
)


def _pct(a: list[float] | np.ndarray, q: float) -> float:
    return round(float(np.percentile(np.asarray(a) * 1e3, q)), 3)


def _machine() -> dict:
    """Load and scheduling of this run (the figures depend on both on a shared machine)."""
    policy = os.sched_getscheduler(0)
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}
    return {"loadavg_1_5_15": [round(x, 2) for x in os.getloadavg()], "cpus": os.cpu_count(),
            "scheduler": names.get(policy, str(policy)), "nice": os.nice(0)}  # fmt: skip


def bench_live(mocap: Path, seconds: float, rate: float, serial: bool) -> dict:
    from pose2robot.motion.live import PlcSink, run_live, run_live_pipelined
    from pose2robot.plc.client import PlcClient
    from pose2robot.sequences.bvh_stream import BvhStreamSource

    take = mocap / "bandai_namco_ds2_subset/dataset-2_wave-right-hand_normal_001.bvh.gz"
    env = dict(os.environ)
    sim = subprocess.Popen([sys.executable, "-m", "pose2robot", "plc-sim", "--port", "0"], stdout=subprocess.PIPE,
                           text=True, env=env)  # fmt: skip
    try:
        port = int(sim.stdout.readline().split()[3].rsplit(":", 1)[1])
        with BvhStreamSource("127.0.0.1", 0) as source, PlcClient("127.0.0.1", port) as client:
            sender = subprocess.Popen([sys.executable, "-m", "pose2robot", "bvh-send", str(take), "--to",
                                       f"127.0.0.1:{source.port}", "--rate", str(rate), "--duration", str(seconds)],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)  # fmt: skip
            q0 = client.read_feedback().q_actual_rad
            before = _machine()
            loop = run_live if serial else run_live_pipelined
            result = loop(source, lambda: source.frame_time_s, SequenceMapper(q_initial_rad=q0),
                              PlcSink(client), q0)  # fmt: skip
            sender.wait(timeout=30)
            out = result.summary()
            out["lost_frames_by_counter"] = source.stats.lost
            out["sent_announced"] = source.stats.announced
            out["loop"] = "serial" if serial else "pipelined"
            out["machine_before"], out["machine_after"] = before, _machine()
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    return out


def bench_mapping(mocap: Path, every: int) -> dict:
    """Per-frame time of the sequence mapping (warm-started) on every ``every``-th training take — wall time
    and the thread's CPU time (the difference is the machine's load) — and the stability figures on the same
    takes: raw mapping vs filter vs filter + rate limit (the output), and the rate limit alone."""
    files = sorted(glob.glob(str(mocap / "*/*.bvh.gz")))[::every]
    times, cpu = [], []
    acc_raw, acc_filt, acc_out = [], [], []
    steps = {"raw": 0, "filtered": 0, "output": 0}
    lags_f, lags_o, lags_ol = [], [], []
    rate_limited = frames = 0
    load_before = os.getloadavg()
    for f in files:
        take = load_mocap(f)
        dt = 1.0 / take.fps
        m_raw = SequenceMapper(config=TemporalConfig(filter=None, speed_fraction=1.0))
        q_raw = []
        for p in take.positions_m:
            t0, c0 = time.perf_counter(), time.thread_time()
            step = m_raw.step(p, dt)
            cpu.append(time.thread_time() - c0)
            times.append(time.perf_counter() - t0)
            q_raw.append(step.q_map_rad)
        q_raw = np.array(q_raw)

        res = _replayed(q_raw, take.positions_m, dt, TemporalConfig())
        q_f = np.array([r.q_filtered_rad for r in res])
        q_o = np.array([r.q_rad for r in res])
        q_l = np.array([r.q_rad for r in _replayed(q_raw, take.positions_m, dt, TemporalConfig(filter=None))])
        rate_limited += sum(r.rate_limited for r in res)
        frames += len(res)
        lim = MAX_SPEED_RAD_S * dt + 1e-12
        for name, q in (("raw", q_raw), ("filtered", q_f), ("output", q_o)):
            steps[name] += int(np.sum(np.abs(np.diff(q, axis=0)) > lim))
        for store, q in ((acc_raw, q_raw), (acc_filt, q_f), (acc_out, q_o)):
            store.append(np.diff(q, 2, axis=0).ravel() / dt**2)
        lags_f.append(_lag(q_raw, q_f))
        lags_o.append(_lag(q_raw, q_o))
        lags_ol.append(_lag(q_l, q_o))
    rms = {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in
           (("raw", acc_raw), ("filtered", acc_filt), ("output", acc_out))}  # fmt: skip
    return {
        "takes": len(files), "frames": len(times), "map_ms_median": _pct(times, 50), "map_ms_p99": _pct(times, 99),
        "map_ms_max": _pct(times, 100), "map_cpu_ms_median": _pct(cpu, 50), "map_cpu_ms_p99": _pct(cpu, 99),
        "map_cpu_ms_max": _pct(cpu, 100), "note": "includes unreachable poses (refined from the seed)",
        "steps_above_vmax_dt": steps, "rms_acc_rad_s2": {k: round(v, 2) for k, v in rms.items()},
        "acc_reduction": {k: round(rms["raw"] / rms[k], 2) for k in ("filtered", "output")},
        "lag_frames_filter": {"median": float(np.median(lags_f)), "max": int(max(lags_f))},
        "lag_frames_output": {"median": float(np.median(lags_o)), "max": int(max(lags_o)), "per_take": lags_o},
        "lag_frames_output_vs_rate_limit_alone": {"median": float(np.median(lags_ol)), "max": int(max(lags_ol))},
        "rate_limited_frames": {"count": rate_limited, "of": frames},
        "machine_before": {"loadavg_1_5_15": [round(x, 2) for x in load_before]}, "machine_after": _machine(),
    }  # fmt: skip


def _replayed(q_raw: np.ndarray, positions: np.ndarray, dt: float, config: TemporalConfig) -> list:
    """The same mapped joints through the temporal stages of ``config``."""
    it = iter(q_raw)
    m = SequenceMapper(lambda p, s: next(it), config)
    return [m.step(p, dt) for p in positions]


def bench_compare(mocap: Path, every: int) -> dict:
    """The twin + Bezier mapping (paper 001; as a sequence, warm-started, and stateless per frame) and paper
    000's direct Euler mapping on the same takes, frame by frame: arm direction error (largest of the four arm
    segments, deg) and frames with a joint at a limit."""
    from pose2robot.mapping.arm_error import segment_errors_deg
    from pose2robot.mapping.retarget import MappingConfig, map_joints
    from pose2robot.mapping.yumi_euler import map_euler

    files = sorted(glob.glob(str(mocap / "*/*.bvh.gz")))[::every]
    err: dict[str, list[float]] = {"bezier": [], "bezier_stateless": [], "euler": []}
    hits = dict.fromkeys(err, 0)
    frames = 0
    for f in files:
        take = load_mocap(f)
        seed = None
        for p in take.positions_m:
            q_b, sat_b = map_joints(p, MappingConfig(), seed)
            seed = q_b
            q_s, sat_s = map_joints(p, MappingConfig())  # no seed: closed form or refined to convergence
            q_e, sat_e = map_euler(p)
            for name, q, sat in (("bezier", q_b, sat_b), ("bezier_stateless", q_s, sat_s), ("euler", q_e, sat_e)):
                err[name].append(float(segment_errors_deg(p, q).max()))
                hits[name] += bool(sat)
            frames += 1
    return {"takes": len(files), "frames": frames, **{
        name: {"arm_direction_error_deg": {"median": round(float(np.median(e)), 2),
                                           "p90": round(float(np.percentile(e, 90)), 2),
                                           "p99": round(float(np.percentile(e, 99)), 2), "max": round(max(e), 2)},
               "frames_with_a_joint_at_a_limit": hits[name]}
        for name, e in err.items()}}  # fmt: skip


def bench_video(mocap: Path, frames: int, repeats: int) -> dict:
    """Frames per second of the video source (decode + vision stage) with tracking and with the person
    finder on every frame, on a 30 fps clip rendered by the synthetic renderer (one mocap take, the same
    person, camera and background in every frame, 256 x 256 px), one estimator thread; interleaved runs."""
    import tempfile

    import cv2

    from pose2robot.sequences.video import VideoSource
    from pose2robot.vision.estimator import make_estimator
    from pose2robot.vision.synth.generate import SynthConfig, render_sample

    take = load_mocap(mocap / "bandai_namco_ds2_subset/dataset-2_wave-right-hand_normal_001.bvh.gz")
    cfg = SynthConfig(size=256, p_real_background=0.0, p_occluder=0.0, p_frontal=1.0, distance_m=(3.0, 3.0),
                      fill=(0.65, 0.65), roll_deg=0.0, target_jitter_m=0.0)  # fmt: skip
    step = max(1, int(round(take.fps / 30)))
    clip = Path(tempfile.mkdtemp()) / "clip.mp4"
    writer = cv2.VideoWriter(str(clip), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (256, 256))
    for k in range(0, min(frames * step, len(take)), step):
        sample = render_sample(np.random.default_rng(7), cfg, take.positions_m[k])  # same draws every frame
        writer.write(cv2.cvtColor(sample.image, cv2.COLOR_RGB2BGR))
    writer.release()
    runs: dict[str, list] = {"tracking": [], "finder_every_frame": []}
    with make_estimator(threads=1) as est:
        for _ in VideoSource(clip, est, tracking=False):  # warm-up
            pass
        for tracking in (True, False) * repeats:
            src = VideoSource(clip, est, tracking=tracking)
            t0 = time.perf_counter()
            n = sum(1 for _ in src)
            runs["tracking" if tracking else "finder_every_frame"].append(
                {"fps": round(n / (time.perf_counter() - t0), 1), "finder_runs": src.finder_runs,
                 "no_person": src.no_person, "frames": n})  # fmt: skip
    return {**{k: {"fps_median": float(np.median([r["fps"] for r in v])), "runs": v} for k, v in runs.items()},
            "clip": "256x256, 30 fps, synthetic (pose2robot.vision.synth)", "machine": _machine()}  # fmt: skip


def _lag(ref: np.ndarray, y: np.ndarray, max_shift: int = 10) -> int:
    errs = [np.sqrt(np.mean((y[k:] - ref[: len(ref) - k]) ** 2)) for k in range(min(max_shift, len(ref) - 1))]
    return int(np.argmin(errs))


def bench_optimise(
    mocap: Path, outer: int, budget: int, teach_speed: float, plots: Path | None, only: list[int] | None = None
) -> dict:
    from pose2robot.motion.limits import YUMI_LIMITS
    from pose2robot.motion.optimise import algorithm1, ours, run_taught
    from pose2robot.motion.record import record
    from pose2robot.motion.report import optimisation_report
    from pose2robot.motion.timefn import fit_time_function
    from pose2robot.motion.topp import time_optimal
    from pose2robot.sequences.bvh_stream import BvhFileSource

    out = {}
    for i, (file, start, end) in enumerate(DEMOS):
        if only is not None and i not in only:
            continue
        src = BvhFileSource(mocap / file, realtime=False)
        demo = record(src, lambda s=src: s.frame_time_s, SequenceMapper(), start_s=start, end_s=end,
                      limits=YUMI_LIMITS.scaled(teach_speed))  # fmt: skip
        tf, fits = fit_time_function(demo)
        q_taught, ex = run_taught(tf)
        t0 = float(ex.time_s[0])
        t = time.perf_counter()
        b = ours(tf, t0, budget=budget)
        tb = time.perf_counter() - t
        t = time.perf_counter()
        a = algorithm1(tf, t0, outer=outer) if outer > 0 else None
        ta = time.perf_counter() - t
        c = time_optimal(tf, 0.004)
        name = Path(file).name.removesuffix(".bvh.gz")
        methods = {"ours": b} if a is None else {"ours": b, "algorithm1": a}
        rep = optimisation_report(tf, q_taught, ex, methods, c,
                                  None if plots is None else plots / name)  # fmt: skip
        moving = [f for f in fits if f.max_rad > 0]
        out[name] = {
            "samples": len(demo.t_s), "duration_s": round(demo.duration_s, 3),
            "fit_rms_deg": [round(float(np.degrees(f.rms_rad)), 3) for f in fits],
            "fit_orders": [f.order for f in fits], "moving_joints": len(moving),
            "summary": rep["summary"], "cpu_s": {"ours": round(tb, 1), "algorithm1": round(ta, 1)},
        }  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mocap", type=Path, required=True)
    ap.add_argument("--part", choices=["live", "mapping", "compare", "video", "optimise"], required=True)
    ap.add_argument("--frames", type=int, default=90, help="video: clip length in frames")
    ap.add_argument("--repeats", type=int, default=4, help="video: interleaved runs per mode")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=120.0)
    ap.add_argument("--serial", action="store_true", help="live: the serial loop instead of the pipeline")
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--outer", type=int, default=300)
    ap.add_argument("--budget", type=int, default=600)
    ap.add_argument("--teach-speed", type=float, default=0.3)
    ap.add_argument("--plots", type=Path, default=None)
    ap.add_argument("--demos", default=None, help="optimise: comma-separated demo indices 0-4 (default all)")
    args = ap.parse_args()
    if args.part == "live":
        result = bench_live(args.mocap, args.seconds, args.rate, args.serial)
    elif args.part == "mapping":
        result = bench_mapping(args.mocap, args.every)
    elif args.part == "compare":
        result = bench_compare(args.mocap, args.every)
    elif args.part == "video":
        result = bench_video(args.mocap, args.frames, args.repeats)
    else:
        only = None if args.demos is None else [int(x) for x in args.demos.split(",")]
        result = bench_optimise(args.mocap, args.outer, args.budget, args.teach_speed, args.plots, only)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
