"""One transfer's report: JSON, PNG figures and a self-contained HTML page (docs/reports.md).

:func:`build_report` computes everything in memory (a :class:`Report`: JSON document, HTML text and the
files by name) so the HTTP service can serve it without touching the disk; :func:`write_report` writes
it to a folder::

    report.json   report.html   curves.png   twins.png   [input.png]   [scene.html]

``scene.html`` is the interactive meshcat snapshot (``viewer.meshcat_view.static_html``, ~1.2 MB; it
carries meshcat's viewer script, so it is a separate file linked from the report, not embedded).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.reports import html as H
from pose2robot.reports.evaluation import Evaluation, evaluate
from pose2robot.reports.figures import curves_figure, input_picture, twins_picture
from pose2robot.robots import LABELS
from pose2robot.viewer.build import build_scene

REPORT_VERSION = 1


@dataclass(frozen=True, eq=False)
class Report:
    json: dict[str, Any]
    html: str
    files: dict[str, bytes] = field(default_factory=dict)  # name -> content, report.* included
    evaluation: Evaluation | None = None


def _round(x: Any) -> Any:
    if isinstance(x, float):
        return round(x, 4)
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_round(v) for v in x]
    return x


def build_report(
    transfer: Any,
    config: MappingConfig | None = None,
    ground_truth_m: np.ndarray | None = None,
    rgb: np.ndarray | None = None,
    source: dict[str, Any] | None = None,
    scene_html: bool = True,
) -> Report:
    """Report of a ``pipeline.Transfer`` mapped with ``config``. ``rgb``: the input image (image
    transfers) for the keypoint picture; ``source``: facts about the input shown as given (paths...)."""
    config = config or MappingConfig()
    t_all = time.perf_counter()
    timings: dict[str, float] = {}

    def timed(name: str, fn: Any, *args: Any) -> Any:
        t0 = time.perf_counter()
        out = fn(*args)
        timings[name] = (time.perf_counter() - t0) * 1e3
        return out

    ev = timed("evaluate", evaluate, transfer, ground_truth_m, config)
    scene = timed("scene", lambda: build_scene(transfer, mirror=config.mirror, ground_truth_m=ground_truth_m))
    files = {
        "curves.png": timed("curves_figure", curves_figure, ev),
        "twins.png": timed("twins_picture", twins_picture, scene),
    }
    if rgb is not None:
        kp = None if transfer.estimate is None else transfer.estimate.keypoints_2d_px
        files["input.png"] = timed("input_picture", input_picture, rgb, kp, 800)
    if scene_html:
        from pose2robot.viewer.meshcat_view import static_html  # meshcat and zmq load only for this file

        files["scene.html"] = timed("scene_html", static_html, scene).encode("utf-8")
    mapping = transfer.mapping
    doc: dict[str, Any] = {
        "pose2robot_report": REPORT_VERSION,
        "input": {"source": transfer.source, "mirror": config.mirror, **(source or {})},
        "robot": {
            "name": mapping.robot,
            "label": LABELS[mapping.robot],
            "joints": len(mapping.joint_names),
            "reachable": mapping.reachable,
            "direction_errors_deg": dict(
                zip(
                    ("left_upper_arm", "left_forearm", "right_upper_arm", "right_forearm"),
                    map(float, mapping.direction_errors_deg()),
                    strict=True,
                )
            ),
        },
        **ev.to_json(),
        "verdict": transfer.verdict.to_json(),
        "transfer": transfer.to_json(),
        "timings_ms": dict(transfer.timings_ms),
        "files": sorted(files),
    }
    t0 = time.perf_counter()
    page = report_html(doc, files)
    timings["html"] = (time.perf_counter() - t0) * 1e3
    timings["total"] = (time.perf_counter() - t_all) * 1e3
    doc["report_timings_ms"] = timings
    doc = _round(doc)
    files["report.json"] = (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode("utf-8")
    files["report.html"] = page.encode("utf-8")
    return Report(doc, page, files, ev)


def write_report(report: Report, out_dir: str | Path) -> list[Path]:
    """Write every file of the report into ``out_dir`` (created); returns the paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file; give a folder for the report")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, content in report.files.items():
        (out / name).write_bytes(content)
        paths.append(out / name)
    return paths


def _arms_phrase(mirror: bool, robot: str = "YuMi") -> str:
    """How the person's arms were given to the robot (``MappingConfig.mirror``), in words."""
    if mirror:
        return f"mirrored (the person's left arm drives {robot}'s right arm: operator facing the robot)"
    return f"not mirrored (the person's left arm drives {robot}'s left arm)"


def _robot_label(doc: dict[str, Any]) -> str:
    return str(doc.get("robot", {}).get("label", "YuMi"))


