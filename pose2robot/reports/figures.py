"""Report pictures as PNG bytes: the arm curves (matplotlib), both twins (CPU render), the input image.

* :func:`curves_figure` — per arm (rows: left, right) two projections of the **normalised** arms the
  accuracy compares (``mapping/accuracy.py``: shoulder at 0, segment directions kept, canonical
  lengths, cm): front view (y left → right, z up; as seen by someone facing the person or robot) and
  side view (x forward → right, z up). For the human twin (chest frame), the robot (``yumi_body``) and,
  when given, the ground truth (its chest frame): the 7 equidistant control points (squares), the 6th-
  degree Bezier curve (line) and its sample points C(k/6) (dots), which Eq. 20 compares point by point.
* :func:`twins_picture` — the viewer scene rendered on the CPU (``viewer/render.py``), seen from the
  scene's own view direction but framed so that everything in it fits (:func:`framed_camera`): raised
  hands, the robot and the table are never cut off.
* :func:`input_picture` — the input photo with the estimated 2D keypoints and bones; optionally shrunk
  to a thumbnail.
"""

from __future__ import annotations

import io
from dataclasses import replace

import cv2
import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from pose2robot.mapping.accuracy import canonical_arm
from pose2robot.mapping.bezier import SPLIT_BERNSTEIN, equidistant_control_points, evaluate
from pose2robot.metrics import skeleton_chest_arms
from pose2robot.reports.evaluation import Evaluation
from pose2robot.twins.human.joints import PARENT_INDEX, SIDES
from pose2robot.twins.human.skeleton import mirror_skeleton
from pose2robot.viewer.render import render_scene
from pose2robot.viewer.scene import CameraView, LineNode, MeshNode, PointsNode, Scene
from pose2robot.vision.synth.camera import look_at

#: Projections (title, horizontal axis index, vertical axis index, axis labels).
VIEWS = (("front", 1, 2, ("y left (cm)", "z up (cm)")), ("side", 0, 2, ("x forward (cm)", "z up (cm)")))
COLOURS = {"human twin": "#f07010", "robot": "#d00070", "ground truth": "#10a030"}
#: (line width, line style, marker size): the twin wide underneath, the robot thin and dashed on top, so
#: both stay visible where they coincide (type II near 100 %).
STYLES = {"human twin": (5.0, "-", 6), "robot": (1.6, "--", 3), "ground truth": (2.2, "-", 4)}
_U = np.linspace(0.0, 1.0, 61)


