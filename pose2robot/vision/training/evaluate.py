"""Evaluation of the estimate path (ours and/or MediaPipe) as the product runs it: whole images in.

Metrics are those of :mod:`pose2robot.metrics` (one implementation each, named by what is aligned to what).

* :func:`estimate_keypoints`: the loop every evaluation and script shares — estimate each image, a
  miss (``NoPersonDetected``) gives infinite keypoints (so PCK counts every joint of it as wrong), time
  each call. :func:`pck02_lsp` is PCK@0.2 over the 14 labelled LSP joints, visible only.
* 2D: ``pck02`` on the LSPET validation split (:mod:`.lspet`); our derived pelvis is reported per joint,
  not in the mean. Also ``pck02_labelled_box``: the same with the person box given from the labels
  (``estimate(rgb, box=...)``, no person finding), which separates the finding's share of the error from
  the pose network's.
* 3D, on renders of held-out mocap takes (``synth_val_*.npz``), estimates against the labels, both at the
  nominal stature (the network's output scale, :mod:`pose2robot.vision.skeleton3d`):

  - ``mpjpe_root_mm`` and ``pa_mpjpe_mm``: root-aligned camera-axis joints, and Procrustes-aligned;
  - ``mpjpe_body_frame_mm``: each in its own body frame (the product's output);
  - ``accuracy_type_i_pct_mean``: accuracy type I (label arms vs estimate arms, each in its own chest
    frame), mean over renders;
  - ``mpjpe_root_mm_lifter_exact_2d`` when the weights ship a lifter: the lifter fed the *exact* 2D
    labels, i.e. what the 3D stage reaches with a perfect 2D stage (how the error splits between 2D
    and lifting);
  - ``pck02_2d``: PCK@0.2 of the estimated 2D keypoints on these renders against their exact 2D labels
    (joints the renderer marks visible; a render without a person found misses all), i.e. how good
    the 2D stage is on the renders the 3D figures come from.
* Latency: median wall time of ``estimate()`` (decoded image in, result out; both passes) per image, and
  of decode + estimate, in the same run for every backend.

Writes ``summary.json``, ``per_joint_pck.csv`` and ``pck_per_joint.png`` to the output folder.
"""

from __future__ import annotations

import csv
import json
import logging
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from tqdm import tqdm

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.metrics import mpjpe_body_frame, mpjpe_root, pa_mpjpe, pck, pck_hits, skeleton_chest_arms, type_i
from pose2robot.twins.human.joints import JOINT_NAMES, HumanJoint
from pose2robot.vision.backend import Estimator
from pose2robot.vision.backend_names import DEFAULT_BACKEND
from pose2robot.vision.estimator import make_estimator
from pose2robot.vision.geometry import person_box
from pose2robot.vision.image_io import read_image
from pose2robot.vision.result import PoseEstimate
from pose2robot.vision.skeleton3d import normalise_root_relative
from pose2robot.vision.training.lspet import LSPET_ORDER, load_lspet, split_indices

log = logging.getLogger(__name__)
Box = tuple[float, float, float, float]


