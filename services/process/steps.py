"""What each step of the assembly cycle does, through motion, vision, ft and the gateway.

Every step is written to be re-run from wherever the robot is (resume, restart, rewind): its
targets come from the cell description and from what earlier steps stored in the panel's record
(the grasp pose vision found), never from where the robot happened to be when the step began.
Each wait has a deadline; :class:`Context` raises ``Interrupted`` as soon as the worker is
superseded (pause, abort, fault, teleop) and ``StepFailed`` with the reason when a step cannot go on.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

import numpy as np

import schemas
from schemas import keys
from services.common.bus import BusError
from services.common.frames import matrix_to_pose, pose_to_matrix
from services.common.transport import default_transport
from services.process.errors import Interrupted, StepFailed
from services.process.jobs import PlanStep
from services.process.requests import (
    guard_request,
    held_panel_pose,
    panel_obstacle_name,
    placed_panel_obstacle,
    select_held_payload,
)

if TYPE_CHECKING:
    import threading

    from services.common.bus import Bus
    from services.common.cell import Cell
    from services.common.config import CellConfig
    from services.common.settings.process import ProcessConfig
    from services.process.jobs import Job

R = TypeVar("R")


class StepHost(Protocol):
    """What a step may ask of the cell: the bus, the job and its plan, what ft and vision last reported, the robot's
    position and clock, motion's goals, and whether its worker is still the current one (the process service)."""

    bus: Bus
    config: CellConfig
    pc: ProcessConfig
    cell: Cell
    news: threading.Condition  # notified whenever a report below (or the robot state) changes
    job: Job | None
    compliance: schemas.ComplianceState | None
    compliance_seq: int
    pbvs: schemas.PbvsError | None

    @property
    def plan(self) -> list[PlanStep]: ...
    def is_current(self, generation: int) -> bool: ...
    def send_goal(self, goal: Any, generation: int | None = None) -> schemas.GoalReply: ...
    def wait_goal(self, goal: Any, generation: int, timeout: float,
                  deadline: float | None = None) -> schemas.MotionStatus: ...
    def measured_q(self) -> list[float] | None: ...
    def robot_time(self) -> float: ...
    def record(self, panel: int) -> dict[str, Any]: ...
    def note_event(self, text: str) -> None: ...

CAMERA_PBVS = "gripper"  # the camera that sees the held panel's board and the reference
CAMERA_LOCALISE = "overhead"
PLAN_TIMEOUT_S = 60.0  # planning runs the controller along the whole path
OVERHEAD_VIEW_MARGIN_M = 0.3  # home: the robot counts as out of the overhead camera's view this far outside it
RELEASE_BACK_OFF_S = 3.0  # release: longest wait for the cups to back off the seated panel [s]


PBVS_AXES = [True, True, False, False, False, True]  # x, y, rz of the reference board: compliance owns the push axis
PBVS_SERVO_TIMEOUT_S = 0.3  # vision publishes at the camera's rate (10 Hz): a twist stays good for three frames
PBVS_STALE_S = 2.0  # place: no valid PBVS frame for this long (robot time) fails the step [s]
PBVS_ROTATION_TOLERANCE_RAD = np.radians(0.02)  # place: aligned about the board normal within this (the goal: 0.05°)


def pose_msg(T: np.ndarray, child: str = "tool", parent: str = "world") -> schemas.Pose:
    p, q = matrix_to_pose(T)
    return schemas.Pose(parent=parent, child=child, p=[float(x) for x in p], q=[float(x) for x in q])


def pose_matrix(pose: schemas.Pose) -> np.ndarray:
    return pose_to_matrix(pose.p, pose.q)


def raised(T: np.ndarray, dz: float) -> np.ndarray:
    """``T`` moved ``dz`` [m] up along the world z axis."""
    out = np.array(T, dtype=float)
    out[2, 3] += dz
    return out