def png_bytes(rgb: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def _arm_curves(arms: dict[str, np.ndarray], arm_length_cm: float) -> dict[str, tuple[np.ndarray, ...]]:
    """side -> (control points (7, 3), dense curve (61, 3), sample points (7, 3)) of the normalised arm."""
    out: dict[str, tuple[np.ndarray, ...]] = {}
    for side in SIDES:
        cp = equidistant_control_points(canonical_arm(arms[side], arm_length_cm))
        out[side] = (cp, evaluate(cp, _U), SPLIT_BERNSTEIN @ cp)
    return out


def curves_figure(ev: Evaluation, dpi: int = 90) -> bytes:
    """PNG of the normalised arm curves of twin, robot and ground truth (module docstring)."""
    mapping = ev.transfer.mapping
    L = ev.config.arm_length_cm
    sets = {"human twin": _arm_curves(mapping.human_arms_chest, L)}
    if ev.ground_truth_m is not None:
        gt = mirror_skeleton(ev.ground_truth_m) if ev.config.mirror else ev.ground_truth_m
        sets["ground truth"] = _arm_curves(skeleton_chest_arms(gt), L)
    sets["robot"] = _arm_curves(mapping.robot_arms, L)  # last: thin and dashed on top
    fig = Figure(figsize=(9, 8.4), dpi=dpi)  # no pyplot: no global state, safe in a server thread
    axes = fig.subplots(2, 2)
    for row, side in enumerate(SIDES):
        acc = getattr(ev.type_ii, side)
        title = f"{side} arm: type II {acc.accuracy_pct:.1f} %"
        if ev.type_i is not None:
            title += f", type I {getattr(ev.type_i, side).accuracy_pct:.1f} %"
        for col, (view, h, v, labels) in enumerate(VIEWS):
            ax = axes[row, col]
            for name, curves in sets.items():
                cp, dense, samples = curves[side]
                c, (lw, ls, ms) = COLOURS[name], STYLES[name]
                ax.plot(dense[:, h], dense[:, v], ls, color=c, lw=lw, alpha=0.8, label=f"{name} curve")
                ax.plot(cp[:, h], cp[:, v], "s", mfc="none", mec=c, ms=ms + 3, label=f"{name} control points")
                ax.plot(samples[:, h], samples[:, v], "o", color=c, ms=ms)
            ax.plot([0], [0], "k+", ms=12)
            ax.set_xlabel(labels[0])
            ax.set_ylabel(labels[1])
            ax.set_title(f"{title}\n{view} view", fontsize=9)
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(f"Normalised arm curves (arm length {L:g} cm; + = shoulder; dots = samples C(k/6))", fontsize=10)
    # fixed margins: tight_layout would cost ~0.8 s (it draws the figure once more to measure it)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.14, top=0.9, wspace=0.25, hspace=0.42)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def scene_points_world(scene: Scene) -> np.ndarray:
    """(N, 3) every point the scene draws: mesh vertices, line and point-set points (world, m)."""
    parts = []
    for node in scene.nodes:
        if isinstance(node, MeshNode):
            parts.append(node.world_vertices())
        elif isinstance(node, LineNode | PointsNode):
            parts.append(np.asarray(node.points, dtype=float).reshape(-1, 3))
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def framed_camera(scene: Scene, width: int, height: int, fov_deg: float = 60.0, margin_px: float = 16.0) -> CameraView:
    """The scene's view direction, aimed at the centre of everything drawn and backed off until every point
    lies ``margin_px`` inside the ``width x height`` picture (pinhole, vertical field of view ``fov_deg``).

    With ``eye = target + D u`` (``u`` the unit vector target -> eye) a point at camera offset ``c`` from
    the target sits at depth ``c_z + D``; it fits when ``|c_x| <= t_x (c_z + D)`` and ``|c_y| <= t_y (c_z +
    D)``, ``t = (half size - margin) / focal``, so ``D`` is the largest of ``|c_x| / t_x - c_z`` and
    ``|c_y| / t_y - c_z`` (and at least 0.5 m in front of every point)."""
    p = scene_points_world(scene)
    if len(p) == 0:
        return scene.camera
    u = scene.camera.eye - scene.camera.target
    u = u / np.linalg.norm(u)
    target = 0.5 * (p.min(axis=0) + p.max(axis=0))
    R = look_at(target + u, target)[:3, :3]
    c = (p - target) @ R.T
    focal = 0.5 * height / np.tan(np.radians(fov_deg) / 2.0)
    t_x, t_y = (max(0.5 * width - margin_px, 1.0) / focal, max(0.5 * height - margin_px, 1.0) / focal)
    D = max(float(np.max(np.abs(c[:, 0]) / t_x - c[:, 2])), float(np.max(np.abs(c[:, 1]) / t_y - c[:, 2])))
    D = max(D, float(np.max(0.5 - c[:, 2])))
    return CameraView(eye=target + D * u, target=target)


def twins_picture(scene: Scene, width: int = 800, height: int = 600) -> bytes:
    """PNG of both twins, skeleton and curves, rendered on the CPU and framed to show all of it."""
    framed = replace(scene, camera=framed_camera(scene, width, height))
    return png_bytes(render_scene(framed, width, height))


def input_picture(rgb: np.ndarray, keypoints_px: np.ndarray | None, max_side: int | None = None) -> bytes:
    """PNG of the input image with 2D keypoints and bones drawn, shrunk first (INTER_AREA) so its longer
    side is at most ``max_side`` pixels (thumbnails keep visible keypoints)."""
    img = np.ascontiguousarray(rgb)
    h, w = img.shape[:2]
    f = 1.0
    if max_side is not None and max(h, w) > max_side:
        f = max_side / max(h, w)
        img = cv2.resize(img, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
    else:
        img = img.copy()
    if keypoints_px is not None:
        thick = max(1, round(max(img.shape[:2]) / 250))
        kp = np.round(np.asarray(keypoints_px) * f * 16).astype(int)
        for j, parent in enumerate(PARENT_INDEX):
            if parent >= 0:
                cv2.line(img, tuple(kp[parent]), tuple(kp[j]), (30, 90, 240), thick, cv2.LINE_AA, shift=4)
        for p in kp:
            cv2.circle(img, tuple(p), (thick + 1) * 16, (250, 200, 0), -1, cv2.LINE_AA, shift=4)
    return png_bytes(img)
