"""The cell as on a real robot, against a controller that never waits: one JSON document on stdout, logs on stderr.

Modes
- ``--scenario still|plans|moving|all``: ``cell up --no-sim`` (the launcher, ``.venv/bin/cell``, as a child
  process) on a private cell: its own cell id, router, EGM, RDT, RWS and API ports (``CELL__`` variables)
  and its state (process DB, loads, taught poses, recordings, audit log) in a temporary directory, not in
  the checkout's ``var/``. The gateway keeps its configured answer deadline (2 ms): not lock-step. The
  robot is ``bench/_rtpeer.py``, a process of its own (SCHED_FIFO where allowed: a controller is a machine
  of its own and nothing of the bench's delays it): an IRC5 sending an EgmRobot every 4 ms on the wall
  clock, never waiting for an answer, its servo following the newest joint target and speed reference
  after ``--lag-ms`` (a pure delay; then the speed reference plus a position correction of
  ``--servo-bandwidth-hz``, clamped at the IRB 6640's speed and acceleration limits from the cell
  description), starting at the ``home`` joint pose; and an ATI Net F/T streaming RDT at 500 Hz to ft (the
  empty gripper's weight at home, from the cell description, plus white noise). RWS is not served: the
  gateway reports it unreachable (no service's readiness needs it: the JSON says what each service
  reported at start, and what ``GET /api/v1/health`` said).
  ``all`` runs still, plans and moving one after the other on one cell start.

  - ``still`` (``--still-seconds``, 30 s): armed and standing, nothing commanded.
  - ``plans`` (``--plans``, 5): path plans through the REST API while the robot stands: the waypoints
    posted (``/motion/waypoints``), ``POST /motion/plan``, ``GET /motion/preview``; each plan's wall
    time and whether it was feasible.
  - ``moving`` (``--moving-seconds``, 600 s): an operator's loop through the REST API: home
    (``POST /motion/home``), 3-4 waypoints around the home tool pose, plan, follow (``/motion/follow``),
    each goal waited for to end (``motion/status`` on the bus); every ``--jog-every`` loops a short jog
    (``/motion/teleop``, then ``/motion/teleop/input`` samples at 25 Hz with the deadman held, released,
    then ``/motion/halt``). Goals sent, succeeded and failed with their reasons.

  Figures per scenario, over its window: the peer's (packets sent, its own misses, answers matched by
  header tm to the packet they answer, latency send -> answer received p50/p99/max, the fraction within
  the 2 ms deadline, answers that never came, malformed ones); the gateway's (ServiceHealth counters'
  differences: packets, answers, late, watchdog trips, refused; late fraction = late / answers); CPU
  cores of each service from /proc (utime + stime, the service's own child processes included) and of
  the cell's services together, the launcher (the router) apart, the peer and the machine as a whole;
  motion's health (``cycle_ms``; ``cycle_p50_ms``, ``cycle_p99_ms``, ``cycle_max_ms`` when it publishes
  them, else null); the gateway's fault events (``egm_gateway/device_events``) counted by kind and
  reason. Each scenario has a ``goals`` section: each of the issue's targets, its value, met or not.

- ``--scenario job [--runs 10]``: the two-panel assembly job on the simulator in real time, as
  ``make run``: ``cell up --identify --run-job --job assembly --exit-when-done`` (no
  ``--lockstep``), each run on a fresh private cell (free ports, fresh state directories, so ft identifies
  the gripper's load first). Per run: completed or faulted (the process state's reason), wall time, the
  gateway's watchdog trips, late answers and refused commands (its last health before the cell stopped,
  and its fault events as they came).

- ``--scenario churn [--visits 20] [--visitor-peer]``: the cell standing still (as ``still``) while a visitor session
  (a tool, an operator's viewer, a restarted service) joins the bus, subscribes to the robot states and four other
  keys, stays 1 s and leaves, ``--visits`` times, 1.5 s apart: the same figures, and how many visits saw a watchdog
  trip. The visitor is a client of the router as every session outside ``bus.peers`` is; ``--visitor-peer`` makes it
  a peer (the design before: every session a peer).

- ``--scenario opcua [--ua-clients 10]`` / ``--scenario foxglove [--fox-clients 5]``: ``still``, then the same
  window with that many OPC UA clients (``bench/_uaclients.py``) or Foxglove clients (``bench/_foxclients.js``,
  subscribed to every channel viz advertises) watching, then ``--ua-jobs`` skeleton jobs while they watch: the cost of
  the watchers on the loop, and the latency from the process publishing a state to a watcher receiving it.

``--quick``: still 5 s, plans 2, moving 30 s, job runs 1, churn visits 5. ``--commit REV``: the services (and the
launcher) run from ``git archive REV`` in a temporary directory instead of the working tree, so a measurement of
committed code does not pick up someone's edits in progress (the bench's own figures of the cell — limits, home,
deadline — still come from the working tree's configuration). The JSON names the code measured (``code``). A missed
goal never fails the bench: the exit code is 0 unless the bench itself could not measure.

    .venv/bin/python bench/realtime.py --scenario all [--lag-ms 20] [--quick] [--out docs/bench/realtime.json]
    .venv/bin/python bench/realtime.py --scenario job --runs 10 [--commit HEAD]
"""

from __future__ import annotations

import argparse
import collections
import json
import logging
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import msgspec
import numpy as np
from _cell import BenchError, HealthLog, emit, free_port
from loop_latency import CLK_TCK, _stat, find_services, groups, sample

import schemas
from schemas import keys
from services.common import bus_security, localcell
from services.common import config as config_mod
from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.frames import matrix_to_pose
from services.launcher import SERVICES, SIM_SERVICES

ROOT = Path(__file__).resolve().parents[1]
CELL_BIN = Path(sys.executable).with_name("cell")
CODE: dict[str, Path | None] = {"root": None}  # --commit: the services run from this export, not the working tree
PEER = Path(__file__).with_name("_rtpeer.py")
STARTUP_TIMEOUT_S = 120.0
STOP_TIMEOUT_S = 20.0
CONTROLLER = "never waits, wall-clock 4 ms"
NO_SIM = [s for s in SERVICES if s not in SIM_SERVICES]
G = 9.81
# The issue's targets.
LATE_FRACTION_MAX = 0.001
PEER_P99_MS_MAX = 2.0
CPU_STILL_MAX = 0.25
CPU_MOVING_MAX = 0.6
MOTION_CYCLE_P99_MS_MAX = 0.5
# Waypoint sets as offsets [m] from the home tool pose, orientation kept (each planned feasible from home).
WAYPOINT_SETS = [
    [[0.3, 0.0, 0.0], [0.3, 0.3, 0.0], [0.0, 0.3, 0.0]],
    [[0.2, 0.0, -0.2], [0.2, 0.3, -0.2], [0.0, 0.3, 0.0], [0.0, 0.0, 0.1]],
    [[0.0, 0.25, 0.0], [0.25, 0.25, -0.15], [0.25, -0.25, -0.15], [0.0, -0.25, 0.0]],
]
HOLD_RETRIES, HOLD_RETRY_S = 10, 0.5  # a goal refused while the gateway holds is sent again, as an operator would
GW_COUNTERS = ["packets", "answers", "late", "watchdog_trips", "refused", "malformed", "foreign", "restarts", "arms",
               "coasts", "brakes"]
log = logging.getLogger("bench")


# ---- the peer ------------------------------------------------------------------------------------


