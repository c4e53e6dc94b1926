"""EGM loop latency: the simulated controller, the gateway and motion, as one JSON document on stdout.

Phases (each can be skipped with ``--skip``):

- ``realtime`` and ``lockstep``: sim_robot, egm_gateway and motion as processes (only these
  three, not ``cell up``), on a Zenoh router in the bench's process and ports of their own, cameras
  off (``CELL__SIM__CAMERAS=false``). Lock-step adds ``CELL__SIM__MODE=lockstep`` and
  ``CELL__EGM__ANSWER_DEADLINE_S=0.1``. Once motion has armed the gateway, MoveJoints goals go back
  and forth between the joint poses ``home`` and ``above_pickup`` (``loop_latency.Mover``: each goal
  once the previous one has ended; results by end state) for ``--seconds`` / ``--lockstep-seconds``.

  ``egm_loop``: sim_robot's health (1 Hz) ``rtt_*_ms`` = EgmRobot sent -> EgmSensor answer received,
  each figure over its last 15000 answers (60 s at 250 Hz). The bench keeps every health message of the
  phase, one window per second, and reports: ``median_ms`` = median of the per-window medians,
  ``p99_ms`` = max of the per-window p99s (an upper bound of the p99 over the phase: windows 1 s apart
  cover every answer, and in any 60 s no more than 1 % of answers are above it),
  ``p99_ms_median_window`` = median of the per-window p99s, ``max_ms`` = max of the maxima (the max of the
  phase). Windows sampled in the first 60 s also hold answers from before the goals started (the idle
  session after start-up). In realtime an answer is timed against the newest EgmRobot, so one that
  arrives after the next tick started reads short; ``late`` counts those ticks (no answer before the
  next tick). In lock-step a tick waits for its answer up to lockstep_timeout_s (0.5 s); ``late`` is a
  tick without an answer, and "no missed tick" means ``late == 0``. Counts (sent, answers, late,
  missed_ticks, robot_time) are differences between the health just before and just after the phase;
  ``robot_per_wall`` = robot time / wall time over the phase.

  ``gateway``: egm_gateway's EgmStats (1 Hz) latency = EgmRobot received -> answer sent, each over the
  last 2500 packets (10 s), summarised the same way; late (answered without the command of its own
  packet) and watchdog trips are differences over the phase. ``cpu_cores``: each process' utime + stime
  over the phase / wall time.

- ``containers`` (``--containers``, not by default): the same figures in real time on a compose cell already up
  (sim_robot, egm_gateway and motion in their containers, cameras off, as docs/containers.md's "Real time in
  containers" starts it), the bench a client of its router (``--router``, ``--cell-id``). Each service's CPU is its
  container's processes' (found by compose's service label); ``fifo_threads`` counts, in every phase, the threads
  of each service under SCHED_FIFO (/proc); ``containers`` says what each container was given (user,
  capabilities, rlimits, real-time budget, network).

- ``gateway_alone``: in the bench's process, a Gateway (its publish_state a real express Zenoh publisher
  on the bench's router, nobody subscribed) is armed and fed ``--packets`` EgmRobot datagrams
  (``build_robot_message``; the joints on a slow cosine), with the JointCommand answering each packet
  already in its CommandSlot, so it never waits: ``Gateway.handle`` timed per packet. Then
  ``udp_loopback``: another Gateway runs its own loop (``Gateway.run``) on loopback; the bench sends
  ``--udp-packets`` EgmRobot every 4 ms from a UDP socket and times send -> answer received, while a
  responder thread plays motion (puts the command for each published state into the CommandSlot); the
  gateway's own receive -> sent figures are over its last 2500 packets.

Goals: median <= 1 ms and p99 <= 3 ms of the EGM loop (the sim's rtt in both modes, Gateway.handle and
the loopback round trip alone), late == 0 in lock-step; each check with ``met``.

    .venv/bin/python bench/egm_latency.py [--seconds 600] [--lockstep-seconds 600] [--skip lockstep]
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import queue
import select
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _cell import (
    BenchError,
    HealthLog,
    cell_env,
    check_running,
    distribution_ms,
    load,
    over_windows,
    router,
    services,
    wait_until,
)
from loop_latency import Mover, groups, sample

import schemas
from schemas import keys
from services.common.bus import Bus, BusError
from services.common.config import CellConfig
from services.egm_gateway.service import Gateway
from services.sim_robot.egm_controller import build_robot_message

GOALS = {"median_ms": 1.0, "p99_ms": 3.0, "lockstep_late": 0}
LOOP_SERVICES = ["egm_gateway", "motion", "sim_robot"]
STARTUP_TIMEOUT_S = 60.0
SIM_COUNTS = ["sent", "answers", "late", "missed_ticks", "malformed", "session_timeouts", "robot_time"]
log = logging.getLogger("bench")


# ---- realtime and lockstep: three processes ------------------------------------------------------


class GoalMover(Mover):
    """loop_latency's Mover, counting failures by end state (aborted, failed, rejected, no end status)."""

    def __init__(self, bus: Bus, poses: list[np.ndarray]) -> None:
        super().__init__(bus, poses)
        self.by_state: dict[str, int] = {}

    def _failed(self, reason: str) -> None:
        state = reason.split(":", 1)[0]
        self.by_state[state] = self.by_state.get(state, 0) + 1
        super()._failed(reason)


