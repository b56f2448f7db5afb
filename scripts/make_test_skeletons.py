"""Sample real motion-capture skeletons into a small JSON-lines file for the regression tests.

    python scripts/make_test_skeletons.py --mocap ../shared/data/mocap/cmu_iclone_cc_rig \
        --out tests/data/mocap_skeletons_cmu.jsonl [--total 100]

Every ``*.bvh`` / ``*.bvh.gz`` take under ``--mocap`` is converted with
:func:`pose2robot.sequences.mocap.load_mocap` (15-joint skeletons, metres, z up) and ``--total`` frames are
spread over the takes (as equal a share per take as possible, evenly spaced frames inside each take). One
line per skeleton: ``{"joints": {name: [x, y, z]}, "units": "m", "take": ..., "frame": ...}``, coordinates
rounded to 1 µm. Deterministic: rerunning it on the same data reproduces the file.

Use only data whose terms allow redistribution (CMU: yes; Bandai-Namco: CC BY-NC, no). CMU
acknowledgement: "The data used in this project was obtained from mocap.cs.cmu.edu. The database was
created with funding from NSF EIA-0196217."
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

from pose2robot.sequences.mocap import load_mocap
from pose2robot.twins.human.joints import JOINT_NAMES

log = logging.getLogger("make_test_skeletons")


def frame_indices(n_frames: int, n_pick: int) -> list[int]:
    """``n_pick`` evenly spaced distinct frame indices in ``[0, n_frames)`` (fewer if the take is short)."""
    n_pick = min(n_pick, n_frames)
    return sorted({int(round(x)) for x in np.linspace(0, n_frames - 1, n_pick + 2)[1:-1]}) if n_pick else []


def skeleton_lines(mocap_dir: Path, total: int) -> list[str]:
    takes = sorted(list(mocap_dir.rglob("*.bvh.gz")) + list(mocap_dir.rglob("*.bvh")))
    if not takes:
        raise SystemExit(f"no *.bvh or *.bvh.gz under {mocap_dir}")
    share = [total // len(takes) + (1 if i < total % len(takes) else 0) for i in range(len(takes))]
    lines = []
    for path, n_pick in zip(takes, share, strict=True):
        mocap = load_mocap(path)
        for f in frame_indices(len(mocap), n_pick):
            p = mocap.positions_m[f]
            obj = {
                "joints": {name: [round(float(v), 6) for v in p[i]] for i, name in enumerate(JOINT_NAMES)},
                "units": "m",
                "take": mocap.take,
                "frame": f,
            }
            lines.append(json.dumps(obj, separators=(",", ":")))
        log.info("%s: %d frames, %d picked", path.name, len(mocap), n_pick)
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mocap", required=True, type=Path, help="folder with BVH takes (searched recursively)")
    ap.add_argument("--out", required=True, type=Path, help="JSON-lines file to write")
    ap.add_argument("--total", type=int, default=100, help="number of skeletons (default 100)")
    args = ap.parse_args()
    lines = skeleton_lines(args.mocap, args.total)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    log.info("wrote %d skeletons to %s", len(lines), args.out)


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    main()
