"""Where the BlazePose models come from: the ``mediapipe==0.10.14`` wheel, fetched at build time only.

``pip download --no-deps mediapipe==0.10.14`` (a 35.7 MB zip) holds
``mediapipe/modules/pose_landmark/pose_landmark_full.tflite`` (BlazePose GHUM full) and
``mediapipe/modules/pose_detection/pose_detection.tflite``; nothing is installed and mediapipe is not a
run-time dependency. The default cache is ``$POSE2ROBOT_CACHE`` or ``~/.cache/pose2robot``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

from pose2robot.errors import Pose2RobotError

WHEEL_REQUIREMENT = "mediapipe==0.10.14"
MODELS = {
    "pose_landmark_full.tflite": "mediapipe/modules/pose_landmark/pose_landmark_full.tflite",
    "pose_detection.tflite": "mediapipe/modules/pose_detection/pose_detection.tflite",
}


def default_cache() -> Path:
    return Path(os.environ.get("POSE2ROBOT_CACHE", Path.home() / ".cache" / "pose2robot"))


def download_wheel(cache: Path) -> Path:
    """``pip download --no-deps mediapipe==0.10.14`` into ``cache`` (reused when already there)."""
    cache.mkdir(parents=True, exist_ok=True)
    found = sorted(cache.glob("mediapipe-0.10.14-*.whl"))
    if found:
        return found[0]
    cmd = [sys.executable, "-m", "pip", "download", "--no-deps", "-d", str(cache), WHEEL_REQUIREMENT]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    found = sorted(cache.glob("mediapipe-0.10.14-*.whl"))
    if done.returncode != 0 or not found:
        raise Pose2RobotError(f"`{' '.join(cmd)}` failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return found[0]


def extract_models(wheel: Path, dest: Path) -> dict[str, Path]:
    """Unzip the two tflite models of ``wheel`` into ``dest``; returns file name -> path."""
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    try:
        with zipfile.ZipFile(wheel) as z:
            for name, member in MODELS.items():
                (dest / name).write_bytes(z.read(member))
                out[name] = dest / name
    except (OSError, KeyError, zipfile.BadZipFile) as exc:
        raise Pose2RobotError(f"{wheel} is not the mediapipe 0.10.14 wheel with its pose models: {exc}") from None
    return out


def find_landmark_model(cache: Path | None = None) -> Path | None:
    """``pose_landmark_full.tflite`` from ``$POSE2ROBOT_BLAZEPOSE_TFLITE`` or the cache, None when absent."""
    env = os.environ.get("POSE2ROBOT_BLAZEPOSE_TFLITE")
    candidates = [Path(env)] if env else []
    candidates.append((cache or default_cache()) / "blazepose" / "pose_landmark_full.tflite")
    return next((p for p in candidates if p.is_file()), None)


def find_detector_model(cache: Path | None = None) -> Path | None:
    """``pose_detection.tflite`` from ``$POSE2ROBOT_POSE_DETECTION_TFLITE`` or the cache, None when absent."""
    env = os.environ.get("POSE2ROBOT_POSE_DETECTION_TFLITE")
    candidates = [Path(env)] if env else []
    candidates.append((cache or default_cache()) / "blazepose" / "pose_detection.tflite")
    return next((p for p in candidates if p.is_file()), None)
