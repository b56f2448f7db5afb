"""``python -m pose2robot map --skeleton FILE [--json] [--mirror]``: good input and bad input.

Bad input must exit 2 with one clear stderr line naming the problem, nothing on stdout and no traceback;
a JSON-lines file is streamed instead (every good line answered, every bad line named on stderr, exit 2
at the end), unless ``--fail-fast`` asks for the whole file to be checked first. Every case runs in a subprocess
(``.venv/bin/python -m pose2robot map ...``); an interpreter start costs 0.7-2 s of CPU here, so by default
only a few cases do, the rest are marked ``slow`` (run them with ``-m slow``) and every case also runs
in-process through ``pose2robot.cli.main.main`` (an escaping exception = a traceback; Python warnings
count as extra stderr lines).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pose2robot.cli.main import main
from pose2robot.mapping.retarget import MappingConfig, map_skeleton
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import read_skeleton_file
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

REPO = Path(__file__).resolve().parents[2]
CMU = REPO / "tests" / "data" / "mocap_skeletons_cmu.jsonl"
EXPECTED_ORDER = [f"yumi_joint_{a}_{s}" for s in ("l", "r") for a in (1, 2, 7, 3, 4, 5, 6)]


def _good_obj() -> dict:
    """A reachable pose: the twin's rest pose with the left arm raised forward and the right elbow bent."""
    p = HumanTwin.default().rest_positions_m.copy()
    by = dict(zip(JOINT_NAMES, p, strict=True))
    by["left_elbow"] = by["left_shoulder"] + [0.25, 0.05, -0.15]
    by["left_wrist"] = by["left_elbow"] + [0.2, 0.1, 0.05]
    by["right_wrist"] = by["right_elbow"] + [0.2, 0.0, 0.1]
    return {"joints": {n: [float(v) for v in by[n]] for n in JOINT_NAMES}, "units": "m"}


def _with(**joints) -> dict:
    obj = _good_obj()
    obj["joints"].update(joints)
    return obj


def _without(name: str) -> dict:
    obj = _good_obj()
    del obj["joints"][name]
    return obj


def _text(obj) -> str:
    return json.dumps(obj)


GOOD = _good_obj()
SENTINEL = 12345.678  # a coordinate replaced by raw JSON text (NaN, 1e999, huge integers)
J = GOOD["joints"]
CMU_LINES = CMU.read_text().splitlines()


def _reachable_lines(lines: list[str], n: int) -> list[str]:
    """The first ``n`` lines whose skeleton YuMi reaches (keeps the subprocesses on the fast path)."""
    out = []
    for line in lines:
        if not map_skeleton(_p(json.loads(line))).saturated:
            out.append(line)
        if len(out) == n:
            return out
    raise AssertionError("too few reachable skeletons in the CMU test file")


def _p(obj: dict) -> np.ndarray:
    scale = {"m": 1.0, "cm": 0.01, "mm": 0.001}[obj.get("units", "m")]
    return np.array([obj["joints"][n] for n in JOINT_NAMES]) * scale


GOOD_LINES = _reachable_lines(CMU_LINES, 4)


@dataclass(frozen=True)
class Case:
    name: str
    content: str | bytes | None  # None: do not create the file
    pattern: str  # regex the one stderr line must match
    args: tuple[str, ...] = ("--json",)
    is_dir: bool = False


def _raw(joint: str, raw: str) -> str:
    """The good skeleton as JSON text with one coordinate of ``joint`` written as ``raw``."""
    return _text(_with(**{joint: [0.0, 0.1, SENTINEL]})).replace(str(SENTINEL), raw)


