"""sim_robot, egm_gateway and motion as real processes on loopback, talking EGM over UDP and Zenoh."""

from __future__ import annotations

import os
import signal
import socket
import time

import numpy as np
import pytest

import schemas
from schemas import keys
from services.common.localcell import LOCKSTEP
from tests import cellkit

pytestmark = pytest.mark.slow

TARGET_DEG = [-58.0, 20.0, -5.0, 0.0, 75.0, -58.0]


class Cell:
    """Three services and a test bus session recording what they publish."""

    def __init__(self, tmp_path, **env: str) -> None:
        self.env = cellkit.cell_env(**env)
        self.cfg = cellkit.load(self.env)
        self.tmp_path = tmp_path
        self.truth: list[schemas.SimTruth] = []
        self.status: list[schemas.MotionStatus] = []
        self.health: dict[str, schemas.ServiceHealth] = {}

    def __enter__(self) -> Cell:
        self._router = cellkit.router(self.cfg)
        self._router.__enter__()
        self._bus_cm = cellkit.bus(self.cfg)
        self.bus = self._bus_cm.__enter__()
        cid = self.cfg.cell_id
        self.bus.subscribe(keys.sim_truth(cid), schemas.SimTruth, self.truth.append)
        self.bus.subscribe(keys.motion_status(cid), schemas.MotionStatus, self.status.append)
        self.bus.subscribe(keys.health_all(cid), schemas.ServiceHealth, lambda h: self.health.__setitem__(h.service, h))
        self._svc_cm = cellkit.services(["egm_gateway", "motion", "sim_robot"], self.env, self.tmp_path)
        self.procs = self._svc_cm.__enter__()
        cellkit.wait_until(lambda: {"egm_gateway", "motion", "sim_robot"} <= self.bus.alive_services(), 30, 0.2,
                           "all three services alive")
        cellkit.wait_until(lambda: bool(self.truth) and self.truth[-1].egm_session, 10, what="EGM session up")
        cellkit.wait_until(lambda: "motion" in self.health and self.health["motion"].ok, 10,
                           what="motion armed the gateway")
        return self

    def __exit__(self, *exc: object) -> None:
        self._svc_cm.__exit__(None, None, None)
        self._bus_cm.__exit__(None, None, None)
        self._router.__exit__(None, None, None)

    def goal(self, target_deg: list[float], speed_scale: float = 0.5) -> schemas.GoalReply:
        goal = schemas.MoveJoints(target=np.radians(target_deg).tolist(), speed_scale=speed_scale)
        reply = self.bus.query(keys.motion_goal(self.cfg.cell_id), goal, schemas.GoalReply, 5.0)
        assert reply.accepted, reply.reason
        return reply

    def wait_goal(self, goal_id: str, timeout: float) -> schemas.MotionStatus:
        def ended() -> bool:
            return any(s.goal_id == goal_id and s.state != schemas.GoalState.ACTIVE for s in self.status)

        cellkit.wait_until(ended, timeout, what=f"goal {goal_id} ended")
        return next(s for s in self.status if s.goal_id == goal_id and s.state != schemas.GoalState.ACTIVE)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_move_to_reaches_target(tmp_path, mode: str) -> None:
    """A move-to goal ends SUCCEEDED, and the simulator's true joints are within 1e-3 rad of the target."""
    env = {"CELL__SIM__MODE": mode, "CELL__SIM__CAMERAS": "false"}
    if mode == "lockstep":
        env |= LOCKSTEP
    else:
        env["CELL__EGM__WATCHDOG_CYCLES"] = "25"  # a loaded test machine's stall is not what this test is about
    with Cell(tmp_path, **env) as cell:
        reply = cell.goal(TARGET_DEG)
        status = cell.wait_goal(reply.goal_id, reply.duration + 30)
        assert status.state == schemas.GoalState.SUCCEEDED, status.reason
        time.sleep(0.1)
        q_true = np.asarray(cell.truth[-1].q)
        assert np.max(np.abs(q_true - np.radians(TARGET_DEG))) < 1e-3
        # the tool really moved: from home (x 1.46 m) to above the pick-up nest (y < -1 m)
        assert cell.truth[-1].T_world_tool.p[1] < -1.0