class Peer:
    """bench/_rtpeer.py as a child process: its windows' reports as they come."""

    def __init__(self, spec: dict[str, Any]) -> None:
        self.spec = spec
        self.proc = subprocess.Popen([sys.executable, str(PEER), "--spec", json.dumps(spec)], cwd=ROOT,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=sys.stderr, text=True,
                                     start_new_session=True)
        self._cond = threading.Condition()
        self._reports: dict[int, dict[str, Any]] = {}
        self.ready: dict[str, Any] | None = None
        self._next_window = 0
        threading.Thread(target=self._read, name="peer-out", daemon=True).start()
        with self._cond:
            if not self._cond.wait_for(lambda: self.ready is not None or self.proc.poll() is not None, 15.0) \
                    or self.ready is None:
                raise BenchError(f"the EGM peer did not start (exit {self.proc.poll()})")
        self.pid = int(self.ready["pid"])

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:
                log.warning("peer: %s", line.rstrip())
                continue
            with self._cond:
                if "ready" in msg:
                    self.ready = msg
                elif "window" in msg:
                    self._reports[int(msg["window"])] = msg
                self._cond.notify_all()

    def _send(self, cmd: str) -> None:
        if self.proc.poll() is not None:
            raise BenchError(f"the EGM peer exited ({self.proc.returncode})")
        assert self.proc.stdin is not None
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()

    def cut(self) -> int:
        """Close the open window (its report comes after the peer's grace); the id of the one closed."""
        self._send("cut")
        wid, self._next_window = self._next_window, self._next_window + 1
        return wid

    def report(self, wid: int, timeout: float = 10.0) -> dict[str, Any]:
        with self._cond:
            if not self._cond.wait_for(lambda: wid in self._reports, timeout):
                raise BenchError(f"no report of the peer's window {wid} within {timeout:.0f} s")
            return self._reports[wid]

    def cpu_s(self) -> float:
        try:
            return _stat(self.pid)[1]
        except (OSError, ValueError, IndexError):
            return float("nan")

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self._send("quit")
                self.proc.wait(timeout=5.0)
            except (BenchError, OSError, subprocess.TimeoutExpired):
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=5.0)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()


def static_wrench(cfg: CellConfig, q: np.ndarray) -> list[float]:
    """The empty gripper's weight as the sensor feels it at joints q: force [N] and torque about its origin [N m],
    in the sensor frame (the cell description's tool mass and centre of mass)."""
    cell = cfg.cell()
    tool = cfg.description.tool
    R = cell.kinematics.fk(q, "ft_sensor")[:3, :3]
    force = R.T @ np.array([0.0, 0.0, -G * tool.mass])
    torque = np.cross(np.asarray(tool.com_in_ft, dtype=float), force)
    return [round(float(v), 4) for v in np.concatenate([force, torque])]


def peer_spec(cfg: CellConfig, args: argparse.Namespace) -> dict[str, Any]:
    cell = cfg.cell()
    home = cell.joint_pose("home")
    return {
        "egm_target": f"{cfg.egm.bind_host}:{cfg.egm.port}",
        "egm_bind_host": cfg.egm.controller_host,
        "rdt_bind": cfg.ft.rdt_address,
        "home_rad": home.tolist(),
        "v_max": cell.kinematics.v_max.tolist(),
        "a_max": cell.acceleration_limits.tolist(),
        "lag_ms": args.lag_ms,
        "period_s": cfg.description.robot.egm_cycle_s,
        "deadline_s": cfg.egm.answer_deadline_s,
        "miss_ms": args.peer_miss_ms,
        "wrench": static_wrench(cfg, home),
        "counts_per_force": cfg.ft.counts_per_force,
        "counts_per_torque": cfg.ft.counts_per_torque,
        "rdt_rate_hz": 500.0,
        "noise_force": cfg.sim.ft_noise_force,
        "noise_torque": cfg.sim.ft_noise_torque,
        "sched": args.peer_sched,
        "bandwidth_hz": args.servo_bandwidth_hz,
    }


# ---- the cell --------------------------------------------------------------------------------------


def _state_env(work: Path) -> dict[str, str]:
    """Every place a service keeps state, under ``work`` (not the checkout's var/)."""
    return {"CELL__PROCESS__DB": str(work / "process.db"), "CELL__FT__DATA_DIR": str(work / "ft"),
            "CELL__VISION__DATA_DIR": str(work / "vision"), "CELL__API__RECORDINGS_DIR": str(work / "recordings"),
            "CELL__API__AUDIT_LOG": str(work / "audit.jsonl"), "CELL__OPCUA__DATA_DIR": str(work / "opcua")}


def nosim_env(work: Path) -> dict[str, str]:
    """A private cell without the simulator: its own id, router, EGM, RDT, API ports; RWS on a port nobody serves."""
    router = json.dumps([f"tcp/127.0.0.1:{free_port()}"])
    env = {
        "CELL__CELL_ID": f"rt{os.urandom(4).hex()}",
        "CELL__BUS__ROUTER_LISTEN": router,
        "CELL__BUS__CONNECT": router,
        "CELL__EGM__PORT": str(free_port(socket.SOCK_DGRAM)),
        "CELL__EGM__RWS_URL": f"http://127.0.0.1:{free_port()}",
        "CELL__FT__RDT_ADDRESS": f"127.0.0.1:{free_port(socket.SOCK_DGRAM)}",
        "CELL__API__PORT": str(free_port()),
        "CELL__OPCUA__PORT": str(free_port()),
        "CELL__VIZ__PORT": str(free_port()),
    }
    return env | _state_env(work)


