"""Hand direction: how closely YuMi's hand (flange approach axis) follows the person's hand direction.

    python scripts/eval_hands.py --lspet ../shared/data/lspet [--limit 400] [--out runs/eval_hands.json]
    python scripts/eval_hands.py --synthetic-only

(a) Synthetic, known and reachable: each CMU skeleton of ``--skeletons`` (default tests/data) is mapped
    without hands; random wrist joints 4-6 within ABB's limits give a flange frame, the person is given
    the hand that frame stands for (flange z = hand direction, flange x = palm normal, in the chest frame),
    and the skeleton is mapped again with those hands. Also: random hand orientations within 60° of the
    neutral hand (in line with the forearm), the way a person holds a hand.
(b) Photos: the LSPET validation split through the BlazePose estimator (1 thread, ``--limit`` photos,
    evenly spread). LSPET has no hand labels, so the reference is the estimator's own hand landmarks: this
    measures the *mapping's* fidelity to the hand as the vision stage saw it, not the vision's hand accuracy.
    Beside it, the same error with the wrists at 0 (what the mapping did before hands) for context, and
    the person's wrist bend (forearm vs hand direction) as a plausibility check of the landmarks.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.errors import NoPersonDetected  # noqa: E402
from pose2robot.mapping.retarget import map_skeleton, robot_hand_frames  # noqa: E402
from pose2robot.twins.human.correction import correct_twin  # noqa: E402
from pose2robot.twins.human.joints import ARM_JOINTS, SIDES  # noqa: E402
from pose2robot.twins.human.skeleton import Skeleton, read_skeleton_file  # noqa: E402
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, arm_slice  # noqa: E402
from pose2robot.vision.training.evaluate import print_report

ROOT = Path(__file__).resolve().parents[1]
#: The neutral hand in the forearm segment frame: direction along the forearm, palm normal along its x.
NEUTRAL_LOCAL = np.stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], axis=1)


def hand_points(side: str, wrist: np.ndarray, frame: np.ndarray) -> np.ndarray:
    x, y, _ = frame.T
    thumb = y if side == "left" else -y
    return np.array([wrist + 0.15 * x + 0.03 * thumb, wrist + 0.14 * x - 0.03 * thumb, wrist + 0.06 * x + 0.05 * thumb])


def with_chest_hands(p: np.ndarray, chest_frames: dict[str, np.ndarray]) -> Skeleton:
    neck = correct_twin(p).g[1]  # the chest frame (twins/human/frames.chest_frame)
    return Skeleton(p, {s: hand_points(s, p[ARM_JOINTS[s][2]], neck @ h) for s, h in chest_frames.items()})


def stats(x: list[float]) -> dict[str, float | int]:
    a = np.asarray(x, dtype=float)
    if not len(a):
        return {"n": 0}
    return {"n": len(a), "median": float(np.median(a)), "p90": float(np.percentile(a, 90)), "max": float(a.max())}


def synthetic(skeletons: Path, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    reach: list[float] = []
    roll: list[float] = []
    natural: list[float] = []
    held = 0
    for _, sk in read_skeleton_file(skeletons):
        p = sk.p_m
        q0 = map_skeleton(p).q_rad
        q = q0.copy()
        for side in SIDES:
            sl = arm_slice(side)
            q[sl][4:] = rng.uniform(LOWER_RAD[sl][4:], UPPER_RAD[sl][4:])
        frames = robot_hand_frames(q)  # flange z, x as the hand's direction and palm normal (chest = yumi_body)
        acc = map_skeleton(with_chest_hands(p, frames)).accuracy.to_json()
        reach += list(acc["hand_direction_error_deg"].values())
        roll += list(acc["palm_normal_error_deg"].values())
        twin = correct_twin(p)
        chest = {}
        for s in SIDES:
            neutral = twin.g[1].T @ twin.g[ARM_JOINTS[s][2]] @ NEUTRAL_LOCAL
            v = Rotation.random(random_state=rng).as_rotvec()
            turn = Rotation.from_rotvec(v / np.linalg.norm(v) * rng.uniform(0.0, np.radians(60.0))).as_matrix()
            chest[s] = turn @ neutral
        res = map_skeleton(with_chest_hands(p, chest))
        natural += list(res.accuracy.to_json()["hand_direction_error_deg"].values())
        held += sum(name.startswith("yumi_joint_5") for name in res.saturated)
    return {
        "reachable_random_wrist": {"hand_direction_error_deg": stats(reach), "palm_normal_error_deg": stats(roll)},
        "within_60deg_of_neutral": {"hand_direction_error_deg": stats(natural), "arms_joint5_at_limit": held},
    }


def photos(lspet: Path, weights: Path, limit: int) -> dict[str, object]:
    import torch

    from pose2robot.vision.blazepose.estimator import BlazePoseEstimator
    from pose2robot.vision.image_io import read_image
    from pose2robot.vision.training.lspet import load_lspet, split_indices

    torch.set_num_threads(1)
    data = load_lspet(lspet)
    _, val = split_indices(len(data))
    pick = val[np.unique(np.linspace(0, len(val) - 1, min(limit, len(val))).round().astype(int))]
    est = BlazePoseEstimator(weights, threads=1)
    errors: dict[str, list[float]] = {"with_hands": [], "wrists_at_0": [], "palm_normal": [], "bend": []}
    n_photos = n_person = 0
    n_hands = {"0": 0, "1": 0, "2": 0}
    held = 0
    t0 = time.perf_counter()
    for i in pick:
        n_photos += 1
        try:
            res = est.estimate(read_image(data.files[i]))
        except NoPersonDetected:
            continue
        n_person += 1
        sk = res.skeleton
        n_hands[str(len(sk.hands_m))] += 1
        if not sk.hands_m:
            continue
        mapped = map_skeleton(sk)
        acc = mapped.accuracy.to_json()
        errors["with_hands"] += list(acc["hand_direction_error_deg"].values())
        errors["palm_normal"] += list(acc["palm_normal_error_deg"].values())
        held += sum(name.startswith("yumi_joint_5") for name in mapped.saturated)
        bare = map_skeleton(sk.p_m)  # the same person without hands: wrists at 0
        arms = mapped.human_arms_chest
        for side, frame in robot_hand_frames(bare.q_rad, tuple(sk.hands_m)).items():
            person = mapped.human_hands_chest[side][:, 0]
            fore = arms[side][2] - arms[side][1]
            errors["bend"].append(float(np.degrees(np.arccos(np.clip(fore @ person / np.linalg.norm(fore), -1, 1)))))
            c = float(np.clip(frame[:, 0] @ person, -1.0, 1.0))
            errors["wrists_at_0"].append(float(np.degrees(np.arccos(c))))
    est.close()
    return {
        "photos": n_photos,
        "person_found": n_person,
        "photos_by_hands_seen": n_hands,
        "hand_direction_error_deg": stats(errors["with_hands"]),
        "palm_normal_error_deg": stats(errors["palm_normal"]),
        "hand_direction_error_wrists_at_0_deg": stats(errors["wrists_at_0"]),
        "hands_joint5_at_limit": held,
        "person_wrist_bend_deg": stats(errors["bend"]),  # forearm vs hand direction, as the estimator saw it
        "seconds": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lspet", type=Path, help="LSPET folder (annotations.json, images/)")
    ap.add_argument("--weights", type=Path, default=ROOT / "weights" / "blazepose_skeleton.pt")
    ap.add_argument("--skeletons", type=Path, default=ROOT / "tests" / "data" / "mocap_skeletons_cmu.jsonl")
    ap.add_argument("--limit", type=int, default=400, help="validation photos, evenly spread (default 400)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--synthetic-only", action="store_true")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    if not args.synthetic_only and args.lspet is None:
        ap.error("--lspet is required unless --synthetic-only")
    out: dict[str, object] = {"synthetic": synthetic(args.skeletons, args.seed)}
    if not args.synthetic_only:
        out["lspet_val"] = photos(args.lspet, args.weights, args.limit)
    print_report(out, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
