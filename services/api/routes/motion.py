"""``/motion``: teleoperation (jog), the operator's waypoints, planning, preview and follow, home.

Motion is called over the bus (goals on ``motion/goal``, plans on ``motion/plan``, jog samples on
``motion/teleop``); when it is not running the answer is 503, when it is late 504.
Teleop: ``POST /motion/teleop`` starts a Jog goal; then send TeleopInput samples at 20–50 Hz while
the deadman is held (``POST /motion/teleop/input`` or, from the page, the WebSocket), and one with
``deadman: false`` on release. Motion stops the robot when samples stop coming (its own deadman).
"""

from __future__ import annotations

import time
import uuid
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Path, status
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

import schemas
from schemas import keys
from services.api import problems
from services.api.deps import (
    AuditDep,
    CellDep,
    ConfigDep,
    LinkDep,
    OperatorDep,
    SettingsDep,
    ViewerDep,
    not_while_running,
)
from services.api.link import CellLink
from services.api.models import (
    FollowRequest,
    GoalReply,
    MotionStatus,
    PlanReply,
    PlanRequestIn,
    PoseIn,
    SpeedOverrideRequest,
    TeleopInputRequest,
    TeleopRequest,
    WaypointAdd,
    WaypointPose,
    Waypoints,
    respond,
)
from services.common.cell import Cell

router = APIRouter(prefix="/motion", tags=["motion"])
GOAL_ERRORS = problems.responses(401, 403, 409, 422, 502, 503, 504)


def _goal(link: CellLink, goal: schemas.MotionGoal) -> schemas.GoalReply:
    reply = link.query("motion", keys.motion_goal(link.settings.cell_id), goal, schemas.GoalReply,
                       link.settings.query_timeout_s)
    if not reply.accepted:
        raise problems.Problem(
            409,
            reply.reason or "motion refused the goal",
            type_=problems.problem_type("goal-rejected"),
            title="Goal rejected",
            goal_id=reply.goal_id,
        )
    return reply


def _goal_id(kind: str) -> str:
    return f"api-{kind}-{uuid.uuid4().hex[:8]}"


# ---- teleop -------------------------------------------------------------------------------


@router.post("/teleop", response_model=GoalReply, responses=GOAL_ERRORS)
async def post_teleop(body: TeleopRequest, link: LinkDep, user: OperatorDep, audit: AuditDep) -> Response:
    """Enter teleoperation in ``frame`` (a Jog goal to motion);
    409 while the process runs a job or when motion refuses."""
    not_while_running(link)
    goal = schemas.Jog(frame=body.frame, pivot=body.pivot, speed_scale=body.speed_scale, goal_id=_goal_id("jog"))
    with audit.entry(user, "motion.teleop", body.model_dump()) as entry:
        reply = await run_in_threadpool(_goal, link, goal)
        entry.outcome = f"accepted {reply.goal_id}"
    return respond(reply)


@router.post("/teleop/input", status_code=status.HTTP_204_NO_CONTENT, responses=problems.responses(401, 403, 422, 503))
async def post_teleop_input(body: TeleopInputRequest, link: LinkDep, user: OperatorDep, audit: AuditDep) -> None:
    """Forward one jog sample to motion (fire and forget). Samples with ``deadman: false`` are audited."""
    if "motion" not in link.alive:
        raise problems.Problem(
            503,
            "the motion service is not running (no liveliness token)",
            type_=problems.problem_type("service-down"),
            title="Service not running",
        )
    link.teleop(schemas.TeleopInput(stamp=time.monotonic(), axes=body.axes, deadman=body.deadman, seq=body.seq,
                                    user=user.name))
    if not body.deadman:
        audit.write(user, "motion.teleop.release", {"seq": body.seq}, "sent")


@router.post("/speed", status_code=status.HTTP_204_NO_CONTENT, responses=problems.responses(401, 403, 422, 503))
async def post_speed_override(body: SpeedOverrideRequest, link: LinkDep, user: OperatorDep) -> None:
    """Shared control: the speed along the path being followed (FollowRequest.shared), one sample."""
    if "motion" not in link.alive:
        raise problems.Problem(
            503,
            "the motion service is not running (no liveliness token)",
            type_=problems.problem_type("service-down"),
            title="Service not running",
        )
    link.speed(schemas.SpeedOverride(stamp=time.monotonic(), scale=body.scale, seq=body.seq, user=user.name))


