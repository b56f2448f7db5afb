"""A transfer as one self-contained HTML page (no scripts, no external files): figures, tables and two
orthographic SVG views (front, side) of the human twin and the YuMi arms.

Front view: looking at the person / robot from the front (camera on +x), screen right = +y (their left),
up = +z. Side view: from their right (camera on -y), screen right = +x (forward), up = +z.
"""

from __future__ import annotations

import html
import json
import time
from typing import Any

import numpy as np

from pose2robot.pipeline import Transfer
from pose2robot.service.views import transfer_json

_VIEWS = {"front": (1, 2), "side": (0, 2)}  # screen x axis, screen up axis (indices into x, y, z)
_STYLE = """body{font-family:system-ui,sans-serif;margin:24px;color:#222}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3}td:first-child{text-align:left}
svg{border:1px solid #ddd;background:#fafafa;margin:4px}.figs{display:flex;flex-wrap:wrap}"""


def _svg(polylines: list[tuple[np.ndarray, str]], view: str, size: int = 220) -> str:
    """Polylines (n, 3) with colours, projected on the ``view`` plane and fitted into a square."""
    ax, up = _VIEWS[view]
    pts = np.concatenate([p for p, _ in polylines])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, span = (lo + hi) / 2, max(float(np.max(hi - lo)), 1e-6) * 1.15
    scale = size / span

    def xy(p: np.ndarray) -> str:
        return " ".join(
            f"{size / 2 + (q[ax] - centre[ax]) * scale:.1f},{size / 2 - (q[up] - centre[up]) * scale:.1f}"
            for q in p
        )

    lines = "".join(
        f'<polyline points="{xy(p)}" fill="none" stroke="{c}" stroke-width="3" stroke-linecap="round"/>'
        for p, c in polylines
    )
    return (
        f'<svg width="{size}" height="{size}" viewBox="0 0 {size} {size}"><title>{view}</title>{lines}'
        f'<text x="4" y="14" font-size="11">{view}</text></svg>'
    )


def _human_lines(view: dict[str, Any]) -> list[tuple[np.ndarray, str]]:
    pts = view["human"]["points_body_m"]
    colour = {"left": "#c0392b", "right": "#2471a3"}
    return [
        (np.array([pts[a], pts[b]]), colour.get(b.split("_")[0], "#555")) for a, b in view["human"]["bones"]
    ]


def _robot_lines(view: dict[str, Any]) -> list[tuple[np.ndarray, str]]:
    arms = view["robot"]["arms_yumi_body_m"]
    base = np.array([arms["left"][0], [0.0, 0.0, 0.0], arms["right"][0]])
    return [(base, "#777"), (np.array(arms["left"]), "#c0392b"), (np.array(arms["right"]), "#2471a3")]


def _table(head: list[str], rows: list[list[Any]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def transfer_report_html(transfer: Transfer) -> str:
    """The report page of one transfer."""
    data = transfer_json(transfer)
    acc = data["accuracy"]["type_ii"]
    joints = data["robot"]["joints"]
    actual = (data.get("plc") or {}).get("actual", {})
    joint_rows = [
        [n, f"{v:.4f}", f"{np.degrees(v):.2f}", f"{np.degrees(actual[n]):.2f}" if n in actual else "-"]
        for n, v in joints.items()
    ]
    acc_rows = [
        [
            side,
            f"{acc[side]:.2f}",
            f"{acc['mean_position_error_mm'][side]:.1f}",
            f"{acc['direction_error_deg'][side]['upper_arm']:.2f}",
            f"{acc['direction_error_deg'][side]['forearm']:.2f}",
        ]
        for side in ("left", "right")
    ]
    parts = [
        f"<h1>Transfer {html.escape(transfer.id)}</h1>",
        f"<p>source: {html.escape(transfer.source)} &middot; created "
        f"{time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(transfer.created_s))} &middot; "
        f"limits ok: {data['limits_ok']} &middot; "
        f"saturated: {html.escape(', '.join(data['saturated']) or 'none')}</p>",
        f"<h2>Accuracy type II: {acc['mean']:.2f} %</h2>",
        _table(
            ["arm", "accuracy %", "mean position error mm", "upper arm dir. err. °", "forearm dir. err. °"],
            acc_rows,
        ),
    ]
    if "type_ii_robot_actual" in data["accuracy"]:
        parts.append(
            f"<p>robot read-back vs twin: {data['accuracy']['type_ii_robot_actual']['mean']:.2f} %</p>"
        )
    parts += ['<h2>Human twin and YuMi</h2><div class="figs">']
    parts += [_svg(_human_lines(data["view"]), v) for v in _VIEWS]
    parts += [_svg(_robot_lines(data["view"]), v) for v in _VIEWS]
    parts += [
        "</div><h2>YuMi joints</h2>",
        _table(["joint", "target rad", "target °", "actual °"], joint_rows),
        "<h2>Timings (ms)</h2>",
        _table(list(data["timings_ms"]), [list(data["timings_ms"].values())]),
    ]
    if data.get("skeleton", {}).get("confidence"):
        conf = data["skeleton"]["confidence"]
        parts += [
            "<h2>Keypoint confidence</h2>",
            _table(["joint", "confidence"], [[k, v] for k, v in conf.items()]),
        ]
    parts.append(
        f"<details><summary>JSON</summary><pre>{html.escape(json.dumps(data, indent=1))}</pre></details>"
    )
    return (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>pose2robot transfer '
        f"{html.escape(transfer.id)}</title><style>{_STYLE}</style></head><body>{''.join(parts)}</body></html>"
    )
