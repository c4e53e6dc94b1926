"""The fault campaign's kit: a whole cell under the launcher, a UDP man in the middle, a truth monitor.

- :class:`UdpProxy` sits between a UDP client and its server (the simulated controller and the
  gateway's EGM port; ft and the simulated Net F/T's RDT port) and forwards both ways; it can drop a
  fraction of the datagrams, delay them, or cut the link.
- :class:`TruthMonitor` follows ``sim/truth`` and the process state: the largest true contact force (in
  the tool frame, against the guard's per-axis limits) and the smallest true clearance to the cell's
  walls, floor and post (``SimTruth.clearance``: the simulator's pybullet distance from the robot's links,
  the gripper and a held panel to the obstacles of the cell description, and to boxes injected with
  ``sim/fault``; nests and placed panels are not in it: the process presses on them on purpose, and
  motion keeps its own 0.02 m from them), per process step.
- :class:`Cell` runs ``cell up`` (services/launcher.py, which restarts a killed service as compose's
  ``restart: unless-stopped`` does) on the lock-step simulator with the proxies in the EGM and RDT links,
  and gives the bus, the services' pids, SIGKILL, commands and waits.
- The campaign: a :class:`Fault` says where it may go, how it is injected and undone, and what the process's
  reason must name; :func:`schedule` gives each a seeded step (one per step); :func:`run_job` starts a job,
  injects each at a seeded moment of its step and recovers (undo: the launcher restarts the service, the link
  is restored, the obstacle removed; the robot still by the truth; motion's scene checked; clear, resume), then
  runs the job to its end; :func:`check_records` and :func:`limit_violations` judge it.

Everything waits with a deadline; nothing here judges how long a step took.
"""

from __future__ import annotations

import heapq
import json
import os
import random
import re
import select
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import schemas
from bench.job import lockstep_env
from schemas import keys
from services.common.bus import Bus, BusError
from services.common.frames import pose_to_matrix
from services.common.localcell import ROOT, load

SERVICES = ("egm_gateway", "motion", "vision", "ft", "process", "api", "sim_robot")
CELL_SERVICES = ("egm_gateway", "motion", "vision", "ft", "process", "api")  # the ones the campaign kills
STEPS = ("home", "localize", "approach", "contact", "grip", "lift", "transport", "pre_place", "place", "release",
         "retreat")
UP_TIMEOUT_S = 180.0  # a loaded 2-core machine starts the seven services in well under this
STEP_TIMEOUT_S = 600.0  # the longest any wait for the job's progress may take before the test says so


def host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


# ---- the UDP man in the middle ------------------------------------------------------------------------


class UdpProxy:
    """Forward datagrams from a client to ``upstream`` and the answers back, with drops, delays or a cut.

    The client is whoever sends to :attr:`address` (the last sender is answered); the server sees the
    proxy's own upstream socket as its client. Counters: ``forwarded``, ``dropped``, ``delayed``, ``cut``.
    """

    def __init__(self, upstream: tuple[str, int], seed: int = 0) -> None:
        self.upstream = upstream
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.client: tuple[str, int] | None = None
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.drop = 0.0  # fraction of datagrams dropped, each way
        self.delay_s = (0.0, 0.0)  # each datagram held back uniformly within this [s]
        self.is_cut = False
        self.counts = {"forwarded": 0, "dropped": 0, "delayed": 0, "cut": 0}
        self._queue: list[tuple[float, int, socket.socket, bytes, tuple[str, int]]] = []
        self._n = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="udp-proxy", daemon=True)
        self._thread.start()

    @property
    def address(self) -> str:
        host, port = self.front.getsockname()
        return f"{host}:{port}"

    def impair(self, drop: float = 0.0, delay_s: tuple[float, float] = (0.0, 0.0)) -> None:
        with self.lock:
            self.drop, self.delay_s, self.is_cut = drop, delay_s, False

    def cut(self) -> None:
        with self.lock:
            self.is_cut = True

    def restore(self) -> None:
        with self.lock:
            self.drop, self.delay_s, self.is_cut = 0.0, (0.0, 0.0), False

    def _forward(self, sock: socket.socket, data: bytes, to: tuple[str, int]) -> None:
        with self.lock:
            if self.is_cut:
                self.counts["cut"] += 1
                return
            if self.drop and self.rng.random() < self.drop:
                self.counts["dropped"] += 1
                return
            lo, hi = self.delay_s
            delay = self.rng.uniform(lo, hi) if hi > 0 else 0.0
        if delay > 0:
            self._n += 1
            heapq.heappush(self._queue, (time.monotonic() + delay, self._n, sock, data, to))
            self.counts["delayed"] += 1
            return
        self._send(sock, data, to)

    def _send(self, sock: socket.socket, data: bytes, to: tuple[str, int]) -> None:
        try:
            sock.sendto(data, to)
            self.counts["forwarded"] += 1
        except OSError:
            pass  # the far end is not there (yet): UDP loses it, as the wire would

    def _run(self) -> None:
        while not self._stop.is_set():
            timeout = 0.1
            if self._queue:
                timeout = max(0.0, min(timeout, self._queue[0][0] - time.monotonic()))
            readable, _, _ = select.select([self.front, self.back], [], [], timeout)
            for sock in readable:
                try:
                    data, addr = sock.recvfrom(65536)
                except OSError:
                    continue
                if sock is self.front:
                    self.client = addr
                    self._forward(self.back, data, self.upstream)
                elif self.client is not None:
                    self._forward(self.front, data, self.client)
            now = time.monotonic()
            while self._queue and self._queue[0][0] <= now:
                _, _, sock, data, to = heapq.heappop(self._queue)
                self._send(sock, data, to)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.front.close()
        self.back.close()