def _delta(before: schemas.ServiceHealth, after: schemas.ServiceHealth, names: list[str]) -> dict[str, float]:
    return {n: round(after.counters.get(n, 0.0) - before.counters.get(n, 0.0), 3) for n in names}


def loop_phase(mode: str, seconds: float) -> dict[str, Any]:
    env = cell_env(CELL__SIM__MODE=mode, CELL__SIM__CAMERAS="false")
    if mode == "lockstep":
        env["CELL__EGM__ANSWER_DEADLINE_S"] = "0.1"
    cfg = load(env)
    log.info("%s: starting %s (cell %s)", mode, ", ".join(LOOP_SERVICES), cfg.cell_id)
    with router(cfg), Bus(cfg, "bench") as bus:
        book = HealthLog(bus, LOOP_SERVICES)
        with services(LOOP_SERVICES, env) as procs:
            wait_until(lambda: set(LOOP_SERVICES) <= bus.alive_services(timeout=0.3), STARTUP_TIMEOUT_S,
                       "all three services alive", procs)
            return measure_loop(cfg, bus, book, {name: p.pid for name, p in procs.items()},
                                lambda: check_running(procs), mode, seconds)


def containers_phase(seconds: float, endpoint: str, cell_id: str) -> dict[str, Any]:
    """The same loop on a compose cell already up (docs/containers.md, "Real time in containers"): the bench is a
    client of its router at ``endpoint``; each service's processes are its container's, found by compose's label."""
    env = {"CELL__CELL_ID": cell_id, "CELL__BUS__CONNECT": json.dumps([endpoint]), "CELL__BUS__LISTEN": "[]"}
    cfg = load(env)
    ids = {name: _container(name) for name in LOOP_SERVICES}
    roots = {name: _container_pid(cid) for name, cid in ids.items()}
    log.info("containers: %s on the router at %s (cell %s)", roots, endpoint, cell_id)
    with Bus(cfg, "bench") as bus:
        book = HealthLog(bus, LOOP_SERVICES)
        wait_until(lambda: set(LOOP_SERVICES) <= bus.alive_services(timeout=0.3), STARTUP_TIMEOUT_S,
                   "all three services alive")

        def check() -> None:
            if (gone := [n for n, pid in roots.items() if not os.path.exists(f"/proc/{pid}")]):
                raise BenchError(f"container(s) stopped: {gone}")

        out = measure_loop(cfg, bus, book, roots, check, "containers", seconds)
    return {**out, "containers": {n: _container_facts(cid) for n, cid in ids.items()}}


def _container(service: str) -> str:
    ids = subprocess.run(["docker", "ps", "-q", "--filter", f"label=com.docker.compose.service={service}"],
                         capture_output=True, text=True, check=True).stdout.split()
    if len(ids) != 1:
        raise BenchError(f"{len(ids)} running containers of compose service {service!r} (one expected)")
    return ids[0]


