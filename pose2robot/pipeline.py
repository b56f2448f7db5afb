"""The composition root of one transfer: image or skeleton or hand-set twin -> robot targets [-> robot].

Front ends (CLI ``run`` / ``report``, the HTTP service, the viewer) build a :class:`Pipeline` once and call
it per request; it owns the estimator (heavy: torch) and the robot profile (``robots/``: YuMi by default,
InMoov or NAO). Each call returns a frozen :class:`Transfer` with per-stage timings (milliseconds,
``time.perf_counter``); its ``mapping`` is a :class:`~pose2robot.robots.base.RobotMapping` (YuMi's wraps
``mapping.retarget.MappingResult``: the same targets, JSON and figures). Delivery to the robot's controller
(YuMi: the PLC; InMoov, NAO: the robot PC) is a separate step (:func:`deliver`) so that a transfer can be
inspected, reported or edited before the robot moves.

Every transfer carries a :class:`~pose2robot.verdict.Verdict` (``ok`` / ``uncertain`` with its reasons,
``pose2robot/verdict.py``): image transfers are judged on the estimate (person score, confidences, person
candidates, the given box), the skeleton and the robot's reach, skeleton transfers on the skeleton and the
reach, and a hand-set twin is ``ok`` by construction. :func:`deliver` refuses an uncertain transfer
(:class:`~pose2robot.errors.UncertainPose`, nothing sent) unless ``confirm_uncertain=True``.

Mirror (``MappingConfig(mirror=True)``): a skeleton is reflected before the twin is corrected to it, a
hand-set twin (the person's pose) is reflected (``mirror_twin``) before it is mapped; either way
``mapping.twin`` is the pose that was mapped.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.errors import UncertainPose
from pose2robot.mapping.accuracy import Accuracy
from pose2robot.mapping.retarget import MappingConfig, map_skeleton, map_twin
from pose2robot.robots import get_profile
from pose2robot.robots.base import RobotMapping, RobotProfile
from pose2robot.robots.yumi import yumi_mapping
from pose2robot.twins.human.model import TwinPose, mirror_twin
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.verdict import Verdict, by_hand, judge, thresholds_for

if TYPE_CHECKING:  # annotations only: importing them would load torch (vision)
    from pose2robot.vision.backend import Estimator
    from pose2robot.vision.result import PoseEstimate


class Delivery(Protocol):
    """A delivered move: ``plc.motion.SendResult`` (YuMi) or ``robots.link.client.LinkMove`` (InMoov, NAO)."""

    @property
    def cmd_seq(self) -> int: ...
    @property
    def q_actual_rad(self) -> np.ndarray: ...
    @property
    def round_trip_s(self) -> float: ...
    @property
    def state(self) -> Any: ...

    def as_dict(self) -> dict[str, Any]: ...


class Mover(Protocol):
    """What :func:`deliver` drives: ``plc.client.PlcClient``, ``robots.link.client.RobotLinkClient`` or the
    service's ``RobotLink``."""

    def move_to(self, q_rad: np.ndarray, timeout_s: float | None = None, wait: bool = True) -> Delivery: ...


@dataclass(frozen=True, eq=False)
class Transfer:
    """One transfer. ``source``: "image", "skeleton" or "twin". ``skeleton``: the skeleton it was mapped
    from (image and skeleton transfers; None for a hand-set twin). ``estimate``: the vision result (image
    transfers; its ``skeleton`` is ``skeleton``). ``delivery``: the robot controller's acknowledged
    read-back once delivered; ``robot_accuracy``: type II of the read-back pose against the human twin.
    ``mapping.robot``: the robot it was mapped onto. ``verdict``: ok / uncertain and why
    (``pose2robot/verdict.py``); ``box``: the person box the estimate was made with (clipped to the image)."""

    id: str
    source: str
    mapping: RobotMapping
    timings_ms: dict[str, float]
    estimate: PoseEstimate | None = None
    skeleton: Skeleton | None = None
    verdict: Verdict = field(default_factory=by_hand)
    box: tuple[float, float, float, float] | None = None
    delivery: Delivery | None = None
    robot_accuracy: Accuracy | None = None
    created_s: float = field(default_factory=time.time)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "source": self.source}
        if self.estimate is not None:
            out["skeleton"] = self.estimate.to_json()
        elif self.skeleton is not None:
            out["skeleton"] = self.skeleton.to_json()
        out.update(self.mapping.to_json())
        out["verdict"] = self.verdict.to_json()
        if self.box is not None:
            out["box"] = [round(v, 2) for v in self.box]
        out["timings_ms"] = {k: round(v, 3) for k, v in self.timings_ms.items()}
        if self.delivery is not None:
            out["plc"] = self.delivery.as_dict()
        if self.robot_accuracy is not None:
            out["accuracy"]["type_ii_robot_actual"] = self.robot_accuracy.to_json()
        return out


def _ms(t0: float) -> float:
    return (time.perf_counter() - t0) * 1e3