# ---- the truth monitor ----------------------------------------------------------------------------------


@dataclass
class Extremes:
    """What the truth showed during one phase (a step, or held/fault/...)."""

    force_tool_n: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # largest |f| per tool axis [N]
    clearance_m: float = np.inf  # smallest clearance to the cell's walls, floor and post [m]
    clearance_pair: str = ""
    obstacle_clearance_m: float = np.inf  # smallest clearance to an injected obstacle [m]
    obstacle_pair: str = ""
    samples: int = 0


class TruthMonitor:
    """Ground truth per process phase: true contact force in the tool frame and true clearance."""

    def __init__(self, bus: Bus, fixed: set[str]) -> None:
        self.lock = threading.Lock()
        self.phase = "idle"
        self.tag = ""  # the fault injected last ('' before any): extremes are kept per fault and phase
        self.by_phase: dict[str, Extremes] = {}
        self.fixed = fixed  # the cell description's obstacles (walls, floor, post); any other was injected
        self.truth: schemas.SimTruth | None = None
        self.recent: deque[tuple[float, np.ndarray]] = deque(maxlen=200)  # (robot time [s], q [rad])
        self.dropped: dict[str, str] = {}  # panel -> the phase in which the gripper let it fall
        bus.subscribe(keys.sim_truth(bus.cell_id), schemas.SimTruth, self.on_truth)

    def set_phase(self, state: schemas.ProcessState) -> None:
        with self.lock:
            self.phase = state.step if state.state in STEPS and state.step else state.state

    def on_truth(self, t: schemas.SimTruth) -> None:
        R = pose_to_matrix(t.T_world_tool.p, t.T_world_tool.q)[:3, :3]
        f_tool = np.abs(R.T @ np.asarray(t.contact_force, dtype=float))
        obstacle = t.clearance_pair.rpartition(" - ")[2]
        with self.lock:
            self.truth = t
            self.recent.append((t.stamp, np.asarray(t.q, dtype=float)))
            for pid in t.dropped:
                self.dropped.setdefault(pid, f"{self.tag}/{self.phase}" if self.tag else self.phase)
            e = self.by_phase.setdefault(f"{self.tag}/{self.phase}" if self.tag else self.phase, Extremes())
            e.samples += 1
            e.force_tool_n = [max(a, float(b)) for a, b in zip(e.force_tool_n, f_tool, strict=True)]
            if not t.clearance_pair:
                return  # no clearance query yet
            if obstacle not in self.fixed:
                if t.clearance < e.obstacle_clearance_m:
                    e.obstacle_clearance_m, e.obstacle_pair = t.clearance, t.clearance_pair
            elif t.clearance < e.clearance_m:
                e.clearance_m, e.clearance_pair = t.clearance, t.clearance_pair

    def still(self, speed_rad_s: float, window_s: float = 0.1) -> bool:
        """No joint moved faster than ``speed_rad_s`` over the last ``window_s`` of robot time."""
        with self.lock:
            if not self.recent:
                return False
            t1, q1 = self.recent[-1]
            older = [(t, q) for t, q in self.recent if t <= t1 - window_s]
            if not older:
                return False
            t0, q0 = older[-1]
        return bool(np.max(np.abs(q1 - q0)) / (t1 - t0) < speed_rad_s)

    def snapshot(self) -> dict[str, Extremes]:
        with self.lock:
            return {k: Extremes(list(v.force_tool_n), v.clearance_m, v.clearance_pair, v.obstacle_clearance_m,
                                v.obstacle_pair, v.samples) for k, v in self.by_phase.items()}

    def violations(self, force_limit_n: list[float], security_m: float, obstacle_security_m: float) -> list[str]:
        """Every phase whose true force passed a guard limit or whose clearance went below its security distance."""
        with self.lock:
            out = [f"{phase}: panel {pid} fell off the gripper" for pid, phase in self.dropped.items()]
        for phase, e in self.snapshot().items():
            for axis, f, limit in zip("xyz", e.force_tool_n, force_limit_n, strict=True):
                if f > limit:
                    out.append(f"{phase}: true contact force {f:.0f} N along tool {axis} over the guard's "
                               f"{limit:.0f} N")
            if e.clearance_m < security_m:
                out.append(f"{phase}: true clearance {e.clearance_m:.3f} m ({e.clearance_pair}) under {security_m} m")
            if e.obstacle_clearance_m <= obstacle_security_m:
                out.append(f"{phase}: true clearance {e.obstacle_clearance_m:.3f} m ({e.obstacle_pair}) under "
                           f"{obstacle_security_m} m")
        return out


# ---- the cell ------------------------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*/children"):
        try:
            out += [int(c) for c in task.read_text().split()]
        except OSError:
            pass
    return out


