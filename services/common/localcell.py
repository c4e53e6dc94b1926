"""A private cell on this machine, for tests and benchmarks: its own cell id, router and ports.

``cell_env()`` gives the ``CELL__`` variables of a cell no other run shares (free router, EGM, RWS,
RDT and API ports), ``router()`` runs its Zenoh router in the calling process, and ``services()``
starts ``python -m services.<name>`` children and stops them (SIGTERM, then SIGKILL).
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

import zenoh

from services.common import config as config_mod
from services.common.bus import zenoh_config
from services.common.config import CellConfig

ROOT = Path(__file__).resolve().parents[2]
STOP_TIMEOUT_S = 10.0
# The simulated controller in lock-step, and the deadlines that keep it lock-step on a loaded machine: the gateway
# waits up to 1 s (wall) for motion's answer to each state instead of re-sending the last command (a robot stopped
# for the cycles motion missed, then a jump to where motion's clock says it is: refused, and a kick to the panel),
# the simulator waits a little longer than that for the gateway, and motion takes only a much longer silence for a
# lost robot state. Robot time then runs as fast as the slowest service, and the figures do not depend on the load.
# The F/T guard's staleness is wall clock: the simulated sensor streams a sample per simulator tick, so its stream
# pauses whenever robot time does (the robot with it); 1 s is the most GuardSet takes (the cell: 20 ms).
# A transport's wall-clock margin beyond its path's duration is minutes here, not the real cell's 30 s: on a
# loaded host robot time runs several times slower than the wall.
LOCKSTEP = {"CELL__SIM__MODE": "lockstep", "CELL__EGM__ANSWER_DEADLINE_S": "1.0", "CELL__EGM__PIPELINE": "0",
            "CELL__SIM__LOCKSTEP_TIMEOUT_S": "1.5",
            "CELL__MOTION__STATE_TIMEOUT_S": "3.0", "CELL__PROCESS__GUARD_STALE_S": "1.0",
            "CELL__PROCESS__TRANSPORT_MARGIN_S": "600"}
log = logging.getLogger("localcell")


def free_port(kind: socket.SocketKind = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cell_env(prefix: str = "t", **overrides: str) -> dict[str, str]:
    """CELL__ variables giving a cell its own id, router, EGM, RWS, RDT and API ports (RWS wired to the sim)."""
    router = f'["tcp/127.0.0.1:{free_port()}"]'
    egm, rws = free_port(socket.SOCK_DGRAM), free_port()
    rdt = free_port(socket.SOCK_DGRAM)
    env = {
        "CELL__CELL_ID": f"{prefix}{uuid.uuid4().hex[:8]}",
        "CELL__BUS__ROUTER_LISTEN": router,
        "CELL__BUS__CONNECT": router,
        "CELL__EGM__PORT": str(egm),  # each wire once, at the cell's end: the simulator takes the other
        "CELL__EGM__RWS_URL": f"http://127.0.0.1:{rws}",
        "CELL__FT__RDT_ADDRESS": f"127.0.0.1:{rdt}",
        "CELL__API__PORT": str(free_port()),
        "CELL__OPCUA__PORT": str(free_port()),
        "CELL__VIZ__PORT": str(free_port()),
    }
    return env | overrides


def tls_env(env: dict[str, str], tls_dir: str | Path) -> dict[str, str]:
    """``env``'s cell on Zenoh's TLS with the certificates of ``cell certs tls_dir`` (bus_security): the same
    loopback router port, every endpoint tls/, peers listening on any port."""
    router = env["CELL__BUS__ROUTER_LISTEN"].replace("tcp/", "tls/")
    return env | {"CELL__BUS__ROUTER_LISTEN": router,
                  "CELL__BUS__CONNECT": env["CELL__BUS__CONNECT"].replace("tcp/", "tls/"),
                  "CELL__BUS__LISTEN": '["tls/127.0.0.1:0"]', "CELL__BUS__TLS_DIR": str(tls_dir)}


def load(env: dict[str, str]) -> CellConfig:
    """The configuration such a cell's services get (the cell file plus these variables)."""
    return config_mod.load(environ=env)


@contextmanager
def router(cfg: CellConfig) -> Iterator[zenoh.Session]:
    """The cell's Zenoh router, in this process."""
    session = zenoh.open(zenoh_config(cfg.bus, router=True))
    try:
        yield session
    finally:
        session.close()


@contextmanager
def services(
    names: list[str], env: dict[str, str], log_dir: Path | None = None
) -> Iterator[dict[str, subprocess.Popen[bytes]]]:
    """``python -m services.<name>`` for each name, output to ``log_dir/<name>.log`` (or stderr)."""
    full_env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(ROOT), **env)
    procs: dict[str, subprocess.Popen[bytes]] = {}
    outputs: list[IO[bytes]] = []
    try:
        for name in names:
            out: IO[bytes] | int = sys.stderr.fileno()
            if log_dir is not None:
                out = open(log_dir / f"{name}.log", "wb")  # noqa: SIM115 - closed below
                outputs.append(out)
            procs[name] = subprocess.Popen([sys.executable, "-m", f"services.{name}"], cwd=ROOT, env=full_env,
                                           stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        yield procs
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for name, proc in procs.items():
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop within %.0f s: killing it", name, STOP_TIMEOUT_S)
                proc.kill()
                proc.wait()
        for out in outputs:
            out.close()