@router.post("/halt", response_model=GoalReply, responses=GOAL_ERRORS)
async def post_halt(link: LinkDep, user: OperatorDep, audit: AuditDep) -> Response:
    """Stop: motion decelerates within its limits and holds (ends teleop or a followed path)."""
    with audit.entry(user, "motion.halt", {}) as entry:
        reply = await run_in_threadpool(_goal, link, schemas.Halt(goal_id=_goal_id("halt")))
        entry.outcome = f"accepted {reply.goal_id}"
    return respond(reply)


@router.post("/home", response_model=GoalReply, responses=GOAL_ERRORS)
async def post_home(link: LinkDep, config: ConfigDep, cell: CellDep, user: OperatorDep, audit: AuditDep) -> Response:
    """Move to the cell's ``home`` joint pose; 409 while the process runs a job."""
    not_while_running(link)
    try:
        target = cell.joint_pose("home").tolist()
    except ValueError as exc:
        raise problems.Problem(409, str(exc), type_=problems.problem_type("no-home"), title="No home pose") from None
    goal = schemas.MoveJoints(target=target, speed_scale=config.motion.speed_scale, goal_id=_goal_id("home"))
    with audit.entry(user, "motion.home", {"target": target}) as entry:
        reply = await run_in_threadpool(_goal, link, goal)
        entry.outcome = f"accepted {reply.goal_id}"
    return respond(reply)


@router.get("/status", response_model=MotionStatus, responses=problems.responses(401, 403, 503))
async def get_motion_status(link: LinkDep, _user: ViewerDep) -> Response:
    """The latest MotionStatus (goal, mode, progress, clearance, the binding limit)."""
    msg = link.motion_status
    if msg is None:
        raise problems.Problem(
            503, "no motion status received yet", type_=problems.problem_type("no-state"), title="No motion status"
        )
    return respond(msg)


# ---- waypoints, plan, preview, follow -----------------------------------------------------


def _waypoints(link: CellLink, status_code: int = 200) -> Response:
    with link.waypoints_lock:
        data = list(link.waypoints)
    return respond({"data": data, "count": len(data)}, status_code)


def _pose(body: PoseIn) -> schemas.Pose:
    q = np.asarray(body.q, dtype=float)
    norm = float(np.linalg.norm(q))
    if not np.isfinite(norm) or norm < 1e-6:  # any other length is normalised
        raise problems.Problem(
            422,
            f"q {body.q} is not a rotation (norm {norm:.3g})",
            type_=problems.problem_type("validation"),
            title="Invalid request",
        )
    return schemas.Pose(parent="world", child="tool", p=list(body.p), q=(q / norm).tolist())


def _here(link: CellLink, cell: Cell) -> schemas.Pose:
    joints = link.joints
    if joints is None:
        raise problems.Problem(
            409,
            "no joint state received yet: cannot take the tool's pose",
            type_=problems.problem_type("no-state"),
            title="No robot state",
        )
    from services.common.frames import matrix_to_pose

    p, q = matrix_to_pose(cell.kinematics.fk(joints.position, "tool"))
    return schemas.Pose(parent="world", child="tool", p=p.tolist(), q=q.tolist())


@router.get("/waypoints", response_model=Waypoints, responses=problems.responses(401, 403))
async def get_waypoints(link: LinkDep, _user: ViewerDep) -> Response:
    """The operator's waypoints (tool poses in world), in path order; kept by the API, per cell."""
    return _waypoints(link)


@router.post(
    "/waypoints", response_model=Waypoints, status_code=status.HTTP_201_CREATED,
    responses=problems.responses(401, 403, 409, 422)
)
async def post_waypoint(
    body: WaypointAdd, link: LinkDep, cell: CellDep, settings: SettingsDep, user: OperatorDep, audit: AuditDep
) -> Response:
    """Add a waypoint: ``pose``, or ``here`` (the tool's pose now); at ``index`` or at the end. Returns all of them."""
    pose = _pose(body.pose) if isinstance(body, WaypointPose) else _here(link, cell)
    with link.waypoints_lock:
        if len(link.waypoints) >= settings.waypoints_max:
            raise problems.Problem(
                409,
                f"already {settings.waypoints_max} waypoints",
                type_=problems.problem_type("too-many"),
                title="Too many waypoints",
            )
        index = len(link.waypoints) if body.index is None else min(body.index, len(link.waypoints))
        link.waypoints.insert(index, pose)
        link.preview = None
    audit.write(user, "motion.waypoints.add", {"index": index, "p": pose.p, "q": pose.q}, "done")
    return _waypoints(link, 201)


