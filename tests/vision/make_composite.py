"""Regenerate the committed two-person composites deliberately (``tests/data/vision/composite_<xy>.png`` + ``.json``).

    .venv/bin/python tests/vision/make_composite.py

Two committed synthetic renders each (:mod:`pose2robot.vision.synth`, no photo data) cut out around their
render labels (``golden.json``) as 160 px tiles and put side by side
(:mod:`pose2robot.vision.training.blazepose.composite`, the LSPET composites' recipe): ``composite_bd``
(``person_b``, ``person_d``: the detector finds both) and ``composite_da`` (``person_d``, ``person_a``: the
detector finds only ``person_d`` at its 0.5 floor, the case of most mixed LSPET composites). The JSON holds
both people's labels in composite pixels (all joints marked visible: the renders label every joint).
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
PAIRS = {"composite_bd": ("person_b", "person_d"), "composite_da": ("person_d", "person_a")}
TILE = 160


def main() -> int:
    labels = json.loads((DATA / "golden.json").read_text())["people"]
    for stem, people in PAIRS.items():
        tiles = []
        for name in people:
            rgb = read_image(DATA / f"{name}.png")
            kp = np.asarray(labels[name]["label_keypoints_2d_px"], float)
            tiles.append(person_tile(rgb, kp, np.ones(15, bool), TILE))
        comp = compose(tiles[0], tiles[1])
        cv2.imwrite(str(DATA / f"{stem}.png"), cv2.cvtColor(comp.image, cv2.COLOR_RGB2BGR))
        kp = np.round(comp.keypoints_px, 3).tolist()
        doc = {"people": list(people), "tile": TILE, "keypoints_2d_px": kp, "visible": comp.visible.tolist()}
        (DATA / f"{stem}.json").write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {DATA / f'{stem}.png'} {comp.image.shape[1]}x{comp.image.shape[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
