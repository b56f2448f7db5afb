"""The service's object graph and its blocking operations (called from the threadpool, never the loop).

:class:`Service` owns one :class:`~pose2robot.pipeline.Pipeline` per robot profile (sharing the estimator,
used under a lock: one inference at a time; ``pipeline`` is the one of the robot the session chose), the
:class:`~pose2robot.service.session.Session` and, when a robot controller is configured, the
:class:`~pose2robot.service.robot.RobotLink` of the cell's robot (``ServiceConfig.robot``). Routes stay
thin: parse, call one method here, shape the JSON.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from pose2robot.mapping.retarget import MappingConfig
from pose2robot.pipeline import Pipeline, Transfer, deliver, refuse_uncertain
from pose2robot.robots import LABELS, ROBOTS
from pose2robot.service.config import ServiceConfig
from pose2robot.service.errors import ServiceError, unavailable
from pose2robot.service.robot import RobotLink
from pose2robot.service.session import Session
from pose2robot.twins.human.model import TwinPose
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.vision.geometry import clip_box
from pose2robot.vision.image_io import decode_image

if TYPE_CHECKING:
    from pose2robot.vision.backend import Estimator

log = logging.getLogger(__name__)


class Service:
    """``estimator``: a ``vision.estimator.Estimator`` (or None: image uploads answer 503 with
    ``estimator_error``); ``robot``: a RobotLink (default: one for ``config.plc``, None without a PLC)."""

    def __init__(
        self,
        config: ServiceConfig,
        estimator: Estimator | None = None,
        estimator_error: str | None = None,
        robot: RobotLink | None = None,
    ) -> None:
        self.config = config
        mapping = MappingConfig(mirror=config.mirror)
        self.pipelines = {name: Pipeline(estimator, mapping, robot=name) for name in ROBOTS}
        self.estimator_error = estimator_error
        self._estimator_lock = threading.Lock()
        self.session = Session(config.max_transfers, robot=config.robot)
        if robot is None and config.plc is not None:
            robot = RobotLink(
                *config.plc,
                connect_timeout_s=config.plc_connect_timeout_s,
                ack_timeout_s=config.plc_ack_timeout_s,
                robot=config.robot,
            )
        self.robot = robot

    @property
    def pipeline(self) -> Pipeline:
        """The pipeline of the robot the session chose."""
        return self.pipelines[self.session.robot]

    def pipeline_for(self, robot: str | None) -> Pipeline:
        """The pipeline of ``robot`` (None: the chosen robot's)."""
        if robot is None:
            return self.pipeline
        if robot not in self.pipelines:
            raise ServiceError(400, "InvalidInput", f"unknown robot {robot!r}; valid: {', '.join(ROBOTS)}")
        return self.pipelines[robot]

    def robots_json(self) -> dict[str, Any]:
        """The robots the page can choose, the chosen one and the cell's (the one that can be sent to)."""
        cell = self.robot.robot if self.robot is not None else None
        return {
            "robots": [
                {
                    "name": name,
                    "label": LABELS[name],
                    "joints": list(pipe.profile.joint_names),
                    "connected": name == cell,
                }
                for name, pipe in self.pipelines.items()
            ],
            "selected": self.session.robot,
            "cell": self.config.robot,
        }

    # ---- transfers -------------------------------------------------------------------------------
    def from_image(self, data: bytes, where: str = "image", box: tuple[float, ...] | None = None) -> Transfer:
        """Encoded image -> transfer (stored; its twin becomes the semi-automatic twin); ``box``: the
        person's extent in pixels when the caller knows it (clipped to the image, ``vision.geometry.clip_box``)."""
        if self.pipeline.estimator is None:
            raise unavailable(
                f"no pose estimator is loaded ({self.estimator_error or 'none configured'}); "
                "semi-automatic mode (/api/twin) and /api/map work without one"
            )
        t0 = time.perf_counter()
        rgb = decode_image(data, where)
        if box is not None:  # checked against the image before the estimator is queued for
            box = clip_box(box, *rgb.shape[:2])
        t_decode = (time.perf_counter() - t0) * 1e3
        with self._estimator_lock:
            transfer = self.pipeline.from_image(rgb, box=box)
        timings = {"decode": t_decode, **transfer.timings_ms}
        timings["total"] = transfer.timings_ms["total"] + t_decode
        transfer = replace(transfer, timings_ms=timings)
        self.session.add(transfer, self.config.mirror)
        self.session.keep_image(transfer.id, rgb)
        return transfer

    def from_skeleton(self, skeleton: Skeleton, mirror: bool | None = None, robot: str | None = None) -> Transfer:
        """``robot``: map onto this robot instead of the chosen one (``/api/map?robot=``)."""
        pipeline = self.pipeline_for(robot)
        config = replace(pipeline.config, mirror=self.config.mirror if mirror is None else mirror)
        transfer = pipeline.from_skeleton(skeleton, config)
        self.session.add(transfer, config.mirror)
        return transfer

    def from_twin(self, pose: TwinPose) -> Transfer:
        """The person's twin (sliders) mapped onto the chosen robot; mirrored when the service mirrors."""
        transfer = self.pipeline.from_twin(pose)
        self.session.add(transfer, self.config.mirror)
        return transfer

    def report(self, transfer_id: str) -> Any:
        """The transfer's report (``reports.single.build_report``: HTML, JSON; input picture while the
        image is still kept). Blocking: matplotlib figure and a CPU render, a few hundred ms."""
        from pose2robot.reports.single import build_report

        transfer = self.session.get(transfer_id)
        config = replace(self.pipeline.config, mirror=self.session.is_mirrored(transfer_id))
        return build_report(
            transfer,
            config,
            rgb=self.session.image(transfer_id),
            source={"via": "pose2robot serve"},
            scene_html=False,
        )

    # ---- robot -----------------------------------------------------------------------------------
    def require_robot(self) -> RobotLink:
        if self.robot is None:
            raise unavailable(
                "no PLC is configured; start the service with --plc HOST:PORT "
                "(e.g. `pose2robot plc-sim --port 5020` and --plc 127.0.0.1:5020)"
            )
        return self.robot

    def deliver(
        self, transfer: Transfer, confirm_uncertain: bool = False, take_over: Callable[[], object] | None = None
    ) -> Transfer:
        """Drive the robot to the transfer's targets (step-limited, waits for arrival); stores and returns
        the transfer with the PLC's read-back and its accuracy attached. An ``uncertain`` transfer is refused
        (``UncertainPose``: 409 with the reasons, nothing sent) unless ``confirm_uncertain``. ``take_over``
        (e.g. ending a live stream) runs once the transfer passed those checks, before the move."""
        robot = self.require_robot()
        if transfer.mapping.robot != robot.robot:
            raise ServiceError(
                409,
                "RobotMismatch",
                f"transfer {transfer.id} was mapped onto {LABELS[transfer.mapping.robot]}, but the cell's robot is "
                f"{LABELS[robot.robot]} (pose2robot serve --robot {robot.robot}); choose {LABELS[robot.robot]} on "
                "the page (PUT /api/robots/selected) and map the pose again",
            )
        how = f'check the pose, then POST /api/robot/send {{"transfer_id": "{transfer.id}", "confirm_uncertain": true}}'
        refuse_uncertain(transfer, confirm_uncertain, how)
        if take_over is not None:
            take_over()
        delivered = deliver(transfer, robot, timeout_s=None, wait=True, confirm_uncertain=confirm_uncertain)
        self.session.add(delivered)
        return delivered

    def health(self) -> dict[str, Any]:
        est = self.pipeline.estimator
        robot = self.robot
        return {
            "status": "ok",
            "estimator": {
                "loaded": est is not None,
                "backend": getattr(est, "name", None),
                "error": None if est is not None else self.estimator_error,
            },
            "plc": {
                "configured": robot is not None,
                "address": robot.address if robot else None,
                "last_error": robot.last_error if robot else None,
                "last_ok_s": robot.last_ok_s if robot else None,
                "last_state": robot.last_state if robot else None,
                "holder": robot.holder if robot else None,  # who drives the robot now (a stream, single moves)
            },
            "robot_control": self.config.token is not None,
            "robot": {"cell": self.config.robot, "selected": self.session.robot},
        }