class Cell:
    """``cell up`` as a child process, its output on stderr, the lines the bench reads kept."""

    def __init__(self, argv: list[str], env: dict[str, str], name: str = "cell") -> None:
        self.env = dict(os.environ, PYTHONUNBUFFERED="1") | env
        self.started = time.monotonic()
        code = CODE["root"]
        if code is None:
            cmd, cwd = [str(CELL_BIN), "up", *argv], ROOT
        else:  # the launcher of the export (its services run from there: it sets PYTHONPATH to its own root)
            cmd, cwd = [sys.executable, "-m", "services.launcher", "up", *argv], code
            self.env["PYTHONPATH"] = str(code)
        self.proc = subprocess.Popen(cmd, cwd=cwd, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        self.lines: list[tuple[float, str]] = []  # the launcher's own lines ("cell | ..."), with when
        self.name = name
        self._pump = threading.Thread(target=self._read, name="cell-out", daemon=True)
        self._pump.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            line = raw.decode(errors="replace").rstrip()
            sys.stderr.write(line + "\n")
            tag, sep, text = line.partition(" | ")
            if sep and tag.strip() == "cell":
                self.lines.append((time.monotonic(), text.strip()))

    def said(self, prefix: str) -> list[tuple[float, str]]:
        return [(t, s) for t, s in self.lines if s.startswith(prefix)]

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                log.warning("the launcher did not stop within %.0f s: killing its process group", STOP_TIMEOUT_S)
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._pump.join(timeout=5.0)
        return self.proc.returncode


class Events:
    """The gateway's device events, with the bench's receive time."""

    def __init__(self, bus: Bus) -> None:
        self.lock = threading.Lock()
        self.items: list[tuple[float, schemas.DeviceEvent]] = []
        bus.subscribe(keys.device_events(bus.cell_id, "egm_gateway"), schemas.DeviceEvent, self._on)

    def _on(self, ev: schemas.DeviceEvent) -> None:
        with self.lock:
            self.items.append((time.monotonic(), ev))

    def between(self, t0: float, t1: float) -> list[schemas.DeviceEvent]:
        with self.lock:
            return [e for t, e in self.items if t0 < t <= t1]


def summarise_events(events: list[schemas.DeviceEvent]) -> dict[str, Any]:
    """Fault events by kind and by reason (numbers replaced by '#'), with a few of them as they were."""
    faults = [e for e in events if e.fault]
    reasons = collections.Counter(re.sub(r"-?\d+(\.\d+)?", "#", e.text) for e in faults)
    return {"faults": len(faults), "by_kind": dict(collections.Counter(e.kind for e in faults)),
            "reasons": dict(reasons.most_common()), "examples": [e.text for e in faults[:5]],
            "other_events": dict(collections.Counter(e.kind for e in events if not e.fault))}


class Goals:
    """The end status of every goal motion finished (motion/status), to wait on."""

    def __init__(self, bus: Bus) -> None:
        self.cond = threading.Condition()
        self.ended: dict[str, schemas.MotionStatus] = {}
        bus.subscribe(keys.motion_status(bus.cell_id), schemas.MotionStatus, self._on)

    def _on(self, st: schemas.MotionStatus) -> None:
        if st.goal_id and st.state not in (schemas.GoalState.ACTIVE, schemas.GoalState.IDLE):
            with self.cond:
                self.ended.setdefault(st.goal_id, st)
                self.cond.notify_all()

    def wait(self, goal_id: str, timeout: float) -> schemas.MotionStatus | None:
        with self.cond:
            self.cond.wait_for(lambda: goal_id in self.ended, timeout)
            return self.ended.get(goal_id)


def all_cpu() -> dict[int, tuple[float, str]]:
    """pid -> (CPU seconds, command line) of every process now."""
    out: dict[int, tuple[float, str]] = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            pid = int(entry.name)
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
                out[pid] = (_stat(pid)[1], cmd[:120])
            except (OSError, ValueError, IndexError):
                pass
    return out


def others_top(before: dict[int, tuple[float, str]], after: dict[int, tuple[float, str]], ours: set[int],
               wall: float) -> list[dict[str, Any]]:
    """The processes not of this bench's cell, peer or bench that used >= 0.02 core over the window."""
    rows = []
    for pid, (cpu1, cmd) in after.items():
        if pid in ours:
            continue
        cores = (cpu1 - before.get(pid, (0.0, ""))[0]) / wall
        if cores >= 0.02:
            rows.append({"pid": pid, "cores": round(cores, 3), "cmd": cmd or "[kernel]"})
    return sorted(rows, key=lambda r: -r["cores"])[:5]


def machine_ticks() -> dict[str, float]:
    """CPU seconds of the whole machine since boot (/proc/stat): busy, and its user, system, irq, softirq; steal."""
    f = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    user, nice, system, _idle, _iowait, irq, softirq, steal = (f + [0] * 8)[:8]
    return {"busy": (user + nice + system + irq + softirq) / CLK_TCK, "user": (user + nice) / CLK_TCK,
            "system": system / CLK_TCK, "irq": irq / CLK_TCK, "softirq": softirq / CLK_TCK, "steal": steal / CLK_TCK}


# ---- one measurement window -------------------------------------------------------------------------


class Measure:
    """Everything the bench reads over one scenario's window."""

    def __init__(self, bench: NoSimBench) -> None:
        self.b = bench
        self.roots = bench.roots

    def start(self) -> None:
        b = self.b
        self.gw0 = b.health.next("egm_gateway")
        self.motion0 = b.health.next("motion")
        b.peer.cut()  # the peer's next window is this one
        self.wid = b.peer._next_window
        self.t0 = time.monotonic()
        self.cpu0 = sample(self.roots)
        self.peer_cpu0 = b.peer.cpu_s()
        self.machine0 = machine_ticks()
        self.bench_cpu0 = sum(os.times()[:2])
        self.all0 = all_cpu()

    def stop(self) -> dict[str, Any]:
        b = self.b
        self.t1 = time.monotonic()
        wall = self.t1 - self.t0
        cpu1 = sample(self.roots)
        peer_cpu1 = b.peer.cpu_s()
        machine1 = machine_ticks()
        bench_cpu1 = sum(os.times()[:2])
        all1 = all_cpu()
        ours = {p for pids in groups(self.roots).values() for p in pids} | {b.peer.pid, os.getpid()}
        b.peer.cut()
        gw1 = b.health.next("egm_gateway")
        motion_h = b.health.health_between("motion", self.t0, self.t1) or [b.health.next("motion")]
        peer = b.peer.report(self.wid)

        cores = {n: round((cpu1[n][0] - self.cpu0[n][0]) / wall, 4) for n in self.roots if n in cpu1 and n in self.cpu0}
        services_total = round(sum(v for n, v in cores.items() if n != "launcher"), 4)
        peer_cores = (peer_cpu1 - self.peer_cpu0) / wall
        bench_cores = (bench_cpu1 - self.bench_cpu0) / wall
        machine = {k: (machine1[k] - self.machine0[k]) / wall for k in machine1}
        machine_cores = machine["busy"]
        gw = {n: gw1.counters.get(n, 0.0) - self.gw0.counters.get(n, 0.0) for n in GW_COUNTERS}
        gw_figs = {n: (round(gw1.counters[n], 3) if n in gw1.counters else None)
                   for n in ("latency_median_ms", "latency_p99_ms", "latency_max_ms")}
        late_fraction = gw["late"] / gw["answers"] if gw["answers"] else None
        sent = peer["sent"]
        return {
            "window_s": round(wall, 2),
            "peer": {**peer, "within_deadline_of_sent": round(peer["within_deadline"] / sent, 6) if sent else None},
            "gateway": {"window_s": round(gw1.stamp - self.gw0.stamp, 2), **{k: int(v) for k, v in gw.items()},
                        "late_fraction": round(late_fraction, 6) if late_fraction is not None else None,
                        **gw_figs, "latency_over": "the gateway's last 2500 packets (10 s), receive -> answer sent",
                        "armed_at_end": bool(gw1.counters.get("armed", 0.0)), "detail_at_end": gw1.detail[:160]},
            "cpu_cores": {"services": {n: v for n, v in cores.items() if n != "launcher"},
                          "services_total": services_total, "launcher_router": cores.get("launcher"),
                          "peer": round(peer_cores, 4), "bench": round(bench_cores, 4),
                          "machine_busy": round(machine_cores, 4),
                          "machine_other": round(machine_cores - services_total - (cores.get("launcher") or 0.0)
                                                 - peer_cores - bench_cores, 4),
                          "machine": {k: round(v, 4) for k, v in machine.items()},
                          "other_processes_top": others_top(self.all0, all1, ours, wall),
                          "machine_note": "machine_other = machine busy - services - launcher - peer - bench: "
                                          "other processes, and irq/softirq time (loopback networking) no process "
                                          "is charged for",
                          "cpus": os.cpu_count()},
            "motion": motion_figures(self.motion0, motion_h),
            "device_events": summarise_events(b.events.between(self.t0, self.t1 + 1.0)),
        }


def motion_figures(before: schemas.ServiceHealth, window: list[schemas.ServiceHealth]) -> dict[str, Any]:
    last = window[-1]
    cyc = [h.counters["cycle_ms"] for h in window if "cycle_ms" in h.counters]

    def worst(name: str) -> float | None:
        vals = [h.counters[name] for h in window if name in h.counters]
        return round(max(vals), 4) if vals else None

    return {
        "cycle_ms_last_cycle": {"median": round(float(np.median(cyc)), 4) if cyc else None,
                                "max": round(float(max(cyc)), 4) if cyc else None, "samples": len(cyc),
                                "what": "cycle_ms: the compute time of the last cycle, sampled by health at 1 Hz"},
        "cycle_p50_ms": worst("cycle_p50_ms"), "cycle_p99_ms": worst("cycle_p99_ms"),
        "cycle_max_ms": worst("cycle_max_ms"),
        "cycle_percentiles_published": any("cycle_p99_ms" in h.counters for h in window),
        **{n: last.counters.get(n, 0.0) - before.counters.get(n, 0.0)
           for n in ("arms", "protective_stops", "qp_failures")},
        "ok_at_end": last.ok, "detail_at_end": last.detail,
    }


def goal(target: str, value: Any, met: bool | None) -> dict[str, Any]:
    return {"target": target, "value": value, "met": met}


def scenario_goals(kind: str, fig: dict[str, Any], goals_ok: tuple[int, int] | None = None) -> dict[str, Any]:
    gw, peer, cpu, motion = fig["gateway"], fig["peer"], fig["cpu_cores"], fig["motion"]
    p99 = peer["latency"]["p99_ms"]
    out: dict[str, Any] = {}
    if kind in ("moving", "churn"):
        out["watchdog_trips"] = goal(f"0 in the {kind} run", gw["watchdog_trips"], gw["watchdog_trips"] == 0)
        out["refused"] = goal("0 in the moving run", gw["refused"], gw["refused"] == 0)
    lf = gw["late_fraction"]
    out["late_fraction"] = goal(f"<= {LATE_FRACTION_MAX:.1%} (gateway late / answers)", lf,
                                None if lf is None else lf <= LATE_FRACTION_MAX)
    if goals_ok is not None:
        ok, total = goals_ok
        out["every_goal_succeeds"] = goal("every goal succeeds" if kind == "moving" else "every plan feasible",
                                          f"{ok}/{total}", total > 0 and ok == total)
    out["peer_answer_p99"] = goal(f"<= {PEER_P99_MS_MAX} ms (peer: send -> answer)", p99,
                                  None if p99 is None else p99 <= PEER_P99_MS_MAX)
    if kind in ("still", "moving", "churn"):
        cap = CPU_MOVING_MAX if kind == "moving" else CPU_STILL_MAX
        out["services_cpu"] = goal(f"<= {cap} core ({kind})", cpu["services_total"], cpu["services_total"] <= cap)
    mp99 = motion["cycle_p99_ms"]
    out["motion_cycle_p99"] = goal(f"<= {MOTION_CYCLE_P99_MS_MAX} ms (motion's cycle_p99_ms; null: not published)",
                                   mp99, None if mp99 is None else mp99 <= MOTION_CYCLE_P99_MS_MAX)
    out["all_met"] = all(g["met"] is True for g in out.values())
    return out


# ---- the REST operator --------------------------------------------------------------------------------


class Operator:
    """What an operator does on the page, through the REST API (development mode: no token on loopback)."""

    def __init__(self, cfg: CellConfig, goals: Goals) -> None:
        self.http = httpx.Client(base_url=f"http://127.0.0.1:{cfg.api.port}/api/v1", timeout=40.0)
        self.goals = goals
        cell = cfg.cell()
        p, q = matrix_to_pose(cell.kinematics.fk(cell.joint_pose("home"), "tool"))
        self.home_p, self.home_q = p, q
        self.counts: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
        self.reasons: collections.Counter[str] = collections.Counter()
        self.seq = 0

    def close(self) -> None:
        self.http.close()

    def _call(self, method: str, path: str, body: Any = None) -> tuple[int, Any]:
        try:
            r = self.http.request(method, path, json=body)
        except httpx.HTTPError as exc:
            return 0, {"detail": f"{type(exc).__name__}: {exc}"}
        try:
            return r.status_code, r.json() if r.content else None
        except ValueError:
            return r.status_code, {"detail": r.text[:200]}

    def _failed(self, kind: str, reason: str) -> None:
        self.counts[kind]["failed"] += 1
        reason = re.sub(r"-?\d+(\.\d+)?", "#", reason)
        if not self.reasons[f"{kind}: {reason}"]:
            log.warning("%s failed: %s", kind, reason)
        self.reasons[f"{kind}: {reason}"] += 1

    def goal(self, kind: str, method: str, path: str, body: Any = None, extra_s: float = 15.0) -> str | None:
        """Send a goal and wait for its end; its id when it was accepted (and counted in any case)."""
        self.counts[kind]["sent"] += 1
        for attempt in range(HOLD_RETRIES):
            code, reply = self._call(method, path, body)
            detail = str((reply or {}).get("detail") or "")
            if code != 409 or "gateway holds the robot" not in detail or attempt == HOLD_RETRIES - 1:
                break
            self.counts[kind]["retried_while_gateway_held"] += 1  # motion re-arms by itself: press again shortly
            time.sleep(HOLD_RETRY_S)
        if code != 200 or not reply or not reply.get("accepted"):
            detail = (reply or {}).get("detail") or (reply or {}).get("reason") or ""
            self._failed(kind, f"rejected (HTTP {code}): {detail}")
            return None
        self.counts[kind]["accepted"] += 1
        return str(reply["goal_id"]) if kind == "jog" else self._wait(kind, reply, extra_s)

    def _wait(self, kind: str, reply: dict[str, Any], extra_s: float) -> str:
        gid = str(reply["goal_id"])
        st = self.goals.wait(gid, float(reply.get("duration") or 0.0) + extra_s)
        if st is None:
            self._failed(kind, "no end status in time")
        elif st.state == schemas.GoalState.SUCCEEDED:
            self.counts[kind]["succeeded"] += 1
        else:
            self._failed(kind, f"{st.state.value}: {st.reason}")
        return gid

    def set_waypoints(self, offsets: list[list[float]]) -> bool:
        code, _ = self._call("DELETE", "/motion/waypoints")
        if code != 200:
            return False
        for d in offsets:
            p = (self.home_p + np.asarray(d)).tolist()
            code, _ = self._call("POST", "/motion/waypoints", {"pose": {"p": p, "q": self.home_q.tolist()}})
            if code != 201:
                return False
        return True

    def plan(self, offsets: list[list[float]]) -> dict[str, Any]:
        """Waypoints, plan, preview: what it took and whether it was feasible."""
        self.counts["plan"]["sent"] += 1
        if not self.set_waypoints(offsets):
            self._failed("plan", "the waypoints were not taken")
            return {"ok": False, "reason": "the waypoints were not taken"}
        t0 = time.monotonic()
        code, reply = self._call("POST", "/motion/plan", {})
        plan_s = time.monotonic() - t0
        t1 = time.monotonic()
        pcode, _ = self._call("GET", "/motion/preview")
        preview_s = time.monotonic() - t1
        feasible = code == 200 and bool(reply and reply.get("feasible"))
        out = {"ok": feasible and pcode == 200, "waypoints": len(offsets), "plan_wall_s": round(plan_s, 3),
               "planning_time_s": round(float((reply or {}).get("planning_time") or 0.0), 3),
               "preview_wall_s": round(preview_s, 3), "http": code,
               "duration_s": round(float((reply or {}).get("duration") or 0.0), 2),
               "reason": (reply or {}).get("reason") or (reply or {}).get("detail") or ""}
        if out["ok"]:
            self.counts["plan"]["succeeded"] += 1
        else:
            self._failed("plan", f"HTTP {code}, preview HTTP {pcode}: {out['reason']}")
        return out

    def jog(self, seconds: float = 1.5) -> None:
        """Teleop in the tool frame: out along x for ``seconds`` and back, 25 Hz samples with the deadman held, then
        released and halted. The jog counts as succeeded when it ran until the halt preempted it."""
        gid = self.goal("jog", "POST", "/motion/teleop", {"frame": "tool", "speed_scale": 0.25})
        if gid is None:
            return
        for sign in (1.0, -1.0):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                self.seq += 1
                self._call("POST", "/motion/teleop/input", {"axes": [0.5 * sign, 0, 0, 0, 0, 0], "deadman": True,
                                                            "seq": self.seq})
                time.sleep(0.04)
        self.seq += 1
        self._call("POST", "/motion/teleop/input", {"axes": [0.0] * 6, "deadman": False, "seq": self.seq})
        halt = self.goal("halt", "POST", "/motion/halt")
        st = self.goals.wait(gid, 5.0)
        if st is not None and st.state == schemas.GoalState.ABORTED and halt and halt in st.reason:
            self.counts["jog"]["succeeded"] += 1
        else:
            self._failed("jog", "no end status" if st is None else f"{st.state.value}: {st.reason}")

    def summary(self) -> dict[str, Any]:
        kinds = {k: dict(v) for k, v in self.counts.items()}
        sent = sum(v.get("sent", 0) for k, v in self.counts.items() if k != "plan")
        ok = sum(v.get("succeeded", 0) for k, v in self.counts.items() if k != "plan")
        return {"goals_sent": sent, "goals_succeeded": ok, "goals_failed": sent - ok, "by_kind": kinds,
                "failure_reasons": dict(self.reasons.most_common())}


# ---- the no-sim bench ------------------------------------------------------------------------------------


class NoSimBench:
    def __init__(self, args: argparse.Namespace, work: Path) -> None:
        self.args = args
        self.env = nosim_env(work)
        if args.tls:  # the bus on Zenoh's TLS and access control (bus_security), certificates made here
            bus_security.issue(work / "certs")
            self.env = localcell.tls_env(self.env, work / "certs")
        self.cfg = config_mod.load(environ=dict(os.environ) | self.env)
        (work / "ft").mkdir(parents=True, exist_ok=True)

    def run(self) -> dict[str, Any]:
        args, cfg = self.args, self.cfg
        spec = peer_spec(cfg, args)
        log.info("EGM peer: controller at %s -> gateway %s, RDT on %s, lag %.0f ms", cfg.egm.controller_host,
                 spec["egm_target"], spec["rdt_bind"], args.lag_ms)
        self.peer = Peer(spec)
        log.info("peer up (pid %d, %s)", self.peer.pid, self.peer.ready["sched"] if self.peer.ready else "")
        cell = Cell(["--no-sim"], self.env)
        out: dict[str, Any] = {}
        try:
            with Bus(cfg, "bench") as bus:
                self.health = HealthLog(bus, NO_SIM)
                self.events = Events(bus)
                self.goals = Goals(bus)
                readiness = self._wait_up(bus, cell)
                self.roots = find_services(cell.proc.pid)
                missing = set(NO_SIM) - set(self.roots)
                if missing:
                    raise BenchError(f"no process found for {sorted(missing)}")
                log.info("cell up: %s", self.roots)
                out["readiness"] = readiness
                time.sleep(args.settle_s)  # the start-up's bursts (imports, first plans of the collision model) pass
                op = Operator(cfg, self.goals)
                try:
                    names = {"all": ["still", "plans", "moving"], "opcua": ["still", "opcua"],
                             "foxglove": ["still", "foxglove"]}.get(args.scenario, [args.scenario])
                    for name in names:
                        log.info("scenario %s", name)
                        out[name] = getattr(self, f"_{name}")(op)
                        if cell.proc.poll() is not None:
                            raise BenchError(f"the cell stopped during {name} (exit {cell.proc.returncode})")
                finally:
                    op.close()
                out["service_restarts"] = [s for _, s in cell.lines
                                           if " restarted (pid " in s or " exited with code " in s]
        finally:
            code = cell.stop()
            self.peer.stop()
            log.info("cell stopped (exit %s)", code)
        return out

    def _wait_up(self, bus: Bus, cell: Cell) -> dict[str, Any]:
        """Until every service is alive, motion has armed the gateway and motion is ok."""
        deadline = time.monotonic() + self.args.startup_timeout
        while not set(NO_SIM) <= bus.alive_services(timeout=0.3):
            if cell.proc.poll() is not None or time.monotonic() > deadline:
                raise BenchError(f"the cell did not come up (launcher exit {cell.proc.poll()})")
            time.sleep(0.3)
        while True:
            gw, mo = self.health.latest("egm_gateway"), self.health.latest("motion")
            if gw is not None and mo is not None and gw.counters.get("armed") and mo.ok:
                break
            if cell.proc.poll() is not None or time.monotonic() > deadline:
                raise BenchError("motion did not arm the gateway: "
                                 f"gateway {gw.detail if gw else 'no health'}; motion "
                                 f"{mo.detail if mo else 'no health'}")
            time.sleep(0.2)
        # the launcher's verdict, and every service's own health as it stands
        t_end = time.monotonic() + 90.0
        while not (cell.said("all ") or cell.said("not ready")) and time.monotonic() < t_end \
                and cell.proc.poll() is None:
            time.sleep(0.2)
        time.sleep(1.5)
        launcher = [s for _, s in cell.lines if s.startswith(("all ", "not ready", "not alive"))]
        services = {}
        for name in NO_SIM:
            h = self.health.latest(name)
            services[name] = None if h is None else {"ok": h.ok, "detail": h.detail[:160]}
        gw = self.health.latest("egm_gateway")
        try:
            api = httpx.get(f"http://127.0.0.1:{self.cfg.api.port}/api/v1/health", timeout=5.0).json()
            api_health = {"ok": api.get("ok"), "not_ok": [s["service"] for s in api.get("services", [])
                                                           if s.get("expected") and not s.get("ok")]}
        except (httpx.HTTPError, ValueError) as exc:
            api_health = {"error": str(exc)}
        return {"launcher": launcher, "services": services, "api_health": api_health,
                "rws": {"served": False, "gateway_detail": gw.detail[:160] if gw else None,
                        "needed_for_readiness": False,
                        "note": "nothing answers RWS; the gateway's health stays ok without it (only its detail names "
                                "it), so no service's readiness needs it. The process's vacuum I/O would."}}

    def _still(self, op: Operator) -> dict[str, Any]:
        m = Measure(self)
        m.start()
        time.sleep(self.args.still_seconds)
        fig = m.stop()
        fig["goals"] = scenario_goals("still", fig)
        return fig

    def _plans(self, op: Operator) -> dict[str, Any]:
        m = Measure(self)
        m.start()
        plans = []
        for i in range(self.args.plans):
            res = op.plan(WAYPOINT_SETS[i % len(WAYPOINT_SETS)])
            log.info("plan %d: %s", i + 1, res)
            plans.append(res)
            time.sleep(1.0)
        fig = m.stop()
        ok = sum(1 for p in plans if p["ok"])
        walls = [p["plan_wall_s"] for p in plans]
        fig["plans"] = {"requested": len(plans), "succeeded": ok, "plan_wall_s_max": max(walls) if walls else None,
                        "each": plans}
        fig["goals"] = scenario_goals("plans", fig, (ok, len(plans)))
        return fig

    def _churn(self, op: Operator) -> dict[str, Any]:
        args = self.args
        names = [f"visitor{i}" for i in range(args.visits)]
        peers = list(self.cfg.bus.peers) + (names if args.visitor_peer else [])
        vcfg = msgspec.structs.replace(self.cfg, bus=msgspec.structs.replace(self.cfg.bus, peers=peers))
        cid = self.cfg.cell_id
        m = Measure(self)
        m.start()
        tripped = 0
        for name in names:
            trips0 = self.health.next("egm_gateway").counters.get("watchdog_trips", 0.0)
            with Bus(vcfg, name) as visitor:
                visitor.subscribe(keys.robot_state(cid), schemas.JointState, lambda _m: None)
                for service in ("process", "motion", "ft", "vision"):
                    visitor.subscribe(keys.health(cid, service), schemas.ServiceHealth, lambda _m: None)
                time.sleep(1.0)
            time.sleep(1.5)
            tripped += self.health.next("egm_gateway").counters.get("watchdog_trips", 0.0) > trips0
        fig = m.stop()
        fig["visits"] = {"count": len(names), "as": "peer" if args.visitor_peer else "client", "with_a_trip": tripped}
        fig["goals"] = scenario_goals("churn", fig)
        return fig

    def _moving(self, op: Operator) -> dict[str, Any]:
        before = op.summary()
        m = Measure(self)
        m.start()
        end = time.monotonic() + self.args.moving_seconds
        loops = 0
        while time.monotonic() < end:
            loops += 1
            op.goal("home", "POST", "/motion/home")
            res = op.plan(WAYPOINT_SETS[loops % len(WAYPOINT_SETS)])
            if res["ok"]:
                op.goal("follow", "POST", "/motion/follow", {})
            if self.args.jog_every and loops % self.args.jog_every == 0 and time.monotonic() < end:
                op.jog()
        op.goal("home", "POST", "/motion/home")
        fig = m.stop()
        after = op.summary()
        summary = _goal_delta(before, after)
        summary["loops"] = loops
        fig["operator"] = summary
        fig["goals"] = scenario_goals("moving", fig, (summary["goals_succeeded"], summary["goals_sent"]))
        return fig


    def _opcua(self, op: Operator) -> dict[str, Any]:
        """``--ua-clients`` OPC UA clients (a process of their own, Basic256Sha256 SignAndEncrypt) subscribed to the
        PackML state machines and the vendor variables at 100 ms: the cell standing still as in ``still`` (its cost,
        beside the ``still`` just before), then ``--ua-jobs`` skeleton jobs through the API while they watch (the
        latency from the process publishing a state to each client's notification of it)."""
        args, cfg = self.args, self.cfg
        url = f"opc.tcp://127.0.0.1:{cfg.opcua.port}{cfg.opcua.endpoint_path}"
        with tempfile.TemporaryDirectory(prefix="ua-") as d, Bus(cfg, "bench-ua") as bus:
            published = _state_changes(bus, cfg)
            out_file = Path(d) / "notified.json"
            fig, jobs, _jobs_s, clients_cpu, notified = self._watched(
                op, "OPC UA", [sys.executable, str(ROOT / "bench" / "_uaclients.py"), url, str(args.ua_clients),
                               str(out_file)], None, out_file)
        lat = _latencies_ms(published, [client[1:] for client in notified["clients"]])  # the first: at subscription
        fig["opcua"] = {
            "clients": args.ua_clients, "security": "Basic256Sha256 SignAndEncrypt", "publishing_interval_ms": 100,
            "jobs": jobs, "process_changes": len(published), "notifications_matched": int(lat.size),
            "errors": notified.get("errors", [])[:5],
            "latency_ms": _spread(lat),
            "latency_over": "the process publishing a state (ProcessState.stamp, its monotonic clock) -> a client's "
                            "data-change notification of the ProcessState variable (the client process's monotonic "
                            "clock: one machine, one clock); each client's first notification (the value when it "
                            "subscribed) left out",
            "clients_cpu_cores_during_jobs": round(clients_cpu / max(sum(j["wall_s"] for j in jobs) + 1.0, 1e-9), 4),
            "published": [[round(t, 4), v] for t, v in published],
            "client0_notified": [[round(t, 4), v] for t, v in (notified["clients"] or [[]])[0]],
        }
        fig["goals"] = scenario_goals("still", fig)
        return fig


    def _watched(self, op: Operator, what: str, argv: list[str], env: dict[str, str] | None,
                 out_file: Path) -> tuple[dict[str, Any], list[dict[str, Any]], float, float, dict[str, Any]]:
        """The watchers' process started (it prints ``ready``), the cell standing still measured while they watch,
        then the skeleton jobs: (the still window's figures, the jobs, their wall time [s], the watchers' CPU over
        the jobs [s], what the watchers wrote to ``out_file`` when stopped)."""
        clients = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True, env=env)
        ready = clients.stdout.readline() if clients.stdout else ""
        if not ready.startswith("ready"):
            clients.kill()
            raise BenchError(f"the {what} clients did not connect: {ready.strip()}")
        time.sleep(2.0)
        m = Measure(self)
        m.start()
        time.sleep(self.args.still_seconds)
        fig = m.stop()
        clients_cpu0 = _proc_cpu_s(clients.pid)
        t_jobs = time.monotonic()
        jobs = _skeleton_jobs(op, self.args.ua_jobs)
        jobs_s = time.monotonic() - t_jobs
        clients_cpu = _proc_cpu_s(clients.pid) - clients_cpu0
        clients.terminate()
        try:
            clients.wait(20)
        except subprocess.TimeoutExpired:
            clients.kill()
        doc = json.loads(out_file.read_text()) if out_file.exists() else {"clients": [], "errors": ["no output"]}
        return fig, jobs, jobs_s, clients_cpu, doc

    def _foxglove(self, op: Operator) -> dict[str, Any]:
        """``--fox-clients`` Foxglove clients (Foxglove's ws-protocol client, a node process of their own) subscribed to
        every channel viz advertises: the cell standing still as in ``still`` (their cost, beside the ``still`` just
        before), then ``--ua-jobs`` skeleton jobs through the API while they watch (the latency from the process
        publishing a state to each client receiving it on /process/state)."""
        args, cfg = self.args, self.cfg
        modules = Path.home() / ".cache" / "panel-cell" / "foxglove-ws-client-0.8.0" / "node_modules"
        if not (modules / "@foxglove" / "ws-protocol").is_dir():
            raise BenchError(f"no Foxglove client in {modules}: run tests/test_viz.py once (it installs it)")
        viz_cpu0 = _proc_cpu_s(self.roots["viz"])
        with tempfile.TemporaryDirectory(prefix="fox-") as d, Bus(cfg, "bench-fox") as bus:
            published = _state_changes(bus, cfg)
            out_file = Path(d) / "watched.json"
            fig, jobs, jobs_s, clients_cpu, watched = self._watched(
                op, "Foxglove", ["node", str(ROOT / "bench" / "_foxclients.js"), f"ws://127.0.0.1:{cfg.viz.port}",
                                 str(args.fox_clients), str(out_file)], dict(os.environ, NODE_PATH=str(modules)),
                out_file)
        # /process/state repeats the current state; a watcher sees a change when the state differs from the last
        changes = [[ts for i, ts in enumerate(c["states"]) if i and ts[1] != c["states"][i - 1][1]]
                   for c in watched["clients"]]
        lat = _latencies_ms(published, changes)
        topics = watched["clients"][0]["topics"] if watched["clients"] else {}
        fig["foxglove"] = {
            "clients": args.fox_clients, "jobs": jobs, "process_changes": len(published),
            "notifications_matched": int(lat.size), "errors": watched.get("errors", [])[:5],
            "latency_ms": _spread(lat),
            "latency_over": "the process publishing a state (ProcessState.stamp, its monotonic clock) -> a Foxglove "
                            "client first receiving it on /process/state (node's hrtime: the same CLOCK_MONOTONIC); "
                            "repeats of a state and each client's first state left out",
            "clients_cpu_cores_during_jobs": round(clients_cpu / max(jobs_s, 1e-9), 4),
            "viz_cpu_s_from_connect_to_jobs_end": round(_proc_cpu_s(self.roots["viz"]) - viz_cpu0, 2),
            "client0_topics": {t: {"messages": n, "bytes": b} for t, (n, b) in sorted(topics.items())},
        }
        fig["goals"] = scenario_goals("still", fig)
        return fig


