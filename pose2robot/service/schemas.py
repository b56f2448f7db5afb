"""Request and response schemas (pydantic) of the HTTP API; they also document it at ``/docs``.

Responses are the project's own JSON (``Transfer.to_json()`` and friends) described here, not rebuilt:
the models list the keys a client can rely on and allow the extra ones. Units as everywhere in the
project: metres, radians, quaternions ``[w, x, y, z]``; degrees only where a name says ``_deg``.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: A number a client sends: a JSON number, finite. Strict: ``true``, ``"0.5"``, ``null`` are refused, not
#: coerced (pydantic's lax mode would read ``true`` as 1.0 and move the robot there); ``NaN``,
#: ``Infinity`` and literals beyond the float range (which Python's JSON reader turns into inf) too.
FiniteNumber = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class _Open(BaseModel):
    model_config = ConfigDict(extra="allow")


class ErrorDetail(BaseModel):
    type: str = Field(description="what went wrong, e.g. InvalidImage, NoPersonDetected, PlcError")
    message: str = Field(description="what was wrong and what would be valid")
    details: dict[str, Any] | None = Field(None, description="the error's fields, for errors that carry them")


class ErrorOut(BaseModel):
    error: ErrorDetail


class SkeletonOut(_Open):
    joints: dict[str, list[float]] = Field(description="15 joints [x, y, z], body frame (origin pelvis), m")
    units: str = "m"
    keypoints_2d: dict[str, list[float]] | None = Field(None, description="(u, v) image pixels")
    confidence: dict[str, float] | None = None
    person_score: float | None = None
    backend: str | None = None


class HumanTwinOut(_Open):
    joints: dict[str, list[float]] = Field(description="local rotation per joint, quaternion [w, x, y, z]")
    positions: dict[str, list[float]] = Field(description="joint positions, m")
    euler_deg: dict[str, list[float]] = Field(description="local rotations as intrinsic XYZ Euler angles, deg")
    quaternion_order: str = "wxyz"
    units: str = "m"


class RobotJointsOut(_Open):
    """Also ``name``: the robot (``inmoov``, ``nao``; absent for YuMi, as in ``pose2robot map --json``)."""

    joints: dict[str, float] = Field(description="the robot's joint targets by URDF name, rad (YuMi: 14)")
    order: list[str]
    units: str = "rad"


class TransferOut(_Open):
    id: str
    source: Literal["image", "skeleton", "twin"]
    skeleton: SkeletonOut | None = None
    human_twin: HumanTwinOut
    robot: RobotJointsOut
    accuracy: dict[str, Any] = Field(
        description="type_ii (twin vs robot twin, %) and, once delivered, "
        "type_ii_robot_actual (twin vs the PLC's read-back)"
    )
    limits_ok: bool
    saturated: list[str]
    verdict: dict[str, Any] = Field(
        description='{"status": "ok" | "uncertain", "basis", "reasons": [{"cause", "measured", "threshold", '
        '"message", "joints"?}]}; an uncertain transfer is sent only with confirm_uncertain (docs/service.md)'
    )
    box: list[float] | None = Field(None, description="the person box the estimate was made with (image px)")
    timings_ms: dict[str, float] = Field(description="per stage: decode, estimate, map, plc, total")
    plc: dict[str, Any] | None = Field(
        None, description="the robot controller's acknowledged read-back once sent (YuMi: PLC; InMoov, NAO: robot PC)"
    )
    view: dict[str, Any] = Field(description="geometry for drawing (body frame / the robot's chest frame, m)")
    report_url: str


class TwinOut(BaseModel):
    twin: HumanTwinOut
    transfer: TransferOut = Field(description="the twin mapped onto the chosen robot (a transfer with source 'twin')")
    slider_ranges_deg: dict[str, list[list[float]]] = Field(
        description="per joint, per Euler axis x, y, z: [min, max] deg reachable turning that axis alone"
    )
    slider_labels: dict[str, dict[str, Any]] = Field(
        description="per joint: motion (the person's joint that moves, e.g. 'left elbow'), axes (what each "
        "Euler axis x, y, z does, e.g. 'bend / straighten') and robot_joints (the chosen robot's joints that follow)"
    )
    has_recognised: bool = Field(description='whether {"from": "last"} is available')


class JointRotation(BaseModel):
    """Exactly one of ``euler_deg`` (intrinsic XYZ, degrees) or ``quaternion`` ([w, x, y, z], unit)."""

    model_config = ConfigDict(extra="forbid")
    euler_deg: list[FiniteNumber] | None = Field(None, min_length=3, max_length=3)
    quaternion: list[FiniteNumber] | None = Field(None, min_length=4, max_length=4)

    @model_validator(mode="after")
    def _exactly_one(self) -> JointRotation:
        if (self.euler_deg is None) == (self.quaternion is None):
            raise ValueError('give exactly one of "euler_deg": [x, y, z] or "quaternion": [w, x, y, z]')
        return self

    def spec(self) -> dict[str, list[float]]:
        if self.euler_deg is not None:
            return {"euler_deg": list(self.euler_deg)}
        return {"quaternion": list(self.quaternion or [])}


class TwinUpdate(BaseModel):
    """Set some or all joints, starting from the current twin, the last recognised pose or neutral."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    joints: dict[str, JointRotation] = Field(
        description="joint name -> rotation; other joints keep the start pose's rotation",
        json_schema_extra={"example": {"left_elbow": {"euler_deg": [0, -90, 0]}}},
    )
    start: Literal["current", "last", "neutral"] = Field("current", alias="from")