BAD_CASES = [
    Case("missing_joint", _text(_without("left_elbow")), r"missing joint\(s\) left_elbow"),
    Case("extra_joint", _text(_with(left_toe=[0.0, 0.1, -0.9])), r"unknown joint\(s\) left_toe"),
    Case("nan_literal", _raw("head", "NaN"), r"joint head has a non-finite coordinate"),
    Case("inf_1e999", _raw("right_knee", "1e999"), r"joint right_knee has a non-finite coordinate"),
    Case("coincident_joints", _text(_with(left_elbow=J["left_shoulder"])), r"left_shoulder and left_elbow coincide"),
    Case("two_coordinates", _text(_with(neck=[0.0, 0.5])), r"neck must be a list of 3 numbers"),
    Case("nested_coordinates", _text(_with(neck=[[0.0, 0.0, 0.5]])), r"neck must be a list of 3 numbers"),
    Case("strings", _text(_with(left_wrist=["0.1", "0.2", "0.3"])), r"left_wrist must be a list of 3 numbers"),
    Case(
        "units_furlong", _text({**GOOD, "units": "furlong"}), r"'furlong'; valid units are \['cm', 'inch', 'm', 'mm'\]"
    ),
    Case("empty_file", "", r"is empty"),
    Case("whitespace_only", "  \n\t\n   \n", r"is empty"),
    Case("not_json", "this is not json {", r"not valid JSON"),
    Case("json_list", _text([GOOD, GOOD]), r"expected a JSON object.*got list"),
    Case("joints_not_object", _text({"joints": [[0, 0, 0]] * 15}), r'"joints" must be an object'),
    Case("no_joints_key", _text({"units": "m"}), r'missing "joints"'),
    Case("nonexistent_path", None, r"does not exist"),
    Case("directory", None, r"cannot read", is_dir=True),
    Case("not_utf8", b"\xff\xfe\x00{bad", r"UTF-8"),
    Case(
        "jsonl_bad_json_line_fail_fast",
        "\n".join([*GOOD_LINES[:2], "{oops", *GOOD_LINES[2:]]),
        r":3: not valid JSON",
        args=("--json", "--fail-fast"),
    ),
    Case(
        "jsonl_bad_skeleton_line_fail_fast",
        "\n".join([*GOOD_LINES[:3], _text(_without("head")), GOOD_LINES[3]]),
        r":4: missing joint\(s\) head",
        args=("--json", "--fail-fast"),
    ),
    Case("bad_input_table_mode", _text(_without("pelvis")), r"missing joint\(s\) pelvis", args=()),
]

FORMER_BUG_CASES = [
    (
        Case("units_not_a_string", _text({**GOOD, "units": ["m"]}), r"units"),
        'BUG: skeleton.parse_skeleton_json: "units": ["m"] (unhashable) -> TypeError traceback, exit 1 '
        "(`units not in UNIT_TO_M` on a list)",
    ),
    (
        Case("huge_integer", _raw("head", "1" + "0" * 400), r"head"),
        "BUG: skeleton.parse_skeleton_json: an integer literal too large for a float (1 followed by 400 "
        "zeros) -> OverflowError traceback from math.isfinite, exit 1",
    ),
    (
        Case("coincident_shoulders", _text(_with(right_shoulder=J["left_shoulder"])), r"shoulder"),
        "BUG: left_shoulder == right_shoulder passes validation (only parent-child segments are checked); "
        "the chest frame then fails: ValueError traceback from theorem._unit, exit 1",
    ),
    (
        Case("coincident_hips", _text(_with(right_hip=J["left_hip"])), r"hip"),
        "BUG: left_hip == right_hip passes validation; the torso frame becomes NaN (RuntimeWarning lines "
        "on stderr) and the error names the wrong problem ('left arm joint vector q7 contains non-finite "
        "values')",
    ),
    (
        Case("deeply_nested_json", "[" * 100_000 + "]" * 100_000, r"JSON"),
        "BUG: skeleton.read_skeleton_file: json.loads raises RecursionError (not JSONDecodeError) on deeply "
        "nested input -> traceback, exit 1",
    ),
]

GOOD_CASES = [
    Case("good_json", _text(GOOD), ""),
    Case("good_table", _text(GOOD), "", args=()),
    Case("good_mirror", _text(GOOD), "", args=("--json", "--mirror")),
    Case("good_jsonl", "\n".join(GOOD_LINES) + "\n", ""),
    Case(
        "good_pretty_cm",
        json.dumps({"joints": {n: [100 * v for v in J[n]] for n in JOINT_NAMES}, "units": "cm"}, indent=2),
        "",
    ),
]
#: Cases that run in a subprocess by default; every other subprocess run is marked slow.
DEFAULT_SUBPROCESS = {"jsonl_bad_skeleton_line_fail_fast", "good_jsonl", "jsonl_streamed_bad_lines"}


