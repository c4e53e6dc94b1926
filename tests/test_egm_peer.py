"""egm_gateway and motion against an independent EGM controller written here on ABB's protobuf,
so the gateway is not only tested against our own simulator; and the gateway's RWS I/O."""

from __future__ import annotations

import signal
import socket
import threading
import time

import numpy as np
import pytest

import schemas
from schemas import keys
from services.common.egm_proto import egm_pb2
from tests import cellkit

pytestmark = pytest.mark.slow


class Controller(threading.Thread):
    """A bare EGM controller: every 4 ms an EgmRobot (degrees), the joints step straight to the last answer."""

    def __init__(self, gateway_port: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.004)
        self.addr = ("127.0.0.1", gateway_port)
        self.q_deg = np.array([0.0, 0, 0, 0, 90, 0])
        self.seq = 0
        self.answers = 0
        self.restart_at: int | None = None
        self.halt = threading.Event()
        self.failures: list[str] = []  # what the thread found wrong (an assert there would die with the thread)

    def run(self) -> None:
        t0 = time.perf_counter()
        while not self.halt.is_set():
            self.seq += 1
            if self.restart_at is not None and self.seq == self.restart_at:
                self.seq = 1  # a controller restart: the sequence starts again
                self.restart_at = None
            msg = egm_pb2.EgmRobot()
            msg.header.seqno = self.seq
            msg.header.tm = int((time.perf_counter() - t0) * 1000)
            msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
            msg.feedBack.joints.joints.extend(self.q_deg.tolist())
            msg.motorState.state = egm_pb2.EgmMotorState.MOTORS_ON
            msg.mciState.state = egm_pb2.EgmMCIState.MCI_RUNNING
            msg.rapidExecState.state = egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
            self.sock.sendto(msg.SerializeToString(), self.addr)
            try:
                data, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            answer = egm_pb2.EgmSensor()
            answer.ParseFromString(data)
            if answer.header.mtype != egm_pb2.EgmHeader.MSGTYPE_CORRECTION:
                self.failures.append(f"answer to packet {self.seq} has message type {answer.header.mtype}")
                continue
            self.q_deg = np.asarray(answer.planned.joints.joints, dtype=float)
            self.answers += 1
            time.sleep(0.003)


@pytest.fixture
def cell(tmp_path):
    # a loaded test machine's scheduling stalls are not what these tests are about: 100 ms watchdog
    env = cellkit.cell_env(CELL__EGM__WATCHDOG_CYCLES="25")
    cfg = cellkit.load(env)
    stats: list[schemas.EgmStats] = []
    events: list[schemas.DeviceEvent] = []
    status: list[schemas.MotionStatus] = []
    ctl = Controller(cfg.egm.port)
    with cellkit.router(cfg), cellkit.bus(cfg) as bus:
        bus.subscribe(keys.egm_stats(cfg.cell_id), schemas.EgmStats, stats.append)
        bus.subscribe(keys.device_events(cfg.cell_id, "egm_gateway"), schemas.DeviceEvent, events.append)
        bus.subscribe(keys.motion_status(cfg.cell_id), schemas.MotionStatus, status.append)
        with cellkit.services(["egm_gateway", "motion"], env, tmp_path) as procs:
            cellkit.wait_until(lambda: {"egm_gateway", "motion"} <= bus.alive_services(), 30, 0.2, "services alive")
            ctl.start()
            try:
                cellkit.wait_until(lambda: any(e.kind == "armed" for e in events), 10, what="motion armed the gateway")
                yield cfg, bus, ctl, stats, events, status, procs
            finally:
                ctl.halt.set()
                ctl.join(2)
            assert not ctl.failures, ctl.failures[:5]


def test_move_through_an_independent_controller(cell) -> None:
    """Motion arms the gateway by itself and a move-to goal drives this controller's joints to the target."""
    cfg, bus, ctl, _, _, status, _ = cell
    target = np.radians([10.0, 5.0, -5.0, 0.0, 80.0, 10.0])
    reply = bus.query(keys.motion_goal(cfg.cell_id), schemas.MoveJoints(target=target.tolist()), schemas.GoalReply, 5)
    assert reply.accepted, reply.reason
    cellkit.wait_until(lambda: any(s.goal_id == reply.goal_id and s.state != "active" for s in status),
                       reply.duration + 20, what="goal ended")
    final = [s for s in status if s.goal_id == reply.goal_id][-1]
    assert final.state == schemas.GoalState.SUCCEEDED, final.reason
    assert np.allclose(np.radians(ctl.q_deg), target, atol=1e-3)


