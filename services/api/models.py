"""Request and response models of the REST API (pydantic, for validation and OpenAPI).

Responses are the bus structs of ``schemas`` (and the API's own msgspec structs), turned into
pydantic models by :func:`bus_model` so their field descriptions, units and bounds are the ones
written once in ``schemas/``; values are built with :func:`from_struct` through
``msgspec.to_builtins``. Requests are written here: the subset of a bus message a client sets.
"""

from __future__ import annotations

import enum
import functools
import types
import typing
from typing import Annotated, Any, Literal, TypeVar, Union

import msgspec
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, create_model

import schemas
from schemas import ProcessCommandKind
from services.common.cell import CellDescription

M = TypeVar("M", bound=BaseModel)
_CONSTRAINTS = ("min_length", "max_length", "ge", "gt", "le", "lt")


def from_struct(model: type[M], struct: Any) -> M:
    """The response model ``model`` of a msgspec struct (or of a list/dict of them)."""
    return model.model_validate(msgspec.to_builtins(struct))


_json = msgspec.json.Encoder()


def respond(value: Any, status_code: int = 200) -> Response:
    """A JSON response of msgspec structs (or dicts and lists of them), encoded by msgspec.

    The route still declares its ``response_model`` (the ``bus_model`` of the struct) for the
    document; returning a Response skips pydantic's validation and serialisation on every request
    (the test suite checks responses against the document instead).
    """
    return Response(_json.encode(value), status_code=status_code, media_type="application/json")


# ---- msgspec struct -> pydantic model --------------------------------------------------------

EXAMPLES: dict[str, dict[str, Any]] = {}  # struct name -> one example instance, for OpenAPI


def _convert(tp: Any) -> Any:
    """``tp`` with msgspec Structs replaced by their models and ``msgspec.Meta`` by pydantic ``Field``."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        inner, *metas = typing.get_args(tp)
        kwargs: dict[str, Any] = {}
        for meta in metas:
            if isinstance(meta, msgspec.Meta):
                kwargs |= {k: getattr(meta, k) for k in (*_CONSTRAINTS, "description") if getattr(meta, k) is not None}
        converted = _convert(inner)
        return Annotated[converted, Field(**kwargs)] if kwargs else converted
    if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
        return bus_model(tp)
    if origin in (Union, types.UnionType):
        args = tuple(_convert(a) for a in typing.get_args(tp))
        return functools.reduce(lambda a, b: a | b, args)
    if origin in (list, tuple, dict, set, frozenset):
        args = tuple(_convert(a) for a in typing.get_args(tp))
        return origin[args] if args else origin
    if (
        origin is Literal
        or tp in (int, float, str, bool, bytes, type(None), Any)
        or (isinstance(tp, type) and issubclass(tp, enum.Enum))
    ):
        return tp
    raise TypeError(f"bus_model cannot convert {tp!r}")


@functools.cache
def bus_model(struct: type[msgspec.Struct]) -> type[BaseModel]:
    """The pydantic model of a msgspec struct: same fields, defaults, bounds and descriptions."""
    hints = typing.get_type_hints(struct, include_extras=True)
    fields: dict[str, Any] = {}
    for f in msgspec.structs.fields(struct):
        tp = _convert(hints[f.name])
        if f.default is not msgspec.NODEFAULT:
            fields[f.name] = (tp, Field(default=f.default))
        elif f.default_factory is not msgspec.NODEFAULT:
            fields[f.name] = (tp, Field(default_factory=f.default_factory))
        else:
            fields[f.name] = (tp, ...)
    example = EXAMPLES.get(struct.__name__)
    config = ConfigDict(extra="ignore", json_schema_extra={"examples": [example]} if example else None)
    doc = (struct.__doc__ or "").strip()
    model: type[BaseModel] = create_model(struct.__name__, __config__=config, __doc__=doc, **fields)
    return model


# ---- examples ----------------------------------------------------------------------------------

_POSE = {"parent": "world", "child": "tool", "p": [1.2, 0.0, 1.1], "q": [0.0, 1.0, 0.0, 0.0]}
EXAMPLES |= {
    "ProcessState": {
        "stamp": 12.34,
        "state": "approach",
        "packml": "Execute",
        "step": "approach",
        "job": "skeleton-1a2b3c4d",
        "step_index": 1,
        "step_count": 3,
        "reason": "",
    },
    "ProcessEvent": {"stamp": 12.3, "kind": "transition", "text": "idle -> running", "state": "home", "step": "home"},
    "CommandReply": {"accepted": True, "state": "home", "reason": ""},
    "JointState": {
        "stamp": 12.34,
        "seq": 3085,
        "position": [0.0, 0.1, -0.2, 0.0, 1.57, 0.0],
        "velocity": [0.0] * 6,
        "armed": True,
    },
    "Wrench": {
        "stamp": 12.34,
        "frame": "tool",
        "force": [0.4, -1.2, 151.0],
        "torque": [0.02, 0.1, 0.0],
        "compensated": True,
        "seq": 98311,
    },
    "GoalReply": {"accepted": True, "goal_id": "api-jog-3f2a", "reason": "", "duration": 0.0},
    "IdentifyReply": {"ok": True, "reason": "", "load": None},
    "PlanReply": {
        "feasible": True,
        "path_id": "p-17",
        "duration": 8.4,
        "min_clearance": 0.21,
        "clearance_pair": "panel/wall_east",
        "shaping": "zvd",
        "mode_hz": 2.23,
    },
    "BoardDetections": {
        "stamp": 12.3,
        "camera": "overhead",
        "frame_seq": 41,
        "boards": [
            {
                "stamp": 12.3,
                "camera": "overhead",
                "board": "tip_a",
                "markers": 16,
                "reprojection_error_px": 0.31,
                "T_camera_board": {"parent": "overhead", "child": "tip_a", "p": [0.1, 0.2, 2.4],
                                   "q": [0.0, 1.0, 0.0, 0.0]},
            }
        ],
    },
    "MotionStatus": {"stamp": 12.3, "goal_id": "api-jog-3f2a", "state": "active", "mode": "jog", "progress": 0.0},
    "Pose": _POSE,
}
# the api's GET /process: the state as published, and whether the process service still runs
EXAMPLES["ProcessStateSeen"] = EXAMPLES["ProcessState"] | {"stale": False, "stale_since": None}


# ---- requests ------------------------------------------------------------------------------


class ProcessCommandRequest(BaseModel):
    """A command to the process state machine."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"command": "start", "job": "skeleton"}]})

    command: ProcessCommandKind
    job: str | None = Field(default=None, max_length=64,
                            description="job name for start/step; the configured default if omitted")


