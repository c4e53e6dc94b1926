"""motion's modes through the whole controller, on a perfect robot: barriers, deadman, stop, servo, singularity."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import schemas
from services.common import config
from services.common.frames import matrix_to_pose
from services.egm_gateway.service import Gateway
from services.motion.service import MotionController
from services.motion.timing import PathTiming, joint_move
from services.sim_robot.servo import ServoModel

CFG = config.load(environ={"CELL__MOTION__STATE_TIMEOUT_S": "30"})  # a loaded machine must not look like a lost robot
CELL = CFG.cell()
DT = 0.004


class Robot:
    """A perfect robot: it is where it was commanded; robot time advances one tick per state."""

    def __init__(self, q: np.ndarray) -> None:
        self.ctl = MotionController(CFG)
        self.q, self.seq = np.asarray(q, dtype=float), 0
        self.tick()

    def tick(self, n: int = 1) -> schemas.JointCommand:
        for _ in range(n):
            self.seq += 1
            cmd = self.ctl.step(schemas.JointState(stamp=self.seq * DT, seq=self.seq, position=list(self.q),
                                                   velocity=[0.0] * 6, armed=True))
            self.q = np.asarray(cmd.position)
        return cmd

    def goal(self, goal) -> schemas.GoalReply:
        reply = self.ctl.accept(goal)
        assert reply.accepted, reply.reason
        return reply

    def run(self, limit: int = 5000) -> schemas.MotionStatus:
        while self.ctl.goal_active and limit:
            self.tick()
            limit -= 1
        return self.ctl.status

    def tool(self) -> np.ndarray:
        return CELL.kinematics.fk(self.q, "tool")

    def teleop(self, axes, deadman: bool = True) -> None:
        self.ctl.inputs.put_teleop(schemas.TeleopInput(stamp=time.monotonic(), axes=list(axes), deadman=deadman,
                                                       seq=self.seq))


def floor_distance(robot: Robot) -> float:
    return min(p.distance for p in robot.ctl.safe.collision.proximities(robot.q, 2.0) if p.obstacle == "floor")


def test_jogging_down_stops_at_the_floor_buffer_and_up_is_free() -> None:
    """Jogging the tool down in world, the robot slows inside the influence distance and stops at the 0.25 m
    buffer (never inside it); jogging up from there goes at once at full speed."""
    robot = Robot(CELL.joint_pose("home"))
    robot.goal(schemas.Jog(frame="world", speed_scale=1.0))
    closest = np.inf
    for _ in range(3000):
        robot.teleop([0, 0, -1, 0, 0, 0])
        robot.tick()
        closest = min(closest, floor_distance(robot))
    assert CFG.motion.security_distance - 0.002 <= closest < CFG.motion.security_distance + 0.03
    assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-3  # stopped
    assert "clearance" in robot.ctl.status.limit
    for _ in range(100):
        robot.teleop([0, 0, 1, 0, 0, 0])
        robot.tick()
    v_tool = (CELL.kinematics.jacobian(robot.q, "tool") @ robot.ctl.v_cmd)[:3]
    assert v_tool[2] == pytest.approx(CFG.motion.jog_linear_speed, rel=0.02)
    assert robot.ctl.status.speed_scale > 0.99


def test_deadman_released_or_quiet_stops_the_robot() -> None:
    """With the deadman released, or no teleop input for 100 ms, the jog velocity goes to zero (decelerating)."""
    robot = Robot(CELL.joint_pose("home"))
    robot.goal(schemas.Jog(frame="tool", speed_scale=0.5))
    for _ in range(100):
        robot.teleop([0.5, 0, 0, 0, 0, 0])
        robot.tick()
    assert np.max(np.abs(robot.ctl.v_cmd)) > 0.01
    robot.teleop([0.5, 0, 0, 0, 0, 0], deadman=False)
    robot.tick(150)
    assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-6
    for _ in range(100):  # moving again, then the sender goes quiet
        robot.teleop([0.5, 0, 0, 0, 0, 0])
        robot.tick()
    time.sleep(CFG.motion.deadman_s * 1.5)
    robot.tick(150)
    assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-6


def test_protective_stop_halts_in_the_next_cycle() -> None:
    """A protective stop during a move aborts the goal with its reason at the next state and decelerates."""
    robot = Robot(CELL.joint_pose("home"))
    robot.goal(schemas.MoveJoints(target=list(CELL.joint_pose("above_pickup")), speed_scale=0.5))
    robot.tick(200)
    v_before = robot.ctl.v_cmd.copy()
    robot.ctl.protective_stop(schemas.ProtectiveStop(stamp=1.0, source="ft", kind="force", reason="fz 260 N > 250 N"))
    robot.tick()
    assert robot.ctl.status.state == schemas.GoalState.ABORTED and "260 N" in robot.ctl.status.reason
    assert robot.ctl.mode == "hold"
    assert np.all(np.abs(robot.ctl.v_cmd) <= np.abs(v_before) + 1e-9)
    robot.tick(500)
    assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-6


def test_servo_follows_the_sum_of_fresh_sources_and_stops_when_stale() -> None:
    """Servo mode moves the tool at the summed twist of its sources (tool frame here); a stale source counts
    for nothing, so with every source stale the tool stops."""
    robot = Robot(CELL.joint_pose("above_pickup"))
    robot.goal(schemas.Servo(sources=["pbvs", "compliance"], timeout_s=0.1, ignore_obstacles=["pickup"]))
    p0 = robot.tool()[:3, 3]
    for _ in range(250):
        robot.ctl.inputs.put_twist(schemas.ServoTwist(stamp=0, source="compliance", linear=[0, 0, 0.01],
                                                      angular=[0, 0, 0], frame="tool"))
        robot.ctl.inputs.put_twist(schemas.ServoTwist(stamp=0, source="pbvs", linear=[0.005, 0, 0],
                                                      angular=[0, 0, 0], frame="world"))
        robot.tick()
    R = robot.tool()[:3, :3]
    moved = robot.tool()[:3, 3] - p0
    expected = (R @ [0, 0, 0.01] + [0.005, 0, 0]) * 250 * DT
    assert np.linalg.norm(moved - expected) < 0.1 * np.linalg.norm(expected)
    time.sleep(0.15)
    robot.tick(200)
    assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-6


def test_servo_twist_starts_and_stops_at_the_slew_limit() -> None:
    """A source that appears at full speed, then goes stale: the tool's speed changes by at most the servo slew
    (0.5 m/s²) per cycle, both ways (a step is a jolt the F/T sensor reads as the gripper's inertia)."""
    from services.motion.modes import SERVO_LINEAR_ACCELERATION

    robot = Robot(CELL.joint_pose("above_pickup"))
    robot.goal(schemas.Servo(sources=["pbvs"], timeout_s=0.1, ignore_obstacles=["pickup"], max_linear_speed=0.02))
    speeds = []
    for k in range(120):
        if k < 60:
            robot.ctl.inputs.put_twist(schemas.ServoTwist(stamp=0, source="pbvs", linear=[0.02, 0, 0],
                                                          angular=[0, 0, 0], frame="world"))
        else:
            robot.ctl.inputs.put_twist(schemas.ServoTwist(stamp=0, source="pbvs", linear=[0, 0, 0],
                                                          angular=[0, 0, 0], frame="world"))
        p_before = robot.tool()[:3, 3]
        robot.tick()
        speeds.append(np.linalg.norm(robot.tool()[:3, 3] - p_before) / DT)
    dv = np.abs(np.diff(speeds))
    assert max(speeds) == pytest.approx(0.02, rel=0.05) and speeds[-1] < 1e-4
    assert np.max(dv) <= SERVO_LINEAR_ACCELERATION * DT * 1.05 + 1e-6


def test_a_servo_goal_replacing_a_moving_one_takes_over_its_speed() -> None:
    """A servo goal that replaces one moving the tool (the release's after the place's) starts its slew from the
    tool's speed, not from rest: the speed changes by at most the servo slew per cycle across the switch."""
    from services.motion.modes import SERVO_LINEAR_ACCELERATION

    robot = Robot(CELL.joint_pose("above_pickup"))
    speeds = []

    def tick(vx: float) -> None:
        robot.ctl.inputs.put_twist(schemas.ServoTwist(stamp=0, source="compliance", linear=[vx, 0, 0],
                                                      angular=[0, 0, 0], frame="world"))
        p_before = robot.tool()[:3, 3]
        robot.tick()
        speeds.append(np.linalg.norm(robot.tool()[:3, 3] - p_before) / DT)

    robot.goal(schemas.Servo(sources=["compliance"], timeout_s=0.1, ignore_obstacles=["pickup"], max_linear_speed=0.02))
    for _ in range(60):
        tick(0.02)
    assert speeds[-1] == pytest.approx(0.02, rel=0.05)
    robot.goal(schemas.Servo(sources=["compliance"], timeout_s=0.1, ignore_obstacles=["pickup"], max_linear_speed=0.02))
    for _ in range(60):
        tick(0.0)  # the new law starts from rest
    assert speeds[-1] < 1e-4
    assert np.max(np.abs(np.diff(speeds))) <= SERVO_LINEAR_ACCELERATION * DT * 1.05 + 1e-6


def test_through_the_wrist_singularity_without_a_velocity_spike() -> None:
    """Jogging the wrist towards q5 = 0 in the tool frame, the joint speeds stay within their limits and change
    by at most a_max·dt per cycle; the manipulability barrier keeps w above its floor."""
    q = np.radians([0.0, 10.0, -10.0, 30.0, 6.0, 0.0])
    robot = Robot(q)
    robot.goal(schemas.Jog(frame="tool", speed_scale=1.0))
    v_prev = np.zeros(6)
    ctl = robot.ctl
    J = CELL.kinematics.jacobian(q, "tool")
    direction = J @ np.array([0, 0, 0, 0, -1.0, 0])  # the twist that drives q5 to 0 from here
    axes = np.concatenate([direction[:3] / CFG.motion.jog_linear_speed, direction[3:] / CFG.motion.jog_angular_speed])
    axes = np.clip(axes / np.max(np.abs(axes)), -1, 1)
    for _ in range(750):
        robot.teleop(axes)
        robot.tick()
        assert np.all(np.abs(ctl.v_cmd) <= ctl.v_max + 1e-9)
        assert np.all(np.abs(ctl.v_cmd - v_prev) <= ctl.a_max * DT + 1e-9)
        v_prev = ctl.v_cmd.copy()
        assert ctl.safe._w(robot.q) > CFG.motion.manipulability_min * 0.9


def test_move_tool_goes_in_a_straight_line() -> None:
    """A MoveTool goal 20 cm down ends within 1 mm, and the tool never strays 3 mm from the line on the way."""
    robot = Robot(CELL.joint_pose("above_pickup"))
    T0 = robot.tool()
    T1 = T0.copy()
    T1[2, 3] -= 0.2
    p, q = matrix_to_pose(T1)
    robot.goal(schemas.MoveTool(target=schemas.Pose(parent="world", child="tool", p=list(p), q=list(q)),
                                speed_scale=0.5,
                                ignore_obstacles=["pickup"]))
    off_line = 0.0
    while robot.ctl.goal_active:
        robot.tick()
        d = robot.tool()[:3, 3] - T0[:3, 3]
        off_line = max(off_line, float(np.linalg.norm(d[:2])))
    assert robot.ctl.status.state == schemas.GoalState.SUCCEEDED, robot.ctl.status.reason
    assert np.linalg.norm(robot.tool()[:3, 3] - T1[:3, 3]) < 1e-3
    assert off_line < 0.003


def test_bad_goals_are_refused_with_reasons() -> None:
    """Non-finite targets, unknown paths and out-of-range joints are refused, naming what is wrong."""
    robot = Robot(CELL.joint_pose("home"))
    bad = [
        (schemas.MoveJoints(target=[float("nan")] * 6), "not finite"),
        (schemas.MoveJoints(target=[0, 0, 0, 0, 3.0, 0]), "joint 5"),
        (schemas.FollowPath(path_id="nope"), "no planned path"),
        (schemas.Jog(pivot=[float("inf"), 0, 0]), "pivot"),
    ]
    for goal, words in bad:
        reply = robot.ctl.accept(goal)
        assert not reply.accepted and words in reply.reason


def test_planned_path_runs_and_shared_control_scales_it() -> None:
    """A path planned through motion/plan runs with FollowPath to its last waypoint; under shared control
    nothing moves without the operator's speed (deadman), and it moves at the operator's scale."""
    from test_motion_planner import transport

    q0, wps = transport()
    robot = Robot(q0)
    grasp = matrix_to_pose(np.linalg.inv(CELL.panel("tip").T_panel_grasp.matrix()))
    reply = robot.ctl.scene(schemas.SceneUpdate(attach="tip", T_tool_panel=schemas.Pose(
        parent="tool", child="panel", p=list(grasp[0]), q=list(grasp[1]))))
    assert reply.accepted and reply.attached == "tip"
    plan = robot.ctl.plan(schemas.PlanRequest(waypoints=wps[:2]))
    assert plan.feasible, plan.reason
    robot.goal(schemas.FollowPath(path_id=plan.path_id, shared=True))
    robot.tick(100)
    assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-9  # no operator speed yet
    while robot.ctl.goal_active:
        robot.ctl.inputs.put_speed(schemas.SpeedOverride(stamp=0, scale=1.0))
        robot.tick()
    assert robot.ctl.status.state == schemas.GoalState.SUCCEEDED, robot.ctl.status.reason
    T_end = robot.tool()
    assert np.linalg.norm(T_end[:3, 3] - np.asarray(wps[1].p)) < 0.005


def test_a_hold_keeps_the_obstacles_its_goal_left_out() -> None:
    """Pressed close to a nest by a goal that leaves the nest out, the robot stays there when the goal ends and when
    halted: the nest's barrier does not push it back out of the buffer."""
    robot = Robot(CELL.joint_pose("above_pickup"))
    nest = CELL.nest("pickup").T_world_nest.matrix()
    T = robot.tool()
    T[:3, 3] = [nest[0, 3], nest[1, 3], nest[2, 3] + 0.01]  # cup lips 1 cm above the table: inside its 2 cm buffer
    p, q = matrix_to_pose(T)
    robot.goal(schemas.MoveTool(target=schemas.Pose(parent="world", child="tool", p=list(p), q=list(q)),
                                speed_scale=0.3,
                                ignore_obstacles=["pickup"]))
    assert robot.run().state == schemas.GoalState.SUCCEEDED, robot.ctl.status.reason
    here = robot.tool()[:3, 3].copy()
    robot.tick(200)
    robot.goal(schemas.Halt())
    robot.tick(200)
    assert np.linalg.norm(robot.tool()[:3, 3] - here) < 1e-4


def test_a_fresh_motion_inside_a_buffer_stays_put() -> None:
    """A motion restarted with the robot pressed 1 cm over a nest (inside its 2 cm buffer, nothing left out yet): its
    first hold stays where the robot is instead of escaping the buffer at the acceleration bound (the jolt tripped
    ft's guard, 300 N sideways, on a resumed release)."""
    robot = Robot(CELL.joint_pose("above_pickup"))
    nest = CELL.nest("pickup").T_world_nest.matrix()
    T = robot.tool()
    T[:3, 3] = [nest[0, 3], nest[1, 3], nest[2, 3] + 0.01]
    p, q = matrix_to_pose(T)
    robot.goal(schemas.MoveTool(target=schemas.Pose(parent="world", child="tool", p=list(p), q=list(q)),
                                speed_scale=0.3,
                                ignore_obstacles=["pickup"]))
    assert robot.run().state == schemas.GoalState.SUCCEEDED, robot.ctl.status.reason
    restarted = Robot(robot.q.copy())
    here = restarted.tool()[:3, 3].copy()
    restarted.tick(200)
    assert np.linalg.norm(restarted.tool()[:3, 3] - here) < 1e-4


RETREAT_A = np.radians([122.2, 34.7, -13.0, 0.0, 68.2, -57.8])  # the retreat pose over assembly nest A
ABOVE_PICKUP_WIDE = np.radians([-58.0, 20.0, -5.0, 0.0, 75.0, -58.0])


def test_a_long_swing_slowed_by_a_wall_never_turns_back() -> None:
    """Joint 1 swung 122° and back by 180° with the 2 m gripper passes the left wall, whose barrier slows it: joint
    1's command moves monotonically towards its target (the trajectory waits for the robot; nothing pulls the
    robot back to a reference it overshot) and both goals succeed. (The other joints may give way to the
    barrier, so only the swinging joint is held to this.)"""
    robot = Robot(CELL.joint_pose("home"))
    for target in (RETREAT_A, ABOVE_PICKUP_WIDE):
        start = robot.q.copy()
        direction = np.sign(target[0] - start[0])
        robot.goal(schemas.MoveJoints(target=list(target), speed_scale=0.5))
        last, slowed = robot.q[0], 1.0
        while robot.ctl.goal_active:
            robot.tick()
            assert (robot.q[0] - last) * direction >= -1e-5, np.degrees(robot.q[0] - last)
            last = robot.q[0]
            slowed = min(slowed, getattr(robot.ctl.active, "rate", 1.0))  # the trajectory's clock
        assert robot.ctl.status.state == schemas.GoalState.SUCCEEDED, robot.ctl.status.reason
        assert np.allclose(robot.q, target, atol=1e-3)
    assert slowed < 0.9  # the wall did slow it: this is the case the test is about


def test_the_trajectory_waits_for_a_robot_held_back_by_the_operator() -> None:
    """A shared path whose operator releases the speed mid-stretch: the robot brakes within its limits and
    stops, moving forward only (the reference stays with it), and resumes when the speed comes back."""
    robot = Robot(CELL.joint_pose("home"))
    target = CELL.joint_pose("home") + np.radians([60.0, 10.0, -10.0, 0.0, 0.0, 30.0])
    traj = joint_move(robot.q, np.zeros(6), np.zeros(6), target, robot.ctl.v_max * 0.5, robot.ctl.a_max * 0.5,
                      robot.ctl.j_max * 0.5)
    robot.ctl.paths["p"] = (PathTiming(np.array([robot.q, target]), robot.ctl.v_max * 0.5, robot.ctl.a_max * 0.5,
                                       robot.ctl.j_max * 0.5), frozenset())
    assert traj.duration > 0
    robot.goal(schemas.FollowPath(path_id="p", shared=True))
    direction = np.sign(target - robot.q)
    last = robot.q.copy()
    for k in range(3000):
        if k < 300 or k > 800:
            robot.ctl.inputs.put_speed(schemas.SpeedOverride(stamp=0, scale=1.0))
        else:
            robot.ctl.inputs.put_speed(schemas.SpeedOverride(stamp=0, scale=0.0))
        robot.tick()
        assert np.all((robot.q - last) * direction >= -1e-5), np.degrees(robot.q - last)
        last = robot.q.copy()
        if k == 790:
            assert np.max(np.abs(robot.ctl.v_cmd)) < 1e-6  # stopped while the operator held it
        if not robot.ctl.goal_active:
            break
    assert robot.ctl.status.state == schemas.GoalState.SUCCEEDED, robot.ctl.status.reason


class ServoRobot(Robot):
    """The simulator's joint servo (it lags and is limited like the drives) behind the gateway's own checks: every
    command motion sends must be one the gateway forwards (lead on the measured position, speed, acceleration)."""

    def __init__(self, q: np.ndarray) -> None:
        kin = CELL.kinematics
        self.servo = ServoModel(q, kin.q_lower, kin.q_upper, kin.v_max, CELL.acceleration_limits,
                                CFG.sim.servo_bandwidth_hz)
        self.gateway = Gateway(config.load(environ={"CELL__EGM__PORT": "0"}), lambda _js: None)
        self.gateway.close()  # only its checks are used, not its socket
        self.gateway.forwarded = (0.0, np.asarray(q, float), np.zeros(6))
        self.refusals: list[str] = []
        super().__init__(q)

    def tick(self, n: int = 1) -> schemas.JointCommand:
        for _ in range(n):
            self.seq += 1
            measured = self.servo.q.copy()
            cmd = self.ctl.step(schemas.JointState(stamp=self.seq * DT, seq=self.seq, position=list(measured),
                                                   velocity=list(self.servo.v), armed=True))
            refusal = Gateway._validate(self.gateway, SimpleNamespace(q=measured), cmd)
            if refusal:
                self.refusals.append(f"{self.seq * DT:.3f} s: {refusal}")
            self.servo.set_target(np.asarray(cmd.position), np.asarray(cmd.velocity))
            self.servo.step(DT)
            self.q = np.asarray(cmd.position)
        return cmd


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
@example(seed=-1)  # the two moves of the job that the gateway refused (see the test above)
def test_long_joint_moves_near_the_walls_are_never_refused_by_the_gateway(seed: int) -> None:
    """Random long joint-1 swings (90° to 250°) with the gripper, sometimes holding a panel, past the walls and
    nests at random speed scales, tracked by the simulator's servo: the gateway forwards every command, and the
    goal ends without being aborted."""
    rng = np.random.default_rng(max(seed, 0))
    if seed < 0:
        moves = [(CELL.joint_pose("home"), RETREAT_A, 0.5), (RETREAT_A, ABOVE_PICKUP_WIDE, 0.5)]
        panel = False
    else:
        j1 = rng.uniform(-160, 160)
        j1_to = np.clip(j1 + rng.choice([-1, 1]) * rng.uniform(90, 250), -165, 165)
        start = np.radians([j1, rng.uniform(-10, 40), rng.uniform(-30, 10), rng.uniform(-30, 30), rng.uniform(50, 100),
                            rng.uniform(-90, 90)])
        target = np.radians([j1_to, rng.uniform(-10, 40), rng.uniform(-30, 10), rng.uniform(-30, 30),
                             rng.uniform(50, 100), rng.uniform(-90, 90)])
        moves = [(start, target, float(rng.uniform(0.3, 1.0)))]
        panel = bool(rng.integers(2))
    robot = ServoRobot(moves[0][0])
    if panel:
        grasp = matrix_to_pose(np.linalg.inv(CELL.panel("tip").T_panel_grasp.matrix()))
        robot.ctl.scene(schemas.SceneUpdate(attach="tip", T_tool_panel=schemas.Pose(parent="tool", child="panel",
                                                                                 p=list(grasp[0]), q=list(grasp[1]))))
    for _, target, scale in moves:
        reply = robot.ctl.accept(schemas.MoveJoints(target=list(target), speed_scale=scale))
        assert reply.accepted, reply.reason
        status = robot.run(limit=int(4 * reply.duration / DT) + 2000)
        assert not robot.refusals, robot.refusals[:3]
        assert status.state != schemas.GoalState.ABORTED, status.reason
