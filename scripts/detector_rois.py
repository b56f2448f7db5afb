"""The shipped person detector's ROI for every LSPET training photo, for fine-tuning on the crops the
estimator makes (``FinetuneConfig.detector_rois``, ``finetune_data.DetectorRois``).

    python scripts/detector_rois.py --lspet ../shared/data/lspet --out runs/detector_rois.npz

Each training photo is detected whole (as ``estimate`` without ``--box`` does); of its detections the one
whose body box overlaps the labelled person's box most is kept and turned into MediaPipe's ROI
(``detection.roi_from_detection``). ``rois`` (n, 4): centre x, y, side px, rotation deg; NaN for the
validation split, for photos with no detection and where no detection overlaps the labelled person.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.vision.blazepose.detection import roi_from_detection, select_person  # noqa: E402
from pose2robot.vision.blazepose.detector import PersonDetector  # noqa: E402
from pose2robot.vision.image_io import read_image  # noqa: E402
from pose2robot.vision.training.evaluate import _label_box  # noqa: E402
from pose2robot.vision.training.lspet import load_lspet, split_indices  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lspet", required=True, help="LSPET folder (annotations.json + images/)")
    ap.add_argument("--out", required=True, help="output .npz")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    data = load_lspet(Path(args.lspet))
    train_idx, _ = split_indices(len(data))
    rois = np.full((len(data), 4), np.nan)
    detector = PersonDetector(threads=args.threads)
    try:
        for i in tqdm(train_idx, desc="detector ROIs", unit="photo"):
            det = detector.detect(read_image(data.files[i]))
            k = select_person(det, box=_label_box(data.keypoints_px[i], data.visible[i]))
            if k is not None:
                roi = roi_from_detection(det, k)
                rois[i] = (*roi.centre_px, roi.side_px, roi.rotation_deg)
    finally:
        detector.close()
    found = int(np.isfinite(rois[:, 0]).sum())
    print(f"{found} of {len(train_idx)} training photos have a detector ROI of the labelled person")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, rois=rois)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