@dataclass(frozen=True)
class Outcome:
    returncode: int
    stdout: str
    stderr: str


def _write(case: Case, tmp: Path) -> Path:
    path = tmp / f"{case.name}.json"
    if case.is_dir:
        path.mkdir()
    elif isinstance(case.content, bytes):
        path.write_bytes(case.content)
    elif case.content is not None:
        path.write_text(case.content)
    return path


def run_subprocess(case: Case, tmp: Path) -> Outcome:
    argv = [sys.executable, "-m", "pose2robot", "map", "--skeleton", str(_write(case, tmp)), *case.args]
    proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=120)
    return Outcome(proc.returncode, proc.stdout, proc.stderr)


def run_in_process(case: Case, tmp: Path, capsys: pytest.CaptureFixture) -> Outcome:
    path = _write(case, tmp)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = main(["map", "--skeleton", str(path), *case.args])
    out, err = capsys.readouterr()
    err += "".join(f"{w.category.__name__}: {w.message}\n" for w in caught)
    return Outcome(rc, out, err)


def _mode_params(cases: list[Case], xfail_reasons: dict[str, str] | None = None) -> list:
    """(mode, case) params: every case in-process, and in a subprocess (slow unless in DEFAULT_SUBPROCESS)."""
    params = []
    for mode in ("in_process", "subprocess"):
        for case in cases:
            marks = []
            if mode == "subprocess" and case.name not in DEFAULT_SUBPROCESS:
                marks.append(pytest.mark.slow)
            if xfail_reasons:
                marks.append(pytest.mark.xfail(strict=True, reason=xfail_reasons[case.name]))
            params.append(pytest.param(mode, case, marks=marks, id=f"{mode}-{case.name}"))
    return params


@pytest.fixture
def run(tmp_path: Path, capsys: pytest.CaptureFixture):
    def _run(mode: str, case: Case) -> Outcome:
        if mode == "in_process":
            return run_in_process(case, tmp_path, capsys)
        return run_subprocess(case, tmp_path)

    return _run


def _assert_clean_error(case: Case, outcome: Outcome) -> None:
    assert "Traceback" not in outcome.stdout + outcome.stderr, outcome.stderr
    assert outcome.returncode == 2, outcome.stderr
    assert outcome.stdout == ""  # no partial output (a one-document file, or a JSON-lines file with --fail-fast)
    lines = outcome.stderr.strip().splitlines()
    assert len(lines) == 1, outcome.stderr
    assert lines[0].startswith("pose2robot map: error: ")
    assert re.search(case.pattern, lines[0]), lines[0]


@pytest.mark.parametrize(("mode", "case"), _mode_params(BAD_CASES))
def test_bad_input_exits_2_with_one_clear_line(mode: str, case: Case, run) -> None:
    _assert_clean_error(case, run(mode, case))


@pytest.mark.parametrize(("mode", "case"), _mode_params([c for c, _ in FORMER_BUG_CASES]))
def test_bad_input_exits_2_former_bugs(mode: str, case: Case, run) -> None:
    """Inputs that once escaped as tracebacks (their bug descriptions are kept in FORMER_BUG_CASES)."""
    _assert_clean_error(case, run(mode, case))


def _check_output_object(out: dict) -> None:
    twin = out["human_twin"]["joints"]
    assert list(twin) == list(JOINT_NAMES)
    q = np.array(list(twin.values()))
    assert q.shape == (15, 4) and np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert out["robot"]["order"] == EXPECTED_ORDER == list(URDF_JOINT_NAMES)
    assert list(out["robot"]["joints"]) == EXPECTED_ORDER
    for key in ("left", "right", "mean"):
        assert np.isfinite(out["accuracy"]["type_ii"][key])
    assert out["limits_ok"] is True


