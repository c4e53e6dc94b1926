"""The gateway's handling of each EGM packet: publish, answer, hold, refuse, count."""

from __future__ import annotations

import numpy as np
import pytest

import schemas
from services.common import config
from services.common.egm_proto import egm_pb2
from services.egm_gateway.egm import MalformedPacket, parse_robot
from services.egm_gateway.service import REORDER_WINDOW, Gateway
from services.sim_robot.egm_controller import parse_sensor_message
from tests import cellkit

CONTROLLER = ("127.0.0.1", 40000)


@pytest.fixture
def gw():
    cfg = config.load(environ={"CELL__EGM__PORT": "0", "CELL__EGM__ANSWER_DEADLINE_S": "0.0"})
    published: list[schemas.JointState] = []
    events: list[schemas.DeviceEvent] = []
    stops: list[schemas.ProtectiveStop] = []
    g = Gateway(cfg, published.append, events.append, stops.append)
    g.published, g.events, g.stops = published, events, stops  # type: ignore[attr-defined]
    yield g
    g.close()


def packet(seq: int, q_deg, t: float | None = None, **states) -> bytes:
    """An EgmRobot from ABB's protobuf (tests/cellkit.py), at 4 ms per packet unless ``t`` says when."""
    return cellkit.egm_robot(seq, seq * 0.004 if t is None else t, q_deg, **states)


def command(seq: int, q_deg) -> schemas.JointCommand:
    return schemas.JointCommand(stamp=seq * 0.004, state_seq=seq, position=np.radians(q_deg).tolist())


def answer(data: bytes | None) -> np.ndarray:
    assert data is not None
    parsed = parse_sensor_message(data)
    assert parsed is not None and parsed.planned_rad is not None
    return np.degrees(parsed.planned_rad)


HOME = [0.0, 0.0, 0.0, 0.0, 90.0, 0.0]


def armed(gw, seq: int = 1, q_deg=HOME) -> None:
    """Feed packet ``seq`` and arm the stream from it."""
    gw.handle(packet(seq, q_deg), CONTROLLER, 0.0)
    reply = gw.arm(schemas.ArmRequest(stamp=seq * 0.004, state_seq=seq, position=np.radians(q_deg).tolist()))
    assert reply.armed, reply.reason


def test_state_is_published_in_si(gw) -> None:
    """Each packet becomes a JointState in radians with the robot's time, seq, states and the arming."""
    gw.handle(packet(1, HOME), CONTROLLER, 0.0)
    gw.handle(packet(2, [1.0, 0, 0, 0, 90, 0]), CONTROLLER, 0.004)
    js = gw.published[-1]
    assert js.seq == 2 and js.stamp == pytest.approx(0.008)
    assert js.position[4] == pytest.approx(np.pi / 2)
    assert js.velocity[0] == pytest.approx(np.radians(1.0) / 0.004)
    assert js.motors_on and js.rapid_running and js.egm_state == schemas.EgmState.RUNNING
    assert not js.armed and js.hold_reason


def test_commands_are_ignored_until_armed(gw) -> None:
    """Before motion arms the stream, the answer is the measured position whatever is commanded."""
    gw.commands.put(command(1, [0.1, 0, 0, 0, 90, 0]))
    out = answer(gw.handle(packet(1, [5, 0, 0, 0, 90, 0]), CONTROLLER, 0.0))
    assert out == pytest.approx([5, 0, 0, 0, 90, 0])


def test_arm_refuses_a_jump(gw) -> None:
    """Arming from a position more than one cycle's motion away from the measured one is refused."""
    gw.handle(packet(1, HOME), CONTROLLER, 0.0)
    reply = gw.arm(schemas.ArmRequest(stamp=0.004, state_seq=1, position=np.radians([1.0, 0, 0, 0, 90, 0]).tolist()))
    assert not reply.armed and "joint 1" in reply.reason
    assert not gw.armed


def test_arm_waits_until_the_robot_is_still(gw) -> None:
    """While the measured joints still move (braking after a hold), arming is refused."""
    gw.handle(packet(1, HOME), CONTROLLER, 0.0)
    gw.handle(packet(2, [0.2, 0, 0, 0, 90, 0]), CONTROLLER, 0.0)  # 50 deg/s
    reply = gw.arm(schemas.ArmRequest(stamp=0.008, state_seq=2, position=np.radians([0.2, 0, 0, 0, 90, 0]).tolist()))
    assert not reply.armed and "braking" in reply.reason


