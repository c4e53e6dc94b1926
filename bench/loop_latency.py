"""EGM loop latency and resource use of the whole cell, as one JSON document on stdout.

What it measures
- The EGM loop: from an EgmRobot packet leaving the simulated controller to its EgmSensor answer
  arriving back (median, p99, max [ms]), and the missed 4 ms ticks, late answers and answers over
  the measurement window. The figures are the ones the services publish in their
  ``ServiceHealth`` counters: sim_robot's ``rtt_*_ms`` (its window is the last 15000 answers, i.e.
  60 s at 250 Hz) and egm_gateway's ``latency_*_ms`` (EGM packet received -> answer sent, the last
  2500 packets, 10 s). Counts (sent, answers, late, missed_ticks, ...) are differences between a
  health message taken just before and one taken just after the window.
- Resident memory (VmRSS [MB], a service's own child processes included; shared pages are counted
  in every process) and CPU share (utime + stime delta / wall time [cores]) of each service and of
  the launcher (which hosts the Zenoh router), in two phases: idle (``--idle-seconds``), then
  moving (``--seconds``: MoveJoints goals back and forth between the cell's joint poses ``home``
  and ``above_pickup``, each sent once the previous one has ended: SUCCEEDED, or counted as a
  failure). RSS is the largest value sampled once a second; totals are summed over the
  processes and compared with the goals.
- The bus topology: which pairs of processes hold a direct TCP link (from /proc/net/tcp and the
  processes' socket fds), i.e. whether motion and egm_gateway talk peer-to-peer or through the
  router, and how many routers/peers the bench's own session sees.

How: ``cell up`` is started as a child process on free router, EGM and API ports (environment
overrides), its services are found as the launcher's children by their ``-m services.<name>``
command line, the bench opens its own Bus ("bench") to wait for them and read health, and the
launcher is stopped with SIGTERM at the end (SIGKILL after 15 s). Logs go to stderr.

    .venv/bin/python bench/loop_latency.py --seconds 60 --idle-seconds 20 [--mode lockstep]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import schemas
from schemas import keys
from services.common import config as config_mod
from services.common.bus import Bus, BusError
from services.common.config import CellConfig
from services.launcher import SERVICES

ROOT = Path(__file__).resolve().parents[1]
CELL_BIN = Path(sys.executable).with_name("cell")
GOALS = {"total_rss_mb_max": 1200.0, "total_cpu_cores_max": 1.5}
STARTUP_TIMEOUT_S = 90.0
STOP_TIMEOUT_S = 15.0
CLK_TCK = os.sysconf("SC_CLK_TCK")
LAUNCHER = "launcher"
log = logging.getLogger("bench")


# ---- processes (/proc) --------------------------------------------------------------------------


def _stat(pid: int) -> tuple[int, float]:
    """(parent pid, CPU seconds used: utime + stime) of a process."""
    text = Path(f"/proc/{pid}/stat").read_text()
    fields = text[text.rindex(")") + 2:].split()  # after "pid (comm) ": state ppid ... utime stime
    return int(fields[1]), (int(fields[11]) + int(fields[12])) / CLK_TCK


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return 0.0


def _parents() -> dict[int, int]:
    """pid -> parent pid of every process."""
    out: dict[int, int] = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                out[int(entry.name)] = _stat(int(entry.name))[0]
            except (OSError, ValueError, IndexError):
                pass  # gone meanwhile
    return out


def find_services(launcher_pid: int) -> dict[str, int]:
    """Service name -> pid of the launcher's children (by their ``-m services.<name>``), plus the launcher."""
    roots = {LAUNCHER: launcher_pid}
    for pid, ppid in _parents().items():
        if ppid != launcher_pid:
            continue
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        for a, b in zip(argv, argv[1:], strict=False):
            if a == b"-m" and b.startswith(b"services."):
                roots[b.decode().removeprefix("services.")] = pid
    return roots


def groups(roots: dict[str, int]) -> dict[str, list[int]]:
    """Each root with its descendants, not descending into another root (the launcher's services)."""
    children: dict[int, list[int]] = {}
    for pid, ppid in _parents().items():
        children.setdefault(ppid, []).append(pid)
    others = set(roots.values())
    out: dict[str, list[int]] = {}
    for name, root in roots.items():
        members, todo = [], [root]
        while todo:
            pid = todo.pop()
            members.append(pid)
            todo += [c for c in children.get(pid, []) if c not in others]
        out[name] = members
    return out


