"""``pose2robot estimate`` loads no training code (issue 12): nothing of ``pose2robot.vision.training``, and
none of the build-time packages (the ``tflite`` reader, LiteRT). onnxruntime is the BlazePose estimator's
run-time engine (a base dependency), so it is not on the list.

The real command line runs in a fresh interpreter on a committed photo, once per shipped backend, and then
lists what it imported. The static side (no run-time module imports the training package, even lazily) is
``tests/test_architecture.py``'s ``test_only_training_front_ends_import_the_training_side``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

PHOTO = Path(__file__).resolve().parents[1] / "data" / "vision" / "person_a.png"

#: Module prefixes that ``estimate`` must not load.
FORBIDDEN = ("pose2robot.vision.training", "tflite", "ai_edge_litert")

_PROBE = """\
import json, sys
for name in sys.argv[2:]:
    __import__(name)
from pose2robot.cli.main import main
code = main(json.loads(sys.argv[1]))
forbidden = {forbidden!r}
print(json.dumps({{"code": code, "loaded": sorted(m for m in sys.modules if m.startswith(forbidden))}}))
"""


def loaded_after(argv: list[str], preload: tuple[str, ...] = ()) -> tuple[int, list[str]]:
    """(exit code, the forbidden modules loaded) of ``pose2robot ARGV`` in a fresh interpreter that first
    imports ``preload``."""
    code = _PROBE.format(forbidden=FORBIDDEN)
    done = subprocess.run([sys.executable, "-c", code, json.dumps(argv), *preload],
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    return int(report["code"]), list(report["loaded"])


@pytest.mark.parametrize("backend", ["blazepose", "posenet"])
def test_estimate_loads_no_training_module(backend: str, tmp_path: Path) -> None:
    out = tmp_path / "skeleton.json"
    code, loaded = loaded_after(["estimate", str(PHOTO), "--backend", backend, "--threads", "1", "--out", str(out)])
    assert code == 0 and len(json.loads(out.read_text())["joints"]) == 15  # it did estimate
    assert loaded == [], f"`pose2robot estimate --backend {backend}` imported training / build-time code: {loaded}"


def test_the_probe_sees_a_training_module_when_one_is_loaded() -> None:
    """The check above is not vacuous: with a training module imported beside the same command, it is listed."""
    code, loaded = loaded_after(["estimate", str(PHOTO.with_name("absent.png"))],
                                preload=("pose2robot.vision.training.evaluate",))  # fmt: skip
    assert code == 2  # the photo is missing: a bad-input exit, the probe still reports
    assert "pose2robot.vision.training.evaluate" in loaded and "pose2robot.vision.training.lspet" in loaded
