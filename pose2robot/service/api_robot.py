"""Robot: read-back, stop, send, reset of the cell's robot (YuMi's PLC or InMoov's / NAO's robot PC).
Everything that writes to the robot's controller needs the robot token."""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter, Depends, Request
from starlette.concurrency import run_in_threadpool

from pose2robot.errors import InvalidInput
from pose2robot.robots import get_profile
from pose2robot.service.api_transfers import ERRORS, service_of
from pose2robot.service.auth import require_token
from pose2robot.service.schemas import RobotSend, RobotStateOut, TransferOut
from pose2robot.service.views import transfer_json

router = APIRouter(prefix="/api/robot", tags=["robot"])


def _state_json(service: Any, fb: Any) -> dict[str, Any]:
    """``fb``: a ``plc.codec.Feedback`` or a ``robots.link.client.LinkState``."""
    out = fb.as_dict()
    out["plc"] = service.robot.address
    out["robot"] = service.robot.robot
    last = service.session.latest(delivered=True)
    if last is not None and last.mapping.robot == service.robot.robot:  # how well the actual pose matches it
        acc = get_profile(last.mapping.robot).pose_accuracy(last.mapping, fb.q_actual_rad)
        out["last_delivered"] = {"transfer_id": last.id, "accuracy_type_ii_actual": acc.to_json()}
    return out


@router.get("/state", response_model=RobotStateOut, responses=ERRORS, summary="Read back the robot (PLC)")
async def robot_state(request: Request) -> dict[str, Any]:
    """Actual joint positions, status bits and fault of the PLC, plus accuracy type II of the actual pose
    against the last delivered transfer. Read-only (no token needed); 503 when the PLC is unreachable."""
    service = service_of(request)
    robot = service.require_robot()
    return _state_json(service, await run_in_threadpool(robot.state))


@router.post(
    "/stop",
    response_model=RobotStateOut,
    responses=ERRORS,
    dependencies=[Depends(require_token)],
    summary="Stop: cut short running moves, hold the actual position",
)
async def robot_stop(request: Request) -> dict[str, Any]:
    service = service_of(request)
    robot = service.require_robot()
    return _state_json(service, await run_in_threadpool(robot.stop))


@router.post(
    "/reset",
    response_model=RobotStateOut,
    responses=ERRORS,
    dependencies=[Depends(require_token)],
    summary="Clear a latched PLC fault (the robot holds)",
)
async def robot_reset(request: Request) -> dict[str, Any]:
    service = service_of(request)
    robot = service.require_robot()
    return _state_json(service, await run_in_threadpool(robot.reset))


def _joint_vector(joints: dict[str, float], robot: str) -> np.ndarray:
    profile = get_profile(robot)
    names = profile.joint_names
    missing = [n for n in names if n not in joints]
    extra = sorted(set(joints) - set(names))
    if missing or extra:
        raise InvalidInput(
            f"joints: missing {missing}, unknown {extra}; give all {len(names)} {robot} joints by URDF name "
            f"(rad): {', '.join(names)}"
        )
    return np.array([float(joints[n]) for n in names])


@router.post(
    "/send",
    response_model=TransferOut | RobotStateOut,
    responses=ERRORS,
    dependencies=[Depends(require_token)],
    summary="Drive the robot to joints or a stored transfer",
)
async def robot_send(request: Request, body: RobotSend) -> dict[str, Any]:
    """``{"transfer_id": ...}``: drive to a stored transfer's targets (mapped onto the cell's robot; 409
    otherwise), answer the transfer with the read-back. ``{"joints": {urdf_name: rad}}``: drive to these
    values (every joint of the cell's robot), answer the read-back. The move is step-limited and waits for
    arrival; unsafe targets are refused before anything is written. A transfer whose verdict is uncertain is
    refused (409, its reasons in ``error.details.verdict``) unless ``"confirm_uncertain": true``. While a live
    stream drives the robot: 409 ``RobotBusy`` naming it, unless ``"take_over": true`` (once the targets passed
    their checks the stream is stopped, the robot holds, then this move runs)."""
    service = service_of(request)
    robot = service.require_robot()
    take_over = robot.end_stream if body.take_over else None
    if body.transfer_id is not None:
        transfer = service.session.get(body.transfer_id)
        return transfer_json(await run_in_threadpool(service.deliver, transfer, body.confirm_uncertain, take_over))
    q = _joint_vector(body.joints or {}, robot.robot)
    if take_over is not None:
        await run_in_threadpool(take_over)
    result = await run_in_threadpool(robot.move_to, q)
    return {**result.as_dict(), "units": "rad", "fault": None, "plc": robot.address}