def sample(roots: dict[str, int]) -> dict[str, tuple[float, float]]:
    """Name -> (CPU seconds, RSS MB) of each process group now."""
    out: dict[str, tuple[float, float]] = {}
    for name, pids in groups(roots).items():
        cpu = rss = 0.0
        for pid in pids:
            try:
                cpu += _stat(pid)[1]
                rss += _rss_mb(pid)
            except (OSError, ValueError, IndexError):
                pass
        out[name] = (cpu, rss)
    return out


@dataclass
class Phase:
    wall_s: float
    processes: dict[str, dict[str, float]]  # name -> {"rss_mb": peak, "cpu_cores": mean}
    total_rss_mb: float  # peak of the sum
    total_cpu_cores: float


def measure_phase(roots: dict[str, int], seconds: float, launcher: subprocess.Popen[bytes]) -> Phase:
    """CPU share and peak RSS of each process group over ``seconds``, with totals."""
    t0, first = time.monotonic(), sample(roots)
    last = first
    peak = {name: rss for name, (_, rss) in first.items()}
    peak_total = sum(peak.values())
    end = t0 + seconds
    while (now := time.monotonic()) < end:
        time.sleep(min(1.0, end - now))
        if launcher.poll() is not None:
            raise RuntimeError(f"the cell stopped during the measurement (exit {launcher.returncode})")
        last = sample(roots)
        for name, (_, rss) in last.items():
            peak[name] = max(peak[name], rss)
        peak_total = max(peak_total, sum(rss for _, rss in last.values()))
    wall = time.monotonic() - t0
    procs = {name: {"rss_mb": round(peak[name], 1), "cpu_cores": round((last[name][0] - first[name][0]) / wall, 3)}
             for name in roots}
    return Phase(round(wall, 2), procs, round(peak_total, 1), round(sum(p["cpu_cores"] for p in procs.values()), 3))


def tcp_links(roots: dict[str, int]) -> dict[str, list[str]]:
    """Which process groups hold a TCP connection with which (from /proc/net/tcp*)."""
    conns: dict[int, tuple[str, str]] = {}  # socket inode -> (local, remote)
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            for line in Path(table).read_text().splitlines()[1:]:
                f = line.split()
                conns[int(f[9])] = (f[1], f[2])
        except OSError:
            pass
    ends: dict[str, set[tuple[str, str]]] = {}
    for name, pids in groups(roots).items():
        ends[name] = set()
        for pid in pids:
            try:
                for fd in os.listdir(f"/proc/{pid}/fd"):
                    m = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
                    if m and int(m[1]) in conns:
                        ends[name].add(conns[int(m[1])])
            except OSError:
                pass
    return {a: sorted(b for b in ends if b != a and any((r, lo) in ends[b] for lo, r in ends[a])) for a in ends}


def _missing_links(links: dict[str, list[str]]) -> list[str]:
    """The pairs of process groups with no direct TCP link ("a-b")."""
    names = sorted(links)
    return [f"{a}-{b}" for i, a in enumerate(names) for b in names[i + 1:] if b not in links[a]]


# ---- the bus side -------------------------------------------------------------------------------


class HealthBook:
    """The latest ServiceHealth of some services, and a way to wait for the next one."""

    def __init__(self, bus: Bus, services: list[str]) -> None:
        self._cond = threading.Condition()
        self._latest: dict[str, schemas.ServiceHealth] = {}
        self._count: dict[str, int] = dict.fromkeys(services, 0)
        for name in services:
            bus.subscribe(keys.health(bus.cell_id, name), schemas.ServiceHealth, self._on)

    def _on(self, h: schemas.ServiceHealth) -> None:
        with self._cond:
            self._latest[h.service] = h
            self._count[h.service] = self._count.get(h.service, 0) + 1
            self._cond.notify_all()

    def next(self, service: str, timeout: float = 5.0) -> schemas.ServiceHealth:
        """The first health message of ``service`` published after this call."""
        with self._cond:
            seen = self._count[service]
            if not self._cond.wait_for(lambda: self._count[service] > seen, timeout):
                raise RuntimeError(f"no health from {service} within {timeout:.0f} s")
            return self._latest[service]