def test_armed_fresh_command_is_sent(gw) -> None:
    """Once armed, the command computed from the current packet is what the answer carries (degrees)."""
    armed(gw)
    gw.commands.put(command(2, [0.0005, 0, 0, 0, 90, 0]))  # a gentle first step (0.5 rad/s^2)
    out = answer(gw.handle(packet(2, HOME), CONTROLLER, 0.0))
    assert out == pytest.approx([0.0005, 0, 0, 0, 90, 0])
    assert gw.stats["late"] == 0 and gw.published[-1].armed


def test_stale_command_trips_the_watchdog_until_rearmed(gw) -> None:
    """A command older than watchdog_cycles packets trips the stream: the measured position is held, a fault
    event says why, and fresh commands are not used again until motion re-arms."""
    armed(gw)
    for seq in range(2, 2 + gw.config.egm.watchdog_cycles):
        assert answer(gw.handle(packet(seq, HOME), CONTROLLER, 0.0)) == pytest.approx(HOME)  # late but usable
    out = answer(gw.handle(packet(10, [0.05, 0, 0, 0, 90, 0]), CONTROLLER, 0.0))
    assert out == pytest.approx([0.05, 0, 0, 0, 90, 0])
    assert gw.stats["watchdog_trips"] == 1 and not gw.armed
    assert any(e.fault and e.kind == "watchdog" for e in gw.events)
    gw.commands.put(command(11, [0.06, 0, 0, 0, 90, 0]))  # fresh again, but not re-armed
    assert answer(gw.handle(packet(11, [0.05, 0, 0, 0, 90, 0]), CONTROLLER,
                            0.0)) == pytest.approx([0.05, 0, 0, 0, 90, 0])
    assert not gw.published[-1].armed and "watchdog" in gw.published[-1].hold_reason
    armed(gw, 12, [0.05, 0, 0, 0, 90, 0])
    gw.commands.put(command(13, [0.0505, 0, 0, 0, 90, 0]))
    assert answer(gw.handle(packet(13, [0.05, 0, 0, 0, 90, 0]), CONTROLLER, 0.0))[0] == pytest.approx(0.0505)


@pytest.mark.parametrize(
    "q_cmd, why",
    [
        ([np.nan, 0, 0, 0, 90, 0], "finite"),
        ([0, 0, 0, 0, 121, 0], "limits"),
        ([20, 0, 0, 0, 90, 0], "jumps"),
        ([0.5, 0, 0, 0, 90, 0], "speed"),  # 0.5° in one cycle: 125 °/s on a 100 °/s joint
        ([0.05, 0, 0, 0, 90, 0], "acceleration"),  # from rest to 12.5 °/s in one cycle
    ],
)
def test_unsafe_commands_are_refused(gw, q_cmd, why) -> None:
    """NaN, a target outside the limits, a jump from the measured position, a step over the speed or
    acceleration limit: refused, the stream trips, the measured position is held, and a fault event names it."""
    armed(gw)
    gw.commands.put(command(2, q_cmd))
    out = answer(gw.handle(packet(2, HOME), CONTROLLER, 0.0))
    assert out == pytest.approx(HOME)
    assert gw.stats["refused"] == 1 and why in gw.hold_reason and not gw.armed
    assert gw.events[-1].fault and why in gw.events[-1].text


def test_smooth_commands_pass_validation(gw) -> None:
    """A command stream accelerating within the limits is forwarded cycle after cycle."""
    armed(gw)
    q, v = np.radians(HOME), 0.0
    for seq in range(2, 200):
        v = min(v + 1.0 * 0.004, 1.0)  # 1 rad/s^2 up to 1 rad/s on joint 1
        q = q + np.array([v * 0.004, 0, 0, 0, 0, 0])
        gw.commands.put(schemas.JointCommand(stamp=seq * 0.004, state_seq=seq, position=q.tolist()))
        out = answer(gw.handle(packet(seq, np.degrees(q)), CONTROLLER, 0.0))
        assert out == pytest.approx(np.degrees(q))
    assert gw.armed and gw.stats["refused"] == 0


def test_fuzzed_datagrams_are_dropped(gw) -> None:
    """Thousands of random and truncated datagrams: none answered or published, all counted, none raises."""
    rng = np.random.default_rng(7)
    good = packet(1, HOME)
    n = 0
    for i in range(3000):
        data = rng.bytes(int(rng.integers(0, 200))) if i % 2 else good[: int(rng.integers(0, len(good)))]
        if gw.handle(data, CONTROLLER, 0.0) is None:
            n += 1
    assert gw.stats["malformed"] == n and n > 2900
    assert len(gw.published) == 3000 - n