def level(T_world_grasp: np.ndarray, T_world_nest: np.ndarray) -> np.ndarray:
    """The grasp pose with its tool z along the nest's normal (into it), keeping the seen yaw and position.

    The panel lies on the level nest; vision's tilt (a few tenths of a degree) would press one end of a 2 m
    gripper millimetres harder than the other, and the cups there would not seal."""
    z = -T_world_nest[:3, 2]
    x = T_world_grasp[:3, 0] - (T_world_grasp[:3, 0] @ z) * z
    x /= np.linalg.norm(x)
    out = np.array(T_world_grasp, dtype=float)
    out[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return out


class Context:
    """One attempt at one step: the worker's generation, the step, the panel, and the services."""

    def __init__(self, host: StepHost, generation: int, step: PlanStep, index: int) -> None:
        self.host, self.generation, self.step, self.index = host, generation, step, index
        self.pc, self.cell, self.cid = host.pc, host.cell, host.config.cell_id
        deadline_s = self.pc.step_deadlines_s.get(step.name, self.pc.step_deadline_s)
        self.deadline = time.monotonic() + deadline_s
        self.deadline_s = deadline_s
        job = host.job
        self.jp = job.panels[step.panel] if job is not None and step.panel >= 0 else None
        self.record: dict[str, Any] = host.record(step.panel)
        self.context: dict[str, Any] = self.record.setdefault("context", {}) if self.record else {}
        self.Interrupted, self.StepFailed = Interrupted, StepFailed  # the steps raise ctx.StepFailed

    # ---- checks and queries -----------------------------------------------------------------------

    def check(self) -> None:
        if not self.host.is_current(self.generation):
            raise self.Interrupted
        if time.monotonic() > self.deadline:
            raise self.StepFailed(f"deadline of {self.deadline_s:.0f} s passed")

    def query(self, key: str, request: Any, reply_type: type[R], what: str, timeout: float | None = None) -> R:
        self.check()
        t = timeout if timeout is not None else self.pc.service_timeout_s
        try:
            return self.host.bus.query(key, request, reply_type, t)
        except BusError as exc:
            raise self.StepFailed(f"{what}: {exc}") from None

    def move(self, goal: Any, timeout: float | None = None) -> schemas.MotionStatus:
        self.check()
        if not goal.goal_id:
            goal.goal_id = f"process-{self.step.name}-{time.monotonic_ns() % 10**9}"
        return self.host.wait_goal(goal, self.generation, self.pc.goal_timeout_s if timeout is None else timeout,
                                   deadline=self.deadline)

    def send(self, goal: Any) -> schemas.GoalReply:
        """A goal that does not end by itself (servo): sent, not waited for."""
        self.check()
        try:
            reply = self.host.send_goal(goal, self.generation)
        except BusError as exc:
            raise self.StepFailed(f"motion did not take the goal: {exc}") from None
        if not reply.accepted:
            raise self.StepFailed(f"motion refused the {type(goal).__name__} goal: {reply.reason}")
        return reply

    def wait(self, predicate: Callable[[], bool], what: str, timeout: float) -> None:
        """Until ``predicate()`` (evaluated under the process lock, woken by new data),
        or StepFailed naming ``what``."""
        end = time.monotonic() + timeout
        with self.host.news:
            while not predicate():
                self.check()
                if time.monotonic() > end:
                    raise self.StepFailed(f"{what} not within {timeout:.0f} s")
                self.host.news.wait(0.05)

    def sleep(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        with self.host.news:
            while (left := end - time.monotonic()) > 0:
                self.check()
                self.host.news.wait(min(left, 0.05))

    def note(self, text: str) -> None:
        if self.record is not None:
            self.record["note"] = (self.record.get("note", "") + "; " if self.record.get("note") else "") + text
        self.host.note_event(f"{self.step.name}: {text}")

    # ---- the robot --------------------------------------------------------------------------------

    def q(self) -> np.ndarray:
        q = self.host.measured_q()
        if q is None:
            raise self.StepFailed("no robot state received")
        return np.asarray(q, dtype=float)

    def T_world_tool(self) -> np.ndarray:
        return self.cell.kinematics.fk(self.q(), "tool")

    def move_joints(self, pose_name: str) -> None:
        self.move(schemas.MoveJoints(target=self.cell.joint_pose(pose_name).tolist(),
                                     speed_scale=self.host.config.motion.speed_scale))

    def move_tool(self, T: np.ndarray, speed: float, ignore: list[str]) -> None:
        self.move(schemas.MoveTool(target=pose_msg(T), speed_scale=speed, ignore_obstacles=ignore))

    # ---- ft and the gateway -------------------------------------------------------------------------

    def guard(self, armed: bool) -> None:
        reply = self.query(keys.ft_guard(self.cid), guard_request(self.pc, self.step.name, armed), schemas.GuardReply,
                           "ft guard")
        if not reply.accepted:
            raise self.StepFailed(f"ft refused the guard: {reply.reason}")

    def compliance(self, enabled: bool, after: float, level: bool = False) -> None:
        req = schemas.ComplianceSet(enabled=enabled, force_before=self.pc.pre_contact_force_n, force_after=after,
                                    damping=self.pc.compliance_damping, max_speed=self.pc.compliance_max_speed,
                                    torque_damping=self.pc.compliance_torque_damping if level else 0.0)
        reply = self.query(keys.ft_compliance(self.cid), req, schemas.ComplianceReply, "ft compliance")
        if not reply.accepted:
            raise self.StepFailed(f"ft refused compliance: {reply.reason}")

    def compliance_off_quietly(self) -> None:
        try:
            self.host.bus.query(keys.ft_compliance(self.cid), schemas.ComplianceSet(enabled=False),
                                schemas.ComplianceReply,
                                self.pc.service_timeout_s)
        except BusError:
            pass

    def payload(self, name: str, tare: bool) -> schemas.IdentifyReply:
        return self.query(keys.ft_payload(self.cid), schemas.PayloadSelect(payload=name, tare=tare),
                          schemas.IdentifyReply,
                          "ft payload", timeout=self.pc.service_timeout_s + 10.0)

    def io(self, signal: str, write: float | None = None) -> float:
        req = (schemas.IoRequest(signal=signal) if write is None
               else schemas.IoRequest(signal=signal, op="write", value=write))
        reply = self.query(keys.io_query(self.cid), req, schemas.IoReply, f"I/O {signal}")
        if not reply.ok:
            raise self.StepFailed(f"I/O {signal}: {reply.reason}")
        return reply.value

    def vacuum(self) -> list[float]:
        return [self.io(s) for s in self.cell.description.tool.pressure_inputs]

    def wait_vacuum(self, ok: Callable[[list[float]], bool], seconds: float) -> tuple[bool, list[float]]:
        end = time.monotonic() + seconds
        kpa = self.vacuum()
        while not ok(kpa) and time.monotonic() < end:
            self.sleep(0.1)
            kpa = self.vacuum()
        return ok(kpa), kpa

    def scene(self, update: schemas.SceneUpdate) -> schemas.SceneReply:
        reply = self.query(keys.motion_scene(self.cid), update, schemas.SceneReply, "motion scene")
        if not reply.accepted:
            raise self.StepFailed(f"motion refused the scene update: {reply.reason}")
        return reply

    # ---- what the panel's record holds ---------------------------------------------------------------

    def stored_pose(self, name: str) -> np.ndarray:
        if name not in self.context:
            raise self.StepFailed(f"no {name} stored for panel {self.step.panel}: rewind to localize")
        return np.asarray(self.context[name], dtype=float)

    def T_world_place(self) -> np.ndarray:
        """The nominal tool pose that places the panel in its nest."""
        assert self.jp is not None
        return (self.cell.nest(self.jp.nest).T_world_nest.matrix()
                @ self.cell.panel(self.jp.panel).T_panel_grasp.matrix())

    def panel_obstacle(self) -> str:
        assert self.host.job is not None
        return panel_obstacle_name(self.host.job.id, self.step.panel)

    def nests_here(self) -> list[str]:
        """The target nest and the nests whose tables overlap it in plan: a panel seated in one lies on the other's
        slab too (side by side, 2.286 m nests closer than their length), so motion's barriers leave both out."""
        assert self.jp is not None
        target = self.cell.nest(self.jp.nest)
        out = [target.name]
        for n in self.cell.description.nests:
            if n.name != target.name and n.kind == target.kind and _overlap_in_plan(target, n):
                out.append(n.name)
        return out

    def T_world_board_nominal(self, board: str) -> np.ndarray:
        """Where ``board`` is when the job's panels so far sit nominally in their nests: a board of the target nest,
        of the panel being placed (in its nest), or of the last panel placed before it that carries it."""
        assert self.jp is not None and self.host.job is not None
        nest = self.cell.nest(self.jp.nest)
        T_world_nest = nest.T_world_nest.matrix()
        carriers = [(T_world_nest, nest.boards), (T_world_nest, self.cell.panel(self.jp.panel).boards)]
        for prev in reversed(self.host.job.panels[: self.step.panel]):
            carriers.append((self.cell.nest(prev.nest).T_world_nest.matrix(), self.cell.panel(prev.panel).boards))
        for T_world_carrier, boards in carriers:
            for b in boards:
                if b.name == board:
                    return T_world_carrier @ b.T_carrier_board.matrix()
        raise self.StepFailed(f"board {board!r} is on neither {self.jp.nest}, panel {self.jp.panel} "
                              "nor a panel placed before")


def _overlap_in_plan(a: Any, b: Any) -> bool:
    """Two nests' rectangles overlap seen from above (separating axis test on their x/y axes)."""
    Ta, Tb = a.T_world_nest.matrix(), b.T_world_nest.matrix()
    d = Tb[:2, 3] - Ta[:2, 3]
    axes = [Ta[:2, 0], Ta[:2, 1], Tb[:2, 0], Tb[:2, 1]]
    half = [(Ta[:2, 0] * a.size[0] / 2, Ta[:2, 1] * a.size[1] / 2),
            (Tb[:2, 0] * b.size[0] / 2, Tb[:2, 1] * b.size[1] / 2)]
    for u in axes:
        u = u / np.linalg.norm(u)
        reach = sum(abs(float(u @ h)) for pair in half for h in pair)
        if abs(float(u @ d)) >= reach:
            return False
    return True


# ---- the steps -------------------------------------------------------------------------------------


def home(ctx: Context) -> None:
    """Home, out of the overhead camera's view. Between panels the robot is out of it already (retreated over an
    assembly nest): the next panel's localisation then goes first, and approach swings straight over."""
    last = ctx.index >= len(ctx.host.plan) - 1  # the job's last step: the robot ends at home
    if ctx.step.panel > 0 and not last and out_of_overhead_view(ctx):
        ctx.note("out of the overhead camera's view already: not going home first")
        return
    ctx.move_joints("home")


def out_of_overhead_view(ctx: Context, margin: float = OVERHEAD_VIEW_MARGIN_M) -> bool:
    """True when no joint origin, the tool nor a corner of the gripper's box is over the overhead camera's
    footprint at the pick-up nest's height, grown by ``margin`` [m]."""
    cam = ctx.cell.camera(CAMERA_LOCALISE)
    T_cam = cam.T_mount_camera.matrix()
    depth = T_cam[2, 3] - ctx.cell.nest("pickup").T_world_nest.matrix()[2, 3]
    half = np.array([cam.width / cam.fx, cam.height / cam.fy]) * depth / 2 + margin
    q = ctx.q()
    kin = ctx.cell.kinematics
    points = [kin.fk(q, f)[:3, 3] for f in ("link_2", "link_3", "link_4", "link_5", "link_6", "tool")]
    T_tool = kin.fk(q, "tool")
    bx, by = np.asarray(ctx.cell.description.tool.box_size[:2]) / 2
    points += [(T_tool @ [x, y, 0.0, 1.0])[:3] for x in (-bx, bx) for y in (-by, by)]
    off = np.abs(np.asarray(points)[:, :2] - T_cam[:2, 3])
    return bool(np.all(np.any(off > half, axis=1)))


def localize(ctx: Context) -> None:
    assert ctx.jp is not None
    req = schemas.LocaliseRequest(target="panel", name=ctx.jp.panel, camera=CAMERA_LOCALISE,
                                  frames=ctx.pc.localise_frames,
                                  timeout_s=ctx.pc.localise_timeout_s)
    reply = ctx.query(keys.vision_localise(ctx.cid), req, schemas.LocaliseReply, "vision localise",
                      timeout=ctx.pc.localise_timeout_s + ctx.pc.service_timeout_s)
    if not reply.found or reply.panel is None:
        raise ctx.StepFailed(f"panel {ctx.jp.panel} not found: {reply.reason or 'no pose'}")
    if reply.confidence < ctx.pc.localise_min_confidence:
        raise ctx.StepFailed(f"panel {ctx.jp.panel} localised with confidence {reply.confidence:.2f}, below "
                             f"{ctx.pc.localise_min_confidence:.2f}: not grasped ({reply.reason or 'no reason given'})")
    T_grasp = pose_matrix(reply.panel.T_world_grasp)
    ctx.context["T_world_grasp_seen"] = T_grasp.tolist()
    ctx.context["T_world_grasp"] = level(T_grasp, ctx.cell.nest("pickup").T_world_nest.matrix()).tolist()
    ctx.context["localise_confidence"] = reply.confidence


def approach(ctx: Context) -> None:
    T_above = raised(ctx.stored_pose("T_world_grasp"), ctx.pc.approach_height_m)
    if np.linalg.norm(ctx.T_world_tool()[:3, 3] - T_above[:3, 3]) > 0.5:
        ctx.move_joints("above_pickup")  # from afar, a joint move: a straight tool line from home is not the way
    ctx.move_tool(T_above, ctx.pc.tool_speed_scale, ["pickup"])
    reply = ctx.payload(ctx.pc.payload_gripper, tare=True)  # still and not touching: zero the sensor's bias for contact
    if not reply.ok:
        raise ctx.StepFailed(f"ft could not tare {ctx.pc.payload_gripper} before contact: {reply.reason}")


def press(ctx: Context, force: float, sources: list[str], ignore: list[str], until: Callable[[], bool] | None = None,
          what: str = "", timeout_s: float | None = None, level: bool = False) -> None:
    """ft's compliance through motion's servo mode until the push settles at ``force`` (and ``until``, if given).

    The servo goal and the law are left running on success: the next step works with the cups pressed (a Halt
    holds with the nest's barrier back on, which lifts the gripper out of its buffer). On an interruption or a
    failure the law is switched off (the pause or fault has halted motion). ``level``: the law also turns the
    tool about its x and y until the cups press alike (the pick-up, on a panel lying tilted)."""
    seq0 = ctx.host.compliance_seq
    ctx.compliance(True, after=force, level=level)
    try:
        kw = {"timeout_s": timeout_s} if timeout_s is not None else {}
        ctx.send(schemas.Servo(sources=sources, ignore_obstacles=ignore, goal_id=f"process-{ctx.step.name}-{ctx.index}",
                               **kw))

        def done() -> bool:
            # settled at this press's set point: a state of the law before (settled at its own set point) can still
            # be on the bus as this one starts (docs/design.md, Process)
            cs = ctx.host.compliance
            return bool(ctx.host.compliance_seq > seq0 and cs is not None and cs.settled
                        and abs(cs.set_point - force) <= 1e-6 and (until is None or until()))

        ctx.wait(done, what or f"push settled at {force:.0f} N", ctx.deadline - time.monotonic())
    except BaseException:
        ctx.compliance_off_quietly()
        raise
    cs = ctx.host.compliance
    ctx.context[f"{ctx.step.name}_force"] = cs.force if cs is not None else 0.0
    if ctx.record:
        ctx.record.setdefault("settled_force", {})[ctx.step.name] = round(cs.force, 1) if cs is not None else 0.0


def contact(ctx: Context) -> None:
    """Force-guarded descent: ft's compliance through motion's servo mode until the cups press with ~250 N."""
    ctx.guard(True)
    press(ctx, ctx.pc.contact_force_n, ["compliance"], ["pickup"], level=True)


def grip(ctx: Context) -> None:
    """Cups pressed (again, after a pause or restart), held still, vacuum on, every cup pair checked; one retry
    pressing harder (a panel lying tilted leaves the cups at one end short of their seal), else a fault.

    The law is switched off before the vacuum goes on: the robot holds the cups where they settled, so the moment
    the panel hangs on them (its weight on the sensor at once) moves nothing, and the cups are sealed with the
    settled press, which is what springs back onto the seated panel at the release. A re-run with the vacuum
    holding already (a resume after a fault or restart in this step) does not press again: with the panel on the
    cups the empty gripper's compensation reads its weight as a pull, and the law would push the panel into the
    pick-up nest with its weight on top of the set point."""
    out = ctx.cell.description.tool.vacuum_output
    kpa = [round(v, 1) for v in ctx.vacuum()]
    if kpa and min(kpa) >= ctx.pc.grip_kpa:
        ctx.record["grip_kpa"] = kpa
        ctx.note(f"the vacuum holds the panel already ({kpa} kPa): not pressed again")
        return
    if kpa and max(kpa) >= ctx.pc.release_kpa:  # a partial seal: let the panel go before pressing again
        ctx.io(out, write=0.0)
        ok, kpa = ctx.wait_vacuum(lambda v: max(v, default=0.0) < ctx.pc.release_kpa, ctx.pc.vacuum_wait_s)
        if not ok:
            raise ctx.StepFailed(f"grip: vacuum {kpa} kPa still above {ctx.pc.release_kpa:.0f} kPa "
                                 "after switching it off")
    for attempt, force in ((1, ctx.pc.contact_force_n), (2, ctx.pc.grip_retry_force_n)):
        ctx.record["grip_attempts"] = attempt
        press(ctx, force, ["compliance"], ["pickup"], level=True)
        ctx.compliance_off_quietly()  # hold where the cups settled (the servo goal stays, its twist falls to zero)
        ctx.io(out, write=1.0)
        ok, kpa = ctx.wait_vacuum(lambda v: bool(v) and min(v) >= ctx.pc.grip_kpa, ctx.pc.vacuum_wait_s)
        ctx.record["grip_kpa"] = [round(v, 1) for v in kpa]
        if ok:
            return
        ctx.note(f"grip attempt {attempt} at {force:.0f} N: vacuum {kpa} kPa below {ctx.pc.grip_kpa:.0f} kPa")
        ctx.io(out, write=0.0)
        ctx.sleep(0.3)
    raise ctx.StepFailed(f"grip failed: vacuum {kpa} kPa below {ctx.pc.grip_kpa:.0f} kPa after 2 attempts")


def lift(ctx: Context) -> None:
    """Attach the panel in motion's scene, lift it straight off, then compensate its load in ft."""
    assert ctx.jp is not None
    ctx.guard(False)  # the panel's weight is not compensated until the tare below
    # off already after grip's press (a no-op then); the move below replaces the servo goal
    ctx.compliance_off_quietly()
    ctx.scene(schemas.SceneUpdate(attach=ctx.jp.panel, T_tool_panel=held_panel_pose(ctx.cell.panel(ctx.jp.panel))))
    T_up = raised(ctx.stored_pose("T_world_grasp"), ctx.pc.lift_height_m)
    ctx.move_tool(T_up, ctx.pc.held_speed_scale, ["pickup"])
    held, reply, fallback = select_held_payload(ctx.pc, ctx.jp.panel, lambda name: ctx.payload(name, tare=True))
    if fallback is not None:
        ctx.note(f"payload {held}: {reply.reason}; tared {ctx.pc.payload_gripper} with the panel held"
                 + ("" if fallback.ok else f" (failed too: {fallback.reason})"))


def transport(ctx: Context) -> None:
    """Plan the default transport from where the tool is (skipping waypoints passed) and follow it."""
    assert ctx.jp is not None
    waypoints = default_transport(ctx.cell, ctx.stored_pose("T_world_grasp"), ctx.jp.nest, ctx.jp.panel)
    reachable = [T for T in waypoints if float(np.hypot(T[0, 3], T[1, 3])) <= ctx.pc.reach_m]
    if len(reachable) < len(waypoints):  # the default's turn point lies beyond the arm for a nest on the +x side
        left_out = len(waypoints) - len(reachable)
        ctx.note(f"transport: {left_out} default waypoint(s) beyond {ctx.pc.reach_m} m of the base left out")
        waypoints = reachable
    p_now = ctx.T_world_tool()[:3, 3]
    dist = [float(np.linalg.norm(T[:3, 3] - p_now)) for T in waypoints]
    first = int(np.argmin(dist))
    if dist[first] < 0.05 and first < len(waypoints) - 1:
        first += 1  # already there
    todo = waypoints[first:]
    req = schemas.PlanRequest(waypoints=[pose_msg(T) for T in todo], speed_scale=ctx.pc.transport_speed_scale)
    plan = ctx.query(keys.motion_plan(ctx.cid), req, schemas.PlanReply, "motion plan", timeout=PLAN_TIMEOUT_S)
    if not plan.feasible or not plan.path_id:
        raise ctx.StepFailed(f"transport not feasible: {plan.reason}")
    ctx.context["transport"] = {"duration": plan.duration, "min_clearance": plan.min_clearance,
                                "waypoints": len(todo)}
    timeout = plan.duration / ctx.pc.transport_speed_scale + ctx.pc.transport_margin_s
    ctx.move(schemas.FollowPath(path_id=plan.path_id), timeout=timeout)


def pre_place(ctx: Context) -> None:
    assert ctx.jp is not None
    ctx.move_tool(raised(ctx.T_world_place(), ctx.pc.pre_place_height_m), ctx.pc.held_speed_scale, ctx.nests_here())


def _moving_board(ctx: Context) -> str:
    """The held panel's board the gripper camera looks at: the one nearest its optical axis (the 4x4 by the edge)."""
    assert ctx.jp is not None
    spec = ctx.cell.panel(ctx.jp.panel)
    if not spec.boards:
        return ""
    T_tool_panel = np.linalg.inv(spec.T_panel_grasp.matrix())
    axis = ctx.cell.camera(CAMERA_PBVS).T_mount_camera.matrix()[:2, 3]

    def off_axis(b: Any) -> float:
        w = b.cols * b.marker_length + (b.cols - 1) * b.gap
        h = b.rows * b.marker_length + (b.rows - 1) * b.gap
        centre = T_tool_panel @ b.T_carrier_board.matrix() @ [w / 2, h / 2, 0.0, 1.0]
        return float(np.linalg.norm(centre[:2] - axis))

    return min(spec.boards, key=off_axis).name


def pbvs_desired(ctx: Context, moving: str, reference: str) -> np.ndarray:
    """T_ref_moving with the panel in its nest and the reference where the description puts it (nominal geometry)."""
    return np.linalg.inv(ctx.T_world_board_nominal(reference)) @ ctx.T_world_board_nominal(moving)


def start_pbvs(ctx: Context, moving: str, reference: str) -> bool:
    """Vision tracks ``moving`` in ``reference`` and publishes the 'pbvs' twist; the pair is taught from the cell's
    geometry first when vision has none. False (and a note) when it does not."""
    track = schemas.PbvsTrack(moving=moving, reference=reference, camera=CAMERA_PBVS, gain=ctx.pc.pbvs_gain,
                              axes=list(PBVS_AXES))
    reply = ctx.query(keys.pbvs_track(ctx.cid), track, schemas.PbvsReply, "vision pbvs track")
    if not reply.accepted:
        T = pbvs_desired(ctx, moving, reference)
        teach = schemas.PbvsTeach(moving=moving, reference=reference, camera=CAMERA_PBVS,
                                  desired=pose_msg(T, moving, reference))
        taught = ctx.query(keys.pbvs_teach(ctx.cid), teach, schemas.PbvsReply, "vision pbvs teach")
        if not taught.accepted:
            ctx.note(f"PBVS {moving} -> {reference} not tracked: {reply.reason}; teaching from the geometry: "
                     f"{taught.reason}")
            return False
        ctx.note(f"PBVS {moving} -> {reference} taught from the cell's geometry")
        reply = ctx.query(keys.pbvs_track(ctx.cid), track, schemas.PbvsReply, "vision pbvs track")
        if not reply.accepted:
            ctx.note(f"PBVS {moving} -> {reference} not tracked: {reply.reason}")
            return False
    return True


def place(ctx: Context) -> None:
    """Seat the panel: compliance (150 N, then 200 N after contact) pushes along the nest's normal, PBVS aligns
    the held panel's board to the reference in x, y and about z, until seated and aligned."""
    assert ctx.jp is not None
    sources = ["compliance"]
    moving, reference = _moving_board(ctx), ctx.jp.reference
    tracking = False
    seq0 = ctx.host.pbvs.frame_seq if ctx.host.pbvs is not None else 0
    if reference and moving:
        if ctx.pc.pbvs_gain > 0:
            tracking = start_pbvs(ctx, moving, reference)
            if tracking:
                sources.append("pbvs")
        else:
            ctx.note("PBVS off: process.pbvs_gain is 0")
    ctx.guard(True)

    def fresh() -> schemas.PbvsError | None:
        err = ctx.host.pbvs
        if err is None or err.moving != moving or err.reference != reference or err.frame_seq <= seq0 or not err.valid:
            return None
        return err

    seen = {"at": ctx.host.robot_time(), "seq": seq0}  # robot time when the last new valid frame came (or the start)

    def aligned() -> bool:
        if "pbvs" not in sources:
            return True
        err = fresh()
        if err is not None and err.frame_seq != seen["seq"]:
            seen["at"], seen["seq"] = ctx.host.robot_time(), err.frame_seq
        if err is None or ctx.host.robot_time() - seen["at"] > PBVS_STALE_S:
            if ctx.host.robot_time() - seen["at"] > PBVS_STALE_S:  # a lost camera or board: fail, do not wait it out
                last = ctx.host.pbvs
                why = last.reason if last is not None and not last.valid and last.reason else "no frame"
                raise ctx.StepFailed(f"PBVS: no new valid frame of {moving} in {reference} from the {CAMERA_PBVS} "
                                     f"camera for {PBVS_STALE_S:.0f} s ({why}); not aligned")
            return False
        e_p, e_r = np.asarray(err.translation_error), np.asarray(err.rotation_error)
        return bool(np.linalg.norm(e_p[:2]) <= ctx.pc.pbvs_tolerance_m and abs(e_r[2]) <= PBVS_ROTATION_TOLERANCE_RAD)

    press(ctx, ctx.pc.place_force_n, sources, ctx.nests_here(), aligned,
          "panel seated" + (f" and aligned to {reference}" if "pbvs" in sources else ""),
          timeout_s=PBVS_SERVO_TIMEOUT_S if "pbvs" in sources else None)
    if ctx.pc.place_dwell_s > 0:  # seated and aligned: the press runs on to its set point before the release
        until = ctx.host.robot_time() + ctx.pc.place_dwell_s
        ctx.wait(lambda: ctx.host.robot_time() >= until, "the dwell", ctx.pc.place_dwell_s + ctx.pc.service_timeout_s)
    err = fresh()
    if tracking and err is not None:
        ctx.record["placement_error"] = [round(float(x), 6) for x in err.translation_error]
        ctx.record["rotation_error"] = [round(float(x), 6) for x in err.rotation_error]
        ctx.context["pbvs_final"] = {"frame_seq": err.frame_seq, "stamp": err.stamp}


def release(ctx: Context) -> None:
    """Ease the press, vacuum off and checked; the placed panel becomes an obstacle; the gripper holds nothing.

    The vacuum's pull balances the cups' own compression while they hold: once it is gone that compression
    pushes on the seated panel too, so the press is eased to a light touch first, and compliance keeps running
    while the cups let go (the panel's weight, no longer on them, reads as a push and backs them off)."""
    assert ctx.jp is not None
    spec = ctx.cell.panel(ctx.jp.panel)
    if max(ctx.vacuum(), default=0.0) >= ctx.pc.release_kpa:
        press(ctx, ctx.pc.release_force_n, ["compliance"], ctx.nests_here())
        T_world_panel = ctx.T_world_tool() @ np.linalg.inv(spec.T_panel_grasp.matrix())  # seated, before the cups move
        ctx.context["T_world_panel_seated"] = T_world_panel.tolist()
        ctx.guard(False)  # the compensation is off by the panel's weight once the cups let go
        ctx.io(ctx.cell.description.tool.vacuum_output, write=0.0)
        ok, kpa = ctx.wait_vacuum(lambda v: max(v, default=0.0) < ctx.pc.release_kpa, ctx.pc.vacuum_wait_s)
        ctx.record["release_kpa"] = [round(v, 1) for v in kpa]
        if not ok:
            ctx.compliance_off_quietly()
            raise ctx.StepFailed(f"release failed: vacuum {kpa} kPa still above {ctx.pc.release_kpa:.0f} kPa")
        reply = ctx.payload(ctx.pc.payload_gripper, tare=False)
    else:
        # re-run after the vacuum went off (a resume, a restart): the panel lies in the nest, the cups may still
        # touch it; with the empty gripper's load back in, compliance settles them on a light touch first
        ctx.note("the vacuum is off already: the panel lies in the nest; backing the cups off")
        ctx.guard(False)
        reply = ctx.payload(ctx.pc.payload_gripper, tare=False)
        press(ctx, ctx.pc.release_force_n, ["compliance"], ctx.nests_here())
        seated = ctx.context.get("T_world_panel_seated")
        T_world_panel = (np.asarray(seated) if seated is not None
                         else ctx.T_world_tool() @ np.linalg.inv(spec.T_panel_grasp.matrix()))
    # let go, the cups spring back onto the panel with what they were pressed with at the grip: compliance backs
    # them off to the light touch before it stops, so the retreat does not start from that push. The held
    # payload's compensation (tared with the panel on the cups) would read the panel's missing weight as a
    # push: the empty gripper's saved load went back in first (above).
    if not reply.ok:
        ctx.note(f"payload {ctx.pc.payload_gripper}: {reply.reason}")
    seq0, light = ctx.host.compliance_seq, 2.0 * ctx.pc.release_force_n

    def backed_off() -> bool:
        cs = ctx.host.compliance
        return bool(ctx.host.compliance_seq > seq0 and cs is not None and cs.force <= light)

    try:
        ctx.wait(backed_off, f"cups backed off to {light:.0f} N", RELEASE_BACK_OFF_S)
    except ctx.StepFailed:
        cs = ctx.host.compliance
        push = cs.force if cs is not None else float("nan")
        ctx.note(f"release: the cups still push {push:.0f} N after {RELEASE_BACK_OFF_S:.0f} s; retreating")
    finally:
        ctx.compliance_off_quietly()
    ctx.context["T_world_panel_placed"] = T_world_panel.tolist()
    obstacle = placed_panel_obstacle(ctx.panel_obstacle(), spec, T_world_panel)
    ctx.scene(schemas.SceneUpdate(add=[obstacle], attach="-"))
    try:
        ctx.host.bus.query(keys.pbvs_track(ctx.cid), schemas.PbvsTrack(), schemas.PbvsReply, ctx.pc.service_timeout_s)
    except BusError:
        pass


def retreat(ctx: Context) -> None:
    assert ctx.jp is not None
    T_placed = np.asarray(ctx.context.get("T_world_panel_placed", ctx.T_world_place().tolist()))
    T_up = raised(T_placed @ ctx.cell.panel(ctx.jp.panel).T_panel_grasp.matrix(), ctx.pc.retreat_height_m)
    ctx.move_tool(T_up, ctx.pc.tool_speed_scale, [*ctx.nests_here(), ctx.panel_obstacle()])
    reply = ctx.payload(ctx.pc.payload_gripper, tare=True)
    if not reply.ok:
        ctx.note(f"payload {ctx.pc.payload_gripper}: {reply.reason}")


STEP_FUNCTIONS: dict[str, Callable[[Context], None]] = {
    "home": home, "localize": localize, "approach": approach, "contact": contact, "grip": grip, "lift": lift,
    "transport": transport, "pre_place": pre_place, "place": place, "release": release, "retreat": retreat,
}


def run_step(ctx: Context) -> None:
    if ctx.step.joint_pose:  # the skeleton's plain joint moves
        ctx.move(schemas.MoveJoints(target=ctx.cell.joint_pose(ctx.step.joint_pose).tolist(),
                                    speed_scale=ctx.host.config.motion.speed_scale))
        return
    STEP_FUNCTIONS[ctx.step.name](ctx)
