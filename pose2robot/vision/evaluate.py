"""Evaluation of the estimate path (ours and/or MediaPipe) as the product runs it: whole images in.

* 2D: PCK@0.2 (LSP convention, :mod:`.metrics`) on the LSPET validation split (:mod:`.lspet`), over the
  14 labelled LSP joints that are marked visible (our derived pelvis is reported per joint, not in the mean).
  An image where the backend finds no person counts every joint as missed. Also ``pck02_labelled_box``:
  the same with the person box given from the labels (``estimate(rgb, box=...)``, no person finding),
  which separates the finding's share of the error from the pose network's.
* 3D: MPJPE and PA-MPJPE (mm) on renders of held-out mocap takes (``synth_val_*.npz``): predicted
  root-relative camera-axis joints against the labels, both at the nominal stature (the network's output
  scale, :mod:`.skeleton3d`); plus MPJPE in the body frame (the product's output) and accuracy type I
  (:mod:`pose2robot.mapping.accuracy`: the twin corrected to the label vs the twin corrected to the
  estimate, arms compared in the chest frame, mean over renders). When the weights ship a lifter, also
  the MPJPE of the lifter fed the *exact* 2D labels (``mpjpe_mm_lifter_exact_2d``): what the 3D stage
  reaches with a perfect 2D stage, i.e. how the error splits between 2D and lifting. And ``pck02_2d``:
  PCK@0.2 of the estimated 2D keypoints on these renders against their exact 2D labels (same convention
  as on the photos, joints the renderer marks visible; a render without a person found misses all),
  i.e. how good the 2D stage is on the renders the 3D figures come from.
* Latency: median wall time of ``estimate()`` (decoded image in, result out; both passes) per image, and
  of decode + estimate, in the same run for every backend.

Writes ``summary.json``, ``per_joint_pck.csv`` and ``pck_per_joint.png`` to the output folder.
"""

from __future__ import annotations

import csv
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.twins.human.joints import JOINT_NAMES, HumanJoint
from pose2robot.vision.estimator import make_estimator
from pose2robot.vision.geometry import person_box
from pose2robot.vision.image_io import read_image
from pose2robot.vision.lspet import LSPET_ORDER, load_lspet, split_indices
from pose2robot.vision.metrics import mpjpe, pa_mpjpe, pck, pck_hits
from pose2robot.vision.skeleton3d import camera_to_body, normalise_root_relative

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvalConfig:
    out_dir: Path
    lspet_dir: Path | None = None
    synth_dir: Path | None = None
    backends: tuple[str, ...] = ("ours",)
    weights: Path | None = None
    limit: int | None = None
    threads: int = 1


def _lspet_eval(est: Any, lspet_dir: Path, limit: int | None) -> dict[str, Any]:
    data = load_lspet(lspet_dir)
    _, val = split_indices(len(data))
    val = val[:limit] if limit else val
    pred = np.zeros((len(val), 15, 2))
    boxed = np.full((len(val), 15, 2), np.inf)
    found = np.zeros(len(val), bool)
    t_est, t_all = [], []
    for k, i in enumerate(tqdm(val, desc=f"LSPET val [{est.name}]", unit="img", mininterval=10)):
        t0 = time.perf_counter()
        rgb = read_image(data.files[i])
        t1 = time.perf_counter()
        try:
            res = est.estimate(rgb)
            pred[k], found[k] = res.keypoints_2d_px, True
        except NoPersonDetected:
            pred[k] = np.inf
        t2 = time.perf_counter()
        t_est.append(t2 - t1)
        t_all.append(t2 - t0)
        try:
            boxed[k] = est.estimate(rgb, box=_label_box(data.keypoints_px[i], data.visible[i])).keypoints_2d_px
        except NoPersonDetected:
            pass
    hits = pck_hits(pred, data.keypoints_px[val], data.visible[val], 0.2)
    boxed_hits = pck_hits(boxed, data.keypoints_px[val], data.visible[val], 0.2)
    lsp = list(LSPET_ORDER)
    per_joint = {JOINT_NAMES[j]: float(np.nanmean(hits[:, j])) for j in range(15)}
    return {
        "images": len(val),
        "detected": float(found.mean()),
        "pck02": float(np.nanmean(hits[:, lsp])),
        "pck02_per_joint": per_joint,
        "pck02_labelled_box": float(np.nanmean(boxed_hits[:, lsp])),
        "latency_ms_median": 1000.0 * float(np.median(t_est)),
        "latency_ms_p90": 1000.0 * float(np.percentile(t_est, 90)),
        "decode_plus_estimate_ms_median": 1000.0 * float(np.median(t_all)),
    }


def _label_box(keypoints_px: np.ndarray, visible: np.ndarray) -> tuple[float, float, float, float]:
    """The person box a perfect person finder would give: the box of the labelled visible joints
    (:func:`.geometry.person_box`) as ``(x0, y0, x1, y1)``, at least the 8 px a given box needs."""
    box = person_box(keypoints_px, visible)
    half = 0.5 * max(box.size_px, 8.0)
    (cx, cy) = box.centre_px
    return float(cx - half), float(cy - half), float(cx + half), float(cy + half)


