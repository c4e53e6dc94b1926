"""Test helpers: a private cell (services.common.localcell), a bus session, and polling with a deadline."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.localcell import ROOT, cell_env, free_port, load, router, services

__all__ = ["ROOT", "bus", "cell_env", "egm_robot", "free_port", "load", "npm_packages", "router", "services",
           "wait_served", "wait_until"]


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


def wait_served(bus: Bus, key: str, timeout: float = 10.0) -> None:
    """Wait until a queryable on ``key`` is known to ``bus``'s session: a queryable just declared elsewhere
    reaches this session through the router some time later, and a query before that has nobody to answer it."""
    querier = bus.session.declare_querier(key)
    try:
        wait_until(lambda: querier.matching_status.matching, timeout, 0.02, f"a queryable on {key}")
    finally:
        querier.undeclare()


def egm_robot(seq: int, t: float, q_deg, motors_on: bool = True, rapid_running: bool = True,
              mci: str = "running") -> bytes:
    """An EgmRobot as a controller sends it, built from ABB's protobuf (abb-robot-client's copy of egm.proto), not
    the simulator's encoder: header, feedback and planned joints [deg] at robot time ``t`` [s], the states."""
    from services.common.egm_proto import egm_pb2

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


def npm_packages(name: str, packages: list[str]) -> Path:
    """The ``node_modules`` of ``packages`` (``pkg@version``) from the npm registry, cached in
    ~/.cache/panel-cell/<name>; nodejs and npm from Debian when missing (root), else the test is skipped saying so."""
    import pytest

    if not (shutil.which("node") and shutil.which("npm")):
        if not shutil.which("apt-get") or os.geteuid() != 0:
            pytest.skip("no node/npm on this machine, and no root apt-get to install them (apt-get install nodejs npm)")
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "--no-install-recommends", "nodejs", "npm"]):
            r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
            if r.returncode != 0:
                pytest.skip(f"could not install nodejs ({' '.join(cmd)}): {r.stderr.strip()[-300:]}")
    folder = Path.home() / ".cache" / "panel-cell" / name
    modules = folder / "node_modules"
    if not all((modules / p.rsplit("@", 1)[0]).is_dir() for p in packages):
        folder.mkdir(parents=True, exist_ok=True)
        r = subprocess.run(["npm", "install", "--prefix", str(folder), "--no-audit", "--no-fund", "--loglevel=error",
                            *packages], capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, f"npm install {packages}: {r.stderr[-2000:]}"
    return modules