class Mover(threading.Thread):
    """Sends MoveJoints goals alternating between joint poses, each once the previous one has ended."""

    def __init__(self, bus: Bus, poses: list[np.ndarray]) -> None:
        super().__init__(name="mover", daemon=True)
        self.bus, self.poses = bus, poses
        self.stop = threading.Event()
        self.goal_id = ""
        self.ended = threading.Event()
        self.outcome: schemas.MotionStatus | None = None
        self.results: dict[str, int] = {"sent": 0, "succeeded": 0, "failed": 0, "unfinished_at_end": 0}
        self.reasons: set[str] = set()
        bus.subscribe(keys.motion_status(bus.cell_id), schemas.MotionStatus, self._on_status)

    def _on_status(self, st: schemas.MotionStatus) -> None:
        if st.goal_id == self.goal_id and st.state not in (schemas.GoalState.ACTIVE, schemas.GoalState.IDLE):
            self.outcome = st
            self.ended.set()

    def run(self) -> None:
        n = 0
        while not self.stop.is_set():
            n += 1
            self.goal_id, self.outcome = f"bench-{n}", None
            self.ended.clear()
            goal = schemas.MoveJoints(target=self.poses[n % len(self.poses)].tolist(), goal_id=self.goal_id)
            try:
                reply = self.bus.query(keys.motion_goal(self.bus.cell_id), goal, schemas.GoalReply, 5.0)
            except BusError as exc:
                reply = schemas.GoalReply(accepted=False, goal_id=self.goal_id, reason=str(exc))
            self.results["sent"] += 1
            if not reply.accepted:
                self._failed(f"rejected: {reply.reason}")
                self.stop.wait(1.0)
                continue
            deadline = time.monotonic() + reply.duration + 10.0
            while not self.ended.wait(0.1) and not self.stop.is_set() and time.monotonic() < deadline:
                pass
            if self.outcome is not None and self.outcome.state == schemas.GoalState.SUCCEEDED:
                self.results["succeeded"] += 1
            elif self.outcome is not None:
                self._failed(f"{self.outcome.state.value}: {self.outcome.reason}")
            elif self.stop.is_set():
                self.results["unfinished_at_end"] += 1
            else:
                self._failed("no end status in time")

    def _failed(self, reason: str) -> None:
        self.results["failed"] += 1
        if reason not in self.reasons:
            log.warning("goal %s %s", self.goal_id, reason)
            self.reasons.add(reason)


def wait_cell(bus: Bus, health: HealthBook, launcher: subprocess.Popen[bytes]) -> None:
    """Until every service is alive and the EGM session runs (sim_robot and egm_gateway healthy)."""
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    wanted = set(SERVICES)
    while not wanted <= bus.alive_services(timeout=0.3):
        if launcher.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"the cell did not come up (launcher exit {launcher.poll()})")
        time.sleep(0.3)
    while not (health.next("sim_robot").ok and health.next("egm_gateway").ok):
        if time.monotonic() > deadline:
            raise RuntimeError("the EGM session did not start")


# ---- the run --------------------------------------------------------------------------------------


def _free_port(kind: socket.SocketKind) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cell_environment(mode: str) -> dict[str, str]:
    router = f"tcp/127.0.0.1:{_free_port(socket.SOCK_STREAM)}"
    egm = _free_port(socket.SOCK_DGRAM)
    return dict(
        os.environ,
        CELL__BUS__ROUTER_LISTEN=json.dumps([router]),
        CELL__BUS__CONNECT=json.dumps([router]),
        CELL__EGM__PORT=str(egm),
        CELL__SIM__EGM_REMOTE=f"127.0.0.1:{egm}",
        CELL__API__PORT=str(_free_port(socket.SOCK_STREAM)),
        CELL__OPCUA__PORT=str(_free_port(socket.SOCK_STREAM)),
        CELL__VIZ__PORT=str(_free_port(socket.SOCK_STREAM)),
        CELL__SIM__MODE=mode,
    )


def _delta(before: schemas.ServiceHealth, after: schemas.ServiceHealth, names: list[str]) -> dict[str, float]:
    return {n: after.counters.get(n, 0.0) - before.counters.get(n, 0.0) for n in names}


def _pick(h: schemas.ServiceHealth, names: list[str]) -> dict[str, float | None]:
    return {n: (round(h.counters[n], 3) if n in h.counters else None) for n in names}


