"""Regenerate the vision golden data deliberately: images + the shipped weights' outputs on them.

    .venv/bin/python tests/vision/make_golden.py

Images (tests/data/vision/*.png) are synthetic renders of :mod:`pose2robot.vision.synth` (sampled
range-of-motion poses, procedural backgrounds: no photo or mocap data), some pasted off-centre into larger
canvases to exercise person localisation, plus person-free images. ``golden.json`` holds, per image, the
render's labels and what ``PoseEstimator`` (shipped weights/posenet.pt) returned, and under ``"blazepose"``
what the opt-in BlazePose backend (shipped weights/blazepose_skeleton.pt) returned on the same images. Run it
after shipping new weights and review the diff: test_estimator.py and test_blazepose_golden.py compare against
it with the tolerances stated there.

    .venv/bin/python tests/vision/make_golden.py --blazepose-only   # only the "blazepose" section, from the
                                                                    # committed images (the rest kept as is)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from pose2robot.errors import NoPersonDetected  # noqa: E402
from pose2robot.vision.estimator import PoseEstimator, make_estimator  # noqa: E402
from pose2robot.vision.synth.generate import SynthConfig, SynthGenerator  # noqa: E402

OUT = ROOT / "tests" / "data" / "vision"
#: (name, sample index, canvas (h, w) or None, paste offset (x, y))
PEOPLE = [
    ("person_a", 3, None, (0, 0)),
    ("person_b", 11, None, (0, 0)),
    ("person_c", 25, (200, 320), (170, 40)),
    ("person_d", 42, (300, 220), (20, 150)),
]


def _people() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    gen = SynthGenerator(SynthConfig(size=128), None, None, seed=2024)
    out = {}
    for name, index, canvas, (ox, oy) in PEOPLE:
        s = gen.sample_at(index)
        img, kp = s.image, s.kp2d.astype(float)
        if canvas is not None:
            rng = np.random.default_rng(index)
            big = np.empty((*canvas, 3), np.uint8)
            big[:] = rng.integers(40, 200, 3)
            big[oy : oy + 128, ox : ox + 128] = img
            img, kp = big, kp + [ox, oy]
        out[name] = (img, kp)
    return out


def _empty() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(5)
    smooth = cv2.resize(rng.uniform(0, 255, (6, 8, 3)).astype(np.float32), (320, 240)).astype(np.uint8)
    return {"empty_grey": np.full((240, 320, 3), 128, np.uint8), "empty_smooth": smooth}


def _read(name: str) -> np.ndarray:
    bgr = cv2.imread(str(OUT / f"{name}.png"), cv2.IMREAD_COLOR)
    if bgr is None:
        raise SystemExit(f"{OUT / name}.png is missing: run make_golden.py without --blazepose-only first")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def blazepose_section(golden: dict) -> dict:
    """The shipped BlazePose backend's outputs on the committed images named in ``golden``."""
    section: dict = {"weights": "weights/blazepose_skeleton.pt", "engine": "torch", "people": {}, "empty": {}}
    with make_estimator("blazepose", threads=1) as est:
        for kind in ("people", "empty"):
            for name in golden[kind]:
                try:
                    r = est.estimate(_read(name))
                    entry = {"person_score": round(r.person_score, 4)}
                    if kind == "people":
                        entry.update(
                            keypoints_2d_px=np.round(r.keypoints_2d_px, 3).tolist(),
                            joints_body_m=np.round(r.joints_body_m, 4).tolist(),
                        )
                except NoPersonDetected:
                    entry = {"no_person": True}
                section[kind][name] = entry
    return section


def main() -> int:
    if "--blazepose-only" in sys.argv[1:]:
        golden = json.loads((OUT / "golden.json").read_text())
        golden["blazepose"] = blazepose_section(golden)
        (OUT / "golden.json").write_text(json.dumps(golden, indent=1) + "\n")
        print(json.dumps({k: {n: e.get("person_score", "none") for n, e in v.items()}
                          for k, v in golden["blazepose"].items() if isinstance(v, dict)}))  # fmt: skip
        return 0
    OUT.mkdir(parents=True, exist_ok=True)
    golden: dict = {"weights": "weights/posenet.pt", "people": {}, "empty": {}}
    with PoseEstimator(threads=1) as est:
        for name, (img, kp) in _people().items():
            cv2.imwrite(str(OUT / f"{name}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            entry = {"label_keypoints_2d_px": np.round(kp, 2).tolist()}
            try:
                r = est.estimate(img)
                entry.update(
                    keypoints_2d_px=np.round(r.keypoints_2d_px, 3).tolist(),
                    joints_body_m=np.round(r.joints_body_m, 4).tolist(),
                    person_score=round(r.person_score, 4),
                )
            except NoPersonDetected:
                entry["no_person"] = True
            golden["people"][name] = entry
        for name, img in _empty().items():
            cv2.imwrite(str(OUT / f"{name}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            try:
                golden["empty"][name] = {"person_score": round(est.estimate(img).person_score, 4)}
            except NoPersonDetected:
                golden["empty"][name] = {"no_person": True}
    golden["blazepose"] = blazepose_section(golden)
    (OUT / "golden.json").write_text(json.dumps(golden, indent=1) + "\n")
    print(
        json.dumps(
            {
                k: {n: e.get("person_score", "none") for n, e in v.items()}
                for k, v in golden.items()
                if isinstance(v, dict) and k != "blazepose"
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
