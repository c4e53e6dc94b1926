"""User-guided path planning (seed §3.2): the safe controller run faster than real time.

The operator gives a few tool poses (waypoints), which may be infeasible: too close to a wall,
out of reach, through a singularity. The planner drives a virtual robot from the start
configuration along the straight segments between them with the same QP as the real loop
(tasks, limits, barriers), at a coarser step, and records the joint path it actually takes. Where
a barrier or a limit holds the virtual robot back, the path bends around or stops short; each
waypoint is reported with how close the path came, and the path's smallest clearance. The result
is deterministic (no randomness, no wall clock), and timed and shaped by :mod:`timing`.
"""

from __future__ import annotations

import hashlib
import time

import numpy as np
import pinocchio as pin

import schemas
from services.common.cell import Cell
from services.common.frames import clamp_norm, pose_to_matrix
from services.common.settings.motion import MotionConfig
from services.motion.control import QpError, TwistTask
from services.motion.controller import COMMAND_ACCELERATION_SHARE, SafeController
from services.motion.timing import PathTiming, Shaper, TimingError, shaper

PREVIEW_POINTS = 200  # joints and tool positions returned for the operator's preview
STALL_STEPS = 50  # steps without progress towards the waypoint before it is given up
CLEARANCE_RANGE = 2.0  # [m] beyond this, clearance is reported as this
PLAN_ACCELERATION_SCALE = 10.0
CARROT_LEAD_M = 0.15  # the carrot waits when it is this far ahead of the tool [m]
ROTATION_LEVER = 1.0  # [m/rad] the tool arc length counts a rotation as this much travel (the panel's half size)
TOOL_SPACING = 0.05  # [m] of tool arc length between the knots of the timed path (smooths the rollout's steps)


class PlanningError(ValueError):
    """A request the planner cannot work on (bad pose, no start)."""


def _rotation_error(R_from: np.ndarray, R_to: np.ndarray) -> np.ndarray:
    """Rotation vector (world axes) taking R_from to R_to [rad]."""
    return R_from @ pin.log3(R_from.T @ R_to)


