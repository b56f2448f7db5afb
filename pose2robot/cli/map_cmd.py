"""``pose2robot map``: skeleton JSON (or JSON lines) -> human twin + robot joint targets + accuracy.

A JSON-lines file is streamed: one answer per line as it is read, in constant memory; a bad line is reported
on stderr (its line number and reason) and skipped, and the command exits 2 at the end if any line was bad.
``--fail-fast`` validates the whole file before printing anything (and prints nothing if any line is bad).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, cast

from pose2robot.errors import InvalidSkeleton, Pose2RobotError
from pose2robot.robots import ROBOTS

if TYPE_CHECKING:
    import numpy as np

    from pose2robot.robots.base import RobotMapping
    from pose2robot.twins.human.skeleton import Skeleton, SkeletonRecord
    from pose2robot.verdict import Verdict

log = logging.getLogger(__name__)
#: How the table names each robot.
ROBOT_TITLES = {"yumi": "YuMi", "inmoov": "InMoov", "nao": "NAO"}

DESCRIPTION = """\
Map a person's pose onto the robot: the 15-joint skeleton corrects the human digital twin, whose arms are
mapped onto the robot's arms (YuMi by default). Prints the robot's joint targets, all within the robot's
joint limits, and how closely the robot's arms follow the person's (accuracy type II, docs/mapping.md).
Nothing is sent to a robot; `pose2robot send` does that.

FILE is one JSON object {"joints": {name: [x, y, z]}, "units": "m"} with the 15 joint names (pelvis,
neck, head, left_/right_ shoulder, elbow, wrist, hip, knee, ankle), as `pose2robot estimate --out` writes
it, or JSON lines: one such object per line. JSON lines are streamed: one answer per line as it is read;
a bad line is reported on stderr with its line number and reason and skipped, the good lines are still
mapped. Each answer carries a verdict ("verdict" in the JSON, the table's last line): ok, or uncertain
with its reasons (implausible proportions, a pose the robot cannot reach; docs/vision.md, "Verdict").

exit codes:
  0  every skeleton mapped
  2  bad input: the file is missing or unreadable, or at least one skeleton in it is bad (each bad line is
     listed on stderr; with --fail-fast nothing is printed on stdout then)"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--skeleton", required=True, metavar="FILE", help="skeleton JSON or JSON-lines file")
    p.add_argument(
        "--mirror",
        action="store_true",
        help="operator faces the robot: the person's left arm drives the robot's right arm",
    )
    p.add_argument("--json", action="store_true", help="print JSON, one object per line per input skeleton")
    p.add_argument(
        "--robot",
        choices=ROBOTS,
        default="yumi",
        help="robot to map onto (default yumi; inmoov and nao: docs/robots.md)",
    )
    p.add_argument(
        "--fail-fast",
        action="store_true",
        help="check the whole file first and print nothing if any skeleton is bad (holds all answers in memory)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pose2robot.robots import get_profile
    from pose2robot.twins.human.skeleton import iter_skeleton_file
    from pose2robot.verdict import judge

    profile = get_profile(args.robot)
    mirror = bool(args.mirror)

    def mapper(p: Skeleton) -> Mapped:  # a Skeleton is array-like and already validated
        mapping = profile.map_skeleton(cast("np.ndarray", p), mirror=mirror)
        return mapping, judge(p_m=p.p_m, saturated=mapping.saturated, type_ii_pct=mapping.accuracy.mean_pct)

    start = time.perf_counter()
    records = iter_skeleton_file(args.skeleton)
    answers = _answers(records, mapper)
    if args.fail_fast:
        answers = _checked_first(answers)
    done = bad = 0
    for where, result, error in answers:
        done += 1
        if error is not None:
            bad += 1
            print(f"pose2robot map: error: {error}", file=sys.stderr, flush=True)
            continue
        assert result is not None
        mapping, verdict = result
        as_json = {**mapping.to_json(), "verdict": verdict.to_json()}
        text = json.dumps(as_json, allow_nan=False) if args.json else _table(where, mapping, verdict)
        print(text, flush=True)
    elapsed = time.perf_counter() - start
    log.info("map: %d skeleton(s) in %.2f s (%.1f ms each), %d bad", done, elapsed, 1e3 * elapsed / max(done, 1), bad)
    if bad:
        raise InvalidSkeleton(
            f"{bad} of {done} skeletons in {args.skeleton} are bad (listed above); the other {done - bad} were mapped"
        )
    return 0


Mapped = tuple["RobotMapping", "Verdict"]
Answer = tuple[str, "Mapped | None", "Pose2RobotError | None"]


def _answers(records: Iterable[SkeletonRecord], mapper: Callable[[Skeleton], Mapped]) -> Iterator[Answer]:
    """``(where, mapping, None)`` or ``(where, None, error)`` per record. A whole-file document's error is
    raised (the file is the one input); a mapping error of one line is that line's error."""
    for record in records:
        error: Pose2RobotError | None = record.error
        if error is None:
            assert record.skeleton is not None
            try:
                yield record.where, mapper(record.skeleton), None
                continue
            except Pose2RobotError as exc:
                error = exc if record.where in str(exc) else InvalidSkeleton(f"{record.where}: {exc}")
        if record.line is None:
            raise error
        yield record.where, None, error


def _checked_first(answers: Iterator[Answer]) -> Iterator[Answer]:
    """``--fail-fast``: every answer computed before the first is given; the first bad one is raised."""
    held = []
    for answer in answers:
        if answer[2] is not None:
            raise answer[2]
        held.append(answer)
    yield from held


def _table(where: str, r: RobotMapping, verdict: Verdict) -> str:
    import numpy as np

    acc = r.accuracy
    width = max(16, *(len(n) for n in r.joint_names))
    lines = [f"{where}:", f"  {ROBOT_TITLES.get(r.robot, r.robot)} joint targets (deg):"]
    for name, v in r.robot_joints().items():
        lines.append(f"    {name:{width}s} {np.degrees(v):9.3f}")
    lines.append(
        f"  accuracy type II: left {acc.left.accuracy_pct:.2f} %, right {acc.right.accuracy_pct:.2f} %, "
        f"mean {acc.mean_pct:.2f} %"
    )
    for side, a in (("left", acc.left), ("right", acc.right)):
        lines.append(
            f"    {side}: mean position error {a.mean_position_error_mm:.1f} mm, direction error "
            f"upper arm {a.upper_arm_direction_error_deg:.2f}°, forearm {a.forearm_direction_error_deg:.2f}°"
        )
    if r.saturated:
        lines.append(f"  at joint limits (pose not fully reachable): {', '.join(r.saturated)}")
    lines.append(f"  verdict: {verdict.explain()}")
    return "\n".join(lines)
