"""Batch report over a folder of images: the table of paper 001's Figs. 8/9 with means.

Every image file (``IMAGE_SUFFIXES``) of the folder is one row, in name order; a skeleton JSON with the
same stem (``photo.jpg`` + ``photo.json``) is its ground truth. A row holds a thumbnail of the image with
the estimated keypoints, a small picture of both twins, accuracy type I (with ground truth) and type II
per arm, MPJPE of the estimate and of the twin (with ground truth) and the stage timings. An image
without a person (``NoPersonDetected``) or an unreadable image or ground truth gives a row saying so,
never an abort. Means are over the rows that have the figure. Output::

    batch.json   batch.html   [<stem>/report.* per image with per_image=True]
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pose2robot.errors import InvalidInput, NoPersonDetected
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.reports import html as H
from pose2robot.reports.evaluation import evaluate
from pose2robot.reports.figures import input_picture, twins_picture
from pose2robot.reports.single import build_report, write_report
from pose2robot.twins.human.skeleton import read_skeleton_file
from pose2robot.viewer.build import build_scene
from pose2robot.vision.image_io import read_image

log = logging.getLogger(__name__)
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
TIMING_KEYS = ("estimate", "map", "total")


def list_images(folder: str | Path) -> list[Path]:
    folder = Path(folder)
    if not folder.is_dir():
        raise InvalidInput(f"--batch {folder} is not a folder; give a folder of images")
    images = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    if not images:
        raise InvalidInput(f"no images in {folder}; expected files ending in {', '.join(IMAGE_SUFFIXES)}")
    return images


def read_ground_truth(path: Path) -> np.ndarray:
    """The one skeleton of a ground-truth JSON file (InvalidSkeleton on bad files)."""
    skeletons = list(read_skeleton_file(path))
    if len(skeletons) != 1:
        raise InvalidInput(f"ground truth {path} holds {len(skeletons)} skeletons; expected exactly one")
    return np.asarray(skeletons[0][1], dtype=float)


def _arms(acc: Any) -> dict[str, float] | None:
    return (
        None if acc is None else {"left": acc.left.accuracy_pct, "right": acc.right.accuracy_pct, "mean": acc.mean_pct}
    )


def _row(image: Path, pipeline: Any, config: MappingConfig, out: Path | None) -> tuple[dict, dict[str, bytes]]:
    gt_path = image.with_suffix(".json")
    row: dict[str, Any] = {
        "image": image.name,
        "ground_truth": gt_path.name if gt_path.exists() else None,
        "status": "ok",
        "message": None,
        "type_i": None,
        "type_ii": None,
        "mpjpe_twin_mm": None,
        "timings_ms": None,
        "saturated": [],
        "hand_direction_error_deg": None,
    }
    pics: dict[str, bytes] = {}
    try:
        rgb = read_image(image)
        pics["thumb"] = input_picture(rgb, None, 160)
        gt = read_ground_truth(gt_path) if gt_path.exists() else None
        transfer = pipeline.from_image(rgb, config)
    except NoPersonDetected as exc:
        return {**row, "status": "no_person", "message": str(exc)}, pics
    except InvalidInput as exc:
        return {**row, "status": "invalid", "message": str(exc)}, pics
    ev = evaluate(transfer, gt, config)
    pics["thumb"] = input_picture(rgb, transfer.estimate.keypoints_2d_px, 160)
    pics["twins"] = twins_picture(build_scene(transfer, mirror=config.mirror, ground_truth_m=gt), 320, 240)
    row.update(
        type_i=_arms(ev.type_i),
        type_ii=_arms(ev.type_ii),
        saturated=list(transfer.mapping.saturated),
        timings_ms={k: transfer.timings_ms.get(k) for k in TIMING_KEYS},
        hand_direction_error_deg=ev.type_ii.to_json().get("hand_direction_error_deg"),
    )
    if gt is not None:
        skeleton_mm = ev.skeleton_errors.mpjpe_twin_mm if ev.skeleton_errors is not None else None
        twin_mm = ev.twin_errors.mpjpe_twin_mm if ev.twin_errors is not None else None
        row["mpjpe_twin_mm"] = {"skeleton": skeleton_mm, "twin": twin_mm}
    if out is not None:
        source = {"image": str(image), "ground_truth": str(gt_path) if gt is not None else None}
        write_report(build_report(transfer, config, gt, rgb, source), out / image.stem)
    return row, pics


def _mean(rows: list[dict], key: str, sub: str) -> float | None:
    vals = [r[key][sub] for r in rows if r.get(key) and r[key].get(sub) is not None]
    return float(np.mean(vals)) if vals else None


def summarise(rows: list[dict]) -> dict[str, Any]:
    """Counts per status and the means of every figure over the rows that have it."""
    means = {
        key: {s: _mean(rows, key, s) for s in subs}
        for key, subs in (
            ("type_i", ("left", "right", "mean")),
            ("type_ii", ("left", "right", "mean")),
            ("mpjpe_twin_mm", ("skeleton", "twin")),
            ("hand_direction_error_deg", ("left", "right")),
            ("timings_ms", TIMING_KEYS),
        )
    }
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "no_person", "invalid")}
    return {"images": len(rows), **counts, "means": means}


def run_batch(
    folder: str | Path,
    out_dir: str | Path,
    pipeline: Any,
    config: MappingConfig | None = None,
    progress: bool = True,
    per_image: bool = False,
) -> dict[str, Any]:
    """Report every image of ``folder`` into ``out_dir`` (module docstring); returns the batch JSON."""
    config = config or MappingConfig()
    images = list_images(folder)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file; give a folder for the report")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows, pics = [], []
    for image in tqdm(images, desc="report", unit="image", disable=not progress):
        row, pic = _row(image, pipeline, config, out if per_image else None)
        rows.append(row)
        pics.append(pic)
        if row["status"] != "ok":
            log.info("%s: %s", image.name, row["message"])
    doc = {
        "pose2robot_batch_report": 1,
        "folder": str(folder),
        "mirror": config.mirror,
        "summary": summarise(rows),
        "rows": rows,
        "report_time_ms": (time.perf_counter() - t0) * 1e3,
    }
    (out / "batch.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    (out / "batch.html").write_text(batch_html(doc, pics), encoding="utf-8")
    return doc


def _cells(r: dict) -> list[str]:
    def trio(x: dict | None) -> list[str]:
        return [H.fmt(None if x is None else x.get(k)) for k in ("left", "right", "mean")]

    mp = r.get("mpjpe_twin_mm") or {}
    tm = r.get("timings_ms") or {}
    hand = r.get("hand_direction_error_deg") or {}
    return (
        trio(r.get("type_i"))
        + trio(r.get("type_ii"))
        + [H.fmt(mp.get("skeleton"), 1), H.fmt(mp.get("twin"), 1)]
        + [f"{H.fmt(hand.get('left'), 1)} / {H.fmt(hand.get('right'), 1)}"]
        + [H.fmt(tm.get(k), 1) for k in TIMING_KEYS]
    )


def batch_html(doc: dict[str, Any], pics: list[dict[str, bytes]]) -> str:
    header = [
        "image",
        "input (2D keypoints)",
        "twins",
        "type I L %",
        "type I R %",
        "type I %",
        "type II L %",
        "type II R %",
        "type II %",
        "MPJPE est. mm",
        "MPJPE twin mm",
        "hand dir. L / R °",
        "estimate ms",
        "map ms",
        "total ms",
    ]
    rows, classes = [], []
    for r, p in zip(doc["rows"], pics, strict=True):
        name = H.fmt(r["image"]) + (
            "" if r["status"] == "ok" else f"<br><b>{H.fmt(r['status'])}</b>: {H.fmt(r['message'])}"
        )
        thumb = f'<span class="thumb">{H.img(p["thumb"], r["image"])}</span>' if "thumb" in p else "–"
        twins = f'<span class="thumb">{H.img(p["twins"], "twins")}</span>' if "twins" in p else "–"
        rows.append([name, thumb, twins] + _cells(r))
        classes.append("")
    s = doc["summary"]
    rows.append([f"mean over {s['ok']} of {s['images']} images", "", ""] + _cells(s["means"]))
    classes.append("mean")
    note = (
        f"<p>{s['ok']} transferred, {s['no_person']} without a person, {s['invalid']} unreadable. "
        "Type I: ground truth vs human twin; type II: human twin vs robot (Eqs. 20–22 of paper 001, "
        "docs/reports.md). MPJPE: root-aligned, scaled to the twin's stature, 14 non-root joints. "
        "Hand dir.: robot flange approach vs the person's hand direction where the hand was seen (– otherwise).</p>"
    )
    return H.page("pose2robot batch report", note + H.table(header, rows, classes))