class TwinReset(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    start: Literal["last", "neutral"] = Field(alias="from")


class RobotSend(BaseModel):
    """Either every joint of the cell's robot by URDF name (rad; YuMi 14) or the id of a stored transfer."""

    model_config = ConfigDict(extra="forbid")
    joints: dict[str, FiniteNumber] | None = Field(
        None, description="every joint of the cell's robot by URDF name (YuMi: 14), rad"
    )
    transfer_id: str | None = None
    confirm_uncertain: bool = Field(
        False,
        strict=True,
        description="send a transfer whose verdict is uncertain (without it: 409 with the reasons, nothing sent)",
    )
    take_over: bool = Field(
        False, description="stop a live stream that drives the robot first (otherwise 409 RobotBusy while it does)"
    )

    @model_validator(mode="after")
    def _exactly_one(self) -> RobotSend:
        if (self.joints is None) == (self.transfer_id is None):
            raise ValueError('give exactly one of "joints": {urdf_name: rad} or "transfer_id": "..."')
        return self


class RobotStateOut(_Open):
    actual: dict[str, float] = Field(description="actual joint positions by URDF name, rad")
    state: str = Field(
        description="the PLC's state (STARTING, IDLE, IN_MOTION, AT_TARGET, HOLDING, FAULTED) or the robot "
        "PC's (OK, FAULTED; AT_TARGET after a move)"
    )
    fault: dict[str, Any] | None
    plc: str


class RobotProfileOut(BaseModel):
    name: str = Field(description="yumi, inmoov or nao")
    label: str
    joints: list[str] = Field(description="joint names in the order of every joint vector")
    connected: bool = Field(description="whether this is the cell's robot (the one that can be sent to)")


class RobotsOut(BaseModel):
    robots: list[RobotProfileOut]
    selected: str = Field(description="the robot uploads and the semi-automatic twin are mapped onto")
    cell: str = Field(description="the cell's robot (pose2robot serve --robot), the one --plc addresses")


class RobotChoice(BaseModel):
    model_config = ConfigDict(extra="forbid")
    robot: Literal["yumi", "inmoov", "nao"]


class HealthOut(_Open):
    status: Literal["ok"]
    estimator: dict[str, Any]
    plc: dict[str, Any]
    robot_control: bool = Field(description="whether a token is configured (robot endpoints usable)")
