"""Write the example files the README tour uses (examples/), reproducibly, from the project's own data.

    python scripts/make_examples.py [--out examples] [--check]

* ``photo.jpg``: a 480x640 (width x height) photo of one person rendered by the project's synthetic
  renderer (:mod:`pose2robot.vision.synth`: the twin's body, a CMU motion-capture pose from
  ``tests/data/mocap_skeletons_cmu.jsonl``, a procedural background), so it may be redistributed with the
  code. ``photo_box.txt`` holds the person's box (pixels, ``X0,Y0,X1,Y1``, the rendered silhouette's
  extent plus a margin) for ``estimate --box``.
* ``poses.jsonl``: five skeletons (one JSON object per line) from the same CMU test file.
* ``wave.bvh``: a 4-second motion-capture take (30 fps) in the Bandai-Namco rig of
  ``tests/data/bandai_style_walk.bvh``: standing, both arms waving, for ``record`` / ``stream`` /
  ``bvh-send``.

``--check`` runs the shipped estimator on the photo and fails unless it finds the person (score >= 0.8).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CMU = REPO / "tests" / "data" / "mocap_skeletons_cmu.jsonl"
WALK = REPO / "tests" / "data" / "bandai_style_walk.bvh"
PHOTO_SEED, PHOTO_LINE = 3, 45  # the render seed and the CMU line of the pose (chosen once, see --check)
POSE_LINES = (0, 20, 40, 60, 80)
WIDTH, HEIGHT = 480, 640


def _cmu_pose(line: int) -> np.ndarray:
    from pose2robot.twins.human.joints import JOINT_NAMES

    obj = json.loads(CMU.read_text().splitlines()[line])
    return np.array([obj["joints"][n] for n in JOINT_NAMES], dtype=float)


def make_photo(out: Path) -> tuple[int, int, int, int]:
    """Render the photo; returns the person box written beside it."""
    from PIL import Image

    from pose2robot.vision.synth.generate import SynthConfig, render_sample

    cfg = SynthConfig(
        size=HEIGHT, p_frontal=1.0, fill=(0.75, 0.75), distance_m=(3.5, 3.5), camera_height_m=(1.3, 1.3),
        roll_deg=0.0, tilt_deg=0.0, target_jitter_m=0.0, p_real_background=0.0, p_occluder=0.0,
    )  # fmt: skip
    sample = None
    rng = np.random.default_rng(PHOTO_SEED)
    while sample is None:
        sample = render_sample(rng, cfg, _cmu_pose(PHOTO_LINE))
    x0, y0, x1, y1 = (float(v) for v in sample.bbox)
    left = int(np.clip(round(0.5 * (x0 + x1) - WIDTH / 2), 0, HEIGHT - WIDTH))
    image = sample.image[:, left : left + WIDTH]
    Image.fromarray(image).save(out / "photo.jpg", quality=92)
    margin = 0.08 * max(x1 - x0, y1 - y0)
    box = (
        max(0, int(x0 - left - margin)),
        max(0, int(y0 - margin)),
        min(WIDTH, int(x1 - left + margin) + 1),
        min(HEIGHT, int(y1 + margin) + 1),
    )
    (out / "photo_box.txt").write_text(",".join(map(str, box)) + "\n")
    return box


def make_poses(out: Path) -> None:
    lines = CMU.read_text().splitlines()
    (out / "poses.jsonl").write_text("".join(lines[k] + "\n" for k in POSE_LINES))


def make_wave(out: Path) -> None:
    """The walk file's hierarchy and first frame, held for 4 s, with both arms waving."""
    from pose2robot.sequences.bvh import parse_bvh

    text = WALK.read_text()
    skeleton, motion, _ = parse_bvh(text)
    fps, seconds = 30, 4.0
    t = np.arange(int(fps * seconds)) / fps
    frames = np.repeat(motion[:1], len(t), axis=0)
    frames[:, :3] = motion[0, :3]  # stand still
    for name, lift, swing, phase in (("UpperArm_R", -70.0, 25.0, 0.0), ("UpperArm_L", 70.0, 25.0, np.pi)):
        k = skeleton.names.index(name)
        z = skeleton.channel_start[k] + skeleton.channels[k].index("Zrotation")
        frames[:, z] += lift * np.clip(t / 1.0, 0, 1) + swing * np.sin(2 * np.pi * 0.5 * t + phase) * (t > 1.0)
    for name, bend in (("LowerArm_R", -40.0), ("LowerArm_L", 40.0)):
        k = skeleton.names.index(name)
        x = skeleton.channel_start[k] + skeleton.channels[k].index("Zrotation")
        frames[:, x] += bend * (0.5 - 0.5 * np.cos(2 * np.pi * 0.5 * t))
    hierarchy = text[: text.index("MOTION")]
    rows = "\n".join(" ".join(f"{v:.4f}" for v in row) for row in frames)
    (out / "wave.bvh").write_text(f"{hierarchy}MOTION\nFrames: {len(t)}\nFrame Time: {1 / fps:.8f}\n{rows}\n")


def check_photo(out: Path) -> None:
    from pose2robot.vision.estimator import make_estimator
    from pose2robot.vision.image_io import read_image

    rgb = read_image(out / "photo.jpg")
    box = tuple(float(v) for v in (out / "photo_box.txt").read_text().split(","))
    with make_estimator() as est:
        found, boxed = est.estimate(rgb), est.estimate(rgb, box=box)
    print(f"person score {found.person_score:.2f} (found), {boxed.person_score:.2f} (--box {box})")
    if min(found.person_score, boxed.person_score) < 0.8:
        raise SystemExit("the estimator does not find the person in the example photo confidently")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "examples")
    ap.add_argument("--check", action="store_true", help="run the estimator on the photo")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print("photo box", make_photo(args.out))
    make_poses(args.out)
    make_wave(args.out)
    if args.check:
        check_photo(args.out)


if __name__ == "__main__":
    main()
