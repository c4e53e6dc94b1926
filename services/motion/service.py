"""motion: for every robot state, the next joint command of the active mode, through the safe QP.

Every robot state (250 Hz) runs one cycle: the active mode (hold, trajectory, path, jog, servo)
says what it wants (a joint velocity or a tool twist), :class:`SafeController` solves the QP of
seed eq. (1)–(2) for the joint velocity that does it best without crossing a constraint (joint
range, speed, acceleration, clearance to every obstacle, singularity), and the integrated command
is published at once on ``robot/command`` tagged with the state it answers.

Goals are queries on ``motion/goal``; progress is published on ``motion/status``. Operator and
servo inputs arrive on ``motion/teleop``, ``motion/speed`` and ``motion/servo/<source>``. A
protective stop from any service halts within the cycle; a QP that fails halts with its reason.
Paths are planned on ``motion/plan`` (faster than real time, by the same controller, in a process
of its own: :mod:`services.motion.planning`) and the collision scene changed on ``motion/scene``.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import sys
import threading
import time
import uuid
from collections import OrderedDict, deque
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import schemas
from schemas import keys
from services.common.bus import Bus, BusError
from services.common.config import CellConfig
from services.common.frames import pose_to_matrix
from services.common.loop import RateMeter
from services.common.realtime import RealtimeThreads
from services.common.service import Health
from services.motion import modes
from services.motion.collision import CollisionError
from services.motion.control import QpError
from services.motion.controller import SafeController, Step
from services.motion.planner import PlanningError
from services.motion.planning import Planning, PlanningProcess, apply_scene
from services.motion.timing import PathTiming, TimingError, joint_move

log = logging.getLogger("motion")

ARM_RETRY_S = 0.2  # at most this often an arm request [s]
ARM_TIMEOUT_S = 0.5
PATHS_KEPT = 16  # planned paths remembered for FollowPath
SCENE_REPEAT_S = 2.0  # the scene state is published again this often, changed or not [s]
TIMING_MARGIN = 0.95  # trajectories are timed within this fraction of the limits the QP enforces
MODE_DAMPING_MAX = 0.2  # an identified mode more damped than this is not a panel's (a few %)
MODE_BAND = (0.67, 1.5)  # an identified mode this far from the held panel's configured one at most (ratio)
STILL_RAD_S = 1e-6  # a hold commanding less than this is at rest: its QP's answer is zero, not solved [rad/s]
CYCLES_KEPT = 2500  # control-step compute times kept for the health figures (10 s)
SLOW_CYCLE_S = 0.01  # a control step longer than this is logged with what it was doing [s]


class MotionController:
    """The per-state control step and the goal book-keeping (no I/O: the bus is wired in main)."""

    def __init__(self, config: CellConfig, planner: Planning | PlanningProcess | None = None) -> None:
        cell = config.cell()
        self.cell = cell
        kin = cell.kinematics
        mc = config.motion
        self.config = config
        self.dt = config.description.robot.egm_cycle_s
        self.q_lower, self.q_upper = kin.q_lower, kin.q_upper
        self.safe = SafeController(cell, mc, self.dt, distance_full_every=mc.distance_full_every)
        self.v_max, self.a_max = kin.v_max, self.safe.a_max  # the QP's bounds (the drives keep a margin)
        self.j_max = cell.jerk_limits
        self.planner = planner if planner is not None else Planning(config)
        self.plan_lock = threading.Lock()  # the planner (its own collision model) plans one request at a time
        self.inputs = modes.Inputs()
        self.eps = (mc.eps_r, mc.eps_p)
        self.jog_speeds = modes.JogSpeeds(self.v_max * 0.25, mc.jog_linear_speed, mc.jog_angular_speed)
        self.lock = threading.Lock()
        self.active: modes.Mode = modes.Hold()
        self.q_cmd: np.ndarray | None = None  # last commanded position and velocity
        self.v_cmd = np.zeros(6)
        self.last_stamp: float | None = None  # robot time of the state the last command answered [s]
        self.status = schemas.MotionStatus(stamp=0.0, goal_id="", state=schemas.GoalState.IDLE, mode="hold")
        self.goal_active = False
        self.last_state: schemas.JointState | None = None
        self.last_state_at = -np.inf  # wall clock [s]
        self.rate = RateMeter()
        self.status_changed = threading.Event()
        self.state_timeout = mc.state_timeout_s
        self.arm_wanted: schemas.ArmRequest | None = None  # set while the gateway holds
        self.arms = 0
        self.finished: list[schemas.MotionStatus] = []  # ended goals' last status, until published
        self.stop_pending: schemas.ProtectiveStop | None = None
        self.stops = 0
        # safety sources' speed caps (schemas.SpeedLimit), replaced whole on a change: the loop reads one reference
        self.caps: dict[str, schemas.SpeedLimit] = {}
        self.cap: tuple[float, str] = (1.0, "")  # the smallest cap and its source
        self.qp_failures = 0
        self.paths: OrderedDict[str, tuple[PathTiming, frozenset[str]]] = OrderedDict()
        # what the bus added to the collision model, published for the 3D views (SceneState)
        self.scene_objects: dict[str, schemas.SceneObject] = {}
        self.T_tool_panel: schemas.Pose | None = None
        self.scene_now = schemas.SceneState(stamp=0.0)
        self.cycle_s = 0.0  # compute time of the last cycle [s]
        self.cycles: deque[float] = deque(maxlen=CYCLES_KEPT)
        self.coast_cycles = config.egm.coast_cycles  # the gateway goes on along a command for this many missed states
        self.restarts_at_rest = 0  # commands restarted from a target the gateway sent again (JointState.repeated)
        self.still_from: float | None = None  # the stand-still (JointState.still_since) restarted from last
        self.chain = 0  # the stream the commands belong to (JointCommand.chain): the state its last restart began at

    @property
    def mode(self) -> str:
        return self.active.name

    # ---- goals (query threads) ----------------------------------------------------------------

    def accept(self, goal: schemas.MotionGoal) -> schemas.GoalReply:
        goal_id = goal.goal_id or uuid.uuid4().hex[:12]
        with self.lock:
            if self.q_cmd is None or time.monotonic() - self.last_state_at > self.state_timeout:
                return schemas.GoalReply(accepted=False, goal_id=goal_id,
                                         reason="no robot state: is the EGM session up?")
            if self.last_state is not None and not self.last_state.armed:
                reason = f"the gateway holds the robot ({self.last_state.hold_reason}); motion is re-arming it, retry"
                return schemas.GoalReply(accepted=False, goal_id=goal_id, reason=reason)
            q0, v0 = self.q_cmd.copy(), self.v_cmd.copy()
        try:
            mode = self._mode_for(goal, q0, v0)
        except (TimingError, PlanningError, ValueError) as exc:
            return schemas.GoalReply(accepted=False, goal_id=goal_id, reason=str(exc))
        with self.lock:
            if self.goal_active and self.status.goal_id != goal_id:
                self._end(schemas.GoalState.ABORTED, f"preempted by goal {goal_id}")
            self.active = mode
            self.goal_active = True
            self.status = schemas.MotionStatus(stamp=self.status.stamp, goal_id=goal_id, state=schemas.GoalState.ACTIVE,
                                               mode=mode.name)
            self.status_changed.set()
        duration = float(getattr(getattr(mode, "traj", None), "duration", 0.0))
        log.info("goal %s accepted: %s (%s), %.2f s", goal_id, type(goal).__name__, mode.name, duration)
        return schemas.GoalReply(accepted=True, goal_id=goal_id, duration=duration)

    def _mode_for(self, goal: schemas.MotionGoal, q0: np.ndarray, v0: np.ndarray) -> modes.Mode:
        mc = self.config.motion
        if isinstance(goal, schemas.Halt):
            return modes.Hold(ignore=self.active.ignore | frozenset(goal.ignore_obstacles))
        if isinstance(goal, schemas.MoveJoints):
            target = _finite(goal.target, "target")
            outside = np.flatnonzero((target < self.q_lower) | (target > self.q_upper))
            if outside.size:
                j = int(outside[0])
                raise ValueError(f"joint {j + 1} target {np.degrees(target[j]):.2f} deg is outside "
                                 f"[{np.degrees(self.q_lower[j]):.1f}, {np.degrees(self.q_upper[j]):.1f}] deg")
            s = goal.speed_scale * TIMING_MARGIN
            traj = joint_move(q0, v0, np.zeros(6), target, self.v_max * s, self.a_max * s, self.j_max * s)
            return modes.FollowJoints(traj, goal.tolerance, mc.settle_timeout_s, self.a_max,
                                      ignore=frozenset(goal.ignore_obstacles))
        if isinstance(goal, schemas.Jog):
            _finite(goal.pivot, "pivot")
            return modes.Jog(goal, self.inputs, self.jog_speeds, mc.deadman_s, self.eps)
        if isinstance(goal, schemas.Servo):
            return modes.Servo(goal, self.inputs, mc.servo_speed_scale, self.eps, frozenset(goal.ignore_obstacles))
        if isinstance(goal, schemas.MoveTool):
            T_target = pose_to_matrix(_finite(goal.target.p, "target position"),
                                      _finite(goal.target.q, "target quaternion"))
            s = goal.speed_scale * TIMING_MARGIN
            with self.plan_lock:  # holding a panel, the line is ZVD-shaped at its mode, as planned paths are
                line = self.planner.line(q0, T_target, frozenset(goal.ignore_obstacles), goal.tolerance,
                                         (self.v_max * s, self.a_max * s, self.j_max * s))
            tol = goal.tolerance * 2.0  # [m] → joint tolerance ~ tool error / 0.5 m lever
            return modes.FollowJoints(line, tol, mc.settle_timeout_s, self.a_max,
                                      ignore=frozenset(goal.ignore_obstacles), name="move_tool")
        if isinstance(goal, schemas.FollowPath):
            with self.lock:
                entry = self.paths.get(goal.path_id)
            if entry is None:
                raise ValueError(f"no planned path {goal.path_id!r}; plan one on motion/plan first")
            planned, ignore = entry
            start_error = float(np.max(np.abs(planned.q_path[0] - q0)))
            if start_error > 0.01:
                raise ValueError(f"path {goal.path_id} starts {np.degrees(start_error):.1f} deg from where the robot"
                                 " is; re-plan")
            return modes.FollowJoints(planned, 1e-3, mc.settle_timeout_s, self.a_max, speed_scale=goal.speed_scale,
                                      shared=goal.shared, inputs=self.inputs, deadman_s=mc.deadman_s,
                                      ignore=ignore | frozenset(goal.ignore_obstacles), name="path")
        raise ValueError(f"unknown goal {type(goal).__name__}")

    def _end(self, state: schemas.GoalState, reason: str = "", **kw: float) -> None:
        """End or change the current goal's status; an ended status is always published."""
        self.status = schemas.MotionStatus(
            stamp=self.status.stamp, goal_id=self.status.goal_id, state=state, mode=self.active.name, reason=reason,
            progress=kw.get("progress", self.status.progress), error=kw.get("error", self.status.error),
            min_clearance=self.status.min_clearance, clearance_pair=self.status.clearance_pair,
            speed_scale=self.status.speed_scale, limit=self.status.limit,
        )
        if state != schemas.GoalState.ACTIVE:
            self.finished.append(self.status)
            self.goal_active = False
        self.status_changed.set()
        if reason:
            log.warning("goal %s %s: %s", self.status.goal_id, state.value, reason)

    def _halt(self, reason: str) -> None:
        """Hold from this cycle on; a goal in progress is aborted with the reason."""
        if self.goal_active:
            self._end(schemas.GoalState.ABORTED, reason)
        self.active = modes.Hold(ignore=self.active.ignore)

    # ---- inputs (bus threads) -----------------------------------------------------------------

    def protective_stop(self, stop: schemas.ProtectiveStop) -> None:
        with self.lock:
            self.stop_pending = stop
            self.stops += 1
        log.warning("protective stop from %s: %s", stop.source, stop.reason)

    def on_limit(self, limit: schemas.SpeedLimit) -> None:
        """A safety source caps every mode's speed (scale 1 lifts its cap); the smallest cap applies."""
        with self.lock:
            before = self.caps.get(limit.source)
            caps = {k: v for k, v in self.caps.items() if k != limit.source}
            if limit.scale < 1.0:
                caps[limit.source] = limit
            low = min(caps.values(), key=lambda c: c.scale, default=None)
            self.caps, self.cap = caps, (low.scale, low.source) if low is not None else (1.0, "")
        if (before.scale if before else 1.0) != limit.scale:
            log.warning("speed cap from %s: %.2f (%s)", limit.source, limit.scale, limit.reason or "no reason given")

    def on_mode(self, mode: schemas.VibrationMode) -> None:
        """ft identified the held panel's mode: shape the next plans for it (a confident estimate, of a panel held,
        plausible for that panel; each grasp starts again from the panel's configured mode, see :meth:`scene`).

        A fit of something else shapes for nothing: in a job ft published 1.97 Hz at damping 0.85 while no panel
        was held, and the next panel's transport, ZVD-shaped for that, left 9 mm of swing instead of 0.05 mm.
        """
        panel = self.safe.collision.attached_panel
        if not panel or mode.confidence < 0.5 or not 0.0 <= mode.damping <= MODE_DAMPING_MAX:
            log.debug("vibration mode %.3f Hz, damping %.3f not taken (panel %r)", mode.frequency_hz, mode.damping,
                      panel)
            return
        nominal = self.cell.panel(panel).mode_hz or self.config.motion.mode_hz
        if nominal and not MODE_BAND[0] <= mode.frequency_hz / nominal <= MODE_BAND[1]:
            log.debug("vibration mode %.3f Hz not taken: %s's is %.2f Hz", mode.frequency_hz, panel, nominal)
            return
        self.planner.set_mode(mode.frequency_hz, mode.damping)  # never waits behind a plan

    def plan(self, request: schemas.PlanRequest) -> schemas.PlanReply:
        with self.lock:
            q_now = None if self.q_cmd is None else self.q_cmd.copy()
        start = np.asarray(request.start, dtype=float) if request.start else q_now
        if start is None:
            return schemas.PlanReply(feasible=False, reason="no robot state and no start configuration given")
        with self.plan_lock:
            reply, timing = self.planner.plan(request, start)
        if timing is not None:
            with self.lock:
                self.paths[reply.path_id] = (timing, frozenset())
                while len(self.paths) > PATHS_KEPT:
                    self.paths.popitem(last=False)
        return reply

    def scene(self, update: schemas.SceneUpdate) -> schemas.SceneReply:
        with self.plan_lock:
            try:
                self.planner.scene(update)  # checked and applied there first: a refusal changes nothing here
                with self.lock:
                    apply_scene(self.safe.collision, update)
            except (CollisionError, ValueError, PlanningError) as exc:
                return schemas.SceneReply(accepted=False, reason=str(exc),
                                          obstacles=sorted(self.safe.collision.obstacles),
                                          attached=self.safe.collision.attached_panel)
            for name in update.remove:
                self.scene_objects.pop(name, None)
            self.scene_objects.update((obj.name, obj) for obj in update.add)
            if update.attach == "-":
                self.T_tool_panel = None
            elif update.attach:
                self.T_tool_panel = update.T_tool_panel
            self.scene_now = schemas.SceneState(stamp=time.monotonic(), obstacles=list(self.scene_objects.values()),
                                                attached=self.safe.collision.attached_panel,
                                                T_tool_panel=self.T_tool_panel)
            return schemas.SceneReply(accepted=True, obstacles=sorted(self.safe.collision.obstacles),
                                      attached=self.safe.collision.attached_panel)

    # ---- the control step (robot state thread) ------------------------------------------------

    def step(self, js: schemas.JointState) -> schemas.JointCommand:
        """The command answering robot state ``js``."""
        t_start = time.perf_counter()
        q_meas = np.asarray(js.position, dtype=float)
        now = time.monotonic()
        with self.lock:
            self.rate.tick()
            gap = now - self.last_state_at
            if self.q_cmd is None or gap > self.state_timeout:
                # first state, or back after a loss: never resume a motion whose time ran on
                if self.active.name != "hold" or self.goal_active:
                    self._halt(f"robot state lost for {gap:.2f} s")
                self.q_cmd, self.v_cmd = q_meas.copy(), np.zeros(6)
                self.last_stamp = None
            self.last_state, self.last_state_at = js, now
            if not js.armed:
                # The gateway holds the robot: nothing we command moves it until we re-arm, from
                # where the robot is. A goal in progress is over.
                if self.goal_active or self.active.name != "hold":
                    self._halt(f"gateway holds the robot: {js.hold_reason}")
                self.q_cmd, self.v_cmd = q_meas.copy(), np.zeros(6)
                self.last_stamp = None
                self.arm_wanted = schemas.ArmRequest(stamp=js.stamp, state_seq=js.seq, position=q_meas.tolist())
                self.status_changed.set()
                return self._command(js)
            if self.stop_pending is not None:
                stop, self.stop_pending = self.stop_pending, None
                self._halt(f"protective stop ({stop.source}): {stop.reason}")
            # integrate over the robot time since the last state: the gateway checks the commands'
            # speed and acceleration on that clock, so a state motion missed must not show as a jerk
            prev = self.last_stamp
            self.last_stamp = js.stamp
            dt = self.dt if prev is None else js.stamp - prev
            if js.repeated and len(js.sent_position) == 6 and prev is not None and js.still_since != self.still_from:
                # the gateway answered the packet before late, with the target before it again: the robot was
                # told to stand there, so go on from there at rest over the time it stood (never jump to where
                # our clock ran on); the gateway checks this command against that stand-still, and while it stands
                # takes only a command of a stream restarted from it (restart_of). Once per stand-still: the states
                # after it that still say so were answered before the restart could reach the gateway
                self.still_from, self.chain = js.still_since, js.seq
                still = js.stamp - js.still_since
                self.q_cmd, self.v_cmd = np.asarray(js.sent_position, dtype=float), np.zeros(6)
                dt = still if 0.0 < still <= self.state_timeout else self.dt
                self.restarts_at_rest += 1
            elif dt > 1.5 * self.dt and round(dt / self.dt) - 1 <= self.coast_cycles:
                # the states missed were answered with our last command's continuation at its speed (the gateway's
                # coast): go on from where that left the stream, and this step's speed for the last cycle only
                self.q_cmd = self.q_cmd + self.v_cmd * (dt - self.dt)
                dt = self.dt
            if dt <= 0:
                return self._command(js)  # the same (or an older) state again: the same command
            # no cap on dt: the gateway divides by the same robot time, and a gap longer than
            # state_timeout has already reset the command above
            self.status.stamp = js.stamp
            step = self._solve(js, dt)
            self.q_cmd = self.q_cmd + step.dq * dt
            self.v_cmd = step.dq
            self._report(step, q_meas, js.stamp, dt)
            self.cycle_s = time.perf_counter() - t_start
            self.cycles.append(self.cycle_s)
            if self.cycle_s > SLOW_CYCLE_S:
                log.warning("control step took %.1f ms (mode %s, %s, clearance %.3f m to %s)", self.cycle_s * 1e3,
                            self.active.name, step.binding or "nothing binding", step.clearance, step.clearance_pair)
            return self._command(js)

    def _solve(self, js: schemas.JointState, dt: float) -> Step:
        assert self.q_cmd is not None
        if isinstance(self.active, modes.Hold) and float(np.max(np.abs(self.v_cmd))) < STILL_RAD_S:
            # a hold at rest stays at rest: zero is feasible for every row (a hold asks no escape) and optimal
            return Step(np.zeros(6), 1.0, "", float("nan"), "")
        try:
            ctx = self.safe.context(self.q_cmd, self.v_cmd, self.active.ignore, dt)
            want = self.active.want(ctx, js.stamp)
            return self.safe.solve(ctx, want.task, want.speed_scale * self.cap[0], want.escape)
        except QpError as exc:
            self.qp_failures += 1
            reason = f"safe controller failed ({exc.status}) in mode {self.active.name}; halting"
            if not self.goal_active:
                log.error(reason)
            self._halt(reason)
            return Step(self.safe.stop_step(self.v_cmd, dt), 0.0, "QP failure", float("nan"), "")

    def _report(self, step: Step, q_meas: np.ndarray, stamp: float, dt: float) -> None:
        out = self.active.advance(step, q_meas, stamp, dt)
        st = self.status
        if np.isfinite(step.clearance):
            st.min_clearance, st.clearance_pair = step.clearance, step.clearance_pair
        st.speed_scale, st.limit = step.alpha, step.binding
        if step.binding.endswith("speed limit") and self.cap[1]:
            st.limit = f"{step.binding} ({self.cap[1]} cap {self.cap[0]:.2f})"
        if not self.goal_active:
            return
        st.progress, st.error = out.progress, out.error
        if out.state != schemas.GoalState.ACTIVE:
            self._end(out.state, out.reason, progress=out.progress, error=out.error)
            if out.state == schemas.GoalState.SUCCEEDED:
                log.info("goal %s succeeded, error %.2e", st.goal_id, out.error)
            if not isinstance(self.active, modes.Hold):
                self.active = modes.Hold(ignore=self.active.ignore)

    def _command(self, js: schemas.JointState) -> schemas.JointCommand:
        assert self.q_cmd is not None
        restart_of = self.still_from if self.chain and self.still_from is not None else 0.0
        return schemas.JointCommand(stamp=js.stamp, state_seq=js.seq, position=self.q_cmd.tolist(),
                                    velocity=self.v_cmd.tolist(), source=self.active.name, restart_of=restart_of,
                                    chain=self.chain)

    def rearm(self, bus: Bus, request: schemas.ArmRequest) -> None:
        """Ask the gateway to forward our commands again, from the measured position."""
        try:
            reply = bus.query(keys.egm_arm(self.config.cell_id), request, schemas.ArmReply, ARM_TIMEOUT_S)
        except BusError as exc:
            log.warning("could not arm the gateway: %s", exc)
            return
        if reply.armed:
            self.arms += 1
            log.info("gateway armed from packet %d", request.state_seq)
        else:
            log.info("gateway did not arm: %s", reply.reason)

    def check_state_lost(self) -> None:
        """Abort an active goal when robot state stops arriving (called periodically)."""
        with self.lock:
            moving = self.goal_active or self.active.name != "hold"
            if moving and time.monotonic() - self.last_state_at > self.state_timeout:
                self._halt("robot state lost")