@pytest.mark.parametrize("data", [b"", b"\x00" * 3, b"\xff" * 40, packet(1, HOME)[:7]])
def test_malformed_packets_are_dropped(gw, data: bytes) -> None:
    """Garbage or a truncated EgmRobot gets no answer, is counted, and nothing is published."""
    assert gw.handle(data, CONTROLLER, 0.0) is None
    assert gw.stats["malformed"] == 1 and not gw.published


def test_packets_from_elsewhere_are_ignored(gw) -> None:
    """Only the configured controller's packets are answered."""
    assert gw.handle(packet(1, HOME), ("127.0.0.2", 40000), 0.0) is None
    assert gw.stats["foreign"] == 1 and not gw.published


def test_controller_restart_is_detected_and_trips(gw) -> None:
    """A sequence number going back is a controller restart: counted, reported, and the stream holds."""
    armed(gw, 100)
    for seq in (101, 102):
        gw.commands.put(command(seq, HOME))
        gw.handle(packet(seq, HOME), CONTROLLER, 0.0)
    gw.handle(packet(1, HOME), CONTROLLER, 0.0)
    assert gw.stats["restarts"] == 1 and not gw.armed
    assert any(e.kind == "restart" for e in gw.events)


def test_a_packet_overtaken_on_the_way_is_dropped_not_a_restart(gw) -> None:
    """Packets 101, 103, then 102 delayed past it (a network that reorders): 102 is not answered (its answer would be
    older than one sent), counted, and the stream stays armed; a sequence far back is still a restart. (The real-time
    fault campaign's 10-30 ms delays once tripped the stream as 'controller restarted: sequence went back to 1255'.)"""
    armed(gw, 100)
    for seq in (101, 103):
        gw.commands.put(command(seq - 1, HOME))
        assert gw.handle(packet(seq, HOME), CONTROLLER, 0.0) is not None
    assert gw.handle(packet(102, HOME), CONTROLLER, 0.0) is None
    assert gw.stats["out_of_order"] == 1 and gw.stats["restarts"] == 0 and gw.armed
    assert [js.seq for js in gw.published][-2:] == [101, 103]  # nothing published for it either
    gw.handle(packet(103 - REORDER_WINDOW, HOME), CONTROLLER, 0.0)
    assert gw.stats["restarts"] == 1 and not gw.armed


@pytest.mark.parametrize("stop, words", [
    ({"motors_on": False}, "robot motors off"),
    ({"rapid_running": False}, "RAPID program stopped"),
    ({"mci": "stopped"}, "EGM motion not running"),
])
def test_a_controller_that_stops_holds_the_stream_stops_the_cell_and_refuses_to_arm(gw, stop, words) -> None:
    """Motors off, RAPID stopped or the EGM motion ended, by the controller's own packet: the stream holds at once
    (the command is not sent), one protective stop names the reason, arming is refused while it lasts, and once
    the controller runs again the stream arms from the measured position (where the robot braked to)."""
    armed(gw, 1)
    moved = [0.5, 0, 0, 0, 90, 0]
    gw.commands.put(command(1, moved))
    out = answer(gw.handle(packet(2, [0.1, 0, 0, 0, 90, 0], **stop), CONTROLLER, 0.0))
    assert out == pytest.approx([0.1, 0, 0, 0, 90, 0])  # the measured position, not the command
    js = gw.published[-1]
    assert not js.armed and words in js.hold_reason
    for seq in range(3, 6):
        gw.handle(packet(seq, [0.1, 0, 0, 0, 90, 0], **stop), CONTROLLER, 0.0)
    assert len(gw.stops) == 1 and gw.stops[0].kind == "controller" and words in gw.stops[0].reason
    assert gw.stats["controller_stops"] == 1
    assert any(e.kind == "controller" and e.fault for e in gw.events)
    here = np.radians([0.1, 0, 0, 0, 90, 0]).tolist()
    reply = gw.arm(schemas.ArmRequest(stamp=5 * 0.004, state_seq=5, position=here))
    assert not reply.armed and words in reply.reason
    gw.handle(packet(6, [0.1, 0, 0, 0, 90, 0]), CONTROLLER, 0.0)  # running again
    reply = gw.arm(schemas.ArmRequest(stamp=6 * 0.004, state_seq=6, position=here))
    assert reply.armed, reply.reason
    assert gw.stops[-1:] == gw.stops[:1]  # no stop for a controller that runs


