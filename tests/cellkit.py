"""Test helpers: a private cell (services.common.localcell), a bus session, and polling with a deadline."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.localcell import ROOT, cell_env, free_port, load, router, services

__all__ = ["ROOT", "bus", "cell_env", "egm_robot", "free_port", "load", "router", "services", "wait_until"]


@contextmanager
def bus(cfg: CellConfig, name: str = "test") -> Iterator[Bus]:
    b = Bus(cfg, name)
    try:
        yield b
    finally:
        b.close()


def wait_until(predicate: Callable[[], object], timeout: float, period: float = 0.05, what: str = "condition") -> None:
    """Poll ``predicate`` until true; AssertionError naming ``what`` after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(period)
    raise AssertionError(f"{what} not reached within {timeout} s")


def egm_robot(seq: int, t: float, q_deg, motors_on: bool = True, rapid_running: bool = True,
              mci: str = "running") -> bytes:
    """An EgmRobot as a controller sends it, built from ABB's protobuf (abb-robot-client's copy of egm.proto), not
    the simulator's encoder: header, feedback and planned joints [deg] at robot time ``t`` [s], the states."""
    from abb_robot_client._egm_protobuf import egm_pb2

    msg = egm_pb2.EgmRobot()
    msg.header.seqno, msg.header.tm, msg.header.mtype = seq & 0xFFFFFFFF, int(t * 1000), egm_pb2.EgmHeader.MSGTYPE_DATA
    msg.feedBack.joints.joints.extend(float(v) for v in q_deg)
    msg.feedBack.time.sec, msg.feedBack.time.usec = int(t), int(round((t - int(t)) * 1e6))
    msg.planned.joints.joints.extend(float(v) for v in q_deg)
    msg.motorState.state = egm_pb2.EgmMotorState.MOTORS_ON if motors_on else egm_pb2.EgmMotorState.MOTORS_OFF
    msg.mciState.state = {"running": egm_pb2.EgmMCIState.MCI_RUNNING, "stopped": egm_pb2.EgmMCIState.MCI_STOPPED,
                          "error": egm_pb2.EgmMCIState.MCI_ERROR}[mci]
    msg.rapidExecState.state = (egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING if rapid_running
                                else egm_pb2.EgmRapidCtrlExecState.RAPID_STOPPED)
    return msg.SerializeToString()
