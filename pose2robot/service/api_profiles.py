"""The robot the page maps onto: ``GET /api/robots`` (the profiles, the chosen one, the cell's) and
``PUT /api/robots/selected`` (choose one; image uploads and the semi-automatic twin are then mapped onto it).

Choosing moves nothing, so it needs no token; only the cell's robot (``serve --robot``) can be sent to.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from pose2robot.service.api_transfers import ERRORS, service_of
from pose2robot.service.schemas import RobotChoice, RobotsOut

router = APIRouter(prefix="/api/robots", tags=["robots"])


@router.get("", response_model=RobotsOut, responses=ERRORS, summary="The robots to map onto, and the chosen one")
def get_robots(request: Request) -> dict[str, Any]:
    return service_of(request).robots_json()


@router.put("/selected", response_model=RobotsOut, responses=ERRORS, summary="Choose the robot to map onto")
def choose_robot(request: Request, choice: RobotChoice) -> dict[str, Any]:
    service = service_of(request)
    service.session.choose_robot(choice.robot)
    return service.robots_json()