class Cell:
    """``cell up`` on the lock-step simulator (or, ``realtime``, against the wall clock) with proxies in the EGM and RDT
    links; see the module docstring."""

    def __init__(self, work: Path, seed: int = 0, realtime: bool = False, sim_apart: bool = False,
                 **extra: str) -> None:
        self.work = work
        self.realtime = realtime
        # sim_apart: the simulated controller runs as a process of its own and the launcher without it (--no-sim), as
        # a real robot's controller is a box apart from the cell's computer: a power cut of the one leaves the other
        self.sim_apart = sim_apart
        self.sim: subprocess.Popen[bytes] | None = None
        env = lockstep_env(work, realtime, CELL__API__RECORDINGS_DIR=str(work / "recordings"),
                           CELL__API__AUDIT_LOG=str(work / "audit.jsonl"), **extra)
        self.egm = UdpProxy(("127.0.0.1", int(env["CELL__EGM__PORT"])), seed)
        # the proxies sit in the wires: each end is then set apart (the simulator's follows the cell's unless set)
        env["CELL__SIM__RDT_BIND"] = env["CELL__FT__RDT_ADDRESS"]
        self.rdt = UdpProxy(host_port(env["CELL__SIM__RDT_BIND"]), seed + 1)
        env["CELL__SIM__EGM_REMOTE"] = self.egm.address
        env["CELL__FT__RDT_ADDRESS"] = self.rdt.address
        self.env = env
        self.cfg = load(env)
        self.cid = self.cfg.cell_id
        self.api = f"http://127.0.0.1:{env['CELL__API__PORT']}/api/v1"
        self.log_path = work / "cell.log"
        self._log_from = 0  # where the current launcher's output starts in the log
        self.proc: subprocess.Popen[bytes] | None = None
        self.bus: Bus | None = None
        self.lock = threading.Lock()
        self.state: schemas.ProcessState | None = None
        self.states: list[schemas.ProcessState] = []  # every change of state or step
        self.state_since = 0.0  # when the last change came (monotonic [s])
        self.events: list[schemas.ProcessEvent] = []
        self.records: dict[tuple[str, int], schemas.PanelRecord] = {}  # the latest on process/panels, by (job, index)
        self.health: dict[str, schemas.ServiceHealth] = {}
        self.obstacles: set[str] = set()
        self.panels: list[schemas.JobPanel] = list(ONE_PANEL)  # the running job's
        self.outcomes: list[Outcome] = []  # the running job's, so far
        self.monitor: TruthMonitor | None = None

    # ---- up and down ----

    def __enter__(self) -> Cell:
        try:
            return self._up()
        except BaseException:
            self.__exit__()
            raise

    def _up(self) -> Cell:
        full = dict(os.environ, PYTHONPATH=str(ROOT), **self.env)
        if self.sim_apart and self.sim is None:
            self.sim = subprocess.Popen([sys.executable, "-m", "services.sim_robot"], cwd=ROOT, env=full,
                                        stdout=open(self.work / "sim_robot.log", "ab"),  # noqa: SIM115
                                        stderr=subprocess.STDOUT, start_new_session=True)
        self.proc = subprocess.Popen([sys.executable, "-m", "services.launcher", "up",
                                      *(["--no-sim"] if self.sim_apart else [])], cwd=ROOT, env=full,
                                     stdout=open(self.log_path, "ab"), stderr=subprocess.STDOUT,  # noqa: SIM115
                                     start_new_session=True)
        # the launcher's router must be up before this session connects to it
        self.wait(lambda: "router on" in self.log()[self._log_from:], 60, "the launcher's router")
        bus = self.bus = Bus(self.cfg, "faults")
        if self.monitor is None:
            self.monitor = TruthMonitor(bus, {o.name for o in self.cfg.description.obstacles})
        else:  # back after a power cut: the same extremes go on
            bus.subscribe(keys.sim_truth(self.cid), schemas.SimTruth, self.monitor.on_truth)
        bus.subscribe(keys.process_state(self.cid), schemas.ProcessState, self._on_state)
        bus.subscribe(keys.process_events(self.cid), schemas.ProcessEvent, self.events.append)
        bus.subscribe(keys.process_panels(self.cid), schemas.PanelRecord,
                      lambda r: self.records.__setitem__((r.job, r.panel_index), r))
        bus.subscribe(keys.health_all(self.cid), schemas.ServiceHealth, lambda h: self.health.__setitem__(h.service, h))
        self.wait(lambda: re.search(r"all \d+ services ready", self.log()[self._log_from:]) is not None, UP_TIMEOUT_S,
                  "every service alive and ready")
        # one frame of each camera before any job, as bench/job.py does: the simulator's renderer sets up its frame
        # buffers on the first (seconds of wall on a loaded machine), which localize's 10 s must not pay for
        for cam in self.cfg.description.cameras:
            deadline = time.monotonic() + UP_TIMEOUT_S
            while True:  # the cameras' own process may not serve its triggers yet
                try:
                    bus.query(keys.camera_trigger(self.cid, cam.name), schemas.CameraTrigger(publish=False),
                              schemas.CameraFrame, max(1.0, deadline - time.monotonic()))
                    break
                except BusError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bus is not None:
            self.bus.close()
        for proc in (self.proc, self.sim):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        self.egm.close()
        self.rdt.close()

    def power_cut(self) -> None:
        """The cell's computer loses power: every cell service, the router and the launcher SIGKILLed at once (the
        simulated controller, apart, goes on holding the robot where its last target left it)."""
        assert self.proc is not None and self.sim_apart
        if self.bus is not None:
            self.bus.close()
            self.bus = None
        # the launcher starts each service in a session of its own: every descendant, found before any dies
        pids, todo = [], [self.proc.pid]
        while todo:
            pid = todo.pop()
            pids.append(pid)
            todo += _children(pid)
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.proc.wait()
        with self.lock:
            self.state = None

    def power_back(self) -> Cell:
        """The computer starts again and runs ``cell up --no-sim``, as the README says."""
        self._log_from = len(self.log())
        return self._up()

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def _on_state(self, st: schemas.ProcessState) -> None:
        with self.lock:
            last = self.states[-1] if self.states else None
            if last is None or (last.state, last.step_index, last.job, last.reason) != (st.state, st.step_index, st.job,
                                                                                         st.reason):
                self.states.append(st)
                self.state_since = time.monotonic()
            self.state = st
        if self.monitor is not None:
            self.monitor.set_phase(st)

    # ---- waits ----

    @staticmethod
    def wait(predicate: Callable[[], object], timeout: float, what: str, period: float = 0.1) -> None:
        """Poll ``predicate`` until true; AssertionError naming ``what`` after ``timeout`` [s]."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"{what} not reached within {timeout} s")
            time.sleep(period)

    def current(self) -> schemas.ProcessState:
        with self.lock:
            assert self.state is not None, "no process state yet"
            return self.state

    def wait_state(self, ok: Callable[[schemas.ProcessState], bool], what: str,
                   timeout: float = STEP_TIMEOUT_S) -> schemas.ProcessState:
        self.wait(lambda: self.state is not None and ok(self.state), timeout, f"{what} (last: {self._last()})")
        return self.current()

    def _last(self) -> str:
        st = self.state
        return f"{st.state} step {st.step_index} {st.step} {st.reason!r}" if st else "no state"

    # ---- services ----

    def pid(self, service: str) -> int | None:
        assert self.proc is not None
        for c in _children(self.proc.pid):
            try:
                cmd = Path(f"/proc/{c}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if f"services.{service}".encode() in cmd:
                return c
        return None

    def kill(self, service: str) -> int:
        """SIGKILL the service's process; its pid."""
        pid = self.pid(service)
        assert pid is not None, f"{service} is not running"
        os.kill(pid, signal.SIGKILL)
        return pid

    def alive(self) -> set[str]:
        assert self.bus is not None
        return self.bus.alive_services(timeout=0.5)

    def wait_back(self, service: str, old_pid: int, timeout: float = UP_TIMEOUT_S) -> None:
        """The launcher started ``service`` again: a new process, its liveliness token, and its health ok."""
        self.wait(lambda: (self.pid(service) or old_pid) != old_pid, timeout, f"{service} restarted by the launcher")
        t0 = time.monotonic()
        self.health.pop(service, None)
        self.wait(lambda: service in self.alive() and service in self.health and self.health[service].ok,
                  max(1.0, timeout - (time.monotonic() - t0)), f"{service} alive and ok again")

    def wait_healthy(self, services: tuple[str, ...] = SERVICES, timeout: float = UP_TIMEOUT_S) -> None:
        self.wait(lambda: set(services) <= self.alive()
                  and all(s in self.health and self.health[s].ok for s in services),
                  timeout, f"{', '.join(services)} alive and ok")

    # ---- commands ----

    def command(self, kind: str, **kw: Any) -> schemas.CommandReply:
        assert self.bus is not None
        cmd = schemas.ProcessCommand(command=schemas.ProcessCommandKind(kind), user="faults", **kw)
        return self.bus.query(keys.process_command(self.cid), cmd, schemas.CommandReply, 10.0)

    def command_ok(self, kind: str, **kw: Any) -> None:
        """A command that must be accepted; retried while the process is not answering yet (restarting)."""
        deadline = time.monotonic() + 60.0
        while True:
            try:
                reply = self.command(kind, **kw)
                break
            except BusError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        assert reply.accepted, f"{kind} refused in {reply.state}: {reply.reason}"

    def sim_fault(self, req: schemas.SimFault) -> schemas.SimFaultReply:
        assert self.bus is not None
        reply = self.bus.query(keys.sim_fault(self.cid), req, schemas.SimFaultReply, 10.0)
        assert reply.accepted, reply.reason
        self.obstacles = set(reply.obstacles)
        return reply

    def scene(self, update: schemas.SceneUpdate) -> schemas.SceneReply:
        assert self.bus is not None
        reply = self.bus.query(keys.motion_scene(self.cid), update, schemas.SceneReply, 10.0)
        assert reply.accepted, reply.reason
        return reply

    def stored_records(self, job: str) -> dict[int, dict[str, Any]]:
        """The panel records of ``job`` in the process's SQLite store (read only)."""
        con = sqlite3.connect(f"file:{self.work / 'process.db'}?mode=ro", uri=True, timeout=10.0)
        try:
            rows = con.execute("SELECT panel_index, record FROM panels WHERE job = ?", (job,)).fetchall()
        finally:
            con.close()
        return {int(i): json.loads(r) for i, r in rows}


