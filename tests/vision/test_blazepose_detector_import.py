"""The imported pose detector against the LiteRT interpreter on the real graph (runs where the mediapipe
wheel's ``pose_detection.tflite`` and ``ai-edge-litert`` are available; skipped otherwise).

The model comes from ``$POSE2ROBOT_POSE_DETECTION_TFLITE`` or ``<cache>/blazepose/``
(``scripts/import_pose_detector.py`` puts it there). Both the freshly converted module and the shipped
``weights/blazepose_detector.pt`` are compared: raw outputs, and the decoded top detection.
"""

from __future__ import annotations

import os
from importlib.util import find_spec
from pathlib import Path

import pytest
import torch

from pose2robot.resources import asset_path
from pose2robot.vision.training.blazepose.source import find_detector_model

TFLITE = find_detector_model()
HERE = Path(__file__).resolve().parents[1] / "data" / "vision"

pytestmark = [
    pytest.mark.skipif(TFLITE is None, reason="pose_detection.tflite absent (run scripts/import_pose_detector.py)"),
    pytest.mark.skipif(find_spec("ai_edge_litert") is None, reason="ai-edge-litert (the reference) not installed"),
    pytest.mark.skipif(find_spec("tflite") is None, reason="the tflite reader package not installed"),
]


def _images() -> list[Path]:
    images = [HERE / "person_b.png", HERE / "person_c.png", HERE / "composite_bd.png"]
    lspet = os.environ.get("POSE2ROBOT_LSPET")
    if lspet and (Path(lspet) / "images" / "im06400.jpg").is_file():
        images.append(Path(lspet) / "images" / "im06400.jpg")
    return images


@pytest.fixture(scope="module")
def converted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from pose2robot.vision.training.blazepose.detector_convert import import_detector

    out = tmp_path_factory.mktemp("detector") / "detector.pt"
    import_detector(TFLITE, out)  # type: ignore[arg-type]
    return out


@pytest.mark.parametrize("image", _images(), ids=lambda p: p.name)
def test_matches_litert(converted: Path, image: Path) -> None:
    from pose2robot.vision.training.blazepose.reference import compare_detector_with_litert

    for weights in (converted, asset_path("weights", "blazepose_detector.pt")):
        diff = compare_detector_with_litert(weights, TFLITE, image)  # type: ignore[arg-type]
        assert diff["score_logits"] <= 5e-3 and diff["regression_px"] <= 0.02, diff
        assert diff["detections"] == diff["reference_detections"] >= 1, diff
        assert diff["top_keypoints_px"] <= 0.01 and diff["top_score"] <= 1e-4, diff


def test_shipped_file_equals_a_fresh_conversion(converted: Path) -> None:
    from pose2robot.vision.blazepose.detector_weights import load_detector

    fresh, shipped = load_detector(converted), load_detector(asset_path("weights", "blazepose_detector.pt"))
    for (name, a), (_, b) in zip(fresh.state_dict().items(), shipped.state_dict().items(), strict=True):
        assert torch.equal(a, b), name