def _finite(values, name: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} is not finite")
    return a


def main(config: CellConfig, stop: threading.Event) -> None:
    # the robot-state callback must not wait out the default 5 ms GIL switch interval behind a
    # status, health or planning thread: hand the GIL over every 0.5 ms
    sys.setswitchinterval(5e-4)
    planner = PlanningProcess(config)  # before any real-time thread: the child starts as an ordinary process
    ctl = MotionController(config, planner)
    # the models built above stay for the process's life: out of the collector's reach, so a full collection
    # (tens of milliseconds over them) never runs inside a control step
    gc.collect()
    gc.freeze()
    cid = config.cell_id
    realtime = RealtimeThreads(config.motion.realtime, "motion")
    with (Bus(config, "motion") as bus, ThreadPoolExecutor(2, "goal") as goals, ThreadPoolExecutor(1, "plan") as plans,
          contextlib.closing(planner)):
        cmd_pub = bus.publisher(keys.robot_command(cid), express=True)
        status_pub = bus.publisher(keys.motion_status(cid))
        # the control step runs on Zenoh's receiving thread: no hand-over to another thread on the 4 ms loop
        bus.subscribe(keys.robot_state(cid), schemas.JointState, lambda js: cmd_pub.put(ctl.step(js)), direct=True)
        bus.subscribe(keys.protective_stop_all(cid), schemas.ProtectiveStop, ctl.protective_stop)
        bus.subscribe(keys.motion_teleop(cid), schemas.TeleopInput, ctl.inputs.put_teleop)
        bus.subscribe(keys.motion_speed(cid), schemas.SpeedOverride, ctl.inputs.put_speed)
        bus.subscribe(keys.motion_limit_all(cid), schemas.SpeedLimit, ctl.on_limit)
        bus.subscribe(keys.motion_servo_all(cid), schemas.ServoTwist, ctl.inputs.put_twist)
        bus.subscribe(keys.ft_mode(cid), schemas.VibrationMode, ctl.on_mode)
        # goals may plan (a straight tool line): off zenoh's threads, which carry the robot state
        # (two workers: a Halt never waits behind a goal that is planning its line)
        bus.queryable(keys.motion_goal(cid), schemas.MotionGoal, ctl.accept, executor=goals)
        planned_pub = bus.publisher(keys.motion_planned(cid))
        scene_pub = bus.publisher(keys.motion_scene_state(cid))

        def plan(request: schemas.PlanRequest) -> schemas.PlanReply:
            reply = ctl.plan(request)
            planned_pub.put(reply)
            return reply

        def scene(update: schemas.SceneUpdate) -> schemas.SceneReply:
            reply = ctl.scene(update)
            if reply.accepted:
                scene_pub.put(ctl.scene_now)
            return reply

        bus.queryable(keys.motion_plan(cid), schemas.PlanRequest, plan, executor=plans)
        bus.queryable(keys.motion_scene(cid), schemas.SceneUpdate, scene, executor=plans)

        def probe() -> dict[str, object]:
            policy = realtime.apply()  # Zenoh starts threads as links come up
            cycles = np.asarray(ctl.cycles) * 1e3
            p50, p99, worst = ((np.percentile(cycles, 50), np.percentile(cycles, 99), cycles.max()) if cycles.size
                               else (0.0,) * 3)
            state = ctl.last_state
            fresh = time.monotonic() - ctl.last_state_at < ctl.state_timeout
            ok = fresh and state is not None and state.armed
            held = f"gateway holds: {state.hold_reason if state else ''}"
            detail = "" if ok else "no robot state" if not fresh else held
            return {"ok": ok, "detail": detail, "loop_hz": ctl.rate.rate_hz,
                    "counters": {"goal_active": float(ctl.goal_active), "arms": float(ctl.arms),
                                 "protective_stops": float(ctl.stops), "qp_failures": float(ctl.qp_failures),
                                 "cycle_ms": ctl.cycle_s * 1e3, "cycle_p50_ms": float(p50), "cycle_p99_ms": float(p99),
                                 "cycle_max_ms": float(worst), "restarts_at_rest": float(ctl.restarts_at_rest),
                                 "planner_restarts": float(planner.restarts), "realtime_fifo": float(policy == "fifo")}}

        realtime.apply()
        with Health(bus, probe):
            period = 1.0 / config.motion.status_rate_hz
            last_arm = last_scene = 0.0
            while not stop.is_set():
                ctl.status_changed.wait(period)
                if time.monotonic() - last_scene > SCENE_REPEAT_S:  # a view that starts late learns the scene
                    last_scene = time.monotonic()
                    scene_pub.put(ctl.scene_now)
                ctl.status_changed.clear()
                ctl.check_state_lost()
                with ctl.lock:
                    arm, ctl.arm_wanted = ctl.arm_wanted, None
                if arm is not None and time.monotonic() - last_arm > ARM_RETRY_S:
                    last_arm = time.monotonic()
                    ctl.rearm(bus, arm)
                with ctl.lock:
                    statuses, ctl.finished = ctl.finished, []
                    statuses.append(ctl.status)
                for status in statuses:
                    status_pub.put(status)
            # shutting down: hold where we are for a few cycles before letting go
            with ctl.lock:
                ctl._halt("motion is shutting down")
            time.sleep(0.05)
