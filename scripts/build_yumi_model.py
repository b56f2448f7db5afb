"""Build models/yumi/ (yumi.urdf + meshes/*.stl) from the reference joint table.

Usage::

    .venv/bin/python scripts/build_yumi_model.py /work/shared/reference/yumi [--out models/yumi]
        [--test-data tests/data]

The reference folder must hold ``yumi_chain.json`` (and ``fk_samples.json`` for ``--test-data``; see
models/yumi/README.md for their provenance). The output is deterministic: rerunning on the same input
rewrites identical files. ``--test-data`` also refreshes the figures the tests compare against:
``yumi_chain.json`` (copied, for the rebuild test) and ``yumi_fk_samples.json`` (the reference FK samples
without the ABB-order duplicates).
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import sys
from pathlib import Path

from pose2robot.errors import Pose2RobotError
from pose2robot.twins.yumi import meshes
from pose2robot.twins.yumi.urdf_build import read_reference_chain, urdf_tree, write_urdf

log = logging.getLogger("build_yumi_model")
REPO_ROOT = Path(__file__).resolve().parents[1]


def build(reference_dir: Path, out_dir: Path) -> Path:
    """Write ``out_dir/yumi.urdf`` and ``out_dir/meshes/{,collision/}<link>.stl``; return the URDF path."""
    chains = read_reference_chain(reference_dir / "yumi_chain.json")
    parts = {"yumi_body": meshes.body_parts()}
    for chain in chains.values():
        parts.update(meshes.link_parts(chain))
    (out_dir / "meshes" / "collision").mkdir(parents=True, exist_ok=True)
    mesh_files: dict[str, tuple[str, str]] = {}
    for link, link_parts in sorted(parts.items()):
        visual, collision = f"meshes/{link}.stl", f"meshes/collision/{link}.stl"
        meshes.visual_mesh(link_parts).export(out_dir / visual)
        meshes.collision_mesh(link_parts).export(out_dir / collision)
        mesh_files[link] = (visual, collision)
    urdf_path = out_dir / "yumi.urdf"
    write_urdf(urdf_tree(chains, mesh_files), urdf_path)
    log.info("wrote %s and %d link meshes", urdf_path, len(mesh_files))
    return urdf_path


def export_test_data(reference_dir: Path, tests_data_dir: Path) -> None:
    """Copy the reference figures the tests use into ``tests_data_dir`` (see module docstring)."""
    tests_data_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(reference_dir / "yumi_chain.json", tests_data_dir / "yumi_chain.json")
    ref = json.loads((reference_dir / "fk_samples.json").read_text())
    keep = ("description", "frame", "units", "conventions", "random_seed", "cross_check")
    out = {k: ref[k] for k in keep if k in ref}
    out["copied_from"] = "reference yumi/fk_samples.json by scripts/build_yumi_model.py --test-data"
    out["samples"] = [{k: v for k, v in smp.items() if k != "q_abb_order_deg"} for smp in ref["samples"]]
    (tests_data_dir / "yumi_fk_samples.json").write_text(json.dumps(out, indent=1) + "\n")
    log.info("wrote yumi_chain.json and yumi_fk_samples.json (%d samples) to %s", len(out["samples"]), tests_data_dir)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference_dir", type=Path, help="folder with yumi_chain.json")
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "models" / "yumi", help="output folder")
    parser.add_argument(
        "--test-data",
        type=Path,
        default=None,
        help="also refresh tests/data/yumi_chain.json and yumi_fk_samples.json there",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    chain_json = args.reference_dir / "yumi_chain.json"
    if not chain_json.is_file():
        log.error("%s not found: pass the folder that holds the reference yumi_chain.json", chain_json)
        return 2
    try:
        build(args.reference_dir, args.out)
        if args.test_data is not None:
            export_test_data(args.reference_dir, args.test_data)
    except Pose2RobotError as exc:
        log.error("%s", exc)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
