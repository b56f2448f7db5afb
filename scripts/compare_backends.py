"""Side by side in one process: ours fine-tuned, the converted network zero-shot and MediaPipe 0.10.14 full.

    python scripts/compare_backends.py --lspet ../shared/data/lspet --out runs/compare \
        [--zero-shot /work/cache/blazepose/blazepose_ghum_full.pt] [--weights weights/blazepose_skeleton.pt] \
        [--estimators finetuned zero_shot mediapipe finetuned_torch] [--limit N]

The estimators (:data:`ESTIMATORS`):

* ``finetuned``: ``--backend blazepose``, the default estimator (``weights/blazepose_skeleton.pt``);
* ``zero_shot``: the same estimator (MediaPipe's imported detector, our finder as fallback) with the
  converted network before fine-tuning (``scripts/import_blazepose.py``'s file);
* ``mediapipe``: ``--backend mediapipe`` (``mediapipe==0.10.14``, ``model_complexity=1`` = full,
  ``static_image_mode``). Without mediapipe installed this column is skipped with a message;
* ``finetuned_torch`` (optional, not in the default set): ``finetuned`` with ``engine="torch"`` instead of
  the default onnxruntime engine.

On the LSPET validation split (``lspet.split_indices``; ``--limit`` keeps the first N photos) every photo is
decoded once, then given to each estimator in turn, the order rotating from photo to photo (photo k starts
with estimator k mod 3), first the full path (``estimate(rgb)``), then with the labelled person box
(``estimate(rgb, box)``, ``evaluate._label_box``). Each estimator is warmed up on the first photo first
(not counted). Reported per estimator, with ``pose2robot.vision.training.evaluate``'s definitions: PCK@0.2 of the
full path, person found, PCK@0.2 with the labelled box, per-joint PCK of the full path; the ``estimate()``
wall time of the full path (decoded image in, skeleton out: median, p90) and its process CPU time (all
threads; CPU / wall ≈ 1 means one busy thread); ``ratio_to_mediapipe``: the median over MediaPipe's, and the
median of the per-photo ratios. Torch and onnxruntime run with 1 thread; MediaPipe's XNNPACK delegate uses 1 thread on
desktop Linux by default. The load average is logged at the start, every 100 photos and at the end.
Writes ``compare.json``, ``compare.md`` (the tables) and ``pck_per_joint.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.errors import NoPersonDetected, Pose2RobotError  # noqa: E402
from pose2robot.metrics import pck_hits  # noqa: E402
from pose2robot.twins.human.joints import JOINT_NAMES  # noqa: E402
from pose2robot.vision.image_io import read_image  # noqa: E402
from pose2robot.vision.result import PoseEstimate  # noqa: E402
from pose2robot.vision.training.blazepose.source import default_cache  # noqa: E402
from pose2robot.vision.training.evaluate import _label_box, _plot, pck02_lsp  # noqa: E402
from pose2robot.vision.training.lspet import load_lspet, split_indices  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ESTIMATORS = ("finetuned", "zero_shot", "mediapipe", "finetuned_torch")
DEFAULT_ESTIMATORS = ESTIMATORS[:3]
LABELS = {
    "finetuned": "ours fine-tuned (`--backend blazepose`, shipped)",
    "zero_shot": "converted network zero-shot, our person finding",
    "mediapipe": "MediaPipe 0.10.14 full",
    "finetuned_torch": 'ours fine-tuned, `engine="torch"`',
}
SHORT = {"finetuned": "ours fine-tuned", "zero_shot": "zero-shot", "mediapipe": "MediaPipe 0.10.14 full",
         "finetuned_torch": "ours fine-tuned, torch"}  # fmt: skip
Box = tuple[float, float, float, float]


class Estimator(Protocol):
    """What this comparison needs of a backend (``make_estimator``'s estimators, or a test's fake)."""

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate: ...

    def close(self) -> None: ...


def make(name: str, weights: Path, zero_shot: Path) -> Estimator:
    """The estimator ``name`` (Pose2RobotError naming what is missing when it cannot be built)."""
    from pose2robot.vision.estimator import make_estimator

    if name == "finetuned":
        return make_estimator("blazepose", weights=weights, threads=1)
    if name == "finetuned_torch":
        return make_estimator("blazepose", weights=weights, threads=1, engine="torch")
    if name == "zero_shot":
        if not zero_shot.is_file():
            raise Pose2RobotError(f"{zero_shot} not found: make it with scripts/import_blazepose.py "
                                  "(or pass --zero-shot PATH)")  # fmt: skip
        return make_estimator("blazepose", weights=zero_shot, threads=1)
    if name == "mediapipe":
        return make_estimator("mediapipe")
    raise ValueError(f"unknown estimator {name!r}; valid: {', '.join(ESTIMATORS)}")


class Timed:
    """Per estimator: keypoints (N, 15, 2; inf where missed), found, wall and CPU seconds of each call."""

    def __init__(self) -> None:
        self.keypoints: list[np.ndarray] = []
        self.found: list[bool] = []
        self.wall_s: list[float] = []
        self.cpu_s: list[float] = []

    def call(self, est: Estimator, rgb: np.ndarray, box: Box | None) -> None:
        c0, t0 = time.process_time(), time.perf_counter()
        try:
            res = est.estimate(rgb) if box is None else est.estimate(rgb, box=box)
            kp = np.asarray(res.keypoints_2d_px, float)
        except NoPersonDetected:
            kp = np.full((15, 2), np.inf)
        t1, c1 = time.perf_counter(), time.process_time()
        self.keypoints.append(kp)
        self.found.append(bool(np.isfinite(kp).all()))
        self.wall_s.append(t1 - t0)
        self.cpu_s.append(c1 - c0)


Runs = dict[str, Timed]


def interleaved(ests: dict[str, Estimator], images: Iterable[np.ndarray], boxes: Sequence[Box],
                on_photo: Callable[[int], None] | None = None) -> tuple[Runs, Runs]:  # fmt: skip
    """Full path and labelled-box runs of every estimator, photo by photo, in rotating order (module doc)."""
    names = list(ests)
    full = {n: Timed() for n in names}
    boxed = {n: Timed() for n in names}
    for k, rgb in enumerate(images):
        order = names[k % len(names) :] + names[: k % len(names)]
        for n in order:
            full[n].call(ests[n], rgb, None)
        for n in order:
            boxed[n].call(ests[n], rgb, boxes[k])
        if on_photo is not None:
            on_photo(k)
    return full, boxed


def summarise(full: Timed, boxed: Timed, labels: np.ndarray, visible: np.ndarray) -> dict[str, Any]:
    kp, kp_box = np.stack(full.keypoints), np.stack(boxed.keypoints)
    hits = pck_hits(kp, labels, visible, 0.2)
    wall, cpu = np.array(full.wall_s), np.array(full.cpu_s)
    return {
        "pck02": pck02_lsp(kp, labels, visible),
        "detected": float(np.mean(full.found)),
        "pck02_labelled_box": pck02_lsp(kp_box, labels, visible),
        "detected_with_box": float(np.mean(boxed.found)),
        "pck02_per_joint": {JOINT_NAMES[j]: float(np.nanmean(hits[:, j])) for j in range(15)},
        "latency_ms_median": 1000.0 * float(np.median(wall)),
        "latency_ms_p90": 1000.0 * float(np.percentile(wall, 90)),
        "cpu_ms_median": 1000.0 * float(np.median(cpu)),
        "cpu_over_wall": float(cpu.sum() / wall.sum()),
    }


def ratios(full: dict[str, Timed], results: dict[str, dict[str, Any]], reference: str = "mediapipe") -> None:
    """Add to each result ``latency_ms_median_all_found`` (the median over the photos where every estimator
    found a person: a miss can end early, e.g. MediaPipe's detector alone) and, beside ``reference``,
    ``ratio_to_<reference>``: median / reference median, the median of the per-photo ratios, and the ratio
    of the all-found medians."""
    found = np.all([full[n].found for n in full], axis=0)
    for name, res in results.items():
        res["latency_ms_median_all_found"] = 1000.0 * float(np.median(np.array(full[name].wall_s)[found]))
        res["photos_all_found"] = int(found.sum())
    if reference not in full:
        return
    ref = np.array(full[reference].wall_s)
    for name, res in results.items():
        if name != reference:
            res[f"ratio_to_{reference}"] = {
                "of_medians": res["latency_ms_median"] / results[reference]["latency_ms_median"],
                "median_per_photo": float(np.median(np.array(full[name].wall_s) / ref)),
                "of_medians_all_found": res["latency_ms_median_all_found"]
                / results[reference]["latency_ms_median_all_found"],
            }


def markdown(result: dict[str, Any]) -> str:
    """The result's tables: headline figures and latency per estimator, then per-joint PCK."""
    res = result["estimators"]
    pct = "{:.1f} %".format
    lines = [
        f"LSPET validation split, {result['images']} photos; load average {result['load_start'][0]:.2f} at the "
        f"start, {result['load_end'][0]:.2f} at the end (1 min); {result['date']}.",
        "",
        "| estimator | PCK@0.2 full path | person found | PCK@0.2 labelled box | `estimate()` median | p90 | "
        "CPU median | CPU / wall | median, photos all found | ours / MediaPipe (of medians; per photo; all found) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in res.items():
        ratio = r.get("ratio_to_mediapipe")
        keys = ("of_medians", "median_per_photo", "of_medians_all_found")
        ratio_txt = "; ".join(f"{ratio[k]:.2f}×" for k in keys) if ratio else "–"
        lines.append(f"| {LABELS.get(name, name)} | {pct(100 * r['pck02'])} | {pct(100 * r['detected'])} | "
                     f"{pct(100 * r['pck02_labelled_box'])} | {r['latency_ms_median']:.1f} ms | "
                     f"{r['latency_ms_p90']:.1f} ms | {r['cpu_ms_median']:.1f} ms | {r['cpu_over_wall']:.2f} | "
                     f"{r['latency_ms_median_all_found']:.1f} ms ({r['photos_all_found']}) | "
                     f"{ratio_txt} |")  # fmt: skip
    lines += ["", "| joint (PCK@0.2, full path) | " + " | ".join(SHORT.get(n, n) for n in res) + " |",
              "|---|" + "---|" * len(res)]  # fmt: skip
    for joint in JOINT_NAMES:
        lines.append(f"| {joint} | " + " | ".join(pct(100 * r["pck02_per_joint"][joint]) for r in res.values()) + " |")
    for name, why in result["skipped"].items():
        lines.append(f"\nSkipped {name}: {why}")
    return "\n".join(lines) + "\n"


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lspet", type=Path, required=True, help="LSPET folder (annotations.json, images/)")
    p.add_argument("--out", type=Path, required=True, help="folder for compare.json, compare.md, the plot")
    p.add_argument("--weights", type=Path, default=ROOT / "weights" / "blazepose_skeleton.pt")
    p.add_argument("--zero-shot", type=Path, default=default_cache() / "blazepose" / "blazepose_ghum_full.pt",
                   help="the converted import (scripts/import_blazepose.py)")  # fmt: skip
    p.add_argument("--estimators", nargs="+", default=list(DEFAULT_ESTIMATORS), choices=ESTIMATORS)
    p.add_argument("--limit", type=int, help="the first N validation photos only")
    args = p.parse_args(argv)
    try:
        data = load_lspet(args.lspet)
    except Pose2RobotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _, val = split_indices(len(data))
    val = val[: args.limit] if args.limit else val
    if len(val) == 0:
        print(f"error: no validation photos in {args.lspet} (limit {args.limit})", file=sys.stderr)
        return 2
    labels, visible = data.keypoints_px[val], data.visible[val]
    boxes = [_label_box(kp, vis) for kp, vis in zip(labels, visible, strict=True)]
    ests: dict[str, Estimator] = {}
    skipped: dict[str, str] = {}
    for name in args.estimators:
        try:
            ests[name] = make(name, args.weights, args.zero_shot)
        except Pose2RobotError as exc:
            skipped[name] = str(exc)
            print(f"skipping {name}: {exc}", file=sys.stderr)
    if not ests:
        print("error: no estimator could be built", file=sys.stderr)
        return 2
    first = read_image(data.files[val[0]])
    for est in ests.values():  # warm-up, not counted
        try:
            est.estimate(first)
        except NoPersonDetected:
            pass
    loads: list[list[float]] = [list(os.getloadavg())]

    def log(k: int) -> None:
        if (k + 1) % 100 == 0:
            loads.append(list(os.getloadavg()))
            print(f"{k + 1}/{len(val)} photos, load {loads[-1][0]:.2f}", file=sys.stderr, flush=True)

    result: dict[str, Any] = {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"), "images": len(val),
        "torch_threads": 1, "weights": str(args.weights), "zero_shot": str(args.zero_shot), "skipped": skipped,
        "load_start": loads[0],
    }  # fmt: skip
    t0 = time.perf_counter()
    full, boxed = interleaved(ests, (read_image(data.files[i]) for i in val), boxes, log)
    result["load_end"] = list(os.getloadavg())
    result["load_samples_1min"] = [s[0] for s in loads[1:]]
    result["run_s"] = time.perf_counter() - t0
    result["estimators"] = {n: summarise(full[n], boxed[n], labels, visible) for n in ests}
    ratios(full, result["estimators"])
    if "mediapipe" in ests:
        result["mediapipe_version"] = _version("mediapipe")
    for est in ests.values():
        est.close()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "compare.json").write_text(json.dumps(result, indent=2) + "\n")
    (args.out / "compare.md").write_text(markdown(result))
    _plot({"backends": {SHORT[n]: {"lspet": r} for n, r in result["estimators"].items()}},
          args.out / "pck_per_joint.png")  # fmt: skip
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