def test_goal_outside_limits_is_refused(tmp_path) -> None:
    """A target beyond a joint limit is refused with the joint named, and the robot does not move."""
    with Cell(tmp_path, **LOCKSTEP) as cell:
        q_before = np.asarray(cell.truth[-1].q)
        goal = schemas.MoveJoints(target=np.radians([0, 100, 0, 0, 90, 0]).tolist())
        reply = cell.bus.query(keys.motion_goal(cell.cfg.cell_id), goal, schemas.GoalReply, 5.0)
        assert not reply.accepted and "joint 2" in reply.reason
        time.sleep(0.3)
        assert np.allclose(cell.truth[-1].q, q_before, atol=1e-9)


def test_killed_motion_robot_holds(tmp_path) -> None:
    """SIGKILL of motion in mid-move: the gateway holds the measured position, the robot stops within 0.5 s."""
    with Cell(tmp_path, CELL__SIM__MODE="realtime") as cell:
        reply = cell.goal(TARGET_DEG, speed_scale=0.3)
        time.sleep(reply.duration / 3)
        os.kill(cell.procs["motion"].pid, signal.SIGKILL)
        time.sleep(0.5)
        q1 = np.asarray(cell.truth[-1].q)
        time.sleep(0.5)
        q2 = np.asarray(cell.truth[-1].q)
        assert np.max(np.abs(q2 - q1)) < 1e-6, "robot still moving after its commands stopped"
        assert np.max(np.abs(q2 - np.radians(TARGET_DEG))) > 0.05, "it was stopped in mid-move"
        def tripped() -> bool:
            health = cell.health.get("egm_gateway")
            return health is not None and health.counters.get("watchdog_trips", 0) >= 1

        cellkit.wait_until(tripped, 3, what="a watchdog trip counted")


def test_gateway_survives_garbage_datagrams(tmp_path) -> None:
    """Random bytes and truncated protobufs sent to the gateway are counted and dropped; EGM keeps running."""
    with Cell(tmp_path, CELL__SIM__MODE="realtime", CELL__SIM__CAMERAS="false",
              CELL__EGM__WATCHDOG_CYCLES="25") as cell:
        rng = np.random.default_rng(1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for _ in range(200):
                s.sendto(rng.bytes(int(rng.integers(1, 300))), ("127.0.0.1", cell.cfg.egm.port))
            s.sendto(b"\x0a\x05\x08", ("127.0.0.1", cell.cfg.egm.port))  # truncated EgmRobot header
        seen = len(cell.truth)
        time.sleep(1.5)
        assert len(cell.truth) > seen + 50 and cell.truth[-1].egm_session
        cellkit.wait_until(lambda: cell.health["egm_gateway"].counters.get("malformed", 0) >= 150, 3,
                           what="malformed datagrams counted")
        reply = cell.goal([10, 0, 0, 0, 90, 0])
        assert cell.wait_goal(reply.goal_id, reply.duration + 20).state == schemas.GoalState.SUCCEEDED


def test_lost_gateway_ends_egm_session(tmp_path) -> None:
    """With no EGM answers for the comm timeout, the simulated controller ends the session and holds: the gateway
    killed while the robot moves, the robot comes to rest and stays there."""
    with Cell(tmp_path, CELL__SIM__MODE="realtime", CELL__SIM__COMM_TIMEOUT_S="0.3") as cell:
        cell.goal([40, 0, 0, 0, 90, 0])

        def speed() -> float:  # [rad/s] of joint 1 over the last two truths
            a, b = cell.truth[-2], cell.truth[-1]
            return abs(b.q[0] - a.q[0]) / max(b.stamp - a.stamp, 1e-6)

        cellkit.wait_until(lambda: len(cell.truth) > 2 and speed() > 0.05, 10, what="the robot moving")
        os.kill(cell.procs["egm_gateway"].pid, signal.SIGKILL)
        cellkit.wait_until(lambda: not cell.truth[-1].egm_session, 3, what="EGM session ended")
        cellkit.wait_until(lambda: speed() < 1e-6, 5, what="the robot at rest")
        q = list(cell.truth[-1].q)
        time.sleep(0.5)
        assert np.allclose(cell.truth[-1].q, q, atol=1e-9)  # it holds there