@router.delete("/waypoints/{index}", response_model=Waypoints, responses=problems.responses(401, 403, 404, 422))
async def delete_waypoint(
    index: Annotated[int, Path(ge=0, le=1000)], link: LinkDep, user: OperatorDep, audit: AuditDep
) -> Response:
    """Remove the waypoint at ``index``; 404 if there is none."""
    with link.waypoints_lock:
        if index >= len(link.waypoints):
            raise problems.Problem(404, f"no waypoint {index} (there are {len(link.waypoints)})")
        del link.waypoints[index]
        link.preview = None
    audit.write(user, "motion.waypoints.remove", {"index": index}, "done")
    return _waypoints(link)


@router.delete("/waypoints", response_model=Waypoints, responses=problems.responses(401, 403))
async def delete_waypoints(link: LinkDep, user: OperatorDep, audit: AuditDep) -> Response:
    """Remove every waypoint."""
    with link.waypoints_lock:
        link.waypoints.clear()
        link.preview = None
    audit.write(user, "motion.waypoints.clear", {}, "done")
    return _waypoints(link)


@router.post("/plan", response_model=PlanReply, responses=problems.responses(401, 403, 409, 422, 502, 503, 504))
async def post_plan(body: PlanRequestIn, link: LinkDep, settings: SettingsDep, user: OperatorDep,
                    audit: AuditDep) -> Response:
    """Plan a feasible path through the waypoints (motion/plan); the reply is also the preview.
    An infeasible plan is a 200 with ``feasible: false`` and the reasons per waypoint."""
    with link.waypoints_lock:
        waypoints = list(link.waypoints)
    if not waypoints:
        raise problems.Problem(
            409, "no waypoints to plan through", type_=problems.problem_type("no-waypoints"), title="No waypoints"
        )
    request = schemas.PlanRequest(waypoints=waypoints, speed_scale=body.speed_scale, shaping=body.shaping,
                                  mode_hz=body.mode_hz)
    key = keys.motion_plan(settings.cell_id)
    with audit.entry(user, "motion.plan", body.model_dump() | {"waypoints": len(waypoints)}) as entry:
        reply = await run_in_threadpool(link.query, "motion", key, request, schemas.PlanReply, settings.plan_timeout_s)
        entry.outcome = f"feasible {reply.path_id}" if reply.feasible else f"infeasible: {reply.reason}"
    link.preview = reply
    return respond(reply)


@router.get("/preview", response_model=PlanReply, responses=problems.responses(401, 403, 404))
async def get_preview(link: LinkDep, _user: ViewerDep) -> Response:
    """The last plan (joints and tool path decimated for drawing, per-waypoint reports); 404 before any
    or after the waypoints changed."""
    if link.preview is None:
        raise problems.Problem(404, "no plan to preview: POST /motion/plan first")
    return respond(link.preview)


@router.post("/follow", response_model=GoalReply, responses=GOAL_ERRORS)
async def post_follow(body: FollowRequest, link: LinkDep, user: OperatorDep, audit: AuditDep) -> Response:
    """Run the previewed path (FollowPath); 409 when there is no feasible preview or the process runs."""
    not_while_running(link)
    preview = link.preview
    if preview is None or not preview.feasible or not preview.path_id:
        raise problems.Problem(
            409, "no feasible plan to follow: POST /motion/plan first", type_=problems.problem_type("no-plan"),
            title="No plan"
        )
    goal = schemas.FollowPath(
        path_id=preview.path_id, speed_scale=body.speed_scale, shared=body.shared, goal_id=_goal_id("follow")
    )
    with audit.entry(user, "motion.follow", body.model_dump() | {"path_id": preview.path_id}) as entry:
        reply = await run_in_threadpool(_goal, link, goal)
        entry.outcome = f"accepted {reply.goal_id}"
    return respond(reply)