def _synth_eval(est: Any, synth_dir: Path, limit: int | None) -> dict[str, Any]:
    files = sorted(Path(synth_dir).glob("synth_val_*.npz"))
    if not files:
        return {"renders": 0, "note": f"no synth_val_*.npz in {synth_dir}"}
    pred_cam, pred_body, gt_cam, found, n = [], [], [], 0, 0
    kp_pred, kp_gt, kp_vis = [], [], []
    lifted, lift_gt = [], []
    can_lift = getattr(est, "has_lifter", False)
    for f in files:
        with np.load(f) as z:
            images, labels, labels_2d, vis = z["images"], z["kp3d_cam"], z["kp2d"], z["vis"]
        for img, lab, lab2, v in zip(images, labels, labels_2d, vis, strict=True):
            if limit and n >= limit:
                break
            n += 1
            if can_lift:
                lifted.append(est.lift(lab2.astype(float)))
                lift_gt.append(normalise_root_relative(lab.astype(float)))
            kp_gt.append(lab2.astype(float))
            kp_vis.append(v.astype(bool))
            try:
                res = est.estimate(np.ascontiguousarray(img))
            except NoPersonDetected:
                kp_pred.append(np.full((15, 2), np.inf))
                continue
            kp_pred.append(res.keypoints_2d_px)
            found += 1
            pred_cam.append(res.joints_camera_m)
            pred_body.append(res.joints_body_m)
            gt_cam.append(normalise_root_relative(lab.astype(float)))
    pck_2d = pck(np.stack(kp_pred), np.stack(kp_gt), np.stack(kp_vis), 0.2, LSPET_ORDER) if kp_gt else float("nan")
    if not gt_cam:
        return {"renders": n, "detected": 0.0, "pck02_2d": pck_2d}  # every joint missed: 0
    pc, pb, gc = np.stack(pred_cam), np.stack(pred_body), np.stack(gt_cam)
    gb = np.stack([camera_to_body(g) for g in gc])
    type_i = _type_i(pb, gb)
    extra = {"mpjpe_mm_lifter_exact_2d": 1000.0 * mpjpe(np.stack(lifted), np.stack(lift_gt))} if lifted else {}
    return {
        "renders": n,
        "detected": found / n,
        "pck02_2d": pck_2d,
        **extra,
        "mpjpe_mm": 1000.0 * mpjpe(pc, gc),
        "pa_mpjpe_mm": 1000.0 * pa_mpjpe(pc, gc),
        "mpjpe_body_frame_mm": 1000.0 * mpjpe(pb, gb),
        "accuracy_type_i_pct_mean": type_i,
    }


def _type_i(pred_body: np.ndarray, gt_body: np.ndarray) -> float:
    """Mean accuracy type I (%) of estimated vs label skeletons (twin corrected to each)."""
    from pose2robot.mapping.accuracy import accuracy
    from pose2robot.mapping.retarget import chest_arms
    from pose2robot.twins.human.correction import correct_twin

    values = []
    for p, g in zip(pred_body, gt_body, strict=True):
        try:
            values.append(accuracy(chest_arms(correct_twin(g)), chest_arms(correct_twin(p))).mean_pct)
        except Pose2RobotError:
            values.append(float("nan"))
    return float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")


def _plot(summary: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [JOINT_NAMES[j] for j in HumanJoint]
    backends = [b for b in summary["backends"] if "lspet" in summary["backends"][b]]
    fig, ax = plt.subplots(figsize=(11, 4))
    width = 0.8 / max(1, len(backends))
    for k, b in enumerate(backends):
        vals = [100 * summary["backends"][b]["lspet"]["pck02_per_joint"][n] for n in names]
        total = 100 * summary["backends"][b]["lspet"]["pck02"]
        ax.bar(np.arange(15) + k * width, vals, width, label=f"{b} (mean {total:.1f} %)")
    ax.set_xticks(np.arange(15) + 0.4 - width / 2, names, rotation=45, ha="right")
    ax.set_ylabel("PCK@0.2 (%)")
    ax.set_ylim(0, 100)
    ax.set_title("LSPET validation split, full estimate path")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_evaluation(cfg: EvalConfig) -> dict[str, Any]:
    """Evaluate every backend of ``cfg`` on the given sets; writes and returns the summary."""
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {"backends": {}}
    for backend in cfg.backends:
        res: dict[str, Any] = {}
        with make_estimator(backend, weights=cfg.weights, threads=cfg.threads) as est:
            if cfg.lspet_dir is not None:
                res["lspet"] = _lspet_eval(est, cfg.lspet_dir, cfg.limit)
            if cfg.synth_dir is not None:
                res["synth_heldout"] = _synth_eval(est, cfg.synth_dir, cfg.limit)
        summary["backends"][backend] = res
        log.info("%s: %s", backend, json.dumps(res))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if cfg.lspet_dir is not None:
        with (out / "per_joint_pck.csv").open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["joint", *cfg.backends])
            for name in JOINT_NAMES:
                w.writerow([name] + [f"{summary['backends'][b]['lspet']['pck02_per_joint'][name]:.4f}"
                                     for b in cfg.backends])  # fmt: skip
        _plot(summary, out / "pck_per_joint.png")
    return summary