def _container_pid(container: str) -> int:
    out = subprocess.run(["docker", "inspect", "-f", "{{.State.Pid}}", container], capture_output=True,
                         text=True, check=True).stdout
    return int(out)


def _container_facts(container: str) -> dict[str, Any]:
    """What the container was given for real time: user, capabilities, rlimits, RT budget, network mode."""
    fmt = ("{{json .Config.User}} {{json .HostConfig.CapAdd}} {{json .HostConfig.Ulimits}} "
           "{{json .HostConfig.CpuRealtimeRuntime}} {{json .HostConfig.NetworkMode}}")
    out = subprocess.run(["docker", "inspect", "-f", fmt, container], capture_output=True, text=True,
                         check=True).stdout.split(" ")
    user, caps, ulimits, rt_runtime, network = (json.loads(x) for x in out)
    return {"user": user or "root", "cap_add": caps, "ulimits": ulimits, "cpu_rt_runtime_us": rt_runtime,
            "network": network}


def fifo_threads(roots: dict[str, int]) -> dict[str, str]:
    """Per service, how many of its threads run under SCHED_FIFO, of all its processes' threads (/proc)."""
    out = {}
    for name, pids in groups(roots).items():
        fifo = total = 0
        for pid in pids:
            for task in Path(f"/proc/{pid}/task").glob("*"):
                try:
                    policy = int((task / "stat").read_text().rsplit(")", 1)[1].split()[38])
                except (OSError, ValueError, IndexError):
                    continue
                total += 1
                fifo += policy == os.SCHED_FIFO
        out[name] = f"{fifo} of {total}"
    return out


def measure_loop(cfg: CellConfig, bus: Bus, book: HealthLog, roots: dict[str, int], check: Callable[[], None],
                 mode: str, seconds: float) -> dict[str, Any]:
    """MoveJoints goals back and forth for ``seconds`` once the EGM session is up and motion armed; the figures."""
    def up() -> bool:
        check()  # a service that died meanwhile ends the wait at once
        return all((h := book.latest(s)) is not None and h.ok for s in LOOP_SERVICES)

    wait_until(up, STARTUP_TIMEOUT_S, "EGM session up and motion armed")
    cell = cfg.cell()
    mover = GoalMover(bus, [cell.joint_pose("home"), cell.joint_pose("above_pickup")])
    sim0, gw0 = book.next("sim_robot"), book.next_stats()
    t0, cpu0 = time.monotonic(), sample(roots)
    log.info("%s: moving for %.0f s", mode, seconds)
    mover.start()
    try:
        while (left := t0 + seconds - time.monotonic()) > 0:
            time.sleep(min(1.0, left))
            check()
        sim1, gw1 = book.next("sim_robot"), book.next_stats()
        t1, cpu1 = time.monotonic(), sample(roots)
    finally:
        mover.stop.set()
        mover.join(timeout=15.0)
    wall = t1 - t0
    sims = book.health_between("sim_robot", t0, t1)
    stats = book.stats_between(t0, t1)
    counts = _delta(sim0, sim1, SIM_COUNTS)
    return {
        "wall_s": round(wall, 2),
        "egm_loop": {
            **over_windows([(h.counters["rtt_median_ms"], h.counters["rtt_p99_ms"], h.counters["rtt_max_ms"])
                            for h in sims if "rtt_median_ms" in h.counters]),
            "window": "sim_robot health, 1 s apart, each over its last 15000 answers (60 s)",
            **counts,
            "robot_per_wall": round(counts["robot_time"] / (sim1.stamp - sim0.stamp), 4),
        },
        "gateway": {
            **over_windows([(s.latency_median_ms, s.latency_p99_ms, s.latency_max_ms) for s in stats if s.packets]),
            "window": "EgmStats, 1 s apart, each over its last 2500 packets (10 s)",
            "packets": gw1.packets - gw0.packets, "late": gw1.late - gw0.late,
            "watchdog_trips": gw1.watchdog_trips - gw0.watchdog_trips, "refused": gw1.refused - gw0.refused,
            "armed_at_end": gw1.armed,
        },
        "fifo_threads": fifo_threads(roots),
        "cpu_cores": {name: round((cpu1[name][0] - cpu0[name][0]) / wall, 3) for name in roots},
        "motion_goals": {**mover.results, "failures_by_state": mover.by_state,
                         "failure_reasons": sorted(mover.reasons)},
    }