def test_parse_rejects_missing_feedback() -> None:
    """An EgmRobot without joint feedback is malformed, with the reason said."""
    msg = egm_pb2.EgmRobot()
    msg.header.seqno = 1
    with pytest.raises(MalformedPacket, match="feedback"):
        parse_robot(msg.SerializeToString())


def test_sim_controller_talks_to_abb_robot_client() -> None:
    """abb-robot-client's own EGM client reads our EgmRobot and its EgmSensor is understood by the sim."""
    import socket

    from abb_robot_client.egm import EGM

    from services.sim_robot.egm_controller import EgmControllerSocket

    port = cellkit.free_port(socket.SOCK_DGRAM)
    client = EGM(port=port)
    ctl = EgmControllerSocket(("127.0.0.1", port))
    try:
        ctl.send(packet(5, [1, 2, 3, 4, 5, 6]))
        ok, state = client.receive_from_robot(timeout=2.0)
        assert ok and state.joint_angles == pytest.approx([1, 2, 3, 4, 5, 6])
        assert state.motors_on and state.rapid_running
        assert client.send_to_robot(np.array([6.0, 5, 4, 3, 2, 1]))
        import select

        select.select([ctl.fileno()], [], [], 2.0)
        (data,) = ctl.receive_all()
        parsed = parse_sensor_message(data)
        assert parsed is not None and np.degrees(parsed.planned_rad) == pytest.approx([6, 5, 4, 3, 2, 1])
    finally:
        client.close()
        ctl.close()


def _run_up(gw, v_share) -> tuple[int, np.ndarray, list[np.ndarray]]:
    """Arm at home and command a run-up at 0.8 of the acceleration limits to ``v_share`` of the axis speeds, each
    packet's measured position the target answered before it (a servo without lag): (last seq, speed, targets)."""
    dt = 0.004
    armed(gw, 1)
    meas = np.radians(HOME)
    gw.handle(packet(2, np.degrees(meas)), CONTROLLER, 0.0)  # answered with the arm position
    q, v, top = meas.copy(), np.zeros(6), gw.v_max * np.asarray(v_share)
    targets = [meas.copy()]
    seq = 2
    while np.any(v < top - 1e-12):
        seq += 1
        v = np.minimum(v + 0.8 * gw.a_max * dt, top)
        q = q + v * dt
        gw.commands.put(schemas.JointCommand(stamp=(seq - 1) * dt, state_seq=seq - 1, position=q.tolist(),
                                             velocity=v.tolist(), source="trajectory"))
        meas = np.radians(answer(gw.handle(packet(seq, np.degrees(meas)), CONTROLLER, 0.0)))
        targets.append(meas)
    assert gw.armed and gw.stats["refused"] == 0 and np.allclose(targets[-1], q)
    return seq, v, targets


def test_a_refused_command_at_speed_brakes_from_the_last_one_sent(gw) -> None:
    """A command that jumps, sent while joint 1 runs at half its axis speed: refused, and the stream brakes from the
    last target sent at its speed, the targets' deceleration (their second difference) within BRAKE_SHARE of the
    acceleration limit, to rest, where it stays (before: a target at the measured position, 0.87 rad/s gone in one
    4 ms cycle)."""
    from services.common.braking import BRAKE_SHARE, brake_steps

    seq, v, targets = _run_up(gw, [0.5, 0, 0, 0, 0, 0])
    meas = targets[-1]
    seq += 1
    gw.commands.put(schemas.JointCommand(stamp=(seq - 1) * 0.004, state_seq=seq - 1, position=(meas + 0.5).tolist(),
                                         velocity=v.tolist()))
    meas = np.radians(answer(gw.handle(packet(seq, np.degrees(meas)), CONTROLLER, 0.0)))
    targets.append(meas)
    assert gw.stats["refused"] == 1 and not gw.armed
    n = brake_steps(v, gw.a_max, 0.004) + 20
    for _ in range(n):
        seq += 1
        meas = np.radians(answer(gw.handle(packet(seq, np.degrees(meas)), CONTROLLER, 0.0)))
        targets.append(meas)
    speed = np.diff(np.array(targets), axis=0) / 0.004
    assert np.all(np.abs(np.diff(speed, axis=0)) / 0.004 <= BRAKE_SHARE * gw.a_max * (1 + 1e-6) + 1e-9)
    assert np.allclose(speed[-10:], 0.0) and speed[-n, 0] > 0.95 * v[0]  # braking from its speed, not stopped
