"""motion's control step and goal handling, fed robot states directly."""

from __future__ import annotations

import numpy as np

import schemas
from services.common import config
from services.common.frames import matrix_to_pose
from services.motion.service import MotionController

HOME = np.radians([0, 0, 0, 0, 90, 0])


def state(seq: int, q: np.ndarray) -> schemas.JointState:
    return schemas.JointState(stamp=seq * 0.004, seq=seq, position=list(q), velocity=[0.0] * 6, armed=True)


def test_goal_without_robot_state_is_refused() -> None:
    """Before any robot state arrives, a goal is refused with a reason."""
    ctl = MotionController(config.load(environ={}))
    reply = ctl.accept(schemas.MoveJoints(target=list(HOME)))
    assert not reply.accepted and "robot state" in reply.reason


def test_hold_commands_the_measured_position_tagged_with_its_state() -> None:
    """With no goal, the command answering state k is where the robot is, tagged k."""
    ctl = MotionController(config.load(environ={}))
    cmd = ctl.step(state(7, HOME))
    assert cmd.state_seq == 7 and np.allclose(cmd.position, HOME) and cmd.source == "hold"


def test_trajectory_runs_on_robot_time_and_succeeds() -> None:
    """A goal is followed on the stamps of robot states; commands move monotonically to the target (to within
    10 µrad: the QP's damping lags it by a hair); success is declared once the measured position is within
    tolerance after the planned duration."""
    ctl = MotionController(config.load(environ={}))
    ctl.step(state(1, HOME))
    target = HOME + np.radians([10, 5, -5, 0, 0, 20])
    reply = ctl.accept(schemas.MoveJoints(target=list(target), speed_scale=1.0))
    assert reply.accepted and reply.duration > 0
    q, seq, last = HOME.copy(), 1, HOME.copy()
    while ctl.status.state == schemas.GoalState.ACTIVE and seq < 5000:
        seq += 1
        cmd = ctl.step(state(seq, q))
        position = np.asarray(cmd.position)
        assert np.all((position - last) * np.sign(target - HOME) >= -1e-5)
        last, q = position, position  # a perfect robot
    assert ctl.status.state == schemas.GoalState.SUCCEEDED
    assert abs((seq - 1) * 0.004 - reply.duration) < 0.02
    assert np.allclose(last, target)


def test_goal_is_aborted_when_robot_state_stops() -> None:
    """An active goal is aborted (and motion holds) when states stop arriving."""
    ctl = MotionController(config.load(environ={}))
    ctl.step(state(1, HOME))
    ctl.accept(schemas.MoveJoints(target=list(HOME + 0.1)))
    ctl.last_state_at -= 1.0  # as if the last state came a second ago
    ctl.check_state_lost()
    assert ctl.status.state == schemas.GoalState.ABORTED and "lost" in ctl.status.reason
    assert ctl.mode == "hold"


def test_trajectory_never_resumes_after_a_state_gap() -> None:
    """States coming back after a gap abort the goal and hold where the robot is: no catch-up jump."""
    ctl = MotionController(config.load(environ={}))
    ctl.step(state(1, HOME))
    ctl.accept(schemas.MoveJoints(target=list(HOME + 0.5), speed_scale=1.0))
    for seq in range(2, 50):
        ctl.step(state(seq, HOME))
    ctl.last_state_at -= 1.0  # a one-second stall, not yet noticed by check_state_lost
    cmd = ctl.step(state(300, HOME))
    assert np.allclose(cmd.position, HOME)
    assert ctl.status.state == schemas.GoalState.ABORTED and "lost" in ctl.status.reason


def test_gateway_hold_aborts_the_goal_and_asks_to_rearm_from_measured() -> None:
    """A state saying the gateway holds aborts the goal, resets the command to the measured position and
    asks to re-arm from exactly that position."""
    ctl = MotionController(config.load(environ={}))
    ctl.step(state(1, HOME))
    ctl.accept(schemas.MoveJoints(target=list(HOME + 0.5)))
    for seq in range(2, 30):
        ctl.step(state(seq, HOME))
    held = schemas.JointState(stamp=0.2, seq=30, position=list(HOME + 0.01), velocity=[0.0] * 6, armed=False,
                              hold_reason="watchdog")
    cmd = ctl.step(held)
    assert ctl.status.state == schemas.GoalState.ABORTED and "watchdog" in ctl.status.reason
    assert np.allclose(cmd.position, HOME + 0.01)
    assert ctl.arm_wanted is not None and ctl.arm_wanted.state_seq == 30
    assert np.allclose(ctl.arm_wanted.position, HOME + 0.01)


