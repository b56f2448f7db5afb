"""Is int8 (onnxruntime static quantisation) worth it for the BlazePose estimator? Profile, quantise, measure.

    python scripts/bench_int8.py --lspet ../shared/data/lspet --out runs/int8 [--calib 160] [--val 200]

1. *Profile* the default estimator (``engine="onnxruntime"``, 1 thread) on the committed
   ``tests/data/vision/person_*.png`` and the first ``--profile`` LSPET validation photos (twice each):
   medians per call of ``estimate()``, the detector (network alone; with its pre/post-processing), the
   skeleton pass (network alone; with its crop warp and mapping back) and the PoseNet finder (fallback).
2. *Calibrate*: the float estimator runs on ``--calib`` LSPET **training** photos (evenly spaced over the
   training split); the inputs its detector and skeleton network receive are kept (crops made exactly as
   the estimator makes them) and the float ONNX models are taken from the export cache.
3. *Quantise* each network (``onnxruntime.quantization.quantize_static``, after ``quant_pre_process``):
   QDQ, uint8 activations, int8 per-channel weights (this CPU has AVX-512 VNNI: no ``reduce_range``),
   MinMax calibration, in the variants of :data:`VARIANTS` (node-name patterns left in float).
4. *Network latency*: float and int8 sessions alternated call by call (1 thread) on the crops of the
   first 30 validation photos; medians, and the int8 - float output difference.
5. *Full path* on the first ``--val`` LSPET validation photos: estimators with the int8 skeleton, the
   int8 detector or both swapped into the default estimator (its onnxruntime sessions replaced), called
   in rotating order photo by photo with the float one; PCK@0.2 (``evaluate.pck02_lsp``), person found,
   ``estimate()`` median and ratio to float, and the body-frame 3D / 2D difference to float (mean over
   the joints, mean and median over the photos both found a person in). Controls: the float estimator with
   Gaussian noise of one grey level (sigma) added to one network's input.

Writes ``int8.json`` and ``int8.md`` into ``--out``. LSPET is read only here (never by the product).
"""

from __future__ import annotations

import argparse
import datetime
import json
import logging
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pose2robot.vision.blazepose.runtime as bp_runtime  # noqa: E402
from pose2robot.errors import NoPersonDetected  # noqa: E402
from pose2robot.vision.blazepose.estimator import BlazePoseEstimator  # noqa: E402
from pose2robot.vision.estimator import make_estimator  # noqa: E402
from pose2robot.vision.image_io import read_image  # noqa: E402
from pose2robot.vision.result import PoseEstimate  # noqa: E402
from pose2robot.vision.runtime import onnx_cached  # noqa: E402
from pose2robot.vision.training.evaluate import pck02_lsp  # noqa: E402
from pose2robot.vision.training.lspet import load_lspet, split_indices  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NETS = ("skeleton", "detector")
#: Variant -> network -> regex of the node names kept in float. "fast": the first layers (the 1x1
#: conv after the stem was the most sensitive tensor measured) and the heads, plus the skeleton's
#: regression tail (4x4 and 2x2 maps: quantised it moved the 3D by ~0.7 m); "careful": also the
#: skeleton's 64 and 32 px stages and the detector's feature-pyramid path.
VARIANTS: dict[str, dict[str, str]] = {
    "fast": {"skeleton": r"/model/(head_|reg2|reg4|stem|block128)", "detector": r"/model/(head|stem|block112)"},
    "careful": {
        "skeleton": r"/model/(head_|reg2|reg4|stem|block128|stage64|stage32)",
        "detector": r"/model/(head|stem|block112|up14|skip14|fuse14|up28|skip28|fuse28)",
    },
}
Run = Callable[[np.ndarray], list[np.ndarray]]


def _session(model: bytes | str) -> Run:
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])
    return lambda x: sess.run(None, {"x": x})


def _noisy(run: Run, sigma: float, seed: int = 0) -> Run:
    """``run`` with Gaussian noise of ``sigma`` (network input units) added to its input: a control, how much
    the full path moves under an imperceptible change of one network's input."""
    rng = np.random.default_rng(seed)
    return lambda x: run((x + rng.normal(0.0, sigma, x.shape)).astype(np.float32))


def _nchw(net: str, images: np.ndarray) -> np.ndarray:
    """The network's float input of (n, S, S, 3) uint8 images, as the estimator feeds it."""
    x = np.ascontiguousarray(images.transpose(0, 3, 1, 2), np.float32)
    return x * np.float32(1.0 / 255.0) if net == "skeleton" else x * np.float32(1.0 / 127.5) - np.float32(1.0)


