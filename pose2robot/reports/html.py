"""Self-contained HTML pages of reports: inline CSS, images as base64 ``data:`` URLs, no scripts, no links
to anything outside the page except the relative files written beside it (``report.json``,
``scene.html``)."""

from __future__ import annotations

import base64
import html
from typing import Any

_CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1200px; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; vertical-align: middle; }
th { background: #f0f0f4; } td.l, th.l { text-align: left; }
tr.mean td { font-weight: bold; background: #fafae8; }
img { max-width: 100%; } .thumb img { height: 120px; max-width: none; }
.note { color: #666; font-size: 0.9em; }
"""


def data_url(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def img(png: bytes, alt: str) -> str:
    return f'<img src="{data_url(png)}" alt="{html.escape(alt)}">'


def fmt(x: Any, digits: int = 2) -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return html.escape(str(x))


def page(title: str, body: str) -> str:
    return (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{_CSS}</style></head>\n<body>\n<h1>{html.escape(title)}</h1>\n{body}\n</body></html>\n"
    )


def table(header: list[str], rows: list[list[str]], row_classes: list[str] | None = None) -> str:
    """Cells are HTML already (escape text with :func:`fmt`); the first column is left-aligned."""
    head = "".join(f'<th class="l">{h}</th>' if i == 0 else f"<th>{h}</th>" for i, h in enumerate(header))
    body = []
    for k, row in enumerate(rows):
        cls = f' class="{row_classes[k]}"' if row_classes and row_classes[k] else ""
        cells = "".join(f'<td class="l">{c}</td>' if i == 0 else f"<td>{c}</td>" for i, c in enumerate(row))
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def accuracy_table(acc: dict[str, Any]) -> str:
    """Type I / II per arm (%), mean sample-point distance (mm) and direction errors (deg)."""
    rows = []
    for kind in ("type_i", "type_ii"):
        a = acc.get(kind)
        label = {"type_i": "type I (ground truth vs twin)", "type_ii": "type II (twin vs robot)"}[kind]
        if a is None:
            rows.append([label, "–", "–", "–", "–", "–", "–", "–"])
            continue
        mm, deg = a["mean_position_error_mm"], a["direction_error_deg"]
        rows.append(
            [label, fmt(a["left"]), fmt(a["right"]), fmt(a["mean"]), fmt(mm["left"], 1), fmt(mm["right"], 1)]
            + [f"{fmt(deg[s]['upper_arm'], 1)} / {fmt(deg[s]['forearm'], 1)}" for s in ("left", "right")]
        )
    return table(
        ["accuracy", "left %", "right %", "mean %", "left mm", "right mm", "left upper/fore °", "right upper/fore °"],
        rows,
    )


def hand_table(type_ii: dict[str, Any] | None) -> str:
    """The hand-direction and palm-normal errors (deg) of type II's sides with a seen hand; "" without hands."""
    if not type_ii or not type_ii.get("hand_direction_error_deg"):
        return ""
    hand, palm = type_ii["hand_direction_error_deg"], type_ii["palm_normal_error_deg"]
    rows = [[side, fmt(hand.get(side), 1), fmt(palm.get(side), 1)] for side in ("left", "right")]
    return table(["robot arm", "hand direction °", "palm normal °"], rows)


def joint_error_table(errors: dict[str, Any]) -> str:
    """Per joint: position error (mm), segment direction error and interior angle error (deg)."""
    kinds = [k for k in ("skeleton", "twin") if errors.get(k)]
    header = ["joint"] + [f"{k} {q}" for k in kinds for q in ("mm", "segment °", "angle °")]
    names = list(errors[kinds[0]]["position_mm"]) if kinds else []
    rows = [
        [fmt(n)]
        + [
            fmt(errors[k][q].get(n), 1)
            for k in kinds
            for q in ("position_mm", "segment_direction_deg", "joint_angle_deg")
        ]
        for n in names
    ]
    means = ("mpjpe_twin_mm", "mean_segment_direction_deg", "mean_joint_angle_deg")
    rows.append(["MPJPE / mean"] + [fmt(errors[k][q], 1) for k in kinds for q in means])
    return table(header, rows, [""] * len(names) + ["mean"])