class Planner:
    """Plans on its own controller and collision model (keep the scene in step with the loop's)."""

    def __init__(self, cell: Cell, config: MotionConfig, dt_control: float) -> None:
        self.config = config
        self.cell = cell
        self.step_s = config.plan_step_s
        # the rollout makes the path's geometry: its acceleration bound is loose (the robot's own
        # limits come back when the path is timed), so the virtual robot keeps to the segments
        self.safe = SafeController(cell, config, self.step_s, acceleration_scale=PLAN_ACCELERATION_SCALE)
        self.collision = self.safe.collision
        self.v_max, self.j_max = self.safe.v_max, cell.jerk_limits
        self.a_max = cell.acceleration_limits * COMMAND_ACCELERATION_SHARE  # the loop's QP bound
        self.mode_hz = config.mode_hz  # replaced by the identified mode when ft publishes one
        self.mode_damping = config.mode_damping
        self.mode_source = "configured"

    def reset_mode(self) -> None:
        """Shape for the configured mode again (a new grasp: what ft identified was another panel's)."""
        self.mode_hz, self.mode_damping, self.mode_source = self.config.mode_hz, self.config.mode_damping, "configured"

    def set_mode(self, frequency_hz: float, damping: float) -> None:
        """Shape for this mode from now on (ft's identification of the held panel)."""
        self.mode_hz, self.mode_damping, self.mode_source = frequency_hz, damping, "identified"

    def held_shaper(self, kind: str = "zvd") -> Shaper | None:
        """The shaper for the held panel's mode (identified, configured, or the panel's own); None with no panel
        held."""
        if not self.collision.attached_panel:
            return None
        mode_hz = self.mode_hz or self.cell.panel(self.collision.attached_panel).mode_hz
        return shaper(kind, mode_hz, self.mode_damping) if mode_hz else None

    # ---- the rollout ---------------------------------------------------------------------------

    def _segment(self, q: np.ndarray, dq: np.ndarray, T_a: np.ndarray, T_b: np.ndarray, ignore: frozenset[str],
                 path: list[np.ndarray], clearances: list[tuple[float, str]]) -> tuple[np.ndarray, np.ndarray, str]:
        """Drive from q (tool at T_a) along the straight line to T_b; returns q, dq and what held it back."""
        mc = self.config
        p_a, p_b = T_a[:3, 3], T_b[:3, 3]
        rot = pin.log3(T_a[:3, :3].T @ T_b[:3, :3])
        length = float(np.linalg.norm(p_b - p_a))
        angle = float(np.linalg.norm(rot))
        duration = max(length / mc.plan_linear_speed, angle / mc.plan_angular_speed, self.step_s)
        tau, dtau = 0.0, self.step_s / duration  # the carrot's clock, 0..1 along the segment
        gain = 1.0 / (4 * self.step_s)  # close a quarter of the error per step
        best, stalled, held_by = np.inf, 0, ""
        max_steps = int(3 * duration / self.step_s) + 3 * STALL_STEPS
        for _ in range(max_steps):
            ctx = self.safe.context(q, dq, ignore)
            p, R = ctx.T_world_tool[:3, 3], ctx.T_world_tool[:3, :3]
            # the carrot moves along the segment with a smooth start and stop (u = 3τ² − 2τ³); the tool
            # follows it by proportional feedback alone (a first-order lag: it never overshoots the
            # waypoint, and the lag does not change the path's geometry); the carrot waits for a tool
            # the barriers hold back
            u = tau * tau * (3 - 2 * tau)
            if float(np.linalg.norm(p_a + u * (p_b - p_a) - p)) < CARROT_LEAD_M and tau < 1.0:
                tau = min(1.0, tau + dtau)
                u = tau * tau * (3 - 2 * tau)
            p_ref = p_a + u * (p_b - p_a)
            R_ref = T_a[:3, :3] @ pin.exp3(u * rot)
            e_p, e_r = p_ref - p, _rotation_error(R, R_ref)
            v = clamp_norm(gain * e_p, 1.5 * mc.plan_linear_speed)
            w = clamp_norm(gain * e_r, 1.5 * mc.plan_angular_speed)
            try:
                step = self.safe.solve(ctx, TwistTask(v, w, mc.eps_p, mc.eps_r))
            except QpError as exc:
                return q, np.zeros(6), f"QP failed ({exc.status})"
            if step.binding:
                held_by = step.binding
            clearances.append((step.clearance, step.clearance_pair))
            dq = step.dq
            q = q + dq * self.step_s
            path.append(q.copy())
            err = float(np.linalg.norm(p_b - p)) + 0.5 * float(np.linalg.norm(_rotation_error(R, T_b[:3, :3])))
            arrived = (np.linalg.norm(e_p) < mc.plan_position_tolerance * 0.2
                       and np.linalg.norm(e_r) < mc.plan_rotation_tolerance * 0.2)
            if tau >= 1.0 and arrived:
                return q, dq, ""
            if err < best - 1e-4:
                best, stalled = err, 0
            else:
                stalled += 1
                if stalled > STALL_STEPS and tau >= 1.0:
                    return q, dq, held_by or "no progress"
        return q, dq, held_by or "step budget exhausted"

    def _settle(self, q: np.ndarray, dq: np.ndarray, ignore: frozenset[str], path: list[np.ndarray]) -> np.ndarray:
        """Bring the virtual robot to rest (the path ends still)."""
        for _ in range(200):
            if float(np.max(np.abs(dq))) < 1e-6:
                break
            dq = self.safe.stop_step(dq)
            q = q + dq * self.step_s
            path.append(q.copy())
        return q

    def rollout(self, start: np.ndarray, waypoints: list[np.ndarray], ignore: frozenset[str] = frozenset(),
                tolerance: float | None = None):
        """The joint path through the waypoints, per-waypoint reports and the clearances seen.

        ``tolerance`` [m]: a waypoint's stretch of path ends at its first sample this close (and within
        a fifth of the rotation tolerance); default: a fifth of the planning tolerance."""
        cut_p = 0.2 * self.config.plan_position_tolerance if tolerance is None else tolerance
        cut_r = 0.2 * self.config.plan_rotation_tolerance
        q = np.asarray(start, dtype=float).copy()
        dq = np.zeros(6)
        path = [q.copy()]
        clearances: list[tuple[float, str]] = []
        reports: list[schemas.WaypointReport] = []
        stops: list[int] = []  # path indices where the virtual robot stopped at a waypoint
        mc = self.config
        T_prev = self.safe.context(q, dq, ignore).T_world_tool
        for i, T_w in enumerate(waypoints):
            first = len(path)
            q, dq, held_by = self._segment(q, dq, T_prev, T_w, ignore, path, clearances)
            # the virtual robot may pass the waypoint and come back to it: the path ends at its first
            # sample within tolerance (else its closest), as a turnaround would put the tool's motion
            # out of step with the path parameter
            if len(path) > first:
                errors = []
                for qk in path[first:]:
                    Tk = _tool_pose(self.safe, qk)
                    errors.append((float(np.linalg.norm(Tk[:3, 3] - T_w[:3, 3])),
                                   float(np.linalg.norm(pin.log3(Tk[:3, :3].T @ T_w[:3, :3])))))
                within = [k for k, (ep, er) in enumerate(errors) if ep <= cut_p and er <= cut_r]
                best = first + (within[0] if within else int(np.argmin([ep + 0.5 * er for ep, er in errors])))
                del path[best + 1:]
                q, dq = path[-1].copy(), np.zeros(6)
            T_now = self.safe.context(q, dq, ignore).T_world_tool
            e_p = float(np.linalg.norm(T_w[:3, 3] - T_now[:3, 3]))
            e_r = float(np.linalg.norm(_rotation_error(T_now[:3, :3], T_w[:3, :3])))
            reached = e_p <= mc.plan_position_tolerance and e_r <= mc.plan_rotation_tolerance
            reports.append(schemas.WaypointReport(index=i, position_error=e_p, rotation_error=e_r, reached=reached,
                                                  reason="" if reached else (held_by or "not reached")))
            # the next segment starts where the robot is, not where the waypoint was
            T_prev = T_now
            stops.append(len(path) - 1)
        q = self._settle(q, dq, ignore, path)
        return np.array(path), reports, clearances, stops

    # ---- queries -------------------------------------------------------------------------------

    def tool_arc_length(self, path: np.ndarray) -> np.ndarray:
        """The tool's arc length along a joint path: travel [m] plus rotation times ROTATION_LEVER."""
        Ts = [_tool_pose(self.safe, q) for q in path]
        steps = [np.linalg.norm(b[:3, 3] - a[:3, 3])
                 + ROTATION_LEVER * np.linalg.norm(pin.log3(a[:3, :3].T @ b[:3, :3]))
                 for a, b in zip(Ts[:-1], Ts[1:], strict=True)]
        return np.concatenate([[0.0], np.cumsum(steps)])

    def line(self, q0: np.ndarray, T_target: np.ndarray, ignore: frozenset[str], tolerance: float = 5e-4) -> np.ndarray:
        """A straight tool line from q0 to T_target (within ``tolerance`` [m]), or PlanningError when the
        controller cannot get there."""
        path, reports, _, _ = self.rollout(q0, [T_target], ignore, tolerance)
        r = reports[0]
        if not r.reached:
            raise PlanningError(f"cannot reach the tool pose in a straight line: {r.position_error * 1e3:.1f} mm, "
                                f"{np.degrees(r.rotation_error):.2f} deg short ({r.reason})")
        return path

    def plan(self, request: schemas.PlanRequest, start: np.ndarray) -> tuple[schemas.PlanReply, PathTiming | None]:
        t0 = time.perf_counter()
        if not request.waypoints:
            return schemas.PlanReply(feasible=False, reason="no waypoints"), None
        try:
            waypoints = [_pose(w, i) for i, w in enumerate(request.waypoints)]
            start = np.asarray(start, dtype=float)
            if start.shape != (6,) or not np.all(np.isfinite(start)):
                raise PlanningError("start must be six finite joint positions [rad]")
        except PlanningError as exc:
            return schemas.PlanReply(feasible=False, reason=str(exc)), None
        path, reports, clearances, stops = self.rollout(start, waypoints)
        mode_hz = request.mode_hz or self.mode_hz
        if not mode_hz and self.collision.attached_panel:
            mode_hz = self.cell.panel(self.collision.attached_panel).mode_hz  # configured 0: the held panel's
        try:
            shape = shaper(request.shaping, mode_hz, self.mode_damping)
            s = request.speed_scale * 0.95  # within the limits the loop's QP enforces
            timing = PathTiming(path, self.v_max * s, self.a_max * s, self.j_max * s, shape, stops,
                                s_path=self.tool_arc_length(path), spacing=TOOL_SPACING)
        except TimingError as exc:
            return schemas.PlanReply(feasible=False, reason=str(exc)), None
        near = [c for c in clearances if np.isfinite(c[0])]
        if near:
            d_min, pair = min(near)
        else:
            sampled = path[:: max(1, len(path) // 20)]
            closest = min((self.collision.clearance(q, within=CLEARANCE_RANGE) for q in sampled),
                          key=lambda p: p.distance if p else np.inf, default=None)
            d_min, pair = (closest.distance, closest.pair) if closest else (CLEARANCE_RANGE, "")
        feasible = all(r.reached for r in reports)
        digest = hashlib.sha1(np.ascontiguousarray(path).tobytes()).hexdigest()[:12]
        idx = np.unique(np.linspace(0, len(path) - 1, min(PREVIEW_POINTS, len(path))).astype(int))
        tool = [_tool_position(self.safe, path[i]) for i in idx]
        missed = [r for r in reports if not r.reached]
        reason = "" if feasible else "; ".join(
            f"waypoint {r.index}: {r.position_error * 1e3:.0f} mm / {np.degrees(r.rotation_error):.1f} deg off"
            f" ({r.reason})"
            for r in missed)
        reply = schemas.PlanReply(
            feasible=feasible, path_id=f"path-{digest}", reason=reason, duration=timing.duration,
            min_clearance=float(d_min), clearance_pair=pair, waypoints=reports,
            joints=[path[i].tolist() for i in idx], tool_path=tool,
            shaping=timing.shaper.name, mode_hz=timing.shaper.mode_hz, planning_time=time.perf_counter() - t0,
        )
        return reply, timing


def _tool_pose(safe: SafeController, q: np.ndarray) -> np.ndarray:
    pin.framesForwardKinematics(safe.model, safe.data, q)
    return safe.data.oMf[safe.tool_frame].homogeneous.copy()


def _tool_position(safe: SafeController, q: np.ndarray) -> list[float]:
    return _tool_pose(safe, q)[:3, 3].tolist()


def _pose(pose: schemas.Pose, i: int) -> np.ndarray:
    p, q = np.asarray(pose.p, dtype=float), np.asarray(pose.q, dtype=float)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))) or np.linalg.norm(q) < 1e-6:
        raise PlanningError(f"waypoint {i} is not a finite pose with a unit quaternion")
    if pose.parent != "world":
        raise PlanningError(f"waypoint {i} is in frame {pose.parent!r}; waypoints are tool poses in 'world'")
    return pose_to_matrix(p, q / np.linalg.norm(q))
