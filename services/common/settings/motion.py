"""Motion's settings (services/motion): the safe controller, its modes and the planner."""

from __future__ import annotations

import msgspec

from services.common.settings.base import RealtimeConfig, Section


class MotionConfig(Section):
    speed_scale: float = 0.5  # default fraction of the joint limits for move-to goals
    settle_timeout_s: float = 3.0  # after a trajectory ends, time allowed to reach tolerance
    state_timeout_s: float = 0.25  # no robot state for this long [s, wall clock] aborts the goal
    status_rate_hz: float = 20.0
    # the safe QP controller (seed eq. 1–2, §6.2); distances [m], gains [1/s]
    influence_distance: float = 0.5  # walls, floor, posts: start to slow this far away
    security_distance: float = 0.25  # and never come closer than this buffer
    nest_influence_distance: float = 0.15  # nests and placed panels, which the process works right above
    nest_security_distance: float = 0.02
    approach_speed: float = 0.5  # ξ: approach speed the barrier allows at the influence distance [m/s]
    approach_deceleration: float = 1.0  # a_c: never approach faster than braking at this can stop [m/s²]
    barrier_reach: float = 1.0  # pairs closer than this get a barrier row (braking term) [m]
    distance_full_every: int = 4  # all pairs every this many cycles; those within 0.6 m every cycle
    joint_barrier_gain: float = 5.0
    joint_margin: float = 0.01  # [rad] kept inside the joint range
    manipulability_min: float = 0.05  # |det J_wrist|: ~1.6° from the wrist singularity
    manipulability_gain: float = 5.0
    damping: float = 1e-3  # damped least squares weight on |q̇|²
    eps_r: float = 0.05  # ε_r, ε_p of eq. (1) (the reference code's values)
    eps_p: float = 0.05
    jog_linear_speed: float = 0.25  # [m/s] full deflection at speed scale 1
    jog_angular_speed: float = 0.5  # [rad/s]
    deadman_s: float = 0.1  # no teleop input (or speed override) for this long: stop
    servo_speed_scale: float = 0.1  # joint speed bound in servo mode (placement), fraction of the limits
    plan_step_s: float = 0.04  # the planner's step of the controller run faster than real time [s]
    plan_linear_speed: float = 0.5  # [m/s] the planner's tool speed along the waypoints' segments
    plan_angular_speed: float = 0.5  # [rad/s]
    plan_position_tolerance: float = 0.005  # a waypoint is reached within this [m]
    plan_rotation_tolerance: float = 0.01  # and this [rad]
    mode_hz: float = 2.23  # panel mode to shape for when none is identified [Hz]; 0: the held panel's
    mode_damping: float = 0.02
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(fifo_priority=70))