# ---- gateway alone: in-process -----------------------------------------------------------------


class Trajectory:
    """The joints on a slow cosine around ``home``: q(t) = q0 + A (1 - cos(w t)) [rad], starting still."""

    AMPLITUDE_RAD, OMEGA_RAD_S = 0.2, 2 * math.pi / 10.0

    def __init__(self, cfg: CellConfig) -> None:
        self.q0 = cfg.cell().joint_pose("home")
        self.dt = cfg.description.robot.egm_cycle_s

    def q(self, t: float) -> np.ndarray:
        return self.q0 + self.AMPLITUDE_RAD * (1.0 - math.cos(self.OMEGA_RAD_S * t))

    def packet(self, seq: int) -> bytes:
        t = seq * self.dt
        return build_robot_message(seq, t, self.q(t), self.q(t), motors_on=True, rapid_running=True, egm_running=True,
                                   convergence_met=False)

    def command(self, seq: int) -> schemas.JointCommand:
        """What motion would answer to state ``seq``: the position one cycle ahead."""
        t = seq * self.dt
        return schemas.JointCommand(stamp=t, state_seq=seq, position=self.q(t + self.dt).tolist(), source="bench")


def _arm(gw: Gateway, traj: Trajectory, seq: int) -> None:
    reply = gw.arm(schemas.ArmRequest(stamp=seq * traj.dt, state_seq=seq, position=traj.q(seq * traj.dt).tolist()))
    if not reply.armed:
        raise BenchError(f"the gateway did not arm: {reply.reason}")


def gateway_in_process(cfg: CellConfig, bus: Bus, packets: int) -> dict[str, Any]:
    state_pub = bus.publisher(keys.robot_state(cfg.cell_id), express=True)
    gw = Gateway(cfg, state_pub.put)
    traj, addr = Trajectory(cfg), ("127.0.0.1", 1)
    try:
        gw.handle(traj.packet(1), addr, time.perf_counter())
        _arm(gw, traj, 1)
        durations = []
        for seq in range(2, packets + 2):
            data = traj.packet(seq)
            gw.commands.put(traj.command(seq))
            t0 = time.perf_counter()
            answer = gw.handle(data, addr, t0)
            durations.append(time.perf_counter() - t0)
            if answer is None:
                raise BenchError(f"the gateway did not answer packet {seq}")
    finally:
        gw.close()
    return {"handle": distribution_ms(durations), "armed_at_end": gw.armed,
            **{k: gw.stats[k] for k in ("late", "watchdog_trips", "refused")}}


def gateway_udp(cfg: CellConfig, packets: int) -> dict[str, Any]:
    states: queue.SimpleQueue[int] = queue.SimpleQueue()
    gw = Gateway(cfg, lambda st: states.put(st.seq))
    traj, stop = Trajectory(cfg), threading.Event()

    def respond() -> None:  # plays motion: the command for each state as it is published
        while not stop.is_set():
            try:
                gw.commands.put(traj.command(states.get(timeout=0.1)))
            except queue.Empty:
                pass

    threads = [threading.Thread(target=gw.run, args=(stop,), daemon=True),
               threading.Thread(target=respond, daemon=True)]
    controller = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    controller.bind(("127.0.0.1", 0))
    rtts: list[float] = []
    lost = 0
    try:
        for t in threads:
            t.start()
        next_send = time.perf_counter()
        for seq in range(1, packets + 1):
            data = traj.packet(seq)
            time.sleep(max(0.0, next_send - time.perf_counter()))
            next_send += traj.dt
            t0 = time.perf_counter()
            controller.sendto(data, ("127.0.0.1", gw.port))
            if select.select([controller], [], [], 0.1)[0]:
                controller.recv(65536)
                rtts.append(time.perf_counter() - t0)
            else:
                lost += 1
            if seq == 1:
                _arm(gw, traj, 1)
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=2.0)
        controller.close()
        gw.close()
    return {"round_trip": distribution_ms(rtts[1:]),
            "gateway_receive_to_sent_last_2500": distribution_ms(list(gw.latencies)),
            "no_answer_within_100ms": lost, "armed_at_end": gw.armed,
            **{k: gw.stats[k] for k in ("late", "watchdog_trips", "refused")}}


