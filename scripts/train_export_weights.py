"""Copy a training checkpoint's model into the shipped weights file (no optimizer state).

    .venv/bin/python scripts/train_export_weights.py runs/posenet_v1/best.pt weights/posenet.pt --note "..."
    .venv/bin/python scripts/train_export_weights.py runs/refine_v1/best.pt weights/posenet.pt \
        --finder runs/find_v1/best.pt --lifter runs/lifter_v1/lifter.pt --note "..."   # all three parts

After exporting, regenerate the golden test data deliberately: ``python tests/vision/make_golden.py``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pose2robot.vision.runtime import export_weights


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--note", default="", help="provenance note stored in the file")
    parser.add_argument("--finder", type=Path, help="checkpoint of a separate first-pass (whole-image) network")
    parser.add_argument("--lifter", type=Path, help="lifter.pt of `pose2robot train-lifter` (2D -> 3D)")
    parser.add_argument("--crop-scale", type=float, help="refine crop / found box measured best (default 1.5)")
    args = parser.parse_args(argv)
    shipped = export_weights(args.checkpoint, args.out, args.note, args.finder, args.lifter, args.crop_scale)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e6:.2f} MB, step {shipped['step']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
