"""The motion modes: each turns the robot's state into the task of this cycle.

A mode is asked once per robot state for a :class:`Want` (a task, the speed limit's scale and the
obstacles it may touch) and then told what the QP did (:meth:`Mode.advance`), so trajectory and
path modes slow their clock when the QP scales their motion down (path following with speed
scaling). Modes hold no I/O; inputs (teleop, servo twists, speed override) come in through
:class:`Inputs`, which the bus threads write.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

import schemas
from services.common.frames import clamp_norm
from services.motion.control import Context, JointVelocityTask, TwistTask
from services.motion.controller import Step


@dataclass
class Want:
    task: TwistTask | JointVelocityTask
    speed_scale: float = 1.0
    escape: bool = True  # inside an obstacle's buffer, move out (at the barrier's escape speed); False: only stay


@dataclass
class Outcome:
    """What a mode reports after a cycle: progress, error, and whether its goal ended."""

    progress: float = 0.0
    error: float = 0.0
    state: schemas.GoalState = schemas.GoalState.ACTIVE
    reason: str = ""


class Inputs:
    """The latest operator and servo inputs, with the wall-clock time each arrived [s]."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.teleop: schemas.TeleopInput | None = None
        self.teleop_at = -np.inf
        self.speed: schemas.SpeedOverride | None = None
        self.speed_at = -np.inf
        self.twists: dict[str, tuple[schemas.ServoTwist, float]] = {}

    def put_teleop(self, msg: schemas.TeleopInput) -> None:
        with self.lock:
            if (self.teleop is not None and msg.seq and msg.seq <= self.teleop.seq
                    and time.monotonic() - self.teleop_at < 1):
                return  # an older sample arriving late
            self.teleop, self.teleop_at = msg, time.monotonic()

    def put_speed(self, msg: schemas.SpeedOverride) -> None:
        with self.lock:
            self.speed, self.speed_at = msg, time.monotonic()

    def put_twist(self, msg: schemas.ServoTwist) -> None:
        with self.lock:
            self.twists[msg.source] = (msg, time.monotonic())

    def teleop_axes(self, deadman_s: float) -> np.ndarray:
        """The operator's axes, or zeros when the deadman is released or the input went quiet."""
        with self.lock:
            msg, at = self.teleop, self.teleop_at
        if msg is None or not msg.deadman or time.monotonic() - at > deadman_s:
            return np.zeros(6)
        axes = np.asarray(msg.axes, dtype=float)
        return np.clip(np.nan_to_num(axes, nan=0.0), -1.0, 1.0)

    def speed_scale(self, deadman_s: float) -> float:
        with self.lock:
            msg, at = self.speed, self.speed_at
        if msg is None or time.monotonic() - at > deadman_s:
            return 0.0
        return float(np.clip(msg.scale, 0.0, 1.0))

    def twist_sum(self, sources: list[str], timeout_s: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Sum of the fresh sources' twists, as (v, ω) in world or tool per each twist's frame."""
        now = time.monotonic()
        with self.lock:
            fresh = [(m, at) for s in sources if (e := self.twists.get(s)) is not None for m, at in [e]]
        v_w, w_w, v_t, w_t, used = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), []
        for msg, at in fresh:
            if now - at > timeout_s:
                continue
            v, w = np.asarray(msg.linear, dtype=float), np.asarray(msg.angular, dtype=float)
            if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
                continue
            if msg.frame == "tool":
                v_t, w_t = v_t + v, w_t + w
            else:
                v_w, w_w = v_w + v, w_w + w
            used.append(msg.source)
        return np.concatenate([v_w, w_w]), np.concatenate([v_t, w_t]), used


class Mode:
    name = "hold"
    ignore: frozenset[str] = frozenset()  # obstacles this mode's goal may touch (the nest worked on)

    def want(self, ctx: Context, stamp: float) -> Want:
        raise NotImplementedError

    def advance(self, step: Step, q_meas: np.ndarray, stamp: float, dt: float) -> Outcome:
        return Outcome()


class Hold(Mode):
    """Decelerate within the acceleration limits and stay (also what Halt and a stop become)."""

    name = "hold"

    def __init__(self, settle: float = 1e-4, ignore: frozenset[str] = frozenset()) -> None:
        self.settle = settle
        # the obstacles the motion before left out: a robot held pressed on a nest must stay there,
        # not be pushed out of the nest's buffer by its barrier
        self.ignore = ignore

    def want(self, ctx: Context, stamp: float) -> Want:
        # a hold stays: inside a buffer (a robot pressed on a nest when a restarted motion comes up, or halted
        # there) its barrier's escape would start the robot at the acceleration bound, and the gripper's and
        # panel's inertia read 300 N sideways on the sensor: ft's guard tripped a resumed release
        return Want(JointVelocityTask(np.zeros(6)), escape=False)

    def advance(self, step: Step, q_meas: np.ndarray, stamp: float, dt: float) -> Outcome:
        still = float(np.max(np.abs(step.dq))) < self.settle
        return Outcome(progress=1.0 if still else 0.0,
                       state=schemas.GoalState.SUCCEEDED if still else schemas.GoalState.ACTIVE)


def approach(error: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
    """Per joint, the speed that closes ``error`` [rad] in one cycle of ``dt`` [s], or, where that
    could not be stopped in time, the fastest from which braking at ``a`` [rad/s²] in steps of dt
    still stops within it: a correction that never overshoots, so never turns back."""
    adt = np.asarray(a, dtype=float) * dt
    e = np.abs(error)
    braking = adt * (np.sqrt(0.25 + 2.0 * e / (adt * dt)) - 0.5)
    return np.sign(error) * np.minimum(e / dt, braking)


class FollowJoints(Mode):
    """A timed joint trajectory (a ruckig move or a planned path), tracked through the QP.

    The task is q̇ = q̇_c + α k q̇_ref: the trajectory's velocity, times its rate k and the QP's
    scaling α, plus a correction towards the reference that can always be braked
    (:func:`approach`). k follows the operator's override, and drops to what the robot did when
    the QP held it back; it changes no faster than the joints can follow along the path (with a
    share of their acceleration), so a released deadman brakes every joint together and a robot
    a barrier slowed speeds up again smoothly. The trajectory's own clock τ advances by how far the
    command actually went along it (the new position projected on the reference's tangent), never
    by what was asked: when a barrier or the acceleration bound slows the robot, or the operator
    lets go, the reference stays with the robot instead of stopping ahead of or behind it, and the
    robot is never pulled back to it.
    """

    name = "trajectory"
    CORRECTION_SHARE = 0.5  # of the acceleration limits, for the correction and for changing the override
    TANGENT_FLOOR = 1e-3  # [rad/s]: slower than this the reference is at rest, and τ runs at α k

    def __init__(self, traj, tolerance: float, settle_timeout: float, a_max: np.ndarray, speed_scale: float = 1.0,
                 shared: bool = False, inputs: Inputs | None = None, deadman_s: float = 0.1,
                 ignore: frozenset[str] = frozenset(), stall_s: float = 2.0, name: str = "trajectory") -> None:
        self.traj, self.tolerance = traj, tolerance
        self.settle_timeout, self.speed_scale = settle_timeout, speed_scale
        self.a_correction = np.asarray(a_max, dtype=float) * self.CORRECTION_SHARE
        self.shared, self.inputs, self.deadman_s = shared, inputs, deadman_s
        self.ignore, self.stall_s, self.name = ignore, stall_s, name
        self.tau = 0.0
        self.rate = 1.0  # dτ/dt of the last cycle
        self.scale = 0.0 if shared else 1.0  # the override as applied (k)
        self.stalled_for = 0.0
        self.ended_at: float | None = None
        self._q_ref = np.zeros(6)  # this cycle's reference [rad] and its velocity at clock rate 1 [rad/s]
        self._v_ref = np.zeros(6)
        self._q = np.zeros(6)  # the configuration this cycle's command starts from [rad]

    def _override(self) -> float:
        if not self.shared or self.inputs is None:
            return 1.0
        return self.inputs.speed_scale(self.deadman_s)

    def want(self, ctx: Context, stamp: float) -> Want:
        q_ref, _, _ = self.traj.sample(self.tau)
        q_next, _, _ = self.traj.sample(self.tau + ctx.dt)
        # the chord to the next cycle's reference: dead-beat at α k = 1 (no lag behind the timing)
        v_ref = (q_next - q_ref) / ctx.dt
        self._q_ref, self._v_ref, self._q = q_ref, v_ref, ctx.q.copy()
        # k changes by at most what the joints can follow along the path (k̇ |q̇_ref| ≤ share · a)
        with np.errstate(divide="ignore"):
            k_rate = float(np.min(self.a_correction / np.abs(v_ref)))
        self.scale += float(np.clip(self._override() - self.scale, -k_rate * ctx.dt, k_rate * ctx.dt))
        correction = approach(q_ref - ctx.q, self.a_correction, ctx.dt)
        return Want(JointVelocityTask(self.scale * v_ref, offset=correction), self.speed_scale)

    def advance(self, step: Step, q_meas: np.ndarray, stamp: float, dt: float) -> Outcome:
        # how far along the reference the command went: the projection of its new position on the
        # tangent (regularised where the reference is at rest, at a start or a stop: there τ runs at α k)
        v = self._v_ref
        moved = self._q + step.dq * dt - self._q_ref
        floor = self.TANGENT_FLOOR**2
        rate = (float(moved @ v) / dt + floor * min(step.alpha, 1.0) * self.scale) / (float(v @ v) + floor)
        self.rate = float(np.clip(rate, 0.0, 1.0))
        self.tau = min(self.tau + self.rate * dt, self.traj.duration)
        # held back (a barrier, the acceleration bound): speed up again from there as k may change,
        # not at once at the bound, where the next barrier row would brake it again (bang-bang)
        self.scale = min(self.scale, self.rate)
        error = float(np.max(np.abs(self.traj.target - q_meas)))
        progress = self.tau / self.traj.duration if self.traj.duration > 0 else 1.0
        if self.tau < self.traj.duration:
            held_back = self.rate < 0.02 and self._override() > 0.02
            self.stalled_for = self.stalled_for + dt if held_back else 0.0
            if self.stalled_for > self.stall_s:
                return Outcome(progress, error, schemas.GoalState.FAILED,
                               f"blocked for {self.stalled_for:.1f} s by {step.binding or 'a constraint'}")
            return Outcome(progress, error)
        if self.ended_at is None:
            self.ended_at = stamp
        if error <= self.tolerance:
            return Outcome(1.0, error, schemas.GoalState.SUCCEEDED)
        if stamp - self.ended_at > self.settle_timeout:
            return Outcome(1.0, error, schemas.GoalState.FAILED, f"did not settle: error {error:.4f} rad")
        return Outcome(1.0, error)


@dataclass
class JogSpeeds:
    joint: np.ndarray  # [rad/s] full deflection per joint
    linear: float  # [m/s]
    angular: float  # [rad/s]


class Jog(Mode):
    """Teleoperation through the safe controller, in one of five frames (see :class:`schemas.Jog`)."""

    def __init__(self, goal: schemas.Jog, inputs: Inputs, speeds: JogSpeeds, deadman_s: float,
                 eps: tuple[float, float]) -> None:
        self.frame, self.pivot = goal.frame, np.asarray(goal.pivot, dtype=float)
        self.scale, self.inputs, self.speeds = goal.speed_scale, inputs, speeds
        self.deadman_s, self.eps = deadman_s, eps
        self.name = f"jog_{goal.frame}"

    def want(self, ctx: Context, stamp: float) -> Want:
        axes = self.inputs.teleop_axes(self.deadman_s) * self.scale
        if self.frame == "joint":
            return Want(JointVelocityTask(axes * self.speeds.joint))
        v_t, w_t = axes[:3] * self.speeds.linear, axes[3:] * self.speeds.angular
        R = ctx.T_world_tool[:3, :3]
        p = ctx.T_world_tool[:3, 3]
        if self.frame == "tool":
            v, w = R @ v_t, R @ w_t
        elif self.frame == "world":
            v, w = v_t, w_t
        elif self.frame == "cylindrical":
            v, w = cylindrical(p, self.pivot, v_t)
            w = w + R @ w_t
        else:
            v, w = spherical(p, self.pivot, v_t)
            w = w + R @ w_t
        return Want(TwistTask(v, w, eps_p=self.eps[1], eps_r=self.eps[0]))


def cylindrical(p: np.ndarray, pivot: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(radial, tangential, vertical) speeds about the world z axis through ``pivot`` → (v, ω) in world.

    The tool turns with its azimuth (ω_z = v_t / r), so it keeps its attitude relative to the axis.
    """
    r_vec = (p - pivot) * np.array([1.0, 1.0, 0.0])
    r = float(np.linalg.norm(r_vec))
    if r < 1e-3:  # on the axis: radial and tangential are undefined
        return np.array([0.0, 0.0, axes[2]]), np.zeros(3)
    e_r = r_vec / r
    e_t = np.cross([0.0, 0.0, 1.0], e_r)
    v = axes[0] * e_r + axes[1] * e_t + axes[2] * np.array([0.0, 0.0, 1.0])
    return v, np.array([0.0, 0.0, axes[1] / r])


def spherical(p: np.ndarray, pivot: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(radial, azimuthal, elevation) speeds about the point ``pivot`` → (v, ω) in world.

    The tool rotates with its position on the sphere (ω = e_r × v_tangential / r), so it keeps
    aiming at the pivot as it was.
    """
    r_vec = p - pivot
    r = float(np.linalg.norm(r_vec))
    if r < 1e-3:
        return np.zeros(3), np.zeros(3)
    e_r = r_vec / r
    e_az = np.cross([0.0, 0.0, 1.0], e_r)
    if np.linalg.norm(e_az) < 1e-6:  # above or below the pivot: azimuth about world x
        e_az = np.cross([1.0, 0.0, 0.0], e_r)
    e_az /= np.linalg.norm(e_az)
    e_el = np.cross(e_r, e_az)
    v_tan = axes[1] * e_az + axes[2] * e_el
    return axes[0] * e_r + v_tan, np.cross(e_r, v_tan) / r


SERVO_LINEAR_ACCELERATION = 0.5  # the servo twist changes at most this fast [m/s²] ...
SERVO_ANGULAR_ACCELERATION = 0.5  # ... and [rad/s²]


class Servo(Mode):
    """External spatial-velocity set points (PBVS + compliance), summed, saturated and slewed.

    The sum is slewed at SERVO_*_ACCELERATION: a source that starts, stops or goes stale steps the twist, and a step
    is a jolt the F/T sensor feels as the gripper's and panel's inertia (95 kg at the QP's joint limits, ~4 m/s² at
    the tool: 380 N, which tripped the guard when PBVS started on a resumed place). The slew starts from the tool's
    twist as the goal takes over (the last cycle's command), not from rest: a servo goal that replaces a moving one
    (the release's after the place's, its law already easing the press) stopped the tool in one cycle, and the
    sensor read 459 N."""

    name = "servo"

    def __init__(self, goal: schemas.Servo, inputs: Inputs, speed_scale: float, eps: tuple[float, float],
                 ignore: frozenset[str]) -> None:
        self.goal, self.inputs, self.speed_scale, self.eps, self.ignore = goal, inputs, speed_scale, eps, ignore
        self.sources_used: list[str] = []
        self.v: np.ndarray | None = None  # the twist commanded last cycle, world frame (None: not yet taken over)
        self.w = np.zeros(3)

    def want(self, ctx: Context, stamp: float) -> Want:
        if self.v is None:
            twist = ctx.J_tool @ ctx.dq_prev
            self.v, self.w = twist[:3].copy(), twist[3:].copy()
        world, tool, self.sources_used = self.inputs.twist_sum(self.goal.sources, self.goal.timeout_s)
        R = ctx.T_world_tool[:3, :3]
        v = world[:3] + R @ tool[:3]
        w = world[3:] + R @ tool[3:]
        v = clamp_norm(v, self.goal.max_linear_speed)
        w = clamp_norm(w, self.goal.max_angular_speed)
        self.v = self.v + clamp_norm(v - self.v, SERVO_LINEAR_ACCELERATION * ctx.dt)
        self.w = self.w + clamp_norm(w - self.w, SERVO_ANGULAR_ACCELERATION * ctx.dt)
        return Want(TwistTask(self.v, self.w, eps_p=self.eps[1], eps_r=self.eps[0]), self.speed_scale)


