"""record -> fit -> optimise -> play on the PLC emulator over loopback (the CLI path of docs/motion.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pose2robot.cli.main import main
from pose2robot.motion.demo import Demonstration
from pose2robot.plc.emulator import PlcEmulator


def _demo(path: Path) -> None:
    t = np.linspace(0.0, 2.0, 61)
    s = 0.5 * (1 - np.cos(np.pi * t / 2.0))
    q = np.zeros((len(t), 14))
    q[:, 0] = 0.8 * s
    q[:, 8] = -0.6 * s
    Demonstration(t, q).save(path)


def test_optimise_and_play_on_the_emulator(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _demo(tmp_path / "demo.json")
    assert main(["fit", str(tmp_path / "demo.json"), "--out", str(tmp_path / "tf.json")]) == 0
    report = tmp_path / "report.json"
    assert main(["optimise", str(tmp_path / "tf.json"), "--out", str(report), "--budget", "30", "--skip-a"]) == 0
    summary = json.loads(report.read_text())["summary"]
    assert summary["ours"]["limit_hits"] == 0 and summary["ours"]["time_s"] < summary["taught"]["time_s"]
    capsys.readouterr()
    with PlcEmulator(port=0) as plc:
        assert main(["play", str(report), "--plc", f"127.0.0.1:{plc.port}", "--method", "ours"]) == 0
        q_end = plc.q_actual_rad()
    out = capsys.readouterr().out
    played = json.loads(out[out.index("{") :])
    assert played["final_error_rad"] <= 0.01
    q_ref = np.array(json.loads(report.read_text())["references"]["ours"]["q_rad"])
    np.testing.assert_allclose(q_end, q_ref[-1], atol=0.01)
    # the robot takes the planned time, give or take the cycles a loaded machine sends late
    assert played["execution_time_s"] >= played["planned_s"] - 0.05


def test_play_refuses_a_report_without_the_method(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "r.json"
    bad.write_text(json.dumps({"dt_s": 0.004, "references": {}}))
    assert main(["play", str(bad), "--plc", "127.0.0.1:1", "--method", "ours"]) == 2
    assert "not an optimise report with a 'ours' reference" in capsys.readouterr().err


WALK = Path(__file__).parents[1] / "data" / "bandai_style_walk.bvh"


def test_stream_cli_both_mappings_and_loops(capsys: pytest.CaptureFixture[str]) -> None:
    from pose2robot.sequences.bvh import load_bvh

    n = len(load_bvh(WALK)[1])
    for extra in (["--mapping", "euler"], ["--mapping", "bezier", "--serial"]):
        assert main(["stream", "--bvh", str(WALK), "--fast", "--json", *extra]) == 0
        out = capsys.readouterr().out
        summary = json.loads(out[out.index("{") :])
        assert summary["frames"] >= n - 5 and summary["lost_frames"] == 0  # leading T-pose frames are skipped
    with pytest.raises(SystemExit) as exc:  # argparse refuses an unknown mapping, naming the valid ones
        main(["stream", "--bvh", str(WALK), "--mapping", "nope"])
    assert exc.value.code == 2 and "choose from 'bezier', 'euler'" in capsys.readouterr().err
