"""Regenerate the committed two-person composite deliberately (``tests/data/vision/composite_bd.png`` + ``.json``).

    .venv/bin/python tests/vision/make_composite.py

Two committed synthetic renders (``person_b``, ``person_d``: :mod:`pose2robot.vision.synth`, no photo data)
cut out around their render labels (``golden.json``) as 160 px tiles and put side by side
(:mod:`pose2robot.vision.training.blazepose.composite`, the LSPET composites' recipe). The JSON holds both people's
labels in composite pixels (all joints marked visible: the renders label every joint).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from pose2robot.vision.image_io import read_image  # noqa: E402
from pose2robot.vision.training.blazepose.composite import compose, person_tile  # noqa: E402

DATA = ROOT / "tests" / "data" / "vision"
PEOPLE = ("person_b", "person_d")
TILE = 160


def main() -> int:
    labels = json.loads((DATA / "golden.json").read_text())["people"]
    tiles = []
    for name in PEOPLE:
        rgb = read_image(DATA / f"{name}.png")
        kp = np.asarray(labels[name]["label_keypoints_2d_px"], float)
        tiles.append(person_tile(rgb, kp, np.ones(15, bool), TILE))
    comp = compose(tiles[0], tiles[1])
    cv2.imwrite(str(DATA / "composite_bd.png"), cv2.cvtColor(comp.image, cv2.COLOR_RGB2BGR))
    doc = {"people": list(PEOPLE), "tile": TILE,
           "keypoints_2d_px": np.round(comp.keypoints_px, 3).tolist(), "visible": comp.visible.tolist()}  # fmt: skip
    (DATA / "composite_bd.json").write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {DATA / 'composite_bd.png'} {comp.image.shape[1]}x{comp.image.shape[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
