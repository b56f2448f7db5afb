"""Evaluate the kinematic core on real motion capture: every BVH take -> skeletons -> `map`.

Reports (stdout + JSON + PNG under --out): how many poses, no NaN / every target within limits,
the distribution of accuracy type II and of upper-arm / forearm direction errors (median, p90, worst),
split into poses YuMi can reach (no joint at a limit) and poses it cannot, and the worst poses with why.

    python scripts/eval_mapping.py --mocap ../shared/data/mocap --stride 10 --out runs/eval_mapping
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pose2robot.errors import Pose2RobotError
from pose2robot.mapping.retarget import MappingConfig, map_skeleton
from pose2robot.sequences.mocap import load_mocap
from pose2robot.twins.yumi.joints import limit_violations

log = logging.getLogger("eval_mapping")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mocap", required=True, type=Path, help="folder with *.bvh.gz takes (searched recursively)")
    ap.add_argument("--stride", type=int, default=10, help="use every N-th frame (default 10)")
    ap.add_argument("--mirror", action="store_true")
    ap.add_argument("--out", type=Path, default=Path("runs/eval_mapping"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    takes = sorted(list(args.mocap.rglob("*.bvh.gz")) + list(args.mocap.rglob("*.bvh")))
    rows, failed = [], []
    for path in tqdm(takes, desc="takes", unit="take"):
        try:
            mocap = load_mocap(path, stride=args.stride)
        except Pose2RobotError as exc:
            failed.append((path.name, str(exc)))
            continue
        for f, p in enumerate(mocap.positions_m):
            try:
                r = map_skeleton(p, MappingConfig(mirror=args.mirror))
            except Pose2RobotError as exc:
                failed.append((f"{path.name}#{f}", str(exc)))
                continue
            acc = r.accuracy
            rows.append(
                {
                    "take": path.name,
                    "frame": f * args.stride,
                    "source": path.parent.name,
                    "type_ii": acc.mean_pct,
                    "nan": bool(not np.all(np.isfinite(r.q_rad))),
                    "limits_ok": not limit_violations(r.q_rad),
                    "saturated": list(r.saturated),
                    "dir_err": [
                        acc.left.upper_arm_direction_error_deg,
                        acc.left.forearm_direction_error_deg,
                        acc.right.upper_arm_direction_error_deg,
                        acc.right.forearm_direction_error_deg,
                    ],
                }
            )
    summary = summarise(rows, failed)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    plot(rows, args.out / "mapping_accuracy.png")
    print(json.dumps(summary, indent=1))


def _stats(x: np.ndarray) -> dict[str, float]:
    if len(x) == 0:
        return {}
    return {
        "median": float(np.median(x)),
        "p90": float(np.percentile(x, 90)),
        "mean": float(np.mean(x)),
        "min": float(np.min(x)),
        "max": float(np.max(x)),
    }


def summarise(rows: list[dict], failed: list) -> dict:
    t2 = np.array([r["type_ii"] for r in rows])
    dirs = np.array([r["dir_err"] for r in rows]).reshape(-1, 4)
    reach = np.array([not r["saturated"] for r in rows])
    worst = sorted(rows, key=lambda r: r["type_ii"])[:10]
    sat_counts: dict[str, int] = {}
    for r in rows:
        for j in r["saturated"]:
            sat_counts[j] = sat_counts.get(j, 0) + 1
    return {
        "poses": len(rows),
        "takes": len({r["take"] for r in rows}),
        "failed": failed[:20],
        "n_failed": len(failed),
        "any_nan": any(r["nan"] for r in rows),
        "all_within_limits": all(r["limits_ok"] for r in rows),
        "reachable_fraction": float(reach.mean()) if len(rows) else 0.0,
        "type_ii_all": _stats(t2),
        "type_ii_reachable": _stats(t2[reach]),
        "type_ii_saturated": _stats(t2[~reach]),
        "upper_arm_dir_err_deg_reachable": _stats(dirs[reach][:, [0, 2]].ravel()),
        "forearm_dir_err_deg_reachable": _stats(dirs[reach][:, [1, 3]].ravel()),
        "upper_arm_dir_err_deg_all": _stats(dirs[:, [0, 2]].ravel()),
        "forearm_dir_err_deg_all": _stats(dirs[:, [1, 3]].ravel()),
        "saturated_joint_counts": dict(sorted(sat_counts.items(), key=lambda kv: -kv[1])),
        "worst": [{k: w[k] for k in ("take", "frame", "type_ii", "saturated", "dir_err")} for w in worst],
    }


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t2 = np.array([r["type_ii"] for r in rows])
    dirs = np.array([r["dir_err"] for r in rows]).reshape(-1, 4)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].hist(np.clip(t2, 0, 100), bins=50)
    ax[0].set(xlabel="accuracy type II (%)", ylabel="poses", title=f"type II, {len(rows)} mocap poses")
    ax[1].hist([dirs[:, [0, 2]].ravel(), dirs[:, [1, 3]].ravel()], bins=50, label=["upper arm", "forearm"])
    ax[1].set(xlabel="direction error (deg)", yscale="log", title="robot vs human twin")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    logging.basicConfig(level=logging.WARNING)
    main()
