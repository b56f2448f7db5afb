"""Import BlazePose GHUM full (Apache-2.0) from the mediapipe 0.10.14 wheel into torch weights (build time).

    python scripts/import_blazepose.py                       # pip download the wheel into the cache, convert
    python scripts/import_blazepose.py --tflite /path/pose_landmark_full.tflite --out blazepose_ghum_full.pt

Writes the converted weights (``pose2robot.vision.training.blazepose.convert``; default
``<cache>/blazepose/blazepose_ghum_full.pt``) and, with ``--check``, compares them with the LiteRT
interpreter (``ai-edge-litert``) on a test photo. Never run at run time; nothing here is committed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.vision.training.blazepose.convert import import_blazepose  # noqa: E402
from pose2robot.vision.training.blazepose.source import default_cache, download_wheel, extract_models  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tflite", type=Path, help="pose_landmark_full.tflite (default: from the wheel)")
    parser.add_argument("--wheel", type=Path, help="the mediapipe 0.10.14 wheel (default: pip download it)")
    parser.add_argument("--cache", type=Path, default=default_cache(), help="download/extract folder")
    parser.add_argument("--out", type=Path, help="converted weights (default <cache>/blazepose/blazepose_ghum_full.pt)")
    parser.add_argument("--heatmaps", action="store_true", help="also import the 64x64 heatmap decoder")
    parser.add_argument("--check", action="store_true", help="compare with LiteRT on tests/data/vision/person_a.png")
    args = parser.parse_args(argv)
    tflite = args.tflite
    if tflite is None:
        wheel = args.wheel or download_wheel(args.cache)
        tflite = extract_models(wheel, args.cache / "blazepose")["pose_landmark_full.tflite"]
    out = args.out or args.cache / "blazepose" / "blazepose_ghum_full.pt"
    state = import_blazepose(tflite, out, heatmaps=args.heatmaps)
    n = sum(v.numel() for v in state["model"].values())
    print(f"wrote {out} ({n / 1e6:.2f} M parameters, from {tflite}, sha256 {state['source']['sha256'][:12]})")
    if args.check:
        from pose2robot.vision.training.blazepose.reference import compare_with_litert

        root = Path(__file__).resolve().parents[1]
        diff = compare_with_litert(out, tflite, root / "tests" / "data" / "vision" / "person_a.png")
        print(", ".join(f"{k} {v:.3g}" for k, v in diff.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
