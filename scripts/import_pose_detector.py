"""Import MediaPipe's pose detector (Apache-2.0) from the mediapipe 0.10.14 wheel into the shipped torch file.

    python scripts/import_pose_detector.py --check               # pip download the wheel into the cache
    python scripts/import_pose_detector.py --tflite /path/pose_detection.tflite --out weights/blazepose_detector.pt

Writes ``weights/blazepose_detector.pt`` (``pose2robot.vision.training.blazepose.detector_convert``: the graph's
float16 weights, packed) and, with ``--check``, compares it with the LiteRT interpreter (``ai-edge-litert``)
on test photos. Build time only: the product reads the weights file, never the wheel.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.vision.blazepose.detector_weights import DETECTOR_FILE  # noqa: E402
from pose2robot.vision.training.blazepose.detector_convert import import_detector  # noqa: E402
from pose2robot.vision.training.blazepose.source import default_cache, download_wheel, extract_models  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tflite", type=Path, help="pose_detection.tflite (default: from the wheel)")
    parser.add_argument("--wheel", type=Path, help="the mediapipe 0.10.14 wheel (default: pip download it)")
    parser.add_argument("--cache", type=Path, default=default_cache(), help="download/extract folder")
    parser.add_argument("--out", type=Path, default=ROOT / "weights" / DETECTOR_FILE, help="the weights file")
    parser.add_argument("--check", action="store_true", help="compare with LiteRT on the committed test images")
    args = parser.parse_args(argv)
    tflite = args.tflite
    if tflite is None:
        wheel = args.wheel or download_wheel(args.cache)
        tflite = extract_models(wheel, args.cache / "blazepose")["pose_detection.tflite"]
    state = import_detector(tflite, args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e6:.2f} MB, from {tflite}, "
          f"sha256 {state['source']['sha256'][:12]})")  # fmt: skip
    if args.check:
        from pose2robot.vision.training.blazepose.reference import compare_detector_with_litert

        for image in sorted((ROOT / "tests" / "data" / "vision").glob("person_*.png")):
            diff = compare_detector_with_litert(args.out, tflite, image)
            print(image.name + ": " + ", ".join(f"{k} {v:.3g}" for k, v in diff.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
