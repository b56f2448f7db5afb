"""The verdict's ``ambiguous_person`` rule measured: two-person composites against single-person photos.

    python scripts/eval_ambiguity.py --lspet ../shared/data/lspet --out runs/verdict/ambiguity.npz \
        [--pairs 350] [--tile 288]                                  # collect the composites (BlazePose, 1 thread)
    python scripts/eval_ambiguity.py --analyse runs/verdict/ambiguity.npz --singles runs/verdict/bp.npz \
        [--max-single 0.02] [--thresholds RATIO COVER SPILL]

Collect: the composites of ``scripts/eval_composites.py`` (validation photos 2k and 2k + 1 side by side),
each estimated with no box and with either person's labelled box; per run the detector's candidates'
features (:func:`pose2robot.verdict.candidate_features`: the runner-up's score over the chosen one's, the
share of the chosen body square another one covers) and whether the skeleton mixes the two people
(``composite.attribute``). The single-person photos' features come from ``scripts/verdict_thresholds.py``'s
collection (``--singles``: its ``full`` and ``label`` runs, the LSPET validation photos as they are).

Analyse: the rule flags a run when (no box and ratio >= RATIO) or cover > COVER or spill > SPILL (spill:
:func:`pose2robot.verdict.skeleton_spill`, how far the skeleton reaches outside the chosen person's body
square). Chosen on the *first half* of the composites and of the single photos: the (RATIO, COVER, SPILL)
flagging the most mixed skeletons, then the most composites without a box, with at most ``--max-single`` of
the single photos (no box, and labelled box) flagged; scored on the second half.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.errors import InvalidInput, NoPersonDetected  # noqa: E402
from pose2robot.verdict import MAPPED_JOINTS, candidate_features, skeleton_spill  # noqa: E402
from pose2robot.vision.image_io import read_image  # noqa: E402
from pose2robot.vision.training.blazepose.composite import attribute, compose, person_tile  # noqa: E402
from pose2robot.vision.training.evaluate import _label_box  # noqa: E402
from pose2robot.vision.training.lspet import load_lspet, split_indices  # noqa: E402

RUNS = ("nobox", "box0", "box1")


def collect(lspet: Path, pairs: int, tile: int) -> dict[str, np.ndarray]:
    from pose2robot.vision.estimator import make_estimator

    data = load_lspet(lspet)
    _, val = split_indices(len(data))
    n = min(pairs, len(val) // 2)
    out: dict[str, np.ndarray] = {}
    for run in RUNS:
        out[f"{run}_found"] = np.zeros(n, bool)
        out[f"{run}_n_cand"] = np.zeros(n, int)
        out[f"{run}_ratio"] = np.zeros(n)
        out[f"{run}_cover"] = np.zeros(n)
        out[f"{run}_mixed"] = np.zeros(n, bool)
        out[f"{run}_on_other"] = np.zeros(n, int)
        out[f"{run}_chosen"] = np.full(n, -1)
        out[f"{run}_spill"] = np.zeros(n)
        out[f"{run}_score"] = np.full(n, np.nan)
        out[f"{run}_mean_conf"] = np.full(n, np.nan)
    t0 = time.perf_counter()
    with make_estimator("blazepose", threads=1) as est:
        for k in range(n):
            a, b = (person_tile(read_image(data.files[i]), data.keypoints_px[i], data.visible[i], tile)
                    for i in (val[2 * k], val[2 * k + 1]))  # fmt: skip
            comp = compose(a, b)
            boxes = [None] + [_label_box(comp.keypoints_px[p], comp.visible[p]) for p in range(2)]
            for run, box in zip(RUNS, boxes, strict=True):
                try:
                    r = est.estimate(comp.image) if box is None else est.estimate(comp.image, box=box)
                except (NoPersonDetected, InvalidInput):
                    continue
                _, ratio, cover = candidate_features(r.candidates) if r.candidates else (0, 0.0, 0.0)
                att = attribute(np.asarray(r.keypoints_2d_px), comp.keypoints_px, comp.visible)
                out[f"{run}_found"][k] = True
                out[f"{run}_n_cand"][k] = len(r.candidates)
                out[f"{run}_ratio"][k], out[f"{run}_cover"][k] = ratio, cover
                out[f"{run}_mixed"][k], out[f"{run}_on_other"][k] = att.mixed, att.joints_on_other
                out[f"{run}_chosen"][k] = att.chosen
                out[f"{run}_spill"][k] = skeleton_spill(r.candidates, r.keypoints_2d_px)
                out[f"{run}_score"][k] = r.person_score
                out[f"{run}_mean_conf"][k] = float(np.asarray(r.confidence)[list(MAPPED_JOINTS)].mean())
            if (k + 1) % 50 == 0:
                print(f"{k + 1}/{n} composites, {time.perf_counter() - t0:.0f} s", flush=True)
    out["seconds"] = np.array(time.perf_counter() - t0)
    return out


SPILLS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.75, 1.0, float("inf"))


def flags(
    f: dict[str, np.ndarray], prefix: str, box_given: bool, r: float, c: float, sp: float, n_key: str = "n_cand"
) -> np.ndarray:
    """The rule of ``pose2robot.verdict.candidates_rule`` on feature arrays (ratio and cover are 0 for one
    candidate, spill 0 for none)."""
    ratio, cover, spill = (f[f"{prefix}{k}"] for k in ("ratio", "cover", "spill"))
    return ((ratio >= r) & (not box_given)) | (cover > c) | (spill > sp)


def _share(flag: np.ndarray, use: np.ndarray) -> dict[str, Any]:
    return {"flagged": int((flag & use).sum()), "of": int(use.sum()),
            "share": round(float((flag & use).sum() / max(int(use.sum()), 1)), 4)}  # fmt: skip


def _singles(single: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """verdict_thresholds.py's names -> this script's (``{run}_ratio``, ``{run}_cover``, ``{run}_spill``)."""
    out = dict(single)
    for run in ("full", "label"):
        for k in ("ratio", "cover", "spill"):
            out[f"{run}_{k}"] = single[f"{run}_cand_{k}"]
    return out


def score(
    comp: dict[str, np.ndarray], single: dict[str, np.ndarray], r: float, c: float, sp: float, part: str,
    min_person_score: float | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Flagged shares on one ``part`` ("first", "second" half or "all") at thresholds (r, c, sp); with
    ``min_person_score`` also the mixed skeletons flagged by this rule or the person-score rule."""

    def sel(n: int) -> np.ndarray:
        h = np.arange(n) < n // 2
        return h if part == "first" else ~h if part == "second" else np.ones(n, bool)

    out: dict[str, Any] = {}
    for run in RUNS:
        use = comp[f"{run}_found"] & sel(len(comp[f"{run}_found"]))
        f = flags(comp, f"{run}_", run != "nobox", r, c, sp)
        out[f"composites_{run}"] = _share(f, use)
        out[f"mixed_{run}"] = _share(f, use & comp[f"{run}_mixed"])
        out[f"clean_{run}"] = _share(f, use & ~comp[f"{run}_mixed"])
        if min_person_score is not None:
            out[f"mixed_{run}_or_low_score"] = _share(f | (comp[f"{run}_score"] < min_person_score),
                                                      use & comp[f"{run}_mixed"])  # fmt: skip
    for run in ("full", "label"):
        use = single[f"{run}_found"].astype(bool) & sel(len(single[f"{run}_found"]))
        out[f"single_{run}"] = _share(flags(single, f"{run}_", run == "label", r, c, sp), use)
        out[f"single_{run}_two_or_more_candidates"] = _share(single[f"{run}_n_cand"] >= 2, use)
    return out


