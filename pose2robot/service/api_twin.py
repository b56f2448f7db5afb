"""Semi-automatic mode: read and set the human twin's joints; the robot's pose follows (paper 001, Fig. 9).

Every change is validated against the twin's range of motion (nothing is clipped) and mapped onto the
robot the session chose (YuMi, InMoov or NAO; mirrored when the service mirrors: the twin is the person's);
``?send=true`` (robot token) also drives the cell's robot there, so a page moving a slider makes it follow.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from starlette.concurrency import run_in_threadpool

from pose2robot.service.api_transfers import ERRORS, SendAsked, send_if_asked, service_of
from pose2robot.service.core import Service
from pose2robot.service.schemas import TwinOut, TwinReset, TwinUpdate
from pose2robot.service.views import slider_labels, slider_ranges_deg, transfer_json, twin_json
from pose2robot.twins.human.manual import set_joints
from pose2robot.twins.human.model import TwinPose

router = APIRouter(prefix="/api/twin", tags=["semi-automatic mode"])


async def _answer(service: Service, pose: TwinPose, send: bool) -> dict[str, Any]:
    transfer = await run_in_threadpool(service.from_twin, pose)
    transfer = await send_if_asked(service, transfer, send)
    labels = await run_in_threadpool(slider_labels, service.config.mirror, transfer.mapping.robot)
    return {
        "twin": twin_json(pose),
        "transfer": transfer_json(transfer),
        "slider_ranges_deg": slider_ranges_deg(),
        "slider_labels": labels,
        "has_recognised": service.session.has_recognised,
    }


@router.get("", response_model=TwinOut, responses=ERRORS, summary="The current twin and its robot pose")
async def get_twin(request: Request) -> dict[str, Any]:
    """The twin the semi-automatic mode edits (neutral at start, the recognised pose after an upload),
    its Euler angles, slider ranges per joint axis and the YuMi pose it maps to."""
    service = service_of(request)
    return await _answer(service, service.session.twin, send=False)


@router.put("", response_model=TwinOut, responses=ERRORS, summary="Set some or all twin joints")
async def put_twin(request: Request, update: TwinUpdate, send: SendAsked) -> dict[str, Any]:
    """Set the given joints (Euler XYZ degrees or quaternions ``[w, x, y, z]``) on the start pose
    (``from``: ``current`` (default), ``last`` recognised, ``neutral``); other joints keep the start
    pose's rotations. A rotation outside the range of motion is refused (422, naming joint and limit)."""
    service = service_of(request)
    specs = {name: rotation.spec() for name, rotation in update.joints.items()}
    pose = await run_in_threadpool(service.session.update_twin, update.start, lambda p: set_joints(p, specs))
    return await _answer(service, pose, send)


@router.post(
    "/reset",
    response_model=TwinOut,
    responses=ERRORS,
    summary="Start over from the last recognised pose or neutral",
)
async def reset_twin(request: Request, reset: TwinReset, send: SendAsked) -> dict[str, Any]:
    service = service_of(request)
    pose = service.session.update_twin(reset.start)
    return await _answer(service, pose, send)
