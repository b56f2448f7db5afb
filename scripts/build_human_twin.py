"""Write the human twin's shipped files: models/human_twin/meshes/<part>.stl and models/human_twin/twin.json.

    python scripts/build_human_twin.py [--out models/human_twin]

Deterministic: rerunning it reproduces the committed files (a test checks this).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pose2robot.twins.human.anthropometry import DEFAULT_STATURE_M, RATIOS
from pose2robot.twins.human.joints import JOINT_NAMES, PARENT, SEGMENT_OF
from pose2robot.twins.human.limits import RANGE_OF_MOTION
from pose2robot.twins.human.meshes import build_part_meshes, part_specs
from pose2robot.twins.human.model import HumanTwin


def twin_description() -> dict:
    twin = HumanTwin()
    return {
        "description": "pose2robot human digital twin: 15-joint kinematic tree, rest pose in the body frame "
        "(x forward, y left, z up, origin pelvis), metres, default stature",
        "stature_m": DEFAULT_STATURE_M,
        "ratios_of_stature": RATIOS,
        "ratios_source": "Drillis & Contini (1966) via Winter, Biomechanics and Motor Control of Human "
        "Movement, 4th ed. (2009), Fig. 4.1",
        "joints": [
            {
                "name": name,
                "parent": None if PARENT[j] is None else PARENT[j].key,
                "segment": SEGMENT_OF.get(j),
                "rest_position_m": [round(float(v), 6) for v in twin.rest_positions_m[j]],
                "segment_length_m": round(float(twin.segment_lengths_m[j]), 6),
            }
            for j, name in zip(PARENT, JOINT_NAMES, strict=True)
        ],
        "range_of_motion_deg": {
            j.key: {
                "rest_dir": lim.rest_dir,
                "axis_a": lim.axis_a,
                "axis_b": lim.axis_b,
                "swing_a_pos": lim.a_pos,
                "swing_a_neg": lim.a_neg,
                "swing_b_pos": lim.b_pos,
                "swing_b_neg": lim.b_neg,
                "twist": [lim.twist_min, lim.twist_max],
            }
            for j, lim in RANGE_OF_MOTION.items()
        },
        "parts": [
            {
                "name": s.name,
                "carrier_joint": s.carrier.key,
                "anchor_joint": PARENT[s.carrier].key,
                "file": f"meshes/{s.name}.stl",
            }
            for s in part_specs()
        ],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("models/human_twin"))
    args = ap.parse_args()
    (args.out / "meshes").mkdir(parents=True, exist_ok=True)
    for name, mesh in build_part_meshes().items():
        mesh.export(args.out / "meshes" / f"{name}.stl")
    (args.out / "twin.json").write_text(json.dumps(twin_description(), indent=1) + "\n")
    print(f"wrote {len(part_specs())} meshes and twin.json to {args.out}")


if __name__ == "__main__":
    main()