def test_watchdog_trip_and_rearm(cell) -> None:
    """Motion stopped (SIGSTOP): the watchdog trips, the robot brakes to rest along its last command and is held
    still there; motion continued (SIGCONT): it re-arms from the measured position with no jump, and a new goal
    runs."""
    cfg, bus, ctl, stats, events, status, procs = cell
    reply = bus.query(keys.motion_goal(cfg.cell_id),
                      schemas.MoveJoints(target=np.radians([20, 0, 0, 0, 90, 0]).tolist(),
                      speed_scale=0.2), schemas.GoalReply, 5)
    time.sleep(reply.duration / 3)
    procs["motion"].send_signal(signal.SIGSTOP)
    try:
        cellkit.wait_until(lambda: any(e.kind == "watchdog" and e.fault for e in events), 3, what="watchdog trip")
        seen = [ctl.q_deg.copy()]

        def at_rest() -> bool:  # the brake's end: the same position over 0.1 s
            time.sleep(0.1)
            seen.append(ctl.q_deg.copy())
            return bool(np.allclose(seen[-1], seen[-2], rtol=0.0, atol=1e-9))

        cellkit.wait_until(at_rest, 3, what="the brake's end")
        q_held = ctl.q_deg.copy()
        time.sleep(0.3)
        assert np.allclose(ctl.q_deg, q_held), f"the robot moved while motion was stopped: {events}"
        assert 0 < q_held[0] < 20, f"held at {q_held[0]:.3f} deg: {events}"
    finally:
        procs["motion"].send_signal(signal.SIGCONT)
    n_armed = sum(e.kind == "armed" for e in events)
    cellkit.wait_until(lambda: sum(e.kind == "armed" for e in events) > n_armed, 5, what="re-armed")
    assert np.allclose(ctl.q_deg, q_held, atol=1e-6), f"re-arming moved the robot: {events}"
    cellkit.wait_until(lambda: any(s.goal_id == reply.goal_id and s.state == "aborted" for s in status), 5,
                       what="the interrupted goal aborted")
    again = bus.query(keys.motion_goal(cfg.cell_id),
                      schemas.MoveJoints(target=np.radians([20, 0, 0, 0, 90, 0]).tolist()),
                      schemas.GoalReply, 5)
    cellkit.wait_until(lambda: any(s.goal_id == again.goal_id and s.state == "succeeded" for s in status),
                       again.duration + 20, what="goal after re-arm")


def test_restart_and_garbage_are_reported(cell) -> None:
    """A controller restart (sequence back to 1) and garbage datagrams show in the gateway's statistics."""
    cfg, bus, ctl, stats, events, _, _ = cell
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for i in range(50):
            s.sendto(bytes([i]) * i, ("127.0.0.1", cfg.egm.port))
    ctl.restart_at = ctl.seq + 10
    cellkit.wait_until(lambda: bool(stats) and stats[-1].restarts >= 1 and stats[-1].malformed >= 49, 5,
                       what="restart and malformed counted")
    assert any(e.kind == "restart" for e in events)
    cellkit.wait_until(lambda: stats[-1].armed, 5, what="re-armed after the restart")
    packets = stats[-1].packets
    cellkit.wait_until(lambda: stats[-1].packets > packets, 5, what="packets counted after the restart")
    assert stats[-1].packet_rate_hz > 0 and stats[-1].latency_median_ms > 0  # rates are load's: bench/, not here


def test_io_through_rws(tmp_path) -> None:
    """The gateway's io query sets and reads the vacuum output and reads a pressure input over RWS (the
    simulator's controller), refuses a bad value and an unknown signal with the controller's reason, and
    answers within its deadline with a clear error when the controller is unreachable."""
    env = cellkit.cell_env(CELL__SIM__CAMERAS="false")
    cfg = cellkit.load(env)
    controllers: list[schemas.ControllerState] = []
    with cellkit.router(cfg), cellkit.bus(cfg) as bus:
        bus.subscribe(keys.controller_state(cfg.cell_id), schemas.ControllerState, controllers.append)
        with cellkit.services(["egm_gateway", "sim_robot"], env, tmp_path) as procs:
            cellkit.wait_until(lambda: {"egm_gateway", "sim_robot"} <= bus.alive_services(), 30, 0.2, "alive")
            key = keys.io_query(cfg.cell_id)
            on = bus.query(key, schemas.IoRequest(signal="Vacuum_enable", op="write", value=1), schemas.IoReply, 5)
            assert on.ok and on.value == 1, on.reason
            p = bus.query(key, schemas.IoRequest(signal="Vacuum_pressure_1"), schemas.IoReply, 5)
            assert p.ok and p.value == pytest.approx(0.0, abs=0.5)
            bad = bus.query(key, schemas.IoRequest(signal="Vacuum_enable", op="write", value=0.5), schemas.IoReply, 5)
            assert not bad.ok and "not a valid digital value" in bad.reason
            unknown = bus.query(key, schemas.IoRequest(signal="Nope"), schemas.IoReply, 5)
            assert not unknown.ok and "Nope" in unknown.reason
            cellkit.wait_until(lambda: any(c.reachable and c.motors_on for c in controllers), 5,
                               what="controller polled")
            procs["sim_robot"].send_signal(signal.SIGSTOP)  # the controller stops answering
            try:
                for _ in range(3):  # each one answered, none left open by the last (its frame in a cycle)
                    t0 = time.monotonic()
                    late = bus.query(key, schemas.IoRequest(signal="Vacuum_enable"), schemas.IoReply, 5)
                    assert not late.ok and "did not answer in time" in late.reason
                    assert time.monotonic() - t0 < cfg.egm.io_timeout_s * 3 + 1
            finally:
                procs["sim_robot"].send_signal(signal.SIGCONT)
