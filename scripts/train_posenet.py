"""Train PoseNet: the same options as ``pose2robot train`` (see ``--help``), runnable without installing.

Example (the shipped weights' command, see weights/README.md)::

    nohup .venv/bin/python scripts/train_posenet.py --lspet ../shared/data/lspet --out runs/posenet \
        --epochs 150 > runs/posenet.log 2>&1 &
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.cli import vision_cmds  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="train_posenet", description=__doc__.splitlines()[0])
    vision_cmds.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["train", *(sys.argv[1:] if argv is None else argv)])
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