def _state_changes(bus: Bus, cfg: CellConfig) -> list[tuple[float, str]]:
    """(the process's stamp, its state) of each change the process publishes from now on (filled by the bus)."""
    published: list[tuple[float, str]] = []
    lock = threading.Lock()

    def on_state(st: schemas.ProcessState) -> None:
        with lock:
            if not published or published[-1][1] != st.state:
                published.append((st.stamp, st.state))

    bus.subscribe(keys.process_state(cfg.cell_id), schemas.ProcessState, on_state)
    return published


def _skeleton_jobs(op: Operator, n: int) -> list[dict[str, Any]]:
    """``n`` skeleton jobs started through the API one after the other, each waited for to its end."""
    jobs = []
    for _ in range(n):
        t0 = time.monotonic()
        code, _body = op._call("POST", "/process/commands", {"command": "start", "job": "skeleton"})
        final = ""
        while time.monotonic() - t0 < 120:
            time.sleep(0.3)
            _c, state = op._call("GET", "/process")
            if isinstance(state, dict) and state.get("state") in ("complete", "fault", "stopped"):
                final = str(state["state"])
                break
        jobs.append({"start_http": code, "final": final or "timeout", "wall_s": round(time.monotonic() - t0, 1)})
        time.sleep(1.0)
    time.sleep(1.0)
    return jobs