def _input_fact(key: str, value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    return H.fmt(value)


def twins_caption(doc: dict[str, Any]) -> str:
    """The caption of ``twins.png``, naming only what the picture shows (``viewer.build.build_scene``):
    the input skeleton (blue) for image and skeleton transfers, the ground truth (green) when given."""
    overlays = []
    if doc["transfer"]["source"] in ("image", "skeleton"):
        overlays.append("the mapped input skeleton in blue")
    if doc.get("errors_vs_ground_truth") is not None or doc["accuracy"].get("type_i") is not None:
        overlays.append("the ground truth in green")
    with_ = f", with {' and '.join(overlays)}" if overlays else ""
    return (
        f"human twin (left{with_}) and {_robot_label(doc)} twin (right); arm Bezier curves: orange (human), "
        "magenta (robot); "
        "dots: the 7 sample points each curve is compared at"
    )


def _verdict_html(verdict: dict[str, Any]) -> str:
    """The transfer's verdict (pose2robot/verdict.py): ok, or uncertain with each reason."""
    head = f"<h2>Verdict: {H.fmt(verdict['status'])}</h2><p>judged: {H.fmt(verdict['basis'])}"
    if not verdict["reasons"]:
        return head + "</p>"
    items = "".join(f"<li>{H.fmt(r['message'])}</li>" for r in verdict["reasons"])
    return head + " · not sent to a robot without a confirmation</p><ul>" + items + "</ul>"


def report_html(doc: dict[str, Any], files: dict[str, bytes]) -> str:
    """The HTML page of a report document (images embedded)."""
    tr = doc["transfer"]
    inp = doc["input"]
    label = _robot_label(doc)
    parts = [
        "<p>"
        + " · ".join(f"<b>{H.fmt(k)}</b>: {_input_fact(k, v)}" for k, v in inp.items() if k != "mirror")
        + f" · <b>robot</b>: {H.fmt(label)} ({len(tr['robot']['joints'])} joints)"
        + f" · <b>arms</b>: {_arms_phrase(bool(inp.get('mirror')), label)} · <b>transfer</b>: {H.fmt(tr['id'])}</p>"
    ]
    pics = []
    if "input.png" in files:
        pics.append(
            f"<td>{H.img(files['input.png'], 'input image with estimated 2D keypoints')}<br>"
            "input image, estimated 2D keypoints</td>"
        )
    pics.append(f"<td>{H.img(files['twins.png'], f'human twin and {label} twin')}<br>{twins_caption(doc)}</td>")
    parts.append(f"<table><tr>{''.join(pics)}</tr></table>")
    parts.append(_verdict_html(doc["verdict"]))
    parts.append("<h2>Accuracy</h2>" + H.accuracy_table(doc["accuracy"]))
    acc = doc["accuracy"]
    parts.append(
        '<p class="note">Eq. 20–22 of paper 001 with d = '
        f"{H.fmt(acc['d'], 0)}, arms normalised to {H.fmt(acc['arm_length_cm'], 0)} cm;"
        " mm = mean distance of the 7 sample points; ° = upper arm / forearm direction error. "
        "Definitions: docs/reports.md and docs/mapping.md.</p>"
    )
    hands = H.hand_table(acc.get("type_ii"))
    if hands:
        parts.append(
            "<h2>Hands</h2>" + hands + '<p class="note">Angle between the person\'s hand direction (wrist → '
            "knuckles, from the skeleton's hand points) and the robot's (flange approach axis), and between the "
            "palm normal and the flange x axis; – = that hand was not seen, its wrist joints stay at 0. Beside "
            "type II, not part of it (docs/mapping.md).</p>"
        )
    if doc.get("errors_vs_ground_truth"):
        errs = doc["errors_vs_ground_truth"]
        parts.append("<h2>Errors against the ground truth</h2>" + H.joint_error_table(errs))
        parts.append(
            f'<p class="note">{H.fmt(errs["alignment"])}; “skeleton” = the mapped input skeleton '
            "(estimate), “twin” = the corrected human twin; angle = interior joint angle.</p>"
        )
    parts.append("<h2>Arm curves</h2>" + H.img(files["curves.png"], "normalised arm Bezier curves"))
    joints = tr["robot"]["joints"]
    rows = [[H.fmt(n), H.fmt(float(np.degrees(v)), 2)] for n, v in joints.items()]
    parts.append(f"<h2>{H.fmt(label)} joint targets</h2>" + H.table(["joint", "deg"], rows))
    if tr.get("saturated"):
        parts.append(f"<p>At joint limits (pose not fully reachable): {H.fmt(', '.join(tr['saturated']))}</p>")
    trows = [[H.fmt(k), H.fmt(v, 1)] for k, v in doc["timings_ms"].items()]
    parts.append("<h2>Timings (ms)</h2>" + H.table(["transfer stage", "ms"], trows))
    links = ['<a href="report.json">report.json</a>']
    if "scene.html" in files:
        links.append('<a href="scene.html">scene.html</a> (interactive 3D view, opens offline)')
    parts.append("<p>Files beside this page: " + ", ".join(links) + "</p>")
    return H.page("pose2robot transfer report", "\n".join(parts))