class TeleopRequest(BaseModel):
    """Enter teleoperation: a Jog goal to motion; then send TeleopInput samples (WebSocket or POST
    /motion/teleop/input)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"frame": "tool", "speed_scale": 0.25}]})

    frame: Literal["joint", "tool", "world", "cylindrical", "spherical"] = Field(
        default="tool", description="how the six axes are read (see the Jog message)"
    )
    pivot: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="cylindrical axis point / sphere centre in world [m]"
    )
    speed_scale: float = Field(default=0.25, gt=0.0, le=1.0,
                               description="full deflection as a fraction of the jog speeds")


class TeleopInputRequest(BaseModel):
    """One sample of the operator's jog device; send 20–50 per second while jogging, deadman false on release."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"axes": [0.0, 0.5, 0.0, 0.0, 0.0, 0.0], "deadman": True, "seq": 17}]}
    )

    axes: Annotated[list[Annotated[float, Field(ge=-1.0, le=1.0)]], Field(min_length=6, max_length=6)] = Field(
        description="deflection of the six axes in [-1, 1]"
    )
    deadman: bool = Field(description="the enabling button is held; false stops the robot at once")
    seq: int = Field(default=0, ge=0, le=2**53, description="sender's sample counter; older samples are ignored")


class SpeedOverrideRequest(BaseModel):
    """Shared control: the operator's speed along the planned path (0 stops on the path, 1 full planned speed)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"scale": 0.5, "seq": 3}]})

    scale: float = Field(ge=0.0, le=1.0)
    seq: int = Field(default=0, ge=0, le=2**53)


class PoseIn(BaseModel):
    """A tool pose in world: position [m] and unit quaternion (w, x, y, z)."""

    model_config = ConfigDict(extra="forbid",
                              json_schema_extra={"examples": [{"p": [1.2, 0.0, 1.1], "q": [0.0, 1.0, 0.0, 0.0]}]})

    p: Annotated[list[Annotated[float, Field(ge=-10.0, le=10.0)]], Field(min_length=3, max_length=3)] = Field(
        description="position of the tool centre point in world [m]"
    )
    q: Annotated[list[Annotated[float, Field(ge=-1.0, le=1.0)]], Field(min_length=4, max_length=4)] = Field(
        description="orientation, unit quaternion (w, x, y, z); normalised on the way in"
    )


class WaypointPose(BaseModel):
    """Add a waypoint at a given tool pose."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"pose": {"p": [1.2, 0.0, 1.1], "q": [0.0, 1.0, 0.0, 0.0]}}]}
    )

    pose: PoseIn
    index: int | None = Field(default=None, ge=0, le=1000, description="insert before this index; append if omitted")