def _latencies_ms(published: list[tuple[float, str]], seen: list[list[Any]]) -> np.ndarray:
    """For each (time, state) a client saw, the time since the process last published that state [ms]."""
    out = []
    for client in seen:
        for t, value in client:
            before = [stamp for stamp, state in published if state == value and stamp <= t]
            if before:
                out.append((t - before[-1]) * 1000.0)
    return np.asarray(out)


def _spread(lat: np.ndarray) -> dict[str, float | None]:
    if not lat.size:
        return {"median": None, "p99": None, "max": None}
    return {"median": round(float(np.median(lat)), 1), "p99": round(float(np.percentile(lat, 99)), 1),
            "max": round(float(lat.max()), 1)}


def _proc_cpu_s(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _goal_delta(before: dict[str, Any], after: dict[str, Any]) -> dict[str, Any]:
    kinds = {}
    for k, v in after["by_kind"].items():
        b = before["by_kind"].get(k, {})
        kinds[k] = {n: c - b.get(n, 0) for n, c in v.items()}
    reasons = {r: c - before["failure_reasons"].get(r, 0) for r, c in after["failure_reasons"].items()}
    sent = sum(v.get("sent", 0) for k, v in kinds.items() if k != "plan")
    ok = sum(v.get("succeeded", 0) for k, v in kinds.items() if k != "plan")
    return {"goals_sent": sent, "goals_succeeded": ok, "goals_failed": sent - ok, "by_kind": kinds,
            "failure_reasons": {r: c for r, c in reasons.items() if c}}


# ---- the job on the real-time simulator ---------------------------------------------------------------------


def job_run(i: int, args: argparse.Namespace) -> dict[str, Any]:
    work = Path(tempfile.mkdtemp(prefix=f"rtjob{i}-"))
    try:
        env = localcell.cell_env("rtjob", **_state_env(work))
        cfg = config_mod.load(environ=dict(os.environ) | env)
        log.info("job run %d: cell %s", i + 1, cfg.cell_id)
        t0 = time.monotonic()
        machine0 = machine_ticks()
        cell = Cell(["--identify", "--run-job", "--job", "assembly", "--exit-when-done"], env)
        states: list[schemas.ProcessState] = []
        gw_last: dict[str, Any] = {}
        last_health: dict[str, schemas.ServiceHealth] = {}
        timed_out = False
        with Bus(cfg, "bench") as bus:
            events = Events(bus)
            bus.subscribe(keys.process_state(cfg.cell_id), schemas.ProcessState, states.append)
            bus.subscribe(keys.health(cfg.cell_id, "egm_gateway"), schemas.ServiceHealth,
                          lambda h: gw_last.__setitem__("h", h))
            for name in ("sim_robot", "ft", "motion"):
                bus.subscribe(keys.health(cfg.cell_id, name), schemas.ServiceHealth,
                              lambda h, n=name: last_health.__setitem__(n, h))
            try:
                cell.proc.wait(timeout=args.job_timeout)
            except subprocess.TimeoutExpired:
                timed_out = True
                log.warning("job run %d: not done within %.0f s", i + 1, args.job_timeout)
            evs = events.between(-1.0, time.monotonic() + 1.0)
        code = cell.stop()
        wall = time.monotonic() - t0
        machine1 = machine_ticks()
        started = cell.said("job assembly started")
        ended = cell.said("job complete") or cell.said("job did not complete")
        ident0 = cell.said("ft cannot compensate")
        ident1 = cell.said(f"'{cfg.process.payload_gripper}' identified") or cell.said("the identification")
        job_states = [s for s in states if s.job] if started else []
        final = job_states[-1] if job_states else (states[-1] if states else None)
        fault = next((s for s in reversed(job_states) if s.state in ("fault", "stopped")), None)
        h = gw_last.get("h")
        counters = {n: int(h.counters.get(n, 0.0)) for n in ("packets", "answers", "late", "watchdog_trips", "refused",
                                                            "coasts", "brakes")} \
            if h is not None else None
        ev = summarise_events(evs)
        completed = bool(cell.said("job complete")) and code == 0
        if completed:
            phase, reason = None, None
        elif started:
            phase, reason = "job", (fault.reason or fault.state) if fault else _why_not(cell)
        elif ident0 and not cell.said(f"'{cfg.process.payload_gripper}' identified"):
            phase, reason = "identify", _why_not(cell)
        else:
            phase, reason = "startup", _why_not(cell)
        return {
            "run": i + 1, "completed": completed, "exit_code": code, "timed_out": timed_out,
            "failed_in": phase, "fault_reason": reason,
            "final_state": final.state if final else None,
            "step": f"{final.step_index + 1}/{final.step_count} {final.step}" if final and started else None,
            "wall_s": round(wall, 1),
            "identify_s": round(ident1[0][0] - ident0[0][0], 1) if ident0 and ident1 else None,
            "job_s": round(ended[0][0] - started[0][0], 1) if started and ended else None,
            "gateway_last_health": counters,
            "gateway_fault_events": {"watchdog": ev["by_kind"].get("watchdog", 0),
                                     "refused": ev["by_kind"].get("refused", 0),
                                     "all": ev["faults"], "reasons": ev["reasons"]},
            "last_health_counters": {n: {k: round(v,
                                                  3) for k, v in h.counters.items()} for n, h in last_health.items()},
            "machine_cores": {k: round((machine1[k] - machine0[k]) / wall, 3) for k in ("busy", "steal")},
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _why_not(cell: Cell) -> str | None:
    """The launcher's own line saying why, the most specific first."""
    for words in (("failed", "refused", "could not", "not ready", "not alive", "fault"), ("did not",)):
        for _, s in cell.lines:
            if any(w in s for w in words):
                return s
    return None


def job_bench(args: argparse.Namespace) -> dict[str, Any]:
    runs = [job_run(i, args) for i in range(args.runs)]
    trips = sum(max(r["gateway_fault_events"]["watchdog"], (r["gateway_last_health"] or {}).get("watchdog_trips", 0))
                for r in runs)
    refused = sum(max(r["gateway_fault_events"]["refused"], (r["gateway_last_health"] or {}).get("refused", 0))
                  for r in runs)
    completed = sum(r["completed"] for r in runs)
    return {
        "runs": runs,
        "summary": {"runs": len(runs), "completed": completed, "faulted_or_stopped": len(runs) - completed,
                    "watchdog_trips_total": trips, "refused_total": refused,
                    "late_total": sum((r["gateway_last_health"] or {}).get("late", 0) for r in runs)},
        "goals": {"every_run_completes": goal("every run completes", f"{completed}/{len(runs)}",
                                              completed == len(runs)),
                  "watchdog_trips": goal("0", trips, trips == 0), "refused": goal("0", refused, refused == 0)},
    }


def export_commit(rev: str, into: Path) -> str:
    """``git archive`` of ``rev`` into ``into``; the commit's short id."""
    commit = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, capture_output=True, text=True, check=True)
    archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return commit.stdout.strip()


def code_state() -> dict[str, Any]:
    """The commit measured, and the paths the services run from that differ from it (a working tree being edited)."""
    def git(*a: str) -> str:
        try:
            return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.rstrip("\n")
        except (OSError, subprocess.SubprocessError):
            return ""
    changed = [line[3:] for line in git("status", "--porcelain", "--", "services", "schemas", "config").splitlines()]
    return {"commit": git("rev-parse", "--short", "HEAD").strip(), "uncommitted_in_services_schemas_config": changed}


# ---- main -----------------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", choices=["still", "plans", "moving", "all", "job", "churn", "opcua", "foxglove"],
                        default="all")
    parser.add_argument("--ua-clients", type=int, default=10, help="OPC UA clients subscribed (--scenario opcua)")
    parser.add_argument("--ua-jobs", type=int, default=5, help="skeleton jobs watched (--scenario opcua, foxglove)")
    parser.add_argument("--fox-clients", type=int, default=5, help="Foxglove clients watching (--scenario foxglove)")
    parser.add_argument("--visits", type=int, default=20,
                        help="visitor sessions joining and leaving (--scenario churn)")
    parser.add_argument("--visitor-peer", action="store_true", help="the visitors join as peers, not clients (churn)")
    parser.add_argument("--still-seconds", type=float, default=30.0)
    parser.add_argument("--plans", type=int, default=5, help="path plans in the plans scenario")
    parser.add_argument("--moving-seconds", type=float, default=600.0)
    parser.add_argument("--runs", type=int, default=10, help="job runs (--scenario job)")
    parser.add_argument("--job-timeout", type=float, default=900.0, help="longest one job run may take [s]")
    parser.add_argument("--lag-ms", type=float, default=20.0, help="the peer's servo lag (pure delay) [ms], 10-40")
    parser.add_argument("--servo-bandwidth-hz", type=float, default=12.0,
                        help="the peer servo's position-correction bandwidth after the delay [Hz] "
                             "(the simulator's: 12)")
    parser.add_argument("--jog-every", type=int, default=3, help="a short jog every this many moving loops (0: none)")
    parser.add_argument("--peer-sched", choices=["fifo", "nice", "none"], default="fifo",
                        help="the peer's scheduling: SCHED_FIFO (where allowed), nice -15, or the default")
    parser.add_argument("--peer-miss-ms", type=float, default=0.5,
                        help="a tick the peer sends later than this after it was due counts as a peer miss [ms]")
    parser.add_argument("--startup-timeout", type=float, default=STARTUP_TIMEOUT_S)
    parser.add_argument("--settle-s", type=float, default=5.0, help="wait this long once the cell is up [s]")
    parser.add_argument("--tls", action="store_true",
                        help="the bus on Zenoh's TLS with mutual authentication and access "
                        "control (bus_security; the no-sim scenarios still, plans, moving, all)")
    parser.add_argument("--quick", action="store_true", help="still 5 s, plans 2, moving 30 s, job runs 1")
    parser.add_argument("--commit", metavar="REV", help="run the services of this commit (git archive into a temporary "
                        "directory), not the working tree (someone may be editing it)")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s bench: %(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)
    if not 10.0 <= args.lag_ms <= 40.0:
        parser.error("--lag-ms must be within 10-40")
    if args.quick:
        args.still_seconds, args.plans, args.moving_seconds, args.runs, args.visits = 5.0, 2, 30.0, 1, 5

    t0 = time.monotonic()
    code = code_state()
    export = None
    if args.commit:
        export = Path(tempfile.mkdtemp(prefix="rtcode-"))
        try:
            code = {"commit": export_commit(args.commit, export), "services_from": f"git archive {args.commit}"}
        except (subprocess.CalledProcessError, OSError) as exc:
            log.error("cannot export %s: %s", args.commit, exc)
            return 1
        CODE["root"] = export
    else:
        code["services_from"] = "the working tree"
    try:
        return run(args, code, t0)
    finally:
        if export is not None:
            shutil.rmtree(export, ignore_errors=True)


