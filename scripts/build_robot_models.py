"""Build models/nao/ and models/inmoov/ (URDF + project meshes) from the BSD-3 reference URDFs.

Usage::

    python scripts/build_robot_models.py /work/shared/reference [--out models] [--test-data tests/data]

The reference folder must hold ``nao/nao.urdf`` and ``inmoov/inmoov.urdf`` (see models/<robot>/README.md for
their provenance). ``--test-data`` also copies the FK samples the tests compare against
(``<robot>_fk_samples.json``: the reference samples, links in base_link, rounded to 1e-7 m).
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import sys
from pathlib import Path

from pose2robot.errors import Pose2RobotError
from pose2robot.robots.model_build import build

log = logging.getLogger("build_robot_models")
REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ("nao", "inmoov")
LICENSES = {"nao": "LICENSE.nao_robot.txt", "inmoov": "LICENSE.inmoov_description.txt"}


def export_test_data(reference: Path, robot: str, tests_data: Path) -> None:
    ref = json.loads((reference / robot / "fk_samples.json").read_text())
    keep = ("robot", "urdf_sha256", "reference_frame", "matrix_convention", "fk_library", "crosscheck_library")
    out = {k: ref[k] for k in keep}
    out["copied_from"] = f"reference {robot}/fk_samples.json by scripts/build_robot_models.py --test-data"

    def sample(s: dict) -> dict:
        poses = {k: [[round(v, 7) for v in row] for row in T[:3]] for k, T in s["T_ref_link"].items()}
        return {"q_actuated": s["q_actuated"], "T_ref_link_3x4": poses}

    out["samples"] = [sample(ref["zero_config"])] + [sample(s) for s in ref["samples"]]
    (tests_data / f"{robot}_fk_samples.json").write_text(json.dumps(out, separators=(",", ":")) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path, help="folder with nao/ and inmoov/")
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "models")
    parser.add_argument("--test-data", type=Path, default=None)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        for robot in ROBOTS:
            path = build(args.reference / robot / f"{robot}.urdf", robot, args.out / robot)
            shutil.copyfile(args.reference / robot / LICENSES[robot], args.out / robot / LICENSES[robot])
            log.info("wrote %s", path)
            if args.test_data is not None:
                export_test_data(args.reference, robot, args.test_data)
    except (Pose2RobotError, OSError) as exc:
        log.error("%s", exc)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
