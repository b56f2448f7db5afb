"""The imported BlazePose network against the LiteRT interpreter on the real graph (runs where the mediapipe
wheel's ``pose_landmark_full.tflite`` and ``ai-edge-litert`` are available; skipped otherwise).

The model comes from ``$POSE2ROBOT_BLAZEPOSE_TFLITE`` or ``<cache>/blazepose/`` (``scripts/import_blazepose.py``
puts it there). Images: a committed render, and an LSPET photo when ``$POSE2ROBOT_LSPET`` names the data.
"""

from __future__ import annotations

import os
from importlib.util import find_spec
from pathlib import Path

import pytest

from pose2robot.vision.training.blazepose.source import find_landmark_model

TFLITE = find_landmark_model()
HERE = Path(__file__).resolve().parents[1] / "data" / "vision"

pytestmark = [
    pytest.mark.skipif(TFLITE is None, reason="pose_landmark_full.tflite absent (run scripts/import_blazepose.py)"),
    pytest.mark.skipif(find_spec("ai_edge_litert") is None, reason="ai-edge-litert (the reference) not installed"),
    pytest.mark.skipif(find_spec("tflite") is None, reason="the tflite reader package not installed"),
]


def _images() -> list[Path]:
    images = [HERE / "person_a.png", HERE / "person_c.png"]
    lspet = os.environ.get("POSE2ROBOT_LSPET")
    if lspet and (Path(lspet) / "images" / "im06400.jpg").is_file():
        images.append(Path(lspet) / "images" / "im06400.jpg")
    return images


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from pose2robot.vision.training.blazepose.convert import import_blazepose

    out = tmp_path_factory.mktemp("blazepose") / "converted.pt"
    import_blazepose(TFLITE, out, heatmaps=True)
    return out


@pytest.mark.parametrize("image", _images(), ids=lambda p: p.name)
def test_matches_litert(weights: Path, image: Path) -> None:
    from pose2robot.vision.training.blazepose.reference import compare_with_litert

    diff = compare_with_litert(weights, TFLITE, image)
    assert diff["landmarks_xy_px"] <= 0.01, diff
    assert diff["world_m"] <= 1e-4, diff
    assert diff["flag"] <= 1e-4, diff
    assert diff["heatmaps"] <= 1e-2, diff  # heatmap logits reach ~40: 1e-2 is 2.5e-4 relative