def _try(est: BlazePoseEstimator, rgb: np.ndarray) -> PoseEstimate | None:
    try:
        return est.estimate(rgb)
    except NoPersonDetected:
        return None


def _timed(obj: Any, attr: str, into: dict[str, float], key: str) -> None:
    """Wrap ``obj.attr`` so that each call adds its wall time to ``into[key]``."""
    fn = getattr(obj, attr)

    def wrapped(*args: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args)
        finally:
            into[key] = into.get(key, 0.0) + time.perf_counter() - t0

    setattr(obj, attr, wrapped)


def profile(images: list[np.ndarray], repeats: int = 2) -> dict[str, Any]:
    """Medians (ms per ``estimate()`` call) of where the default estimator's time goes (module doc, 1)."""
    est = make_estimator("blazepose", threads=1)
    assert isinstance(est, BlazePoseEstimator)
    parts: dict[str, float] = {}
    _timed(est._detector, "_ort", parts, "detector network")
    _timed(est._detector, "detect_floors", parts, "detector with pre/post-processing")
    _timed(est._net, "_ort", parts, "skeleton network")
    _timed(est, "skeleton", parts, "skeleton pass with crop and mapping")
    _timed(est._finder, "run", parts, "PoseNet finder (fallback)")
    for rgb in images[:3]:
        _try(est, rgb)
    rows: list[dict[str, float]] = []
    for _ in range(repeats):
        for rgb in images:
            parts.clear()
            t0 = time.perf_counter()
            _try(est, rgb)
            rows.append({"estimate()": time.perf_counter() - t0, **parts})
    est.close()
    keys = ["estimate()", "detector network", "detector with pre/post-processing", "skeleton network",
            "skeleton pass with crop and mapping", "PoseNet finder (fallback)"]  # fmt: skip
    out: dict[str, Any] = {k: 1000.0 * float(np.median([r.get(k, 0.0) for r in rows])) for k in keys}
    rest = [r["estimate()"] - sum(r.get(k, 0.0) for k in keys[2::2] + keys[5:]) for r in rows]
    out["rest (selection, 3D turn, body frame, hands)"] = 1000.0 * float(np.median(rest))
    out["finder ran (calls)"] = f"{sum('PoseNet finder (fallback)' in r for r in rows)} of {len(rows)}"
    return out


def capture(photos: list[Path]) -> tuple[dict[str, bytes], dict[str, np.ndarray]]:
    """The float ONNX models (from the export cache) and the uint8 inputs each network gets on ``photos``."""
    models: dict[str, bytes] = {}

    def keep(kind: str, state: dict, export: Callable[[], bytes], refresh: bool = False) -> bytes:
        models[kind.removeprefix("blazepose-")] = data = onnx_cached(kind, state, export, refresh)
        return data

    setattr(bp_runtime, "onnx_cached", keep)  # noqa: B010 - the sessions' models, as the estimator builds them
    try:
        est = make_estimator("blazepose", threads=1)
    finally:
        setattr(bp_runtime, "onnx_cached", onnx_cached)  # noqa: B010
    assert isinstance(est, BlazePoseEstimator)
    assert est._detector is not None
    seen: dict[str, list[np.ndarray]] = {"skeleton": [], "detector": []}
    for obj, attr, net in ((est._net, "run", "skeleton"), (est._detector, "raw", "detector")):
        fn = getattr(obj, attr)

        def keeping(c: np.ndarray, fn: Callable[[np.ndarray], Any] = fn, net: str = net) -> Any:
            seen[net].append(c.copy())
            return fn(c)

        setattr(obj, attr, keeping)
    for path in photos:
        _try(est, read_image(path))
    est.close()
    return models, {k: np.concatenate(v) for k, v in seen.items()}


def quantise(model: bytes, net: str, inputs: np.ndarray, keep_float: str) -> tuple[bytes, int]:
    """The QDQ int8 model of ``model`` calibrated on ``inputs`` (uint8 images) and how many nodes stay float."""
    import onnx
    from onnxruntime.quantization import (
        CalibrationDataReader,
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quantize_static,
    )
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.items = iter(_nchw(net, inputs[k : k + 1]) for k in range(len(inputs)))

        def get_next(self) -> dict[str, np.ndarray] | None:
            x = next(self.items, None)
            return None if x is None else {"x": x}

    with tempfile.TemporaryDirectory() as tmp:
        src, pre, out = (Path(tmp) / n for n in ("float.onnx", "pre.onnx", "int8.onnx"))
        src.write_bytes(model)
        quant_pre_process(str(src), str(pre), skip_symbolic_shape=True)
        excluded = [n.name for n in onnx.load(str(pre)).graph.node if re.search(keep_float, n.name)]
        quantize_static(str(pre), str(out), Reader(), quant_format=QuantFormat.QDQ, per_channel=True,
                        activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, nodes_to_exclude=excluded,
                        calibrate_method=CalibrationMethod.MinMax)  # fmt: skip
        return out.read_bytes(), len(excluded)


