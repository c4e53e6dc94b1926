"""The simulated cell: an ABB controller (EGM, RWS), an ATI Net F/T (RDT), cameras, and the truth.

Each tick (4 ms of robot time) the simulated controller sends an EgmRobot to the sensor
address, applies the newest EgmSensor answer to the servo model, and steps the world (robot,
cups, vacuum, panels, contact). Around the tick loop: the RWS server (I/O and controller state) in
a thread; in child processes, as on hardware of their own, the Net F/T box (the tick's true wrench
through shared memory, with bias and noise, served over RDT: :mod:`.ft_box`) and the cameras
(frames rendered from the true scene), so that neither a tick holds up the F/T stream nor copying
20 MB frames a tick.

- realtime: ticks are paced by the wall clock; an answer that arrives after the next tick has
  started is late (counted) and is used at the tick after.
- lockstep: each tick waits for its answer up to ``lockstep_timeout_s`` of wall time, so the
  robot's clock and the results do not depend on the machine's load.

No answer for ``comm_timeout_s`` of robot time ends the EGM session (MCI stopped, the robot brakes
and holds); the next answer starts a new session, as a RAPID loop around EGMRunJoint would.

Fault injection for tests and the fault campaign (``sim/fault``, :class:`schemas.SimFault`): a camera
lost (no frames, every trigger fails) or back, and box obstacles put into the world or taken out (the
truth's clearance counts them like the walls), a cup pair's vacuum leaking or lost (a held panel falls
when the pairs' mean vacuum is under the hold level: ``SimTruth.dropped``), and the controller's own stops
(emergency stop, guard stop, RAPID stop) and the program's restart. Links and services are faulted from outside (a proxy
in the UDP links, SIGKILL), so only what the simulator alone can do lives here.
"""

from __future__ import annotations

import logging
import math
import select
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import schemas
from schemas import keys
from services.common import logs
from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.frames import matrix_to_pose, pose_to_matrix
from services.common.realtime import RealtimeThreads
from services.common.service import Health
from services.sim_robot.camera_process import CameraProcess
from services.sim_robot.egm_controller import EgmControllerSocket, build_robot_message, parse_sensor_message
from services.sim_robot.ft_box import FtBoxProcess
from services.sim_robot.io_board import IoBoard
from services.sim_robot.physics import ContactModel, Panel, VacuumParams
from services.sim_robot.rws import RwsServer
from services.sim_robot.scene import Scene
from services.sim_robot.servo import ServoModel
from services.sim_robot.snapshot import Snapshot, perturb

log = logging.getLogger("sim_robot")
CLEARANCE_EVERY = 25  # ticks between clearance queries (10 Hz)
FAULT_APPLY_TIMEOUT_S = 5.0  # a sim/fault waits this long [s, wall] for the tick loop to take its obstacles
SNAPSHOT_EVERY = 5  # ticks between snapshots sent to the camera process (50 Hz)


def _pose(parent: str, child: str, T: np.ndarray) -> schemas.Pose:
    p, q = matrix_to_pose(T)
    return schemas.Pose(parent=parent, child=child, p=p.tolist(), q=q.tolist())


def host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


