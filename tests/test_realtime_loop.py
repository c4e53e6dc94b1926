"""The 4 ms loop as a controller that never waits sees it: the gateway and motion in one loop, packet by packet,
with a servo that lags, answers that come late and a motion that misses states; nothing is refused that a healthy
robot does, and a real jump still is."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import msgspec
import numpy as np
import pytest

import schemas
from services.common import config
from services.egm_gateway.service import Gateway
from services.motion.service import MotionController
from tests import cellkit

DT = 0.004
CONTROLLER = ("127.0.0.1", 40000)
HOME = np.radians([0.0, 0.0, 0.0, 0.0, 90.0, 0.0])
FAR = HOME + np.radians([40.0, 0.0, 0.0, 200.0, 0.0, 300.0])
# from one end of joint 6's range to the other: long enough for it to reach its full speed under the jerk limit
WRIST_A, WRIST_B = HOME + np.radians([0, 0, 0, -250, 0, -330]), HOME + np.radians([30, 0, 0, 250, 0, 330])
STAND = {"CELL__EGM__COAST_CYCLES": "0"}  # a late answer stands the stream still at once (the stand-still's tests)


class Loop:
    """A controller that never waits, the gateway and motion: one EGM packet per call of :meth:`tick`.

    The robot follows the targets it was sent ``lag_s`` ago (a pure delay of the IRC5's servo: the measured
    position is the target of lag/4 ms packets before). ``miss`` states are not seen by motion (its process
    stalled): the gateway answers those packets late, with what it sent before. With ``pipeline`` 0 packet k is
    answered with the command of state k (here computed at once, unless ``late_all``); with 1 (the cell's default)
    with the command of state k - 1, and ``late_all`` is then how the loop runs: each command arrives within the
    cycle after its packet.
    """

    def __init__(self, lag_s: float, env: dict[str, str] | None = None, honour_repeats: bool = True,
                 pipeline: int = 0, late_all: bool = False) -> None:
        cfg = config.load(environ={"CELL__EGM__PORT": "0", "CELL__EGM__ANSWER_DEADLINE_S": "0.0",
                                   "CELL__EGM__PIPELINE": str(pipeline),
                                   # the loop runs slower than real time on a loaded machine: not a lost state
                                   "CELL__MOTION__STATE_TIMEOUT_S": "10.0", **(env or {})})
        self.ctl = MotionController(cfg)
        self.miss: set[int] = set()
        self.honour_repeats = honour_repeats
        self.events: list[schemas.DeviceEvent] = []
        self.gw = Gateway(cfg, self._on_state, self.events.append)
        self.delay = deque([HOME.copy()] * (round(lag_s / DT) + 1), maxlen=round(lag_s / DT) + 1)
        self.seq = 0
        self.sent: list[np.ndarray] = []
        self.late_all = late_all  # every command arrives after its packet was answered (before the next one)
        self.stash: list[schemas.JointCommand] = []

    def _on_state(self, js: schemas.JointState) -> None:
        if js.seq in self.miss:
            return
        if not self.honour_repeats:
            js = msgspec.structs.replace(js, repeated=False, sent_position=[])
        cmd = self.ctl.step(js)
        if self.late_all and js.armed:
            self.stash.append(cmd)
        else:
            self.gw.commands.put(cmd)
        if not js.armed:
            self.gw.arm(schemas.ArmRequest(stamp=js.stamp, state_seq=js.seq, position=js.position))

    def tick(self) -> None:
        self.seq += 1
        q = self.delay[0]
        out = self.gw.handle(cellkit.egm_robot(self.seq, self.seq * DT, np.degrees(q)), CONTROLLER, 0.0)
        assert out is not None
        self.gw.flush_decimated()
        while self.stash:
            self.gw.commands.put(self.stash.pop(0))
        self.sent.append(np.asarray(self.gw.sent[1] if self.gw.sent else q))
        self.delay.append(self.sent[-1].copy())

    def run_goal(self, goal: schemas.MotionGoal, limit_s: float = 20.0) -> schemas.GoalState:
        for _ in range(5):
            self.tick()
        reply = self.ctl.accept(goal)
        assert reply.accepted, reply.reason
        start = self.seq
        while self.ctl.status.state == schemas.GoalState.ACTIVE and self.seq - start < limit_s / DT:
            self.tick()
        return self.ctl.status.state

    def close(self) -> None:
        self.gw.close()
        self.ctl.planner.close()


@pytest.mark.parametrize("lag_ms", [10, 20, 40])
def test_a_lagging_robot_at_full_speed_is_not_refused(lag_ms: int) -> None:
    """A move at the axes' full speed, the robot 10, 20 or 40 ms behind its targets (the cell's pipelined loop:
    a command answers the packet after its state's): no command is refused, the watchdog never trips, no answer
    is late and the goal succeeds."""
    loop = Loop(lag_ms / 1e3, pipeline=1, late_all=True)
    try:
        assert loop.run_goal(schemas.MoveJoints(target=WRIST_A.tolist(),
                                                speed_scale=1.0)) == schemas.GoalState.SUCCEEDED
        start = len(loop.sent)
        state = loop.run_goal(schemas.MoveJoints(target=WRIST_B.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        speeds = np.abs(np.diff(np.asarray(loop.sent[start:]), axis=0)) / DT
        assert speeds[:, 5].max() > 0.9 * loop.gw.v_max[5]  # joint 6 did run at (the timing's 95 % of) full speed
        assert loop.gw.stats["late"] == 0
    finally:
        loop.close()


def test_a_robot_lagging_more_than_configured_is_refused() -> None:
    """The lead check is live: the same move with a servo 40 ms behind and a bound set for 5 ms of lag trips."""
    loop = Loop(0.04, env={"CELL__EGM__SERVO_LAG_MAX_S": "0.005"}, pipeline=1, late_all=True)
    try:
        loop.run_goal(schemas.MoveJoints(target=WRIST_A.tolist(), speed_scale=1.0))
        assert loop.gw.stats["refused"] >= 1
        assert any("from the measured position" in e.text for e in loop.events)
    finally:
        loop.close()


@pytest.mark.parametrize("missed", [1, 3, 6])
def test_motion_restarts_at_rest_after_a_stall_and_is_never_refused(missed: int) -> None:
    """motion misses ``missed`` states in the middle of a full-speed move (fewer than the watchdog's cycles): the
    gateway answers them with the target it sent before (the stream stands still there) and says so in the
    next state; motion goes on from that target at rest instead of jumping to where its clock ran on. Nothing is
    refused, the watchdog does not trip, the goal succeeds, and no target sent moves faster than the axes can."""
    loop = Loop(0.02, env=STAND)
    loop.miss = set(range(300, 300 + missed))
    try:
        state = loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.gw.stats["late"] == missed and loop.ctl.restarts_at_rest >= 1
        speeds = np.abs(np.diff(np.asarray(loop.sent), axis=0)) / DT
        assert np.all(speeds <= loop.gw.v_max * loop.gw.config.egm.velocity_margin + 1e-9)
    finally:
        loop.close()


def test_a_motion_that_ignored_the_repeat_would_be_refused() -> None:
    """The control case of the test above: the same stall, motion integrating over the whole gap as if the robot
    had gone on (what it did before the gateway said the stream stood still), is never sent: none of its commands is
    of a stream restarted from the stand-still, so the stream stands until the watchdog trips (or the jump is
    refused), and no target sent moves faster than the axes can."""
    loop = Loop(0.02, env=STAND, honour_repeats=False)
    loop.miss = set(range(300, 306))
    try:
        loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert loop.gw.stats["refused"] + loop.gw.stats["watchdog_trips"] >= 1
        speeds = np.abs(np.diff(np.asarray(loop.sent), axis=0)) / DT
        assert np.all(speeds <= loop.gw.v_max * loop.gw.config.egm.velocity_margin + 1e-9)
    finally:
        loop.close()


def test_a_real_jump_is_still_refused() -> None:
    """A command 9 deg from the last one, one cycle later (a healthy robot lagging 40 ms at full speed leads by
    less than that at joint 6), is refused and the gateway holds."""
    loop = Loop(0.04)
    try:
        for _ in range(5):
            loop.tick()
        assert loop.gw.armed
        q = np.asarray(loop.gw.sent[1]) + np.radians([0, 0, 0, 0, 0, 9.0])
        seq = loop.seq + 1
        loop.miss.add(seq)
        loop.gw.commands.put(schemas.JointCommand(stamp=seq * DT, state_seq=seq, position=q.tolist()))
        loop.tick()
        assert loop.gw.stats["refused"] == 1 and not loop.gw.armed
        assert "joint 6" in loop.events[-1].text
    finally:
        loop.close()


def test_the_decimated_stream_carries_every_fifth_state() -> None:
    """Readers other than motion and ft get every ``egm.decimate``-th state, after the packet is answered."""
    loop = Loop(0.01)
    seen: list[int] = []
    loop.gw.publish_decimated = lambda js: seen.append(js.seq)
    try:
        for _ in range(23):
            loop.tick()
        assert seen == [5, 10, 15, 20]
    finally:
        loop.close()


def test_a_late_command_from_before_a_brake_is_not_sent() -> None:
    """Two late answers in a row at full speed, with no coast: the command motion computed for the first late packet
    (from the stream before it braked) arrives after that packet was answered with the brake's first step; the
    gateway does not send it at the next late packet (it continues a stream the robot left) but brakes on."""
    from services.common.braking import BRAKE_SHARE

    loop = Loop(0.02, env=STAND)
    try:
        for _ in range(5):
            loop.tick()
        assert loop.ctl.accept(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0)).accepted
        for _ in range(300):
            loop.tick()
        late: list[schemas.JointCommand] = []
        original = loop._on_state

        def slow(js: schemas.JointState) -> None:  # motion answers each of two states after its packet's deadline
            if js.seq == loop.seq and not late:
                late.append(loop.ctl.step(js))
                return
            original(js)

        loop.gw.publish_state = slow
        loop.tick()  # answered with the brake's first step; motion's command for it is late
        stale = late.pop()
        loop.gw.commands.put(stale)
        loop.miss.add(loop.seq + 1)
        loop.tick()  # late again: the freshest command predates the brake
        loop.gw.publish_state = original
        assert loop.gw.stats["late"] == 2 and loop.gw.stats["refused"] == 0, [e.text for e in loop.events]
        assert loop.gw.stats["brakes"] == 1 and not np.allclose(loop.sent[-1], stale.position)
        speed = np.diff(np.asarray(loop.sent[-4:]), axis=0) / DT
        assert np.all(np.abs(np.diff(speed, axis=0)) <= BRAKE_SHARE * loop.gw.a_max * DT * (1 + 1e-6) + 1e-9)
        assert np.all(np.abs(speed[-1]) < np.abs(speed[0]) + 1e-12) and np.abs(speed[-1]).max() > 0  # slowing, moving
        assert loop.run_goal(schemas.Halt()) == schemas.GoalState.SUCCEEDED
        assert loop.gw.stats["refused"] == 0
    finally:
        loop.close()


def test_every_answer_late_still_moves_the_robot_one_cycle_behind() -> None:
    """motion answers every state after its packet's deadline (a slow machine): each packet is answered with the
    command of the state before, so the robot follows motion's own stream one cycle late; it is never left
    standing, nothing is refused and the goal succeeds."""
    loop = Loop(0.02)
    loop.late_all = True
    try:
        state = loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.gw.stats["late"] > 100 and loop.ctl.restarts_at_rest <= 2
    finally:
        loop.close()


def test_a_stall_while_every_answer_is_late_resumes() -> None:
    """A stall (motion misses three states) while every answer is late: the stream stands still, then resumes from
    the first command that knows it stood still, one cycle late, instead of standing for good."""
    loop = Loop(0.02, env=STAND)
    loop.late_all = True
    loop.miss = set(range(300, 303))
    try:
        state = loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.ctl.restarts_at_rest >= 1
    finally:
        loop.close()


@pytest.mark.parametrize("missed", [1, 3, 6])
def test_a_stall_in_the_pipelined_loop_restarts_at_rest(missed: int) -> None:
    """The cell's loop (each command answers the packet after its state's) with motion missing ``missed`` states at
    full speed: the packets it could not answer are repeats, and so is the next (its command was computed from the
    state before the stand-still was told), motion restarts from the target they held, nothing is refused, the
    watchdog does not trip and the goal succeeds."""
    loop = Loop(0.02, env=STAND, pipeline=1, late_all=True)
    loop.miss = set(range(300, 300 + missed))
    try:
        state = loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert missed <= loop.gw.stats["late"] <= missed + 1 and loop.ctl.restarts_at_rest >= 1
    finally:
        loop.close()


def _worst_acceleration(loop: Loop, start: int = 0) -> np.ndarray:
    """The largest cycle-to-cycle speed change of the targets sent, per joint, as an acceleration [rad/s²]."""
    speed = np.diff(np.asarray(loop.sent[start:]), axis=0) / DT
    return np.abs(np.diff(speed, axis=0)).max(axis=0) / DT


@pytest.mark.parametrize("coast", [2, 0])
def test_a_late_answer_coasts_along_the_last_command(coast: int) -> None:
    """The cell's loop at full speed, motion missing one state: the gateway answers that packet with the last
    command's continuation at its speed, motion's next command goes on from there, and the stream as sent never
    changes speed faster than the gateway's own acceleration bound; no brake, no restart, nothing refused. The control
    case (``coast_cycles`` 0) brakes the whole motion to rest for the one late answer, and motion restarts from there:
    within the bound too, but a stop the coast spares."""
    loop = Loop(0.02, env={"CELL__EGM__COAST_CYCLES": str(coast)}, pipeline=1, late_all=True)
    loop.miss = {300}
    try:
        for _ in range(5):  # armed (the first command after the arm may restart: it is not the stall's)
            loop.tick()
        base = loop.ctl.restarts_at_rest
        state = loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.gw.stats["late"] == (1 if coast else 2)  # the stand-still after a brake skips the pipelined command
        assert not (_worst_acceleration(loop) > loop.gw._a_bound).any(), _worst_acceleration(loop)
        if coast:
            assert loop.gw.stats["coasts"] == 1 and loop.gw.stats["brakes"] == 0 and loop.ctl.restarts_at_rest == base
        else:
            assert loop.gw.stats["coasts"] == 0 and loop.gw.stats["brakes"] == 1
            assert loop.ctl.restarts_at_rest == base + 1
    finally:
        loop.close()


def test_a_stall_longer_than_the_coast_brakes_and_restarts() -> None:
    """motion misses four states: two are coasted, then the stream brakes along the last coasted target to rest,
    taking none of motion's commands meanwhile, and motion restarts from where it stood; nothing is refused, the
    watchdog does not trip, the goal succeeds, and no target sent changes speed faster than the gateway's bound."""
    loop = Loop(0.02, pipeline=1, late_all=True)
    loop.miss = set(range(300, 304))
    try:
        state = loop.run_goal(schemas.MoveJoints(target=FAR.tolist(), speed_scale=1.0))
        assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.gw.stats["coasts"] == 2 and loop.gw.stats["brakes"] == 1 and loop.ctl.restarts_at_rest >= 1
        assert not (_worst_acceleration(loop) > loop.gw._a_bound).any(), _worst_acceleration(loop)
    finally:
        loop.close()


@pytest.mark.parametrize("lag_ms", [10, 40])
def test_motion_dying_at_full_speed_brakes_within_the_acceleration_limit(lag_ms: int) -> None:
    """motion dies while joint 1 runs at its full speed: the gateway coasts twice, then brakes along the last target
    sent (the watchdog trips on the way and the brake goes on) to rest, where it holds. The targets' deceleration,
    their second difference, stays within BRAKE_SHARE of the robot's acceleration limit on every joint (standing still
    past the coast instead asked 394 rad/s^2 of joint 1, whose limit is 1.5)."""
    from services.common.braking import BRAKE_SHARE, brake_steps

    loop = Loop(lag_ms / 1e3, pipeline=1, late_all=True)
    try:
        for _ in range(5):
            loop.tick()
        assert loop.ctl.accept(schemas.MoveJoints(target=(HOME + np.radians([160, 0, 0, 0, 0, 0])).tolist(),
                                                  speed_scale=1.0)).accepted
        v_max = loop.gw.v_max[0]
        while abs(loop.sent[-1][0] - loop.sent[-2][0]) / DT < 0.9 * v_max:
            loop.tick()
            assert loop.seq < 2000, "joint 1 never reached its full speed"
        died = len(loop.sent)
        v0 = np.diff(np.asarray(loop.sent[-2:]), axis=0)[0] / DT
        loop.miss = set(range(loop.seq + 1, loop.seq + 10**6))
        for _ in range(brake_steps(v0, loop.gw.a_max, DT) + 60):
            loop.tick()
        assert loop.gw.stats["coasts"] == 2 and loop.gw.stats["brakes"] == 1 and loop.gw.stats["refused"] == 0
        assert loop.gw.stats["watchdog_trips"] == 1 and not loop.gw.armed
        speed = np.diff(np.asarray(loop.sent[died - 2:]), axis=0) / DT
        worst = np.abs(np.diff(speed, axis=0)).max(axis=0) / DT
        assert np.all(worst <= BRAKE_SHARE * loop.gw.a_max * (1 + 1e-6) + 1e-9), worst
        assert speed[2, 0] > 0.9 * v_max  # the coasts kept the speed: the brake began from it
        assert np.allclose(speed[-20:], 0.0)  # at rest, and held there
        assert "braking along the last command" in loop.events[-1].text
    finally:
        loop.close()


def test_a_coast_never_leaves_the_joint_range() -> None:
    """A command at a joint's limit moving towards it: the coast would leave the range, so the stream stands."""
    loop = Loop(0.02, pipeline=1)
    try:
        for _ in range(5):
            loop.tick()
        gw = loop.gw
        with gw.lock:
            gw.sent = (gw.sent[0], gw.q_upper.copy())
            gw.sent_speed = np.full(6, 0.1)
            assert gw._coast() is None
            gw.sent = (gw.sent[0], (gw.q_lower + gw.q_upper) / 2)
            assert gw._coast() is not None and gw.stats["coasts"] == 1
    finally:
        loop.close()


def _deliver_late(loop: Loop, due: Callable[[], int]) -> None:
    """motion's commands reach the gateway at the packet ``due()`` names (at the latest ``loop.seq``: on time); the
    arm goes at once, as in the cell."""
    held: list[tuple[int, schemas.JointCommand]] = []

    def on_state(js: schemas.JointState) -> None:
        cmd = loop.ctl.step(js)
        if not js.armed:
            loop.gw.commands.put(cmd)
            loop.gw.arm(schemas.ArmRequest(stamp=js.stamp, state_seq=js.seq, position=js.position))
            return
        held.append((due(), cmd))

    def deliver() -> None:
        for at, cmd in list(held):
            if at <= loop.seq:
                loop.gw.commands.put(cmd)
                held.remove((at, cmd))

    loop.gw.publish_state = on_state
    tick = loop.tick
    loop.tick = lambda: (tick(), deliver())  # type: ignore[method-assign]


@pytest.mark.parametrize("seed", [1])
def test_commands_arriving_late_at_random_are_never_refused(seed: int) -> None:
    """The cell's loop at full speed with one command in five arriving one to three packets after its deadline (a far
    harsher machine than measured: 0.3 % late): coasts, stand-stills and restarts that come late too, nothing
    refused, both goals succeed."""
    rng = np.random.default_rng(seed)
    loop = Loop(0.02, pipeline=1)
    _deliver_late(loop, lambda: loop.seq + (int(rng.choice([1, 1, 2, 3])) if rng.random() < 0.2 else 0))
    try:
        for target in (WRIST_A, WRIST_B):
            state = loop.run_goal(schemas.MoveJoints(target=target.tolist(), speed_scale=1.0), limit_s=40.0)
            assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.gw.stats["coasts"] > 50
    finally:
        loop.close()


@pytest.mark.parametrize("seed", [3])
def test_motion_stalling_in_bursts_is_never_refused(seed: int) -> None:
    """motion stalls now and then for one to five cycles, its commands of those states then arriving together (a
    control step of 12-24 ms, as on the loaded machine): its restarts after a stand-still arrive late too, and it
    restarts again; the gateway takes only the stream it took last, or a restart of the stand-still. Three full-speed
    moves of every joint succeed with nothing refused."""
    rng = np.random.default_rng(seed)
    loop = Loop(0.02, pipeline=1)
    stall_until = [0]

    def due() -> int:
        if loop.seq >= stall_until[0] and rng.random() < 0.02:
            stall_until[0] = loop.seq + int(rng.integers(1, 6))  # the commands of the next states come in a burst
        return max(loop.seq, stall_until[0])

    _deliver_late(loop, due)
    try:
        for target in (HOME + np.radians([30, 20, -10, 150, 20, 200]),
                       HOME + np.radians([-30, -10, 10, -150, -40, -200]),
                       HOME):
            state = loop.run_goal(schemas.MoveJoints(target=target.tolist(), speed_scale=1.0), limit_s=60.0)
            assert state == schemas.GoalState.SUCCEEDED, loop.ctl.status.reason
        assert loop.gw.stats["refused"] == 0 and loop.gw.stats["watchdog_trips"] == 0, [e.text for e in loop.events]
        assert loop.ctl.restarts_at_rest > 20  # the stand-stills and the restarts this is about did happen
    finally:
        loop.close()