def network_latency(net: str, f32: Run, i8: Run, inputs: np.ndarray, repeats: int = 3) -> dict[str, float]:
    """Float and int8 alternated call by call on ``inputs``: medians (ms), speed-up, output differences."""
    tf, tq, diffs = [], [], []
    for rep in range(repeats):
        for k in range(len(inputs)):
            x = _nchw(net, inputs[k : k + 1])
            t0 = time.perf_counter()
            a = f32(x)
            t1 = time.perf_counter()
            b = i8(x)
            tq.append(time.perf_counter() - t1)
            tf.append(t1 - t0)
            if rep == 0 and net == "skeleton":  # coords (crop units), joints_3d (m), confidence, person
                d3 = 1000 * float(np.linalg.norm(a[1] - b[1], axis=-1).mean())
                diffs.append([256 * float(np.abs(a[0] - b[0]).mean()), d3, float(np.abs(a[2] - b[2]).mean()),
                              float(np.abs(a[3] - b[3]).max())])  # fmt: skip
            elif rep == 0:  # the float's best anchor: its score, its 12 regression values (input px)
                j = int(np.argmax(a[0][0]))
                sig = 1.0 / (1.0 + np.exp(-np.array([a[0][0, j], b[0][0, j]], np.float64)))
                diffs.append([float(abs(sig[0] - sig[1])), float(np.abs(a[1][0, j] - b[1][0, j]).mean())])
    d = np.array(diffs)
    names = (["2D px (256 crop)", "3D mm", "confidence", "person"] if net == "skeleton"
             else ["best anchor score", "best anchor regression px (224 input)"])  # fmt: skip
    out = {"float_ms": 1000 * float(np.median(tf)), "int8_ms": 1000 * float(np.median(tq))}
    out["speed_up"] = out["float_ms"] / out["int8_ms"]
    out.update({f"mean |diff| {n}": float(d[:, i].mean()) for i, n in enumerate(names)})
    return out


def full_path(ests: dict[str, BlazePoseEstimator], photos: list[Path], labels: np.ndarray,
              visible: np.ndarray) -> dict[str, dict[str, float]]:  # fmt: skip
    """Every estimator on every photo, rotating the order; figures of the module doc (5); the first one is
    the float reference."""
    names = list(ests)
    res: dict[str, list[PoseEstimate | None]] = {n: [] for n in names}
    wall: dict[str, list[float]] = {n: [] for n in names}
    first = read_image(photos[0])
    for est in ests.values():
        _try(est, first)
    for k, path in enumerate(photos):
        rgb = read_image(path)
        for n in names[k % len(names) :] + names[: k % len(names)]:
            t0 = time.perf_counter()
            res[n].append(_try(ests[n], rgb))
            wall[n].append(time.perf_counter() - t0)
    ref = names[0]
    out: dict[str, dict[str, float]] = {}
    for n in names:
        kp = np.stack([np.full((15, 2), np.inf) if r is None else r.keypoints_2d_px for r in res[n]])
        both = [(a, b) for a, b in zip(res[ref], res[n], strict=True) if a is not None and b is not None]
        d3 = [1000 * float(np.linalg.norm(a.joints_body_m - b.joints_body_m, axis=1).mean()) for a, b in both]
        d2 = [float(np.linalg.norm(a.keypoints_2d_px - b.keypoints_2d_px, axis=1).mean()) for a, b in both]
        out[n] = {
            "pck02": 100 * pck02_lsp(kp, labels, visible),
            "found_pct": 100 * float(np.mean([r is not None for r in res[n]])),
            "estimate_ms_median": 1000 * float(np.median(wall[n])),
            "speed_up_of_medians": float(np.median(wall[ref]) / np.median(wall[n])),
            "speed_up_per_photo_median": float(np.median(np.array(wall[ref]) / np.array(wall[n]))),
            "d3_mm_mean": float(np.mean(d3)),
            "d3_mm_median": float(np.median(d3)),
            "d2_px_mean": float(np.mean(d2)),
        }
    return out


