"""Transfers: photo upload (automatic mode), skeleton JSON (``/api/map``), stored transfers and reports."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Depends, File, Query, Request, UploadFile
from fastapi.responses import HTMLResponse
from starlette.concurrency import run_in_threadpool

from pose2robot.errors import PlcError
from pose2robot.pipeline import Transfer
from pose2robot.robots.link.client import RobotLinkError
from pose2robot.service.auth import send_requested
from pose2robot.service.core import Service
from pose2robot.service.errors import ServiceError
from pose2robot.service.schemas import ErrorOut, TransferOut
from pose2robot.service.views import transfer_json
from pose2robot.twins.human.skeleton import parse_skeleton_json
from pose2robot.vision.geometry import parse_box

router = APIRouter(prefix="/api", tags=["transfers"])
ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorOut} for code in (400, 401, 403, 404, 409, 413, 422, 503)
}
SendAsked = Annotated[bool, Depends(send_requested)]
_FIELD = "image"
_HOW = f'send multipart/form-data with the photo in a file field named "{_FIELD}" (curl -F {_FIELD}=@photo.jpg)'


def service_of(request: Request) -> Service:
    return request.app.state.service


ConfirmUncertain = Annotated[
    bool,
    Query(
        description="with send=true: send even when the transfer's verdict is uncertain (without it an uncertain "
        "transfer is kept, not sent: 409 with the reasons)"
    ),
]


async def send_if_asked(service: Service, transfer: Transfer, send: bool, confirm_uncertain: bool = False) -> Transfer:
    """Deliver when ``send``; a PLC / robot-PC failure keeps the computed transfer and says how to retry; an
    uncertain transfer without ``confirm_uncertain`` is kept and refused (409, the reasons, how to confirm)."""
    if not send:
        return transfer
    retry = (
        f"The transfer {transfer.id} was computed and kept: retry with POST "
        f'/api/robot/send {{"transfer_id": "{transfer.id}"}}'
    )
    try:
        return await run_in_threadpool(service.deliver, transfer, confirm_uncertain)
    except PlcError as exc:
        raise exc.rephrased(f"{exc}. {retry}") from None
    except RobotLinkError as exc:
        raise RobotLinkError(f"{exc}. {retry}") from None


async def _missing_image(request: Request) -> ServiceError:
    content_type = request.headers.get("content-type", "none").split(";")[0]
    if not content_type.startswith("multipart/form-data"):
        return ServiceError(400, "InvalidInput", f"no image: the request's content type is {content_type}; {_HOW}")
    form = await request.form()
    fields = ", ".join(sorted(set(form.keys()))) or "none"
    return ServiceError(400, "InvalidInput", f'no file field "{_FIELD}" in the upload (fields sent: {fields}); {_HOW}')


@router.post(
    "/transfers",
    response_model=TransferOut,
    responses=ERRORS,
    summary="Photo -> skeleton -> human twin -> YuMi joints (optionally sent to the robot)",
)
async def create_transfer(
    request: Request,
    send: SendAsked,
    image: Annotated[
        UploadFile | None, File(description="JPEG/PNG/BMP/TIFF/WebP photo of one person, at least 16x16 px")
    ] = None,
    box: Annotated[
        str | None,
        Query(description="the person's extent X0,Y0,X1,Y1 in pixels when known (skips person finding)"),
    ] = None,
    confirm_uncertain: ConfirmUncertain = False,
) -> dict[str, Any]:
    """Upload one photo (multipart field ``image``). Answers the 3D + 2D skeleton with confidences, the
    corrected human twin, the 14 YuMi joint targets, accuracy type II, the verdict (ok / uncertain and why)
    and per-stage timings. With ``?send=true`` (robot token) the robot is also driven there and the
    read-back is attached; an uncertain transfer only with ``&confirm_uncertain=true`` (else 409 with the
    reasons; the transfer is kept). ``?box=`` gives the person's box when the client knows it."""
    person_box = parse_box(box) if box is not None else None
    if image is None or not hasattr(image, "read"):
        raise await _missing_image(request)
    data = await image.read()
    service = service_of(request)
    where = f"upload {image.filename or _FIELD!r}"
    transfer = await run_in_threadpool(service.from_image, data, where, person_box)
    return transfer_json(await send_if_asked(service, transfer, send, confirm_uncertain))


_SKELETON_EXAMPLE = {
    "joints": {"pelvis": [0, 0, 1.0], "neck": [0, 0, 1.5], "...": "all 15 joints"},
    "units": "m",
}


@router.post(
    "/map",
    response_model=TransferOut,
    responses=ERRORS,
    summary="Skeleton JSON -> human twin -> robot joints (as `pose2robot map`)",
)
async def map_skeleton_json(
    request: Request,
    skeleton: Annotated[
        dict[str, Any], Body(examples=[_SKELETON_EXAMPLE], description="the `pose2robot map` skeleton format")
    ],
    send: SendAsked,
    mirror: Annotated[bool | None, Query(description="operator faces the robot")] = None,
    robot: Annotated[
        str | None, Query(description="yumi, inmoov or nao (default: the robot chosen with PUT /api/robots/selected)")
    ] = None,
    confirm_uncertain: ConfirmUncertain = False,
) -> dict[str, Any]:
    """The skeleton format of ``pose2robot map --skeleton`` (15 named joints, ``units`` m/cm/mm/inch); the same
    validation and the same numbers as the CLI (``pose2robot map --robot``) and the robot profile's mapping."""
    parsed = parse_skeleton_json(skeleton, "skeleton")
    service = service_of(request)
    transfer = await run_in_threadpool(service.from_skeleton, parsed, mirror, robot)
    return transfer_json(await send_if_asked(service, transfer, send, confirm_uncertain))


@router.get(
    "/transfers/{transfer_id}",
    response_model=TransferOut,
    responses=ERRORS,
    summary="A stored transfer as JSON",
)
def get_transfer(request: Request, transfer_id: str) -> dict[str, Any]:
    return transfer_json(service_of(request).session.get(transfer_id))


@router.get(
    "/transfers/{transfer_id}/report",
    response_class=HTMLResponse,
    responses=ERRORS,
    summary="A stored transfer's accuracy report as a self-contained HTML page (pose2robot.reports)",
)
async def get_report(request: Request, transfer_id: str) -> HTMLResponse:
    report = await run_in_threadpool(service_of(request).report, transfer_id)
    return HTMLResponse(report.html)


@router.get(
    "/transfers/{transfer_id}/report.json",
    responses=ERRORS,
    summary="A stored transfer's accuracy report as JSON (the report page links it)",
)
async def get_report_json(request: Request, transfer_id: str) -> dict[str, Any]:
    report = await run_in_threadpool(service_of(request).report, transfer_id)
    return report.json