def measure(cfg: CellConfig, args: argparse.Namespace, launcher: subprocess.Popen[bytes]) -> dict[str, object]:
    with Bus(cfg, "bench") as bus:
        health = HealthBook(bus, ["sim_robot", "egm_gateway"])
        wait_cell(bus, health, launcher)
        roots = find_services(launcher.pid)
        missing = set(SERVICES) - set(roots)
        if missing:
            raise RuntimeError(f"no process found for {sorted(missing)}")
        log.info("cell up: %s", roots)
        cell = cfg.cell()
        mover = Mover(bus, [cell.joint_pose("home"), cell.joint_pose("above_pickup")])

        log.info("idle phase: %.0f s", args.idle_seconds)
        idle = measure_phase(roots, args.idle_seconds, launcher)
        sim0, gw0 = health.next("sim_robot"), health.next("egm_gateway")
        log.info("moving phase: %.0f s", args.seconds)
        mover.start()
        moving = measure_phase(roots, args.seconds, launcher)
        sim1, gw1 = health.next("sim_robot"), health.next("egm_gateway")
        mover.stop.set()
        mover.join(timeout=15.0)
        links = tcp_links(roots)
        info = bus.session.info
        session = {"routers": len(list(info.routers_zid())), "peers": len(list(info.peers_zid()))}

    counts = _delta(sim0, sim1, ["sent", "answers", "late", "missed_ticks", "robot_time", "session_timeouts"])
    worst_rss = max(idle.total_rss_mb, moving.total_rss_mb)
    worst_cpu = max(idle.total_cpu_cores, moving.total_cpu_cores)
    rss_met = worst_rss <= GOALS["total_rss_mb_max"]
    cpu_met = worst_cpu <= GOALS["total_cpu_cores_max"]
    return {
        "mode": args.mode,
        "window_s": args.seconds,
        "idle_s": args.idle_seconds,
        "cpu_cores_available": os.cpu_count(),
        "egm_loop": {
            **_pick(sim1, ["rtt_median_ms", "rtt_p99_ms", "rtt_max_ms"]),
            "rtt_over": f"sim_robot's last {min(15000, int(sim1.counters.get('answers', 0)))} answers (<= 60 s)",
            "missed_ticks": counts["missed_ticks"],
            "late": counts["late"],
            "answers": counts["answers"],
            "sent": counts["sent"],
            "robot_time_s": round(counts["robot_time"], 3),
            "session_timeouts": counts["session_timeouts"],
            "gateway": {
                **_pick(gw1, ["latency_median_ms", "latency_p99_ms", "latency_max_ms"]),
                "latency_over": "egm_gateway's last 2500 packets (10 s), EGM receive -> answer sent",
                **_delta(gw0, gw1, ["packets", "answers", "late", "watchdog_trips", "refused", "malformed"]),
            },
        },
        "phases": {"idle": asdict(idle), "moving": asdict(moving)},
        "motion_goals": {**mover.results, "failure_reasons": sorted(mover.reasons)},
        "goals": {**GOALS, "total_rss_mb": worst_rss, "total_cpu_cores": worst_cpu,
                  "rss_met": rss_met, "cpu_met": cpu_met, "met": rss_met and cpu_met},
        "topology": {
            "motion_egm_gateway_peer_to_peer": "egm_gateway" in links.get("motion", []),
            "full_mesh": not _missing_links(links),
            "pairs_without_direct_link": _missing_links(links),
            "bench_session": session,
        },
    }


def stop_cell(launcher: subprocess.Popen[bytes]) -> None:
    if launcher.poll() is None:
        launcher.send_signal(signal.SIGTERM)
        try:
            launcher.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            log.warning("the launcher did not stop within %.0f s: killing it", STOP_TIMEOUT_S)
            launcher.kill()
            launcher.wait()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0, help="measurement window while moving [s]")
    parser.add_argument("--idle-seconds", type=float, default=20.0, help="idle phase before it [s]")
    parser.add_argument("--mode", choices=["realtime", "lockstep"], default="realtime", help="simulator mode")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s bench: %(message)s")

    env = cell_environment(args.mode)
    cfg = config_mod.load(environ=env)
    log.info("starting %s up (router %s, EGM port %d)", CELL_BIN, cfg.bus.router_listen[0], cfg.egm.port)
    launcher = subprocess.Popen([str(CELL_BIN), "up"], cwd=ROOT, env=env, stdout=sys.stderr, stderr=sys.stderr,
                                start_new_session=True)
    try:
        report = measure(cfg, args, launcher)
    except (RuntimeError, BusError) as exc:
        log.error("%s", exc)
        return 1
    finally:
        stop_cell(launcher)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