def choose(comp: dict[str, np.ndarray], single: dict[str, np.ndarray], max_single: float) -> tuple[float, float, float]:
    """On the first halves: the most mixed skeletons flagged, then the most composites flagged without a
    box, then the fewest single photos, with at most ``max_single`` of the single photos (box or not)."""
    best: tuple[tuple[float, ...], float, float, float] | None = None
    for r in np.round(np.arange(0.3, 1.001, 0.025), 3):
        for c in np.round(np.arange(0.0, 1.001, 0.05), 3):
            for sp in SPILLS:
                s = score(comp, single, float(r), float(c), sp, "first")
                if max(s["single_full"]["share"], s["single_label"]["share"]) > max_single:
                    continue
                mixed = sum(s[f"mixed_{run}"]["flagged"] for run in RUNS)
                key = (mixed, s["composites_nobox"]["share"], -s["single_full"]["share"] - s["single_label"]["share"])
                if best is None or key > best[0]:
                    best = (key, float(r), float(c), sp)
    assert best is not None
    return best[1], best[2], best[3]


def analyse(
    comp_path: Path, singles_path: Path, max_single: float, given: list[float] | None, min_person_score: float
) -> dict[str, Any]:
    comp = dict(np.load(comp_path))
    raw = dict(np.load(singles_path))
    if "full_cand_spill" not in raw:
        raise SystemExit(f"{singles_path} has no candidate features: collect it with the current verdict_thresholds.py")
    single = _singles(raw)
    r, c, sp = (given[0], given[1], given[2]) if given else choose(comp, single, max_single)
    q = (10, 25, 50, 75, 90, 99)
    pct = lambda x: np.percentile(x, q).round(3).tolist()  # noqa: E731
    mixed_rows = [
        {"composite": int(k), "run": run, "ratio": round(float(comp[f"{run}_ratio"][k]), 3),
         "cover": round(float(comp[f"{run}_cover"][k]), 3), "spill": round(float(comp[f"{run}_spill"][k]), 3),
         "joints_on_other": int(comp[f"{run}_on_other"][k]), "n_cand": int(comp[f"{run}_n_cand"][k]),
         "person_score": round(float(comp[f"{run}_score"][k]), 3)}
        for run in RUNS for k in np.flatnonzero(comp[f"{run}_mixed"])
    ]  # fmt: skip
    found = single["full_found"].astype(bool)
    return {
        "max_runner_up_ratio": r,
        "max_candidate_overlap": c,
        "max_skeleton_spill": sp,
        "chosen_on_first_half" if not given else "given": True,
        "first_half": score(comp, single, r, c, sp, "first", min_person_score),
        "second_half": score(comp, single, r, c, sp, "second", min_person_score),
        "all": score(comp, single, r, c, sp, "all", min_person_score),
        "percentiles": list(q),
        "ratio_composites_nobox": pct(comp["nobox_ratio"][comp["nobox_found"]]),
        "ratio_single_full": pct(single["full_ratio"][found]),
        "spill_composites_clean_nobox": pct(comp["nobox_spill"][comp["nobox_found"] & ~comp["nobox_mixed"]]),
        "spill_single_full": pct(single["full_spill"][found]),
        "cover_single_full": pct(single["full_cover"][found]),
        "two_candidates_nobox": round(float((comp["nobox_n_cand"] >= 2)[comp["nobox_found"]].mean()), 4),
        "mixed": mixed_rows,
        "seconds_collect": float(comp["seconds"]),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lspet", type=Path, help="LSPET folder (annotations.json, images/)")
    p.add_argument("--pairs", type=int, default=350, help="number of composites (at most 350)")
    p.add_argument("--tile", type=int, default=288, help="tile side px (canvas tile x 2 tile)")
    p.add_argument("--out", type=Path, help="where to store the collected arrays (.npz)")
    p.add_argument("--analyse", type=Path, help="analyse a collected .npz instead")
    p.add_argument("--singles", type=Path, help="verdict_thresholds.py's .npz (blazepose) for the single photos")
    p.add_argument("--max-single", type=float, default=0.02, help="largest share of single photos flagged")
    p.add_argument("--thresholds", type=float, nargs=3, metavar=("RATIO", "COVER", "SPILL"), help="score these")
    p.add_argument("--min-person-score", type=float, default=0.775, help="the backend's, for 'or low score'")
    args = p.parse_args(argv)
    if args.analyse:
        if args.singles is None:
            p.error("--analyse needs --singles")
        print(
            json.dumps(
                analyse(args.analyse, args.singles, args.max_single, args.thresholds, args.min_person_score), indent=1
            )
        )
        return 0
    if args.lspet is None or args.out is None:
        p.error("collecting needs --lspet and --out")
    d = collect(args.lspet, args.pairs, args.tile)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save: Any = np.savez  # numpy's stub reads **arrays as its allow_pickle flag
    save(args.out, **d)
    print(f"{args.out}: {len(d['nobox_found'])} composites in {float(d['seconds']):.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