@runtime_checkable
class _Lifting(Protocol):
    """An estimator that may carry a 2D -> 3D lifter (ours, ``PoseEstimator``, when its weights ship one)."""

    @property
    def has_lifter(self) -> bool: ...

    def lift(self, keypoints_px: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class EvalConfig:
    out_dir: Path
    lspet_dir: Path | None = None
    synth_dir: Path | None = None
    backends: tuple[str, ...] = (DEFAULT_BACKEND,)
    weights: Path | None = None
    limit: int | None = None
    threads: int = 1


@dataclass(frozen=True, eq=False)
class KeypointRun:
    """One estimator over N images: ``keypoints_px`` (N, 15, 2), infinite where no person was found;
    ``found`` (N,); ``estimate_s`` (N,) wall time of each ``estimate()``; ``load_s`` (N,) time spent
    drawing each image from the input (decoding, for a lazy iterable of files); ``estimates`` the
    results (None where missed)."""

    keypoints_px: np.ndarray
    found: np.ndarray
    estimate_s: np.ndarray
    load_s: np.ndarray
    estimates: tuple[PoseEstimate | None, ...]

    @property
    def detected(self) -> float:
        """Share of the images where a person was found (NaN for no images)."""
        return float(self.found.mean()) if len(self.found) else float("nan")


def estimate_keypoints(
    est: Estimator, images: Iterable[np.ndarray], boxes: Sequence[Box] | None = None, desc: str | None = None
) -> KeypointRun:
    """Run ``est.estimate`` on every image (with ``boxes[k]`` as the given person box when set)."""
    kps: list[np.ndarray] = []
    found: list[bool] = []
    t_est: list[float] = []
    t_load: list[float] = []
    results: list[PoseEstimate | None] = []
    it = iter(images)
    bar = tqdm(desc=desc, unit="img", mininterval=10, disable=desc is None)
    while True:
        t0 = time.perf_counter()
        rgb = next(it, None)
        if rgb is None:
            break
        t1 = time.perf_counter()
        k = len(kps)
        res: PoseEstimate | None
        try:
            res = est.estimate(rgb) if boxes is None else est.estimate(rgb, box=boxes[k])
        except NoPersonDetected:
            res = None
        t2 = time.perf_counter()
        kps.append(np.full((15, 2), np.inf) if res is None else np.asarray(res.keypoints_2d_px, float))
        found.append(res is not None)
        t_load.append(t1 - t0)
        t_est.append(t2 - t1)
        results.append(res)
        bar.update(1)
    bar.close()
    return KeypointRun(
        np.stack(kps) if kps else np.zeros((0, 15, 2)), np.array(found, bool), np.array(t_est), np.array(t_load),
        tuple(results),
    )  # fmt: skip


def pck02_lsp(keypoints_px: np.ndarray, labels_px: np.ndarray, visible: np.ndarray) -> float:
    """PCK@0.2 (LSP convention) over the 14 labelled LSP joints marked visible, (N, 15, 2) arrays."""
    return pck(keypoints_px, labels_px, visible, 0.2, LSPET_ORDER)


def _lspet_eval(est: Estimator, lspet_dir: Path, limit: int | None) -> dict[str, Any]:
    data = load_lspet(lspet_dir)
    _, val = split_indices(len(data))
    val = val[:limit] if limit else val
    labels, visible = data.keypoints_px[val], data.visible[val]
    files = [data.files[i] for i in val]
    run = estimate_keypoints(est, (read_image(f) for f in files), desc=f"LSPET val [{est.name}]")
    boxes = [_label_box(kp, vis) for kp, vis in zip(labels, visible, strict=True)]
    boxed = estimate_keypoints(est, (read_image(f) for f in files), boxes)
    hits = pck_hits(run.keypoints_px, labels, visible, 0.2)
    return {
        "images": len(val),
        "detected": run.detected,
        "pck02": pck02_lsp(run.keypoints_px, labels, visible),
        "pck02_per_joint": {JOINT_NAMES[j]: float(np.nanmean(hits[:, j])) for j in range(15)},
        "pck02_labelled_box": pck02_lsp(boxed.keypoints_px, labels, visible),
        "latency_ms_median": 1000.0 * float(np.median(run.estimate_s)),
        "latency_ms_p90": 1000.0 * float(np.percentile(run.estimate_s, 90)),
        "decode_plus_estimate_ms_median": 1000.0 * float(np.median(run.estimate_s + run.load_s)),
    }


def _label_box(keypoints_px: np.ndarray, visible: np.ndarray) -> Box:
    """The person box a perfect person finder would give: the box of the labelled visible joints
    (:func:`pose2robot.vision.geometry.person_box`) as ``(x0, y0, x1, y1)``, at least the 8 px a given box needs."""
    box = person_box(keypoints_px, visible)
    half = 0.5 * max(box.size_px, 8.0)
    (cx, cy) = box.centre_px
    return float(cx - half), float(cy - half), float(cx + half), float(cy + half)


def _synth_eval(est: Estimator, synth_dir: Path, limit: int | None) -> dict[str, Any]:
    files = sorted(Path(synth_dir).glob("synth_val_*.npz"))
    if not files:
        return {"renders": 0, "note": f"no synth_val_*.npz in {synth_dir}"}
    labels = [_render_labels(f) for f in files]
    kp3d, kp2d, vis = (np.concatenate([lab[k] for lab in labels])[: limit or None] for k in range(3))
    n = len(kp3d)
    labels_cam = normalise_root_relative(kp3d)
    run = estimate_keypoints(est, _render_images(files, n))
    pck_2d = pck02_lsp(run.keypoints_px, kp2d, vis)
    extra = {}
    if isinstance(est, _Lifting) and est.has_lifter:
        lifted = np.stack([est.lift(k) for k in kp2d])
        extra["mpjpe_root_mm_lifter_exact_2d"] = 1000.0 * mpjpe_root(lifted, labels_cam)
    hit = [r for r in run.estimates if r is not None]
    if not hit:
        return {"renders": n, "detected": 0.0, "pck02_2d": pck_2d, **extra}  # every joint missed: 0
    pred_cam = np.stack([r.joints_camera_m for r in hit])
    pred_body = np.stack([r.joints_body_m for r in hit])
    gt_cam = labels_cam[run.found]
    return {
        "renders": n,
        "detected": run.detected,
        "pck02_2d": pck_2d,
        **extra,
        "mpjpe_root_mm": 1000.0 * mpjpe_root(pred_cam, gt_cam),
        "pa_mpjpe_mm": 1000.0 * pa_mpjpe(pred_cam, gt_cam),
        "mpjpe_body_frame_mm": 1000.0 * mpjpe_body_frame(pred_body, gt_cam),
        "accuracy_type_i_pct_mean": _mean_type_i(pred_body, gt_cam),
    }


def _render_labels(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3D camera-frame labels (m), 2D labels (px) and visibility of one render shard (images not read)."""
    with np.load(path) as z:
        return z["kp3d_cam"].astype(float), z["kp2d"].astype(float), z["vis"].astype(bool)


def _render_images(paths: list[Path], n: int) -> Iterator[np.ndarray]:
    """The first ``n`` render images of the shards, one shard in memory at a time."""
    count = 0
    for path in paths:
        with np.load(path) as z:
            images = z["images"]
        for image in images[: n - count]:
            yield np.ascontiguousarray(image)
        count += min(len(images), n - count)


def _mean_type_i(pred: np.ndarray, labels: np.ndarray) -> float:
    """Mean accuracy type I (%) of estimated (N, 15, 3) skeletons against their labels (any frames)."""
    values = []
    for p, g in zip(pred, labels, strict=True):
        try:
            values.append(type_i(g, skeleton_chest_arms(p)).mean_pct)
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


def print_report(result: dict[str, Any], out: Path | None) -> None:
    """Print an evaluation script's result as indented JSON and, with ``out``, write it there too."""
    text = json.dumps(result, indent=2)
    print(text)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")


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