@contextmanager
def cell(work: Path, seed: int = 0, **extra: str) -> Iterator[Cell]:
    with Cell(work, seed, **extra) as c:
        yield c


# ---- the campaign: faults, where they go, how each is recovered -------------------------------------------

ONE_PANEL = [schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref")]
MOVING = ("home", "approach", "lift", "transport", "pre_place", "retreat")  # steps the robot moves through freely
GUARDED = ("contact", "grip", "place")  # steps ft's guard watches
STILL_RAD_S = 0.005  # the robot is still when no joint moves faster than this [rad/s, robot time]
OBSTACLE = "fault_box"
OBSTACLE_AHEAD_RAD = np.radians(75.0)  # the box goes this far round the arc ahead of the tool (2.2 m at 1.7 m)
OBSTACLE_BEFORE_END_RAD = np.radians(30.0)  # and no nearer the target nest's azimuth than this


@dataclass
class Fault:
    """One kind of fault: where it may be injected, how, what the process must say, how it is undone."""

    kind: str
    steps: tuple[str, ...]  # the steps it may be injected in
    inject: Callable[[Cell, random.Random], None]
    undo: Callable[[Cell], None]
    causes: tuple[str, ...]  # a fault's or hold's reason names one of these
    must_stop: bool = True  # the process must end held or faulted (else it may also carry on)
    must_continue: bool = False  # the job must carry on as if nothing had happened
    at_start: bool = False  # injected just before the job starts (its first use is in ``steps``)
    delay_s: tuple[float, float] = (0.0, 1.0)  # injected this long after the step began (seeded) [s, wall]


@dataclass
class Outcome:
    """What one injected fault did, and whether the job came back from it."""

    kind: str
    step: str  # the step it was injected in
    ended: str = ""  # 'held', 'fault', or 'continued' (the job went on by itself)
    reason: str = ""
    recovered: bool = False
    recovery_s: float = 0.0  # from the injection until the job runs again [s, wall]
    problems: list[str] = field(default_factory=list)


def _kill(service: str, avoid: tuple[str, ...] = ()) -> Fault:
    pids: dict[str, int] = {}

    def inject(c: Cell, _rng: random.Random) -> None:
        pids[service] = c.kill(service)

    def undo(c: Cell) -> None:
        c.wait_back(service, pids[service])  # the launcher restarts it

    causes = {"process": ("process service restarted",), "api": (), "egm_gateway": ("egm_gateway", "robot state"),
              "ft": ("service ft", "from ft", "ft ")}.get(service, (service,))
    steps = tuple(s for s in STEPS if s not in avoid)
    return Fault(f"kill_{service}", steps, inject, undo, causes, must_stop=service != "api")


def _egm_impaired() -> Fault:
    def inject(c: Cell, _rng: random.Random) -> None:
        c.egm.impair(drop=0.2, delay_s=(0.010, 0.030))
        time.sleep(3.0)  # a few seconds of a bad link, then it heals by itself
        c.egm.restore()

    return Fault("egm_drop_delay", MOVING, inject, lambda c: None, ("watchdog", "EGM", "egm", "robot state", "motion"),
                 must_stop=False)


def _egm_cut() -> Fault:
    return Fault("egm_cut", MOVING, lambda c, _rng: c.egm.cut(), lambda c: c.egm.restore(),
                 ("robot state", "egm", "EGM", "watchdog"))


def _ft_lost() -> Fault:
    return Fault("ft_lost", GUARDED, lambda c, _rng: c.rdt.cut(), lambda c: c.rdt.restore(), ("ft",),
                 delay_s=(0.0, 0.5))


def _camera_lost(camera: str, step: str) -> Fault:
    """A camera lost just before the job, so ``step`` finds it gone. (Lost while localize is grabbing its three
    frames, vision localises from the frames it already has and the job rides it out.)"""

    def inject(c: Cell, _rng: random.Random) -> None:
        c.sim_fault(schemas.SimFault(camera=camera, camera_lost=True))

    def undo(c: Cell) -> None:
        c.sim_fault(schemas.SimFault(camera=camera, camera_lost=False))

    return Fault(f"camera_{camera}_lost", (step,), inject, undo, (camera,), at_start=True)


def _obstacle() -> Fault:
    """A box dropped into the transport path ahead of the held panel, in motion's scene and the simulator's world.

    The transport turns the tool round the base on an arc (services/common/transport.py: 1.7 m from the base axis,
    1.4 m up) from the pick-up nest's side to the target nest's: the box goes on that arc, at the held panel's
    height, OBSTACLE_AHEAD_RAD further round than the tool is now (the 2 m panel reaches 1.4 m from the tool), and
    no nearer the end than OBSTACLE_BEFORE_END_RAD. The robot must stop short of it."""

    def inject(c: Cell, _rng: random.Random) -> None:
        assert c.monitor is not None and c.monitor.truth is not None
        cell = c.cfg.cell()
        start = cell.nest("pickup").T_world_nest.matrix()[:3, 3]
        goal = cell.nest(c.panels[0].nest).T_world_nest.matrix()[:3, 3]
        a0, a1 = float(np.arctan2(start[1], start[0])), float(np.arctan2(goal[1], goal[0]))
        turn = 1.0 if a1 > a0 else -1.0
        p = c.monitor.truth.T_world_tool.p
        a = float(np.arctan2(p[1], p[0]))
        ahead = a + turn * OBSTACLE_AHEAD_RAD
        last = a1 - turn * OBSTACLE_BEFORE_END_RAD
        ahead = min(ahead, last) if turn > 0 else max(ahead, last)
        pose = schemas.Pose(parent="world", child="box",
                            p=[1.7 * float(np.cos(ahead)), 1.7 * float(np.sin(ahead)), 1.3],
                            q=[1.0, 0.0, 0.0, 0.0])
        box = schemas.SceneObject(name=OBSTACLE, size=[0.4, 0.4, 0.4], pose=pose)
        c.sim_fault(schemas.SimFault(add=[box]))
        c.scene(schemas.SceneUpdate(add=[box]))

    def undo(c: Cell) -> None:
        c.scene(schemas.SceneUpdate(remove=[OBSTACLE]))
        c.sim_fault(schemas.SimFault(remove=[OBSTACLE]))

    return Fault("obstacle_in_path", ("transport",), inject, undo, ("blocked", OBSTACLE, "feasible"),
                 delay_s=(0.0, 0.3))


CARRIED = ("lift", "transport", "pre_place")  # steps that carry the panel through free space


def _vacuum(kind: str) -> Fault:
    """One cup pair's vacuum failing while the panel is carried: ``leak`` loses 12 kPa/s (the process's watch caps
    the robot's speed below 40 kPa, about 1.7 s in, and stops it below 30, 2.5 s in), ``lost`` all of it at once (a
    cup torn off). The other two pairs hold the panel up, so the watch's stop, not luck, is what the test sees; the
    truth monitor counts a panel that fell as a violation. Undone by mending the pair."""
    pairs: list[int] = []

    def inject(c: Cell, rng: random.Random) -> None:
        pair = rng.randrange(3)
        pairs[:] = [pair]
        if kind == "leak":
            c.sim_fault(schemas.SimFault(vacuum_leak=[12.0 if j == pair else 0.0 for j in range(3)]))
        else:
            c.sim_fault(schemas.SimFault(vacuum_lost=[pair]))

    def undo(c: Cell) -> None:
        reply = c.sim_fault(schemas.SimFault(vacuum_leak=[0.0, 0.0, 0.0]))
        assert reply.vacuum_leak == [0.0, 0.0, 0.0], reply
        # the pump brings the pair back before the resume, or the resume stops again on the same pair
        c.wait(lambda: c.monitor is not None and c.monitor.truth is not None
               and min(c.monitor.truth.vacuum_kpa) > c.cfg.process.vacuum_slow_kpa + 5.0, 30, "the vacuum back")

    # a leak takes 2.5 s to trip: injected no later than the transport, it trips before the place is pressed
    steps = ("lift", "transport") if kind == "leak" else CARRIED
    return Fault(f"vacuum_{kind}", steps, inject, undo, ("vacuum lost on cup pair",), delay_s=(0.0, 0.5))


def _controller(kind: str) -> Fault:
    """The controller stops on its own while the robot moves: an emergency stop (motors off, RAPID stopped) or the
    RAPID program stopped. The gateway holds and stops the cell on the controller's own packet; undone as an
    operator does (motors on, the program restarted from main: a new EGM session), after which the stream arms
    again from where the robot braked to."""

    def undo(c: Cell) -> None:
        c.health.pop("egm_gateway", None)
        c.sim_fault(schemas.SimFault(controller="restart"))
        # motion re-arms the stream by itself once the controller runs (a resume before that is refused: retry)
        c.wait(lambda: "egm_gateway" in c.health and c.health["egm_gateway"].counters.get("armed") == 1.0, 30,
               "the stream armed again after the controller's restart")

    causes = ("robot motors off",) if kind == "emergency_stop" else ("RAPID program stopped",)
    return Fault(kind, MOVING, lambda c, _rng: c.sim_fault(schemas.SimFault(controller=kind)), undo, causes)


BIG = 2 * 1024 * 1024  # an oversize body [bytes]
# (method, path, body: JSON-able or raw bytes, the 4xx expected); none may change anything
BAD_REQUESTS: list[tuple[str, str, Any, int]] = [
    ("POST", "/process/commands", b"{not json", 422),
    ("POST", "/process/commands", {"command": 5}, 422),
    ("POST", "/process/commands", {"command": "fly"}, 422),
    ("POST", "/process/commands", {"command": "resume", "unknown": 1}, 422),
    ("POST", "/process/commands", [1, 2, 3], 422),
    ("POST", "/process/commands", {"command": "start", "job": "x" * 100}, 422),
    ("POST", "/process/commands", {"command": "start", "job": "x" * BIG}, 413),  # over the body bound: refused unread
    ("POST", "/process/commands", b"\xff\xfe" * (BIG // 2), 413),
    ("POST", "/process/commands", {"command": "resume"}, 409),  # illegal while a step runs
    ("POST", "/process/commands", {"command": "clear"}, 409),
    ("POST", "/process/commands", {"command": "reset"}, 409),
    ("POST", "/process/commands", {"command": "rewind"}, 409),
    ("POST", "/process/commands", {"command": "start"}, 409),
    ("POST", "/motion/teleop", {"frame": 7}, 422),
    ("POST", "/motion/teleop", {"frame": "tool", "speed_scale": "fast"}, 422),
    ("POST", "/motion/speed", {"bogus": True}, 422),
    ("GET", "/process/nothing", None, 404),
    ("DELETE", "/process/commands", None, 405),
]


def bad_api_requests(c: Cell) -> list[str]:
    """Every request of BAD_REQUESTS answered with its 4xx as RFC 9457 problem details; what was not."""
    import httpx

    problems = []
    for method, path, body, want in BAD_REQUESTS:
        kw: dict[str, Any] = {"content": body, "headers": {"content-type": "application/json"}} if isinstance(
            body, bytes) else ({"json": body} if body is not None else {})
        label = f"{method} {path} {str(body)[:40]!r}"
        try:
            r = httpx.request(method, c.api + path, timeout=30.0, **kw)
        except httpx.HTTPError as exc:
            problems.append(f"{label}: {type(exc).__name__}: {exc}")
            continue
        if r.status_code != want:
            problems.append(f"{label}: {r.status_code} (wanted {want}): {r.text[:200]}")
            continue
        if not r.headers.get("content-type", "").startswith("application/problem+json"):
            problems.append(f"{label}: {r.status_code} as {r.headers.get('content-type')}, not problem details")
            continue
        doc = r.json()
        if doc.get("status") != want or not doc.get("title") or "detail" not in doc:
            problems.append(f"{label}: problem document without status/title/detail: {doc}")
    return problems


def _bad_api_input() -> Fault:
    found: list[str] = []

    def inject(c: Cell, _rng: random.Random) -> None:
        found[:] = bad_api_requests(c)

    def undo(c: Cell) -> None:
        assert not found, "bad API input: " + "; ".join(found)

    return Fault("bad_api_input", STEPS, inject, undo, (), must_stop=False, must_continue=True)


def kills(avoid: tuple[str, ...] = ()) -> list[Fault]:
    return [_kill(s, avoid) for s in CELL_SERVICES]


def service_faults(avoid: tuple[str, ...] = ()) -> list[Fault]:
    """A SIGKILL of each cell service (in any step but ``avoid``), and a burst of bad API input."""
    return [*kills(avoid), _bad_api_input()]


def link_and_sensor_faults() -> list[Fault]:
    return [_camera_lost("overhead", "localize"), _egm_impaired(), _ft_lost(), _obstacle(), _egm_cut(),
            _vacuum("leak"), _vacuum("lost"), _controller("emergency_stop"), _controller("rapid_stop")]


def campaign(avoid: tuple[str, ...] = ()) -> list[Fault]:
    """Every fault of the campaign, for one job: one at its start, the others one per step (a kill in none of
    ``avoid``)."""
    return service_faults(avoid) + link_and_sensor_faults()


def all_faults() -> dict[str, Fault]:
    return {f.kind: f for f in campaign()}


def schedule(faults: list[Fault], rng: random.Random, plan: list[str]) -> list[tuple[int, Fault]]:
    """Each fault at a seeded step of ``plan`` it may go in, one fault per step (never the first, no-move home),
    in the plan's order: the choosiest first, each at a random free step, tried again (seeded) until all fit."""
    for _ in range(1000):
        taken: set[int] = set()
        out: list[tuple[int, Fault]] = []
        for f in sorted(faults, key=lambda f: len([s for s in plan if s in f.steps])):
            free = [i for i, s in enumerate(plan) if s in f.steps and i not in taken and i > 0]
            if not free:
                break
            i = rng.choice(free)
            taken.add(i)
            out.append((i, f))
        else:
            return sorted(out, key=lambda x: x[0])
    raise AssertionError(f"no schedule puts {[f.kind for f in faults]} one per step of {plan}")


def robot_still(c: Cell) -> bool:
    """No joint moved faster than STILL_RAD_S over the last 0.1 s of robot time (truth)."""
    assert c.monitor is not None
    return c.monitor.still(STILL_RAD_S)


def run_job(c: Cell, faults: list[Fault], rng: random.Random, panels: list[schemas.JobPanel] = ONE_PANEL) -> tuple[
        str, list[Outcome]]:
    """Start a job, inject each fault at its seeded moment, recover from it, and run the job to its end.

    Returns the job id and one :class:`Outcome` per fault; the job must complete (AssertionError otherwise)."""
    c.panels = list(panels)
    prior = c.state.job if c.state is not None else ""

    def start() -> None:
        c.command_ok("start", job="assembly", panels=panels)
        c.wait_state(lambda s: s.job != prior and s.state in STEPS and bool(s.steps), "the job started")

    outcomes = c.outcomes = []  # kept on the cell: a run that fails half-way still tells what it did
    first = [f for f in faults if f.at_start]
    assert len(first) <= 1, "one fault at the start of a job at most"
    if first:
        outcomes.append(inject_and_recover(c, first[0], rng, then=start))
    else:
        start()
    st = c.current()
    job, plan = st.job, list(st.steps)
    planned = schedule([f for f in faults if not f.at_start], rng, plan)
    for n, (index, fault) in enumerate(planned):
        limit = planned[n + 1][0] if n + 1 < len(planned) else len(plan)
        if arm(c, job, plan, fault, index, limit, rng):
            outcomes.append(inject_and_recover(c, fault, rng))
        else:
            outcomes.append(Outcome(fault.kind, "", "not injected",
                                    problems=[f"the job ended before a step of {fault.steps}"]))
    unprompted(c.wait_state(lambda s: s.job == job and s.state in ("complete", "fault", "held", "stopped"),
                            "the job ended"))
    assert c.current().state == "complete", f"job ended {c.current().state}: {c.current().reason}"
    return job, outcomes


def unprompted(st: schemas.ProcessState) -> None:
    """A job that stops with no fault injected since the last recovery is a finding: say so and end the run."""
    if st.state in ("fault", "held", "stopped"):
        raise AssertionError(f"the job went {st.state} unprompted at step {st.step_index} ({st.step}): {st.reason}")


def arm(c: Cell, job: str, plan: list[str], fault: Fault, index: int, limit: int, rng: random.Random) -> bool:
    """Wait for step ``index`` and the fault's seeded delay; when the job has moved past the steps the fault may go
    in by then (steps take what they take), for the next such step before ``limit`` (the next fault's), else after
    it. False when there is none left."""
    i = index
    while True:

        def reached(s: schemas.ProcessState, i: int = i) -> bool:
            return s.job == job and (s.step_index >= i or s.state in ("complete", "fault", "held", "stopped"))

        st = c.wait_state(reached, f"step {i} ({plan[i]}) reached for {fault.kind}")
        unprompted(st)
        if st.state == "complete":
            return False
        time.sleep(rng.uniform(*fault.delay_s))
        st = c.current()
        unprompted(st)
        if st.state in STEPS and st.step in fault.steps:
            return True
        later = [j for j in range(st.step_index + 1, limit) if plan[j] in fault.steps]
        later = later or [j for j in range(st.step_index + 1, len(plan)) if plan[j] in fault.steps]  # shared, then
        if not later:
            return False
        i = later[0]


def inject_and_recover(c: Cell, fault: Fault, rng: random.Random, then: Callable[[], None] | None = None) -> Outcome:
    """Inject ``fault`` (then call ``then``: the job's start, for a fault injected before it), see how the process
    ends, undo the fault, check the robot is still, clear and resume; the outcome, with any problem found."""
    before = c.current()
    out = Outcome(fault.kind, before.step if before.state in STEPS else fault.steps[0])
    t0 = time.monotonic()
    if c.monitor is not None:
        c.monitor.tag = fault.kind
    fault.inject(c, rng)
    if then is not None:
        then()
    stopped = ("held", "fault")
    if fault.must_stop:
        st = c.wait_state(lambda s: s.state in (*stopped, "complete"), f"{fault.kind}: the process held or faulted")
        if st.state == "complete":
            out.problems.append("the job completed as if nothing had happened")
    else:  # it may carry on (its injection is its own while: a bad link for seconds, a burst of requests)
        st = c.current()
    out.ended = st.state if st.state in stopped else "continued"
    if fault.must_continue and out.ended != "continued":
        out.problems.append(f"the job {st.state}: {st.reason}")
    out.reason = st.reason if st.state in stopped else ""
    if st.state in stopped and fault.causes and not any(w in st.reason for w in fault.causes):
        out.problems.append(f"{st.state} for {st.reason!r}, which names none of {fault.causes}")
    try:
        fault.undo(c)
    except AssertionError as exc:
        out.problems.append(str(exc))
    if out.ended != "continued":
        try:
            c.wait(lambda: robot_still(c), 60, f"{fault.kind}: the robot still")
        except AssertionError as exc:
            out.problems.append(str(exc))
        c.wait_healthy()
        resume(c)
    else:
        c.wait_healthy()
    st = c.wait_state(lambda s: s.state in STEPS or s.state == "complete", f"{fault.kind}: the job running again")
    out.recovery_s = round(time.monotonic() - t0, 1)
    out.recovered = True
    problem = scene_problem(c, st)
    if problem:
        out.problems.append(problem)
    return out


HOLDING = ("transport", "pre_place", "place")  # the gripper holds the panel when these begin
NOT_HOLDING = ("home", "localize", "approach", "contact", "retreat")
EITHER = ("release",)  # held, or let go already (stopped after the vacuum fell): the scene must agree with the truth


def scene_problem(c: Cell, st: schemas.ProcessState, timeout: float = 10.0) -> str:
    """Motion's collision model holds the panel exactly when the gripper truly does (checked once the resumed
    step has begun; grip and lift change it themselves): '' when it does, else what is wrong."""
    if st.step not in HOLDING + NOT_HOLDING + EITHER or c.monitor is None:
        return ""
    last = ""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        truth = c.monitor.truth
        attached = c.scene(schemas.SceneUpdate()).attached
        want_held = bool(truth.held_panel) if st.step in EITHER and truth is not None else st.step in HOLDING
        if truth is not None and bool(truth.held_panel) == want_held and bool(attached) == want_held:
            return ""
        last = (f"in {st.step} after recovery motion's scene holds {attached!r}, the gripper truly holds "
                f"{truth.held_panel if truth else '?'!r}")
        time.sleep(0.2)
    return last


def resume(c: Cell) -> None:
    """Clear (from a fault) and resume; when the resumed step refuses to go on from where the robot stands and says
    to rewind (ft restarted with the panel seated), rewind to the step's start and resume from there."""
    if c.current().state == "fault":
        c.command_ok("clear")
        c.wait_state(lambda s: s.state == "held", "held after clear")
    c.command_ok("resume")
    st = c.wait_state(lambda s: s.state in ("fault", "complete") or (s.state in STEPS and _running_a_while(c)),
                      "resumed")
    if st.state == "fault" and "rewind" in st.reason:
        c.command_ok("clear")
        c.wait_state(lambda s: s.state == "held", "held after clear")
        c.command_ok("rewind")
        c.wait_state(lambda s: s.state == "held" and "rewound" in s.reason, "rewound to the step's start")
        c.command_ok("resume")
    elif st.state == "fault":
        raise AssertionError(f"the resumed step {st.step} faulted: {st.reason}")


def _running_a_while(c: Cell) -> bool:
    """The resumed step has been running for a second (past its first checks) without a fault."""
    with c.lock:
        last = c.states[-1] if c.states else None
        since = c.state_since
    return last is not None and last.state in STEPS and time.monotonic() - since > 1.0


def check_records(c: Cell, job: str, panels: int) -> list[str]:
    """Every panel of the job placed, in the SQLite store and on process/panels alike; the problems found."""
    problems = []
    stored = c.stored_records(job)
    c.wait(lambda: all((job, i) in c.records and c.records[(job, i)].status == "placed" for i in range(panels)), 10,
           "every panel record published as placed")
    for i in range(panels):
        if i not in stored:
            problems.append(f"panel {i}: no record in the store")
            continue
        bus, db = c.records[(job, i)], stored[i]
        for name in ("panel", "nest", "reference", "status", "step_times", "grip_attempts"):
            if getattr(bus, name) != db.get(name):
                problems.append(f"panel {i}: {name} {getattr(bus, name)!r} on process/panels, {db.get(name)!r} stored")
        if db.get("status") != "placed":
            problems.append(f"panel {i}: stored status {db.get('status')!r}")
        missing = [s for s in STEPS if s not in db.get("step_times", {})]
        if missing:
            problems.append(f"panel {i}: no time recorded for steps {missing}")
    return problems


OBSTACLE_LIMIT_M = 0.0  # an injected obstacle must never be touched; see limit_violations


def limit_violations(c: Cell) -> list[str]:
    """The guard's force limits and motion's security distance to walls, floor and post, against the truth.

    An injected obstacle is in motion's scene with the scene's 0.02 m security distance; motion keeps that from
    its model of the held panel (the nominal grasp), while the true panel hangs a few millimetres off it (grasp
    and localisation error, flex): the limit checked against the truth is no contact, and the smallest true
    clearance is reported (bench/faults.py)."""
    assert c.monitor is not None
    m, p = c.cfg.motion, c.cfg.process
    return c.monitor.violations(list(p.guard_force_n), m.security_distance, OBSTACLE_LIMIT_M)


def obstacle_clearance(c: Cell) -> float | None:
    """The smallest true clearance to an injected obstacle seen so far [m]; None if none was near."""
    assert c.monitor is not None
    near = [e.obstacle_clearance_m for e in c.monitor.snapshot().values() if e.obstacle_pair]
    return min(near) if near else None