def _q(out: dict) -> np.ndarray:
    return np.array([out["robot"]["joints"][n] for n in EXPECTED_ORDER])


GOOD_BY_NAME = {c.name: c for c in GOOD_CASES}


def _good(name: str) -> list:
    return _mode_params([GOOD_BY_NAME[name]])


@pytest.mark.parametrize(("mode", "case"), _good("good_json"))
def test_good_json(mode: str, case: Case, run) -> None:
    outcome = run(mode, case)
    assert outcome.returncode == 0 and outcome.stderr == ""
    [line] = outcome.stdout.splitlines()
    out = json.loads(line)
    _check_output_object(out)
    assert np.allclose(_q(out), map_skeleton(_p(GOOD)).q_rad, atol=1e-12)
    assert out["accuracy"]["type_ii"]["mean"] > 99.99  # a reachable pose


@pytest.mark.parametrize(("mode", "case"), _good("good_mirror"))
def test_good_mirror_matches_in_process_mirror(mode: str, case: Case, run) -> None:
    outcome = run(mode, case)
    assert outcome.returncode == 0
    out = json.loads(outcome.stdout)
    _check_output_object(out)
    assert np.allclose(_q(out), map_skeleton(_p(GOOD), MappingConfig(mirror=True)).q_rad, atol=1e-12)
    assert not np.allclose(_q(out), map_skeleton(_p(GOOD)).q_rad)


@pytest.mark.parametrize(("mode", "case"), _good("good_jsonl"))
def test_good_jsonl_one_line_per_input_line(mode: str, case: Case, run) -> None:
    outcome = run(mode, case)
    assert outcome.returncode == 0 and outcome.stderr == ""
    lines = outcome.stdout.splitlines()
    assert len(lines) == len(GOOD_LINES) == 4
    for in_line, out_line in zip(GOOD_LINES, lines, strict=True):
        out = json.loads(out_line)
        _check_output_object(out)
        assert np.allclose(_q(out), map_skeleton(_p(json.loads(in_line))).q_rad, atol=1e-12)


@pytest.mark.parametrize(("mode", "case"), _good("good_pretty_cm"))
def test_good_pretty_printed_json_in_cm(mode: str, case: Case, run) -> None:
    outcome = run(mode, case)
    assert outcome.returncode == 0
    out = json.loads(outcome.stdout)
    _check_output_object(out)
    assert np.allclose(_q(out), map_skeleton(_p(GOOD)).q_rad, atol=1e-9)


@pytest.mark.parametrize(("mode", "case"), _good("good_table"))
def test_good_table(mode: str, case: Case, run) -> None:
    outcome = run(mode, case)
    assert outcome.returncode == 0 and outcome.stderr == ""
    assert "accuracy type II" in outcome.stdout
    for name in EXPECTED_ORDER:
        assert name in outcome.stdout


def test_cmu_file_is_readable_as_skeletons() -> None:
    assert len(list(read_skeleton_file(CMU))) == len(CMU_LINES)


# ---- issue 13 item 9: JSON lines are streamed ---------------------------------------------------------

#: A JSON-lines file with good lines between bad ones (blank lines are skipped and keep the numbering).
STREAM_LINES = [
    GOOD_LINES[0],
    "{oops",  # line 2
    GOOD_LINES[1],
    "",
    _text(_without("head")),  # line 5
    _raw("left_wrist", "1e308"),  # line 6: one clear message, not "pelvis and neck coincide"
    GOOD_LINES[2],
    "x" * (2 << 20),  # line 8: longer than MAX_LINE_BYTES, skipped without decoding it
    GOOD_LINES[3],
]
STREAM_BAD = {
    2: r"not valid JSON",
    5: r"missing joint\(s\) head",
    6: r"left_wrist: a coordinate of 1e\+308 m",
    8: "MiB",
}
STREAM_CASE = Case("jsonl_streamed_bad_lines", "\n".join(STREAM_LINES) + "\n", "")