def gateway_phase(packets: int, udp_packets: int) -> dict[str, Any]:
    cfg = load(cell_env(CELL__EGM__PORT="0"))
    out: dict[str, Any] = {}
    with router(cfg), Bus(cfg, "bench") as bus:
        log.info("gateway alone: %d packets through Gateway.handle", packets)
        out["in_process"] = gateway_in_process(cfg, bus, packets)
    if udp_packets:
        log.info("gateway alone: %d packets over UDP loopback, one per EGM cycle", udp_packets)
        out["udp_loopback"] = gateway_udp(cfg, udp_packets)
    return out


# ---- goals and main ------------------------------------------------------------------------------


def checks(report: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each goal applied where it is measured: name -> {value, goal, met}."""
    out: dict[str, dict[str, Any]] = {}

    def check(name: str, value: float | None, goal: float) -> None:
        out[name] = {"value": value, "goal": goal, "met": value is not None and value <= goal}

    for mode in ("realtime", "lockstep", "containers"):
        if mode in report:
            check(f"{mode}.egm_loop.median_ms", report[mode]["egm_loop"]["median_ms"], GOALS["median_ms"])
            check(f"{mode}.egm_loop.p99_ms", report[mode]["egm_loop"]["p99_ms"], GOALS["p99_ms"])
    if "lockstep" in report:
        check("lockstep.egm_loop.late", report["lockstep"]["egm_loop"]["late"], GOALS["lockstep_late"])
    for part, figure in (("in_process", "handle"), ("udp_loopback", "round_trip")):
        if part in report.get("gateway_alone", {}):
            dist = report["gateway_alone"][part][figure]
            check(f"gateway_alone.{part}.{figure}.median_ms", dist["median_ms"], GOALS["median_ms"])
            check(f"gateway_alone.{part}.{figure}.p99_ms", dist["p99_ms"], GOALS["p99_ms"])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=600.0, help="realtime phase, moving [s]")
    parser.add_argument("--lockstep-seconds", type=float, default=600.0, help="lock-step phase, moving [s]")
    parser.add_argument("--packets", type=int, default=100_000, help="packets through Gateway.handle in-process")
    parser.add_argument("--udp-packets", type=int, default=15_000,
                        help="packets over UDP loopback, one per 4 ms (0: none)")
    parser.add_argument("--skip", action="append", default=[], choices=["realtime", "lockstep", "gateway_alone"],
                        help="leave a phase out (repeatable)")
    parser.add_argument("--containers", action="store_true",
                        help="also measure the loop of a compose cell already up (docs/containers.md)")
    parser.add_argument("--router", default="tcp/127.0.0.1:7447", help="--containers: the compose router")
    parser.add_argument("--cell-id", default="cell1", help="--containers: the compose cell's id")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s bench: %(message)s")

    report: dict[str, Any] = {"cpu_cores_available": os.cpu_count(), "cameras": False,
                              "processes": "sim_robot, egm_gateway, motion (+ Zenoh router in the bench)"}
    try:
        if "realtime" not in args.skip:
            report["realtime"] = loop_phase("realtime", args.seconds)
        if "lockstep" not in args.skip:
            report["lockstep"] = loop_phase("lockstep", args.lockstep_seconds)
        if "gateway_alone" not in args.skip:
            report["gateway_alone"] = gateway_phase(args.packets, args.udp_packets)
        if args.containers:
            report["containers"] = containers_phase(args.seconds, args.router, args.cell_id)
    except (BenchError, BusError, subprocess.CalledProcessError) as exc:
        log.error("%s", exc)
        return 1
    report["goals"] = {**GOALS, "checks": (c := checks(report)), "met": all(v["met"] for v in c.values())}
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