def run(args: argparse.Namespace, code: dict[str, Any], t0: float) -> int:
    result: dict[str, Any] = {
        "bench": "realtime", "controller": CONTROLLER, "lag_ms": args.lag_ms,
        "mode": {"scenario": args.scenario, "quick": args.quick,
                 "bus": "tls + access control" if args.tls else "plaintext",
                 "cell": "cell up --identify --run-job --job assembly --exit-when-done (simulator in real time)"
                 if args.scenario == "job" else "cell up --no-sim (bench/_rtpeer.py is the controller "
                                                "and the F/T box)"},
        "machine": {"cpus": os.cpu_count(), "loadavg_at_start": list(os.getloadavg())},
        "code": code,
    }
    try:
        if args.scenario == "job":
            result["job"] = job_bench(args)
        else:
            with tempfile.TemporaryDirectory(prefix="rtbench-") as tmp:
                bench = NoSimBench(args, Path(tmp))
                cfg = bench.cfg
                result["mode"] |= {"answer_deadline_ms": cfg.egm.answer_deadline_s * 1e3,
                                   "watchdog_cycles": cfg.egm.watchdog_cycles,
                                   "egm_cycle_ms": cfg.description.robot.egm_cycle_s * 1e3, "settle_s": args.settle_s}
                result["durations"] = {"still_s": args.still_seconds, "plans": args.plans,
                                       "moving_s": args.moving_seconds}
                result["scenarios"] = bench.run()
                result["peer"] = {"sched": (bench.peer.ready or {}).get("sched"), "miss_ms": args.peer_miss_ms,
                                  "servo": "pure delay of lag_ms on the received (joint target, speed reference); "
                                           "then per joint speed = speed reference + bandwidth_hz position correction "
                                           "(braking-aware), clamped at the cell's speed and acceleration limits",
                                  "bandwidth_hz": args.servo_bandwidth_hz,
                                  "v_max_deg_s": np.degrees(cfg.cell().kinematics.v_max).round(2).tolist(),
                                  "a_max_rad_s2": cfg.cell().acceleration_limits.tolist(),
                                  "home_deg": np.degrees(cfg.cell().joint_pose("home")).round(3).tolist(),
                                  "wrench_sensor": peer_spec(cfg, args)["wrench"],
                                  "wrench_note": "the empty gripper's weight at home, static, plus white noise"}
    except BenchError as exc:
        log.error("%s", exc)
        return 1
    result["wall_s"] = round(time.monotonic() - t0, 1)
    emit(result, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