class SimController:
    """The simulated robot controller and world, one tick at a time."""

    def __init__(self, config: CellConfig) -> None:
        self.config = config
        sim = config.sim
        d = config.description
        cell = config.cell()
        self.kin = cell.kinematics
        self.dt = d.robot.egm_cycle_s
        self.rng = np.random.default_rng(sim.seed)
        self.servo = ServoModel(np.radians(sim.initial_joints_deg), self.kin.q_lower, self.kin.q_upper, self.kin.v_max,
                                cell.acceleration_limits, sim.servo_bandwidth_hz)
        self.nests = {n.name: perturb(n.T_world_nest.matrix(), self.rng, sim.nest_error_m, sim.nest_error_deg)
                      for n in d.nests}
        self.scene = Scene(d, self.nests, gui=sim.gui)
        self.contact = ContactModel(d, self.nests, VacuumParams())
        self.io = IoBoard.for_cell(d.tool)
        self.pickup = next((n.name for n in d.nests if n.kind == "pickup"), "")
        self.feed_queue = list(sim.feed)
        self.fed = 0
        self.egm = EgmControllerSocket(host_port(sim.egm_remote), host_port(sim.egm_bind))
        self.tick = 0
        self.seqno = 0
        self.session_active = False
        self.last_answer_time = -np.inf  # robot time of the last answer [s]
        self.sent_at = 0.0  # perf_counter when the last EgmRobot left
        self.stats: dict[str, float] = {"sent": 0, "answers": 0, "late": 0, "malformed": 0, "sessions": 0,
                                        "session_timeouts": 0, "missed_ticks": 0,
                                        "tick_max_ms": 0.0}
        self.latencies: deque[float] = deque(maxlen=15_000)  # EgmRobot sent -> answer received [s], last 60 s
        self.clearance = (np.inf, "")
        self.T_world_tool = self.kin.fk(self.servo.q, "tool")
        self.wrench_sensor = np.zeros(6)  # true wrench in the sensor frame, this tick
        # fault injection (sim/fault): changes of the world wait for the tick loop, which owns pybullet
        self.cameras_lost: frozenset[str] = frozenset()
        self.on_cameras_lost: Callable[[frozenset[str]], None] = lambda lost: None  # the camera process's, in main
        self.injected: set[str] = set()
        self.fault_lock = threading.Lock()
        self.pending: list[tuple[schemas.SimFault, threading.Event]] = []
        self.feed_next()
        self.snapshot = self._snapshot()

    @property
    def robot_time(self) -> float:
        return self.tick * self.dt

    # ---- panels ---------------------------------------------------------------------------------

    def feed_next(self) -> str | None:
        """A new panel, loosely placed on the pick-up nest, if one is left to feed."""
        if not self.feed_queue or not self.pickup:
            return None
        ptype = self.feed_queue.pop(0)
        spec = self.config.cell().panel(ptype)
        sim = self.config.sim
        dx, dy = self.rng.uniform(-sim.feed_offset_m, sim.feed_offset_m, size=2)
        yaw = math.radians(self.rng.uniform(-sim.feed_yaw_deg, sim.feed_yaw_deg))
        T_nest_panel = np.eye(4)
        T_nest_panel[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        T_nest_panel[:3, 3] = [dx, dy, spec.thickness / 2]
        self.fed += 1
        pid = f"panel_{self.fed}"
        T = self.nests[self.pickup] @ T_nest_panel
        self.contact.add_panel(Panel(pid, spec, T, on=self.pickup))
        self.scene.add_panel(pid, spec.size, spec.thickness, T)
        log.info("fed %s (%s) on %s at dx %.1f mm dy %.1f mm yaw %.2f deg", pid, ptype, self.pickup,
                 dx * 1e3, dy * 1e3, math.degrees(yaw))
        return pid

    # ---- EGM ---------------------------------------------------------------------------------------

    def send_state(self) -> None:
        self.seqno += 1
        payload = build_robot_message(
            self.seqno, self.robot_time, self.servo.q, self.servo.target,
            motors_on=self.io.motors_on, rapid_running=self.io.rapid_running,
            egm_running=self.session_active and self.io.rapid_running,
            convergence_met=bool(np.all(np.abs(self.servo.target - self.servo.q) < np.radians(0.5))),
        )
        self.sent_at = time.perf_counter()
        self.egm.send(payload)
        self.stats["sent"] += 1

    def take_answers(self, datagrams: list[bytes], received_at: float) -> bool:
        """Apply the newest valid answer; True if one was taken."""
        newest = None
        for data in datagrams:
            answer = parse_sensor_message(data)
            if answer is None or answer.planned_rad is None:
                self.stats["malformed"] += 1
                continue
            newest = answer
        if newest is None or newest.planned_rad is None:
            return False
        self.stats["answers"] += 1
        self.latencies.append(received_at - self.sent_at)
        if not (self.io.motors_on and self.io.rapid_running):
            return True  # received (lock-step goes on), but no EGM motion runs to take it
        if not self.session_active:
            self.session_active = True
            self.stats["sessions"] += 1
            log.info("EGM session started")
        self.last_answer_time = self.robot_time
        if self.io.motors_on:
            self.servo.set_target(newest.planned_rad, newest.speed_rad_s)
        return True

    # ---- fault injection -----------------------------------------------------------------------

    def fault(self, req: schemas.SimFault) -> schemas.SimFaultReply:
        """A sim/fault query: checked, then the camera changed at once and obstacles at the next tick."""
        d = self.config.description
        cameras = {c.name for c in d.cameras}
        fixed = {o.name for o in d.obstacles}
        with self.fault_lock:
            if req.camera and req.camera not in cameras:
                return self._fault_reply(f"no camera {req.camera!r}; known: {sorted(cameras)}")
            for obj in req.add:
                if obj.name in fixed or not obj.name:
                    return self._fault_reply(f"obstacle name {obj.name!r} is empty or one of the cell's: "
                                             f"{sorted(fixed)}")
                if len(obj.size) != 3 or min(obj.size) <= 0:
                    return self._fault_reply(f"obstacle {obj.name!r}: size {obj.size} needs three positive extents")
            unknown = [n for n in req.remove if n not in self.injected | {o.name for o in req.add}]
            if unknown:
                return self._fault_reply(f"no injected obstacle {unknown[0]!r}; injected: {sorted(self.injected)}")
            problem = self.contact.leak_problem(req.vacuum_leak, req.vacuum_lost)
            if problem:
                return self._fault_reply(problem)
            if req.camera:
                lost = set(self.cameras_lost)
                (lost.add if req.camera_lost else lost.discard)(req.camera)
                self.cameras_lost = frozenset(lost)
                self.on_cameras_lost(self.cameras_lost)  # before the reply: no frame leaves a lost camera after it
                log.warning("sim fault: camera %s %s", req.camera, "lost" if req.camera_lost else "back")
            done = threading.Event()
            if req.add or req.remove or req.vacuum_leak or req.vacuum_lost or req.controller:
                self.pending.append((req, done))
            else:
                done.set()
        if not done.wait(FAULT_APPLY_TIMEOUT_S):
            return self._fault_reply(f"the tick loop did not take the faults within {FAULT_APPLY_TIMEOUT_S:.0f} s")
        with self.fault_lock:
            return self._fault_reply("")

    def _fault_reply(self, reason: str) -> schemas.SimFaultReply:
        return schemas.SimFaultReply(accepted=not reason, reason=reason, cameras_lost=sorted(self.cameras_lost),
                                     obstacles=sorted(self.injected), vacuum_leak=self.contact.faults())

    def _apply_faults(self) -> None:
        with self.fault_lock:
            pending, self.pending = self.pending, []
            for req, done in pending:
                for obj in req.add:
                    self.scene.add_obstacle(obj.name, list(obj.size), pose_to_matrix(obj.pose.p, obj.pose.q))
                    self.injected.add(obj.name)
                    log.warning("sim fault: obstacle %s (%s m) put into the world at %s", obj.name, obj.size,
                                obj.pose.p)
                for name in req.remove:
                    self.scene.remove_obstacle(name)
                    self.injected.discard(name)
                    log.warning("sim fault: obstacle %s taken out of the world", name)
                if req.controller:
                    self._controller_fault(req.controller)
                if req.vacuum_leak or req.vacuum_lost:
                    self.contact.set_leak(req.vacuum_leak, req.vacuum_lost)  # checked in fault()
                    log.warning("sim fault: vacuum per cup pair now %s [kPa/s leaked; -1 lost]", self.contact.faults())
                done.set()
        if pending:
            self.clearance = (np.inf, "")  # measured again at the next clearance tick

    def _controller_fault(self, what: str) -> None:
        """What the controller does on a stop (tick loop): an emergency or guard stop switches the motors off and stops
        RAPID, a RAPID stop only the program; either way the EGM motion ends and the robot brakes where it is. A
        restart is the operator's recovery: motors on, the program started again from main, a new EGM session whose
        sequence starts again."""
        io = self.io
        if what == "restart":
            io.controller_state, io.rapid_running, self.seqno = "motoron", True, 0
        else:
            if what != "rapid_stop":
                io.controller_state = "emergencystop" if what == "emergency_stop" else "guardstop"
            io.rapid_running = False
            self.session_active = False
            self.servo.hold()
        log.warning("sim fault: controller %s (%s, RAPID %s)", what.replace("_", " "), io.controller_state,
                    "running" if io.rapid_running else "stopped")

    # ---- the world --------------------------------------------------------------------------------

    def advance(self) -> None:
        """One tick of robot time: session timeout, servo, contact, vacuum, I/O, truth."""
        if self.session_active and self.robot_time - self.last_answer_time > self.config.sim.comm_timeout_s:
            self.session_active = False
            self.stats["session_timeouts"] += 1
            self.servo.hold()
            log.warning("no EGM answer for %.2f s: EGM session ended, robot holds", self.config.sim.comm_timeout_s)
        self.servo.step(self.dt)
        self.tick += 1
        self.T_world_tool = self.kin.fk(self.servo.q, "tool")
        self.contact.step(self.T_world_tool, self.io.get(self.config.description.tool.vacuum_output) > 0.5, self.dt)
        self.wrench_sensor = self.contact.wrench_in_sensor(self.T_world_tool)
        for name, kpa in zip(self.config.description.tool.pressure_inputs, self.contact.pressure, strict=False):
            self.io.force(name, round(float(kpa), 2))
        for event in self.contact.events:
            log.info("%s", event)
        self.contact.events.clear()
        if self.contact.held is None and not any(p.on == self.pickup for p in self.contact.panels):
            self.feed_next()
        if self.pending:
            self._apply_faults()
        if self.tick % CLEARANCE_EVERY == 0:
            held = self.contact.held
            self.scene.update(self.servo.q, self.T_world_tool,
                              {p.pid: self.contact.panel_pose(p, self.T_world_tool) for p in self.contact.panels})
            self.clearance = self.scene.clearance(held.pid if held else None)
        self.snapshot = self._snapshot()

    def _snapshot(self) -> Snapshot:
        held = self.contact.held
        return Snapshot(
            stamp=self.robot_time, q=self.servo.q.copy(), T_world_tool=self.T_world_tool,
            panels=tuple((p.pid, p.spec.name,
                          self.contact.panel_pose(p, self.T_world_tool)) for p in self.contact.panels),
            held=held.pid if held else "", vibration_m=held.u if held else 0.0,
            contact_force=self.contact.contact_force.copy(), vacuum_kpa=self.contact.pressure.copy(),
            clearance_m=float(self.clearance[0]), clearance_pair=self.clearance[1], egm_session=self.session_active,
            dropped=tuple(p.pid for p in self.contact.panels if p.on == "floor"),
        )

    def truth(self) -> schemas.SimTruth:
        s = self.snapshot
        return schemas.SimTruth(
            stamp=s.stamp, q=s.q.tolist(), T_world_tool=_pose("world", "tool", s.T_world_tool),
            panels=[_pose("world", pid, T) for pid, _, T in s.panels],
            nests=[_pose("world", name, T) for name, T in self.nests.items()],
            contact_force=s.contact_force.tolist(), egm_session=s.egm_session, held_panel=s.held,
            panel_vibration=s.vibration_m, vacuum_kpa=s.vacuum_kpa.tolist(), dropped=list(s.dropped),
            clearance=min(s.clearance_m, 1e3), clearance_pair=s.clearance_pair,
        )

    # ---- figures ----------------------------------------------------------------------------------------

    def figures(self) -> dict[str, float]:
        """Counters and the EGM round-trip latency (packet sent -> answer received) [ms]."""
        out = {k: float(v) for k, v in self.stats.items()} | {"robot_time": self.robot_time, "panels_fed": self.fed}
        lat = np.asarray(self.latencies) * 1e3
        if lat.size:
            out |= {"rtt_median_ms": float(np.median(lat)), "rtt_p99_ms": float(np.percentile(lat, 99)),
                    "rtt_max_ms": float(lat.max())}
        return out

    def close(self) -> None:
        self.egm.close()
        self.scene.close()


def _wait_readable(fd: int, timeout: float) -> bool:
    if timeout <= 0:
        return False
    readable, _, _ = select.select([fd], [], [], timeout)
    return bool(readable)


def run_realtime(sim: SimController, stop: threading.Event, on_tick: Callable[[], None]) -> None:
    """Strict 4 ms ticks on the wall clock; answers are applied at the first tick after they arrive."""
    period = sim.dt
    next_tick = time.perf_counter()
    while not stop.is_set():
        sim.send_state()
        answered = False
        next_tick += period
        while True:  # until the next tick: collect answers as they come (the newest wins)
            remaining = next_tick - time.perf_counter()
            if remaining <= 0:
                break
            if _wait_readable(sim.egm.fileno(), remaining):
                answered = sim.take_answers(sim.egm.receive_all(), time.perf_counter()) or answered
        if not answered:  # a tick that ran long used the window up: an answer already in the socket is on time
            answered = sim.take_answers(sim.egm.receive_all(), time.perf_counter())
        if not answered:
            sim.stats["late"] += 1
        behind = time.perf_counter() - next_tick
        if behind > period:  # we fell behind by whole ticks: count them and resynchronise
            sim.stats["missed_ticks"] += int(behind / period)
            next_tick = time.perf_counter()
        t = time.perf_counter()
        sim.advance()
        on_tick()
        sim.stats["tick_max_ms"] = max(sim.stats["tick_max_ms"], (time.perf_counter() - t) * 1e3)


def run_lockstep(sim: SimController, stop: threading.Event, on_tick: Callable[[], None]) -> None:
    """Each tick waits for its answer (up to lockstep_timeout_s of wall time)."""
    timeout = sim.config.sim.lockstep_timeout_s
    while not stop.is_set():
        sim.send_state()
        deadline = time.perf_counter() + timeout
        while not stop.is_set():
            if not _wait_readable(sim.egm.fileno(), deadline - time.perf_counter()):
                sim.stats["late"] += 1
                break
            if sim.take_answers(sim.egm.receive_all(), time.perf_counter()):
                break
        sim.advance()
        on_tick()


def main(config: CellConfig, stop: threading.Event) -> None:
    sim = SimController(config)
    truth_every = max(1, round(1.0 / (config.sim.truth_rate_hz * sim.dt)))
    rws_host, rws_port = host_port(config.sim.rws_bind)
    rdt_host, rdt_port = host_port(config.sim.rdt_bind)
    logs.secret(config.sim.rws_password)
    rws = RwsServer(sim.io, rws_host, rws_port, config.sim.rws_user, config.sim.rws_password)
    # the box streams on a process of its own, as on hardware of its own; in real time under SCHED_FIFO
    rdt = FtBoxProcess(config, rdt_host, rdt_port,
                       config.sim.realtime.fifo_priority if config.sim.mode == "realtime" else 0)
    threads: list[threading.Thread] = []
    try:
        with Bus(config, "sim_robot") as bus, rws, ThreadPoolExecutor(1, thread_name_prefix="fault") as faults:
            truth_pub = bus.publisher(keys.sim_truth(config.cell_id))
            bus.queryable(keys.sim_fault(config.cell_id), schemas.SimFault, sim.fault, executor=faults)

            def on_tick() -> None:
                rdt.write(sim.wrench_sensor)
                if sim.tick % truth_every == 0:
                    truth_pub.put(sim.truth())
                if cameras is not None and sim.tick % SNAPSHOT_EVERY == 0:
                    cameras.send(sim.snapshot)

            def probe() -> dict[str, object]:
                dead = [name for name, alive in (("the F/T box", rdt.alive),
                                                 ("the cameras", cameras is None or cameras.alive))
                        if not alive]
                warming = cameras is not None and cameras.alive and not cameras.ready
                problems = [f"{name} process died" for name in dead] \
                    + ([] if sim.session_active else ["no EGM session"]) \
                    + (["the cameras are building their caches"] if warming else [])
                detail = "; ".join(problems)
                return {"ok": not problems, "detail": detail,
                        "loop_hz": 1.0 / sim.dt, "deadline_misses": int(sim.stats["missed_ticks"]),
                        "counters": sim.figures() | {"rdt_records": float(rdt.stats["records_sent"]),
                                                     "rdt_missed": float(rdt.stats["missed"]),
                                                     "rdt_max_gap_ms": rdt.stats["max_gap_us"] / 1e3,
                                                     "cameras_alive": float(cameras is not None and cameras.alive),
                                                     "cameras_ready": float(cameras is not None and cameras.ready),
                                                     "cameras_lost": float(len(sim.cameras_lost)),
                                                     "obstacles_injected": float(len(sim.injected))}}

            cameras = CameraProcess(config, sim.nests) if config.sim.cameras else None
            if cameras is not None:
                sim.on_cameras_lost = cameras.set_lost
            for t in threads:
                t.start()
            if config.sim.mode == "realtime":
                # the simulated controller keeps its 4 ms like the real one, which runs on hardware of its own
                RealtimeThreads(config.sim.realtime, "sim_robot").apply()
            with Health(bus, probe):
                log.info("simulated controller: EGM to %s every %.0f ms (%s), RWS on %s, RDT on %s:%d",
                         config.sim.egm_remote, sim.dt * 1e3, config.sim.mode, rws.url, rdt_host, rdt.port)
                runner = run_lockstep if config.sim.mode == "lockstep" else run_realtime
                runner(sim, stop, on_tick)
            stop.set()
            for t in threads:
                t.join(timeout=2.0)
            if cameras is not None:
                cameras.close()
    finally:
        rdt.close()
        sim.close()