@pytest.mark.parametrize(("mode", "case"), _mode_params([STREAM_CASE]))
def test_jsonl_answers_every_good_line_and_names_every_bad_one(mode: str, case: Case, run) -> None:
    outcome = run(mode, case)
    assert "Traceback" not in outcome.stderr and outcome.returncode == 2, outcome.stderr
    answers = outcome.stdout.splitlines()
    assert len(answers) == len(GOOD_LINES)
    for in_line, out_line in zip(GOOD_LINES, answers, strict=True):
        assert np.allclose(_q(json.loads(out_line)), map_skeleton(_p(json.loads(in_line))).q_rad, atol=1e-12)
    errors = outcome.stderr.strip().splitlines()
    assert len(errors) == len(STREAM_BAD) + 1, outcome.stderr  # one line per bad line, then the summary
    for (lineno, pattern), line in zip(STREAM_BAD.items(), errors, strict=False):
        assert re.match(rf"pose2robot map: error: \S+\.json:{lineno}: ", line), line
        assert re.search(pattern, line), line
    assert "coincide" not in outcome.stderr and "RuntimeWarning" not in outcome.stderr
    assert re.search(r"4 of 8 skeletons .* are bad .* the other 4 were mapped", errors[-1]), errors[-1]


def test_fail_fast_prints_nothing_but_the_first_bad_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    outcome = run_in_process(Case("ff", STREAM_CASE.content, "", args=("--json", "--fail-fast")), tmp_path, capsys)
    assert outcome.returncode == 2 and outcome.stdout == ""
    [line] = outcome.stderr.strip().splitlines()
    assert re.search(r"ff\.json:2: not valid JSON", line), line


@pytest.mark.parametrize("robot", ["yumi", "nao"])
def test_fail_fast_and_streaming_give_the_same_answers(
    robot: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    content = "\n".join(GOOD_LINES) + "\n"
    streamed = run_in_process(Case("s", content, "", args=("--json", "--robot", robot)), tmp_path, capsys)
    checked = run_in_process(Case("s", content, "", args=("--json", "--robot", robot, "--fail-fast")), tmp_path, capsys)
    assert streamed.returncode == checked.returncode == 0
    assert streamed.stdout == checked.stdout and len(streamed.stdout.splitlines()) == len(GOOD_LINES)


def test_a_robot_profile_streams_too(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``--robot inmoov`` runs the same streaming path: the good lines answered, the bad one named."""
    content = "\n".join([GOOD_LINES[0], _text(_without("neck")), GOOD_LINES[1]])
    outcome = run_in_process(Case("p", content, "", args=("--robot", "inmoov")), tmp_path, capsys)
    assert outcome.returncode == 2
    assert outcome.stdout.count("InMoov joint targets (deg):") == 2
    assert re.search(r"p\.json:2: missing joint\(s\) neck", outcome.stderr)


def test_answers_come_while_the_file_is_still_being_written(tmp_path: Path) -> None:
    """Streaming, shown by order of events (no timing): through a FIFO, the first answer arrives after two
    lines are written and before the writer closes the file (the reader looks one line ahead)."""
    import os
    import select

    fifo = tmp_path / "live.jsonl"
    os.mkfifo(fifo)
    argv = [sys.executable, "-m", "pose2robot", "map", "--skeleton", str(fifo), "--json"]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with fifo.open("w") as writer:  # blocks until the command opens the FIFO
            writer.write(GOOD_LINES[0] + "\n" + GOOD_LINES[1] + "\n")
            writer.flush()
            ready, _, _ = select.select([proc.stdout], [], [], 120.0)  # generous: a loaded 2-core machine
            assert ready, "no answer while the file was still open: the command does not stream"
            first = json.loads(proc.stdout.readline())
            writer.write(GOOD_LINES[2] + "\n")
        rest = proc.stdout.read()  # not communicate(): it would skip what readline() has buffered
        err = proc.stderr.read()
        proc.wait(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert np.allclose(_q(first), map_skeleton(_p(json.loads(GOOD_LINES[0]))).q_rad, atol=1e-12)
    assert len(rest.splitlines()) == 2