class Pipeline:
    """``Pipeline(estimator, config, robot)``: ``estimator`` is a ``vision.estimator.Estimator`` (our
    PoseNet backend, the MediaPipe backend) or None for skeleton/twin-only use; ``robot`` one of
    ``robots.ROBOTS`` (default ``"yumi"``). YuMi is mapped with the whole ``config``
    (``mapping.retarget``); the other profiles take its ``mirror``."""

    def __init__(
        self, estimator: Estimator | None = None, config: MappingConfig | None = None, robot: str = "yumi"
    ) -> None:
        self.estimator = estimator
        self.config = config or MappingConfig()
        self.profile: RobotProfile = get_profile(robot)

    def from_image(
        self, rgb: np.ndarray, config: MappingConfig | None = None, box: Sequence[float] | None = None
    ) -> Transfer:
        """``box``: the person's extent (x0, y0, x1, y1) in pixels when known (skips person finding)."""
        if self.estimator is None:
            raise RuntimeError("this Pipeline was built without an estimator; pass one to use images")
        from pose2robot.vision.geometry import clip_box  # OpenCV: for images only

        t0 = time.perf_counter()
        used = None if box is None else clip_box(box, *np.shape(rgb)[:2])
        estimate = self.estimator.estimate(rgb) if used is None else self.estimator.estimate(rgb, box=used)
        t_est = _ms(t0)
        transfer = self.from_skeleton(estimate.skeleton, config)
        timings = {"estimate": t_est, **transfer.timings_ms}
        timings["total"] = t_est + transfer.timings_ms["total"]
        verdict = judge(
            p_m=estimate.joints_body_m,
            saturated=transfer.mapping.saturated,
            type_ii_pct=transfer.mapping.accuracy.mean_pct,
            person_score=estimate.person_score,
            confidence=estimate.confidence,
            keypoints_px=estimate.keypoints_2d_px,
            box=used,
            # the people the estimator's detector found (empty from an estimator without one)
            candidates=estimate.candidates,
            thresholds=thresholds_for(estimate.backend),
        )
        return replace(transfer, source="image", estimate=estimate, timings_ms=timings, verdict=verdict, box=used)

    def from_skeleton(self, skeleton: Skeleton | ArrayLike, config: MappingConfig | None = None) -> Transfer:
        """A (15, 3) array is validated here; a :class:`Skeleton` was validated where it was made."""
        t0 = time.perf_counter()
        skeleton = Skeleton.of(skeleton)
        config = config or self.config
        if self.profile.name == "yumi":
            mapping = yumi_mapping(map_skeleton(skeleton, config))
        else:
            mapping = self.profile.map_skeleton(skeleton.p_m, config.mirror)
        t_map = _ms(t0)
        verdict = judge(p_m=skeleton.p_m, saturated=mapping.saturated, type_ii_pct=mapping.accuracy.mean_pct)
        return Transfer(
            _new_id(), "skeleton", mapping, {"map": t_map, "total": t_map}, skeleton=skeleton, verdict=verdict
        )

    def from_twin(self, pose: TwinPose, config: MappingConfig | None = None) -> Transfer:
        """A hand-set twin (the person's pose; reflected first when ``config.mirror``)."""
        t0 = time.perf_counter()
        config = config or self.config
        mapped = mirror_twin(pose) if config.mirror else pose
        if self.profile.name == "yumi":
            mapping = yumi_mapping(map_twin(mapped, config))
        else:
            mapping = self.profile.map_twin(mapped)
        t_map = _ms(t0)
        return Transfer(_new_id(), "twin", mapping, {"map": t_map, "total": t_map}, verdict=by_hand())


def deliver(
    transfer: Transfer,
    plc: Mover,
    timeout_s: float | None = None,
    wait: bool = False,
    confirm_uncertain: bool = False,
) -> Transfer:
    """Send a transfer's targets through a connected client of its robot (``plc.client.PlcClient`` for
    YuMi, ``profile.client(...)`` for InMoov / NAO, or anything with their ``move_to``).

    Uses ``move_to``: a target within the step limit of the actual pose is one acknowledged command; a
    farther one is streamed as step-limited intermediate targets first. ``wait=False`` returns once the
    final target is acknowledged, ``wait=True`` once the robot reports it is at the target. The read-back
    pose's accuracy type II against the human twin is attached (timing key ``plc``, for every robot).

    An ``uncertain`` transfer is refused with :class:`UncertainPose` (its reasons as fields) before anything
    is sent, unless ``confirm_uncertain`` (a person has seen the reasons and confirmed).
    """
    refuse_uncertain(transfer, confirm_uncertain)
    t0 = time.perf_counter()
    result = plc.move_to(transfer.mapping.q_rad, timeout_s=timeout_s, wait=wait)
    t_plc = _ms(t0)
    timings = {**transfer.timings_ms, "plc": t_plc, "total": transfer.timings_ms["total"] + t_plc}
    acc = get_profile(transfer.mapping.robot).pose_accuracy(transfer.mapping, result.q_actual_rad)
    return replace(transfer, delivery=result, robot_accuracy=acc, timings_ms=timings)


def refuse_uncertain(transfer: Transfer, confirmed: bool, how: str = "confirm_uncertain=True") -> None:
    """:class:`UncertainPose` when the transfer is uncertain and not ``confirmed``; ``how``: how the caller's
    user confirms (the message ends with it)."""
    v = transfer.verdict
    if v.ok or confirmed:
        return
    raise UncertainPose(
        f"transfer {transfer.id} is uncertain, not sent to the robot: "
        + "; ".join(r.message for r in v.reasons)
        + f". To send it anyway: {how}",
        transfer_id=transfer.id,
        reasons=[r.to_json() for r in v.reasons],
    )


def _new_id() -> str:
    return uuid.uuid4().hex[:12]