class WaypointHere(BaseModel):
    """Add a waypoint where the tool is now (from the latest joint state)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"here": True}]})

    here: Literal[True]
    index: int | None = Field(default=None, ge=0, le=1000, description="insert before this index; append if omitted")


WaypointAdd = WaypointPose | WaypointHere


class PlanRequestIn(BaseModel):
    """Plan a feasible path through the stored waypoints."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"speed_scale": 0.5, "shaping": "zvd"}]})

    speed_scale: float = Field(
        default=1.0, gt=0.0, le=1.0, description="fraction of the joint velocity, acceleration and jerk limits"
    )
    shaping: Literal["zv", "zvd", "none"] = Field(default="zvd",
                                                  description="input shaper at the panel's mode frequency")
    mode_hz: float = Field(
        default=0.0, ge=0.0, le=100.0, description="mode to shape for [Hz]; 0: identified by ft, else configured"
    )


class FollowRequest(BaseModel):
    """Run the previewed path."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"speed_scale": 0.5, "shared": False}]})

    speed_scale: float = Field(default=1.0, gt=0.0, le=1.0)
    shared: bool = Field(default=False,
                         description="shared control: SpeedOverride samples scale the speed along the path")


class TareRequest(BaseModel):
    """Re-zero the F/T bias at the current pose, compensating with a saved load (no contact!)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"payload": "gripper"}]})

    payload: str = Field(default="gripper", min_length=1, max_length=64, description="name of a saved identification")