def test_only_a_plausible_mode_of_the_held_panel_reshapes_the_plans() -> None:
    """ft's identified mode is taken only while a panel is held, lightly damped and near that panel's own mode; a
    new grasp starts again from the configured mode."""
    cfg = config.load(environ={})
    ctl = MotionController(cfg)
    ctl.step(state(1, HOME))
    configured = ctl.planner.mode

    def mode(hz: float, damping: float) -> schemas.VibrationMode:
        return schemas.VibrationMode(stamp=1.0, frequency_hz=hz, damping=damping, amplitude=1.0, confidence=0.9,
                                     cycles=6.0)

    ctl.on_mode(mode(2.1, 0.03))  # no panel held: not a panel's mode
    assert ctl.planner.mode == configured
    grasp = np.linalg.inv(cfg.cell().panel("tip").T_panel_grasp.matrix())
    p, q = matrix_to_pose(grasp)
    attach = schemas.SceneUpdate(attach="tip",
                                 T_tool_panel=schemas.Pose(parent="tool", child="panel", p=list(p), q=list(q)))
    assert ctl.scene(attach).accepted
    ctl.on_mode(mode(1.97, 0.85))  # what a job saw: no lightly damped panel mode
    ctl.on_mode(mode(6.0, 0.02))  # far from the panel's 2.23 Hz
    assert ctl.planner.mode == configured
    ctl.on_mode(mode(2.1, 0.03))
    assert ctl.planner.mode == (2.1, 0.03)
    assert ctl.scene(attach).accepted  # the next grasp
    assert ctl.planner.mode == configured


def _follow(ctl: MotionController, target: np.ndarray, steps: int, on_step=None) -> np.ndarray:
    """Velocities [rad/s] of the commands over ``steps`` states of a perfect robot following them."""
    q = np.asarray(ctl.last_state.position if ctl.last_state else HOME, dtype=float)
    seq = ctl.last_state.seq if ctl.last_state else 0
    out = []
    for i in range(steps):
        seq += 1
        if on_step is not None:
            on_step(i)
        cmd = ctl.step(state(seq, q))
        q = np.asarray(cmd.position)
        out.append(np.asarray(cmd.velocity))
    return np.array(out)


def test_a_speed_cap_slows_a_moving_robot_within_its_acceleration_limits_and_lifts_again() -> None:
    """A safety source's cap (the vacuum watch's 0.25) brings every joint under that share of its axis speed,
    braking no harder than the command's acceleration bound; a second, laxer source changes nothing; lifted,
    the trajectory speeds up again and still succeeds."""
    ctl = MotionController(config.load(environ={}))
    ctl.step(state(1, HOME))
    target = HOME + np.radians([120, 0, 0, 0, 0, 0])
    assert ctl.accept(schemas.MoveJoints(target=list(target), speed_scale=1.0)).accepted
    free = _follow(ctl, target, 150)  # 0.6 s of joint 1 accelerating
    assert abs(free[-1][0]) > 0.35 * ctl.v_max[0]

    def cap(i: int) -> None:
        if i == 0:
            ctl.on_limit(schemas.SpeedLimit(stamp=0.0, source="vacuum", scale=0.25, reason="cup pair 2 at 38 kPa"))
            ctl.on_limit(schemas.SpeedLimit(stamp=0.0, source="other", scale=0.5))

    capped = _follow(ctl, target, 150, cap)
    v = np.abs(capped[:, 0])
    assert v[-1] <= 0.25 * ctl.v_max[0] + 1e-6
    decel = np.abs(np.diff(np.concatenate([free[-1:, 0], capped[:, 0]]))) / 0.004
    assert decel.max() <= ctl.a_max[0] * (1 + 1e-6)
    assert ctl.status.limit == "joint 1 speed limit (vacuum cap 0.25)"
    ctl.on_limit(schemas.SpeedLimit(stamp=0.0, source="vacuum", scale=1.0))
    assert ctl.cap == (0.5, "other")
    ctl.on_limit(schemas.SpeedLimit(stamp=0.0, source="other", scale=1.0))
    assert ctl.cap == (1.0, "")
    _follow(ctl, target, 1500)
    assert ctl.status.state == schemas.GoalState.SUCCEEDED


def test_the_scene_state_follows_what_motion_accepted() -> None:
    """``scene_now`` (published for the 3D views) lists the obstacles added and not removed, and the held panel with
    its grasp; a refused change leaves it as it was; a detach clears the grasp."""
    cfg = config.load(environ={})
    ctl = MotionController(cfg)
    ctl.step(state(1, HOME))
    box = schemas.SceneObject(name="panel:tip-1", size=[2.0, 2.0, 0.012],
                              pose=schemas.Pose(parent="world", child="panel:tip-1", p=[-1.1, 1.75, 0.506],
                                                q=[1, 0, 0, 0]))
    grasp = schemas.Pose(parent="tool", child="panel", p=[0.0, 0.0, 0.006], q=[0.0, 1.0, 0.0, 0.0])
    assert ctl.scene(schemas.SceneUpdate(add=[box], attach="tip", T_tool_panel=grasp)).accepted
    assert ctl.scene_now.obstacles == [box] and ctl.scene_now.attached == "tip" and ctl.scene_now.T_tool_panel == grasp
    before = ctl.scene_now
    assert not ctl.scene(schemas.SceneUpdate(remove=["nowhere"])).accepted
    assert ctl.scene_now is before
    assert ctl.scene(schemas.SceneUpdate(remove=["panel:tip-1"], attach="-")).accepted
    assert ctl.scene_now.obstacles == [] and ctl.scene_now.attached == "" and ctl.scene_now.T_tool_panel is None
