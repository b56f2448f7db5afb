"""Wall time and peak memory of whole ``pose2robot`` processes, hyperfine-style (median of N runs).

    python scripts/bench_startup.py [--runs 5] [--tree DIR] [--only help,map,...] [--json OUT]

Each case is one command line, run ``--warmup`` times unmeasured (so the OS file cache and the
frozen-module cache of ``estimate`` are warm, as they are for a user's second command) and then
``--runs`` times. The report gives the median, min and max wall time in seconds, the median CPU time
(user + system) and the peak resident memory (MiB, the largest of the runs), both from ``wait4``'s
rusage. ``--tree`` runs the code of another checkout (``PYTHONPATH=DIR`` and that working folder, e.g.
an export of the main branch for a before/after comparison).

Targets (issue 13): ``--help`` <= 1 s, ``map`` <= 1.5 s, ``estimate`` on one photo <= 4 s on the
project's 2-core machine when it is quiet. The 1-minute load average is printed beside the figures: on
a shared machine they scale with it.

Cases: ``help`` (``pose2robot --help``), ``map`` (the example skeleton), ``estimate`` (the example
photo), ``map2000`` (2,000 JSON lines: the CMU test skeletons 20 times; at most 3 runs, no warm-up).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CMU = REPO / "tests" / "data" / "mocap_skeletons_cmu.jsonl"


@dataclass(frozen=True)
class Timing:
    case: str
    argv: list[str]
    median_s: float
    min_s: float
    max_s: float
    peak_rss_mib: float
    median_cpu_s: float  # user + system CPU of the process: less sensitive to the load than wall time
    runs: int


def _cases(scratch: Path) -> dict[str, list[str]]:
    many = scratch / "poses2000.jsonl"
    lines = CMU.read_text().splitlines()
    many.write_text("\n".join((lines * (2000 // len(lines) + 1))[:2000]) + "\n")
    examples = REPO / "examples"
    photo = examples / "photo.jpg" if (examples / "photo.jpg").is_file() else REPO / "tests/data/vision/person_a.png"
    return {
        "help": ["--help"],
        "map": ["map", "--skeleton", str(examples / "skeleton_wave.json"), "--json"],
        "estimate": ["estimate", str(photo), "--json"],
        "map2000": ["map", "--skeleton", str(many), "--json"],
    }


def _run_once(argv: list[str], env: dict[str, str]) -> tuple[float, float, float]:  # env["PYTHONPATH"]: the tree
    """(wall s, peak RSS MiB, CPU s) of one process; a non-zero exit is an error."""
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pose2robot", *argv],
        env=env,
        cwd=env["PYTHONPATH"],  # `python -m` puts the working folder first on sys.path
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"pose2robot {' '.join(argv)} exited {proc.returncode}: {err.decode()[-500:]}")
    return wall, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime


def bench(case: str, argv: list[str], runs: int, warmup: int, env: dict[str, str]) -> Timing:
    for _ in range(warmup):
        _run_once(argv, env)
    results = [_run_once(argv, env) for _ in range(runs)]
    walls = [w for w, _, _ in results]
    peak = max(r for _, r, _ in results)
    cpu = statistics.median(c for _, _, c in results)
    return Timing(case, argv, statistics.median(walls), min(walls), max(walls), peak, cpu, runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--tree", type=Path, default=REPO, help="checkout whose pose2robot runs (default: this one)")
    ap.add_argument("--only", default="help,map,estimate,map2000", help="comma-separated cases")
    ap.add_argument("--json", type=Path, help="also write the timings here")
    args = ap.parse_args()
    env = {**os.environ, "PYTHONPATH": str(args.tree.resolve())}
    with tempfile.TemporaryDirectory() as scratch:
        cases = _cases(Path(scratch))
        wanted = args.only.split(",")
        unknown = sorted(set(wanted) - set(cases))
        if unknown:
            raise SystemExit(f"unknown case(s) {unknown}; valid: {sorted(cases)}")
        print(f"tree {args.tree.resolve()}; load average {os.getloadavg()[0]:.2f}; {args.runs} runs per case")
        timings = []
        for case in wanted:
            runs = min(args.runs, 3) if case == "map2000" else args.runs
            t = bench(case, cases[case], runs, args.warmup if case != "map2000" else 0, env)
            timings.append(t)
            print(
                f"  {case:<9} median {t.median_s:7.2f} s  (min {t.min_s:.2f}, max {t.max_s:.2f})  "
                f"CPU {t.median_cpu_s:6.2f} s  peak RSS {t.peak_rss_mib:6.1f} MiB",
                flush=True,
            )
        print(f"load average at the end {os.getloadavg()[0]:.2f}")
    if args.json:
        args.json.write_text(json.dumps([asdict(t) for t in timings], indent=2) + "\n")


if __name__ == "__main__":
    main()