class IdentifyRequestIn(BaseModel):
    """Identify the load (mass, centre of mass, biases) from static poses; moves the robot."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"payload": "gripper"}]})

    payload: str = Field(default="gripper", min_length=1, max_length=64, description="name the result is saved under")
    poses: list[Annotated[list[Annotated[float, Field(ge=-7.0, le=7.0)]], Field(min_length=6, max_length=6)]] = Field(
        default_factory=list, max_length=64, description="joint poses to measure in [rad]; empty: the configured set"
    )
    settle_s: float = Field(default=0.5, ge=0.0, le=10.0)
    average_s: float = Field(default=0.5, gt=0.0, le=10.0)
    timeout_s: float = Field(default=120.0, gt=0.0, le=600.0)


# ---- responses -----------------------------------------------------------------------------


class Problem(BaseModel):
    """RFC 9457 problem details (``application/problem+json``); extra members carry the context."""

    model_config = ConfigDict(
        extra="allow",
        json_schema_extra={
            "examples": [
                {
                    "type": "urn:cell:problem:command-rejected",
                    "title": "Command rejected",
                    "status": 409,
                    "detail": "'resume' is not allowed in 'idle'; allowed: ['start']",
                    "command": "resume",
                    "state": "idle",
                }
            ]
        },
    )

    type: str = "about:blank"
    title: str
    status: int
    detail: str


ProcessState = bus_model(schemas.ProcessState)
ProcessEvent = bus_model(schemas.ProcessEvent)
CommandReply = bus_model(schemas.CommandReply)
JointState = bus_model(schemas.JointState)
Wrench = bus_model(schemas.Wrench)
GoalReply = bus_model(schemas.GoalReply)
PlanReply = bus_model(schemas.PlanReply)
MotionStatus = bus_model(schemas.MotionStatus)
IdentifyReply = bus_model(schemas.IdentifyReply)
BoardDetections = bus_model(schemas.BoardDetections)
Pose = bus_model(schemas.Pose)
Cell = bus_model(CellDescription)


class Shape3D(msgspec.Struct, kw_only=True):
    """A box (size: extents x, y, z [m]) or a cylinder along its z (size: diameter, diameter, length [m]) in a frame."""

    name: str
    frame: str
    kind: Literal["box", "cylinder"]
    size: list[float]
    p: list[float]  # centre in frame [m]
    q: list[float]  # orientation in frame (w, x, y, z)
    rgba: list[float]


class Frame3D(msgspec.Struct, kw_only=True):
    """The pose of frame child in frame parent."""

    parent: str
    child: str
    p: list[float]
    q: list[float]  # (w, x, y, z)


class PanelSize(msgspec.Struct, kw_only=True):
    size: list[float]  # x, y [m]
    thickness: float  # [m]


class Scene3D(msgspec.Struct, kw_only=True):
    """What the cell looks like: the robot's and the cell's shapes, the fixed frames and the panel types' sizes.

    The links move: their frames come over the WebSocket (topic ``links``), the parts too (topic ``scene``).
    """

    root: str  # the frame every chain starts from
    links: list[str]  # frames posed by the robot's joints, parent before child
    shapes: list[Shape3D]
    frames: list[Frame3D]  # the frames that do not move with the joints (the cameras')
    panels: dict[str, PanelSize]


Scene3DOut = bus_model(Scene3D)


class ProcessEvents(BaseModel):
    data: list[ProcessEvent] = Field(description="oldest first")  # type: ignore[valid-type]
    count: int


class Step(BaseModel):
    index: int = Field(description="from 0")
    name: str = Field(description="the step's name; empty for a step not reached yet "
                                  "(the process does not publish its list)")
    status: Literal["done", "current", "pending"]


class Steps(BaseModel):
    """The current job's steps as far as the API has seen them."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "job": "skeleton-1a2b3c4d",
                    "steps": [
                        {"index": 0, "name": "home", "status": "done"},
                        {"index": 1, "name": "approach", "status": "current"},
                        {"index": 2, "name": "", "status": "pending"},
                    ],
                }
            ]
        }
    )

    job: str
    steps: list[Step]


class Waypoints(BaseModel):
    """The operator's waypoints for the planner (tool poses in world), kept by the API per cell."""

    data: list[Pose] = Field(description="in path order")  # type: ignore[valid-type]
    count: int


class Detections(BaseModel):
    """The latest BoardDetections of each camera, and how old each is."""

    data: dict[str, BoardDetections] = Field(  # type: ignore[valid-type]
        description="camera name -> its latest detections")
    age_s: dict[str, float] = Field(description="camera name -> time since those arrived [s]")


class WsTicket(BaseModel):
    """A one-use ticket for the WebSocket's handshake: ``/api/v1/ws?ticket=<ticket>``."""

    ticket: str = Field(description="good for one handshake, as the user who asked for it")
    expires_in_s: float = Field(description="the handshake must come within this long [s]")


class Me(BaseModel):
    """Who the request's token belongs to."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"user": "ana", "role": "operator", "dev_mode": False}]})

    user: str
    role: Literal["viewer", "operator", "admin"]
    dev_mode: bool = Field(description="the API runs without tokens (development machine only)")


class AuditEntry(BaseModel):
    model_config = ConfigDict(extra="allow")

    time: str = Field(description="UTC, ISO 8601")
    user: str
    role: str
    action: str
    request: dict[str, Any]
    outcome: str


class AuditEntries(BaseModel):
    data: list[AuditEntry] = Field(description="oldest first")
    count: int


class Recording(BaseModel):
    """One job's recording."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "name": "skeleton-1a2b3c4d_20261213T051500Z.mcap",
                    "job": "skeleton-1a2b3c4d",
                    "size_bytes": 181234,
                    "modified": "2026-12-13T05:16:40Z",
                    "active": False,
                }
            ]
        }
    )

    name: str = Field(description="file name, the id to download it by")
    job: str
    size_bytes: int
    modified: str = Field(description="UTC, ISO 8601")
    active: bool = Field(description="still being written")


class Recordings(BaseModel):
    data: list[Recording] = Field(description="newest first")
    count: int
    dropped: int = Field(description="messages the recorder dropped since start (its queue was full)")