def markdown(result: dict[str, Any]) -> str:
    lines = [f"{result['date']}; load (1 min) {result['load_start']:.2f} at the start, {result['load_end']:.2f} "
             "at the end; 1 thread.", "", "Profile (ms, medians per `estimate()` call):", ""]  # fmt: skip
    lines += [f"- {k}: {v:.2f}" if isinstance(v, float) else f"- {k}: {v}" for k, v in result["profile"].items()]
    lines += [
        "",
        "| variant | network | float ms | int8 ms | speed-up | mean int8 - float |",
        "|---|---|---|---|---|---|",
    ]
    for var, nets in result["networks"].items():
        for net, r in nets.items():
            diff = "; ".join(f"{k.removeprefix('mean |diff| ')} {v:.3g}" for k, v in r.items() if k.startswith("mean"))
            lines.append(
                f"| {var} | {net} | {r['float_ms']:.2f} | {r['int8_ms']:.2f} | {r['speed_up']:.2f}x | {diff} |"
            )
    lines += ["", f"Full path, first {result['val']} LSPET validation photos:", "",
              "| estimator | PCK@0.2 | found | `estimate()` median | speed-up (of medians; per photo) | "
              "3D vs float, mean (median) | 2D vs float, mean |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for n, r in result["full_path"].items():
        lines.append(f"| {n} | {r['pck02']:.1f} % | {r['found_pct']:.1f} % | {r['estimate_ms_median']:.1f} ms | "
                     f"{r['speed_up_of_medians']:.2f}x; {r['speed_up_per_photo_median']:.2f}x | "
                     f"{r['d3_mm_mean']:.0f} mm ({r['d3_mm_median']:.0f} mm) | {r['d2_px_mean']:.1f} px |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lspet", type=Path, required=True, help="LSPET folder (annotations.json, images/)")
    p.add_argument("--out", type=Path, required=True, help="folder for int8.json and int8.md")
    p.add_argument("--calib", type=int, default=160, help="LSPET training photos for calibration")
    p.add_argument("--val", type=int, default=200, help="first N validation photos for the full path")
    p.add_argument("--profile", type=int, default=50, help="validation photos for the profile")
    args = p.parse_args(argv)
    logging.disable(logging.WARNING)  # quantize_static's pre-processing advice, once per model
    data = load_lspet(args.lspet)
    train, val = split_indices(len(data))
    load_start = os.getloadavg()[0]
    renders = sorted((ROOT / "tests" / "data" / "vision").glob("person_*.png"))
    prof = profile([read_image(f) for f in renders] + [read_image(data.files[i]) for i in val[: args.profile]])
    print(json.dumps(prof, indent=1), flush=True)
    calib_photos = [data.files[i] for i in train[:: max(1, len(train) // args.calib)][: args.calib]]
    models, calib = capture(calib_photos)
    _, held_out = capture([data.files[i] for i in val[:30]])
    result: dict[str, Any] = {"date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
                              "load_start": load_start, "profile": prof, "val": args.val,
                              "calibration": {k: len(v) for k, v in calib.items()}, "networks": {}}  # fmt: skip
    int8: dict[str, dict[str, bytes]] = {}
    for var, keep in VARIANTS.items():
        int8[var], result["networks"][var] = {}, {}
        for net in NETS:
            int8[var][net], n_float = quantise(models[net], net, calib[net], keep[net])
            r = network_latency(net, _session(models[net]), _session(int8[var][net]), held_out[net])
            result["networks"][var][net] = {**r, "nodes_kept_float": n_float, "int8_bytes": len(int8[var][net])}
            print(var, net, json.dumps(result["networks"][var][net]), flush=True)
    ests: dict[str, BlazePoseEstimator] = {}
    configs = [("float (default)", "", ())] + [(f"{v}: int8 {w}", v, nets) for v in VARIANTS
               for w, nets in (("skeleton", ("skeleton",)), ("detector", ("detector",)), ("both", NETS))]  # fmt: skip
    configs += [(f"control: float, {net} input + N(0, 1 grey level)", "noise", (net,)) for net in NETS]
    for name, var, nets in configs:
        est = make_estimator("blazepose", threads=1)
        assert isinstance(est, BlazePoseEstimator) and est._detector is not None and est._net._ort is not None
        assert est._detector._ort is not None
        if "skeleton" in nets:
            est._net._ort = _noisy(est._net._ort, 1 / 255) if var == "noise" else _session(int8[var]["skeleton"])
        if "detector" in nets:
            est._detector._ort = (
                _noisy(est._detector._ort, 1 / 127.5) if var == "noise" else _session(int8[var]["detector"])
            )
        ests[name] = est
    v = val[: args.val]
    result["full_path"] = full_path(ests, [data.files[i] for i in v], data.keypoints_px[v], data.visible[v])
    result["load_end"] = os.getloadavg()[0]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "int8.json").write_text(json.dumps(result, indent=2) + "\n")
    (args.out / "int8.md").write_text(markdown(result))
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
