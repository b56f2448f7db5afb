"""Robot: read-back, stop, send, reset. Everything that writes to the PLC needs the robot token."""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter, Depends, Request
from starlette.concurrency import run_in_threadpool

from pose2robot.errors import InvalidInput
from pose2robot.mapping.retarget import robot_pose_accuracy
from pose2robot.service.api_transfers import ERRORS, service_of
from pose2robot.service.auth import require_token
from pose2robot.service.schemas import RobotSend, RobotStateOut, TransferOut
from pose2robot.service.views import transfer_json
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

router = APIRouter(prefix="/api/robot", tags=["robot"])


def _state_json(service, fb) -> dict[str, Any]:  # noqa: ANN001
    out = fb.as_dict()
    out["plc"] = service.robot.address
    last = service.session.latest(delivered=True)
    if last is not None:  # how well the robot's actual pose matches the last delivered twin
        acc = robot_pose_accuracy(last.mapping, fb.q_actual_rad)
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


def _joint_vector(joints: dict[str, float]) -> np.ndarray:
    missing = [n for n in URDF_JOINT_NAMES if n not in joints]
    extra = sorted(set(joints) - set(URDF_JOINT_NAMES))
    if missing or extra:
        raise InvalidInput(
            f"joints: missing {missing}, unknown {extra}; give all 14 YuMi joints by URDF name "
            f"(rad): {', '.join(URDF_JOINT_NAMES)}"
        )
    return np.array([float(joints[n]) for n in URDF_JOINT_NAMES])


@router.post(
    "/send",
    response_model=TransferOut | RobotStateOut,
    responses=ERRORS,
    dependencies=[Depends(require_token)],
    summary="Drive the robot to joints or a stored transfer",
)
async def robot_send(request: Request, body: RobotSend) -> dict[str, Any]:
    """``{"transfer_id": ...}``: drive to a stored transfer's targets, answer the transfer with the
    read-back. ``{"joints": {urdf_name: rad}}``: drive to these 14 values, answer the read-back. The
    move is step-limited and waits for arrival; unsafe targets are refused before anything is written."""
    service = service_of(request)
    robot = service.require_robot()
    if body.transfer_id is not None:
        transfer = service.session.get(body.transfer_id)
        return transfer_json(await run_in_threadpool(service.deliver, transfer))
    q = _joint_vector(body.joints or {})
    result = await run_in_threadpool(robot.move_to, q)
    return {**result.as_dict(), "units": "rad", "fault": None, "plc": robot.address}
