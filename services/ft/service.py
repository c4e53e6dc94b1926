"""ft: the Net F/T sensor, load compensation, guard, vibration mode and compliance.

Threads:

- the **sample loop** (``run_samples``) reads the backend with a deadline, and for each sample
  compensates it, checks the guard on that same sample (a stop is published at once) and feeds
  the vibration-mode tracker; the raw wrench (``ft/wrench/raw``) and the compensated one in the
  sensor frame (``ft/wrench/sensor``) and the tool frame (``ft/wrench``) are published at most at
  ``ft.publish_rate_hz`` (250 Hz); when no sample comes it checks staleness;
- the **robot state** callback (250 Hz) updates the sensor's orientation (forward kinematics of
  the measured joints) and, while compliance runs, steps the admittance law and publishes its
  twist and state, one per robot state;
- queries (guard, compliance) are answered at once; identification and payload selection wait
  for motion and for samples, so they run on a worker.

Samples are stamped with robot time: the stamp of the robot state received last.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

import schemas
from schemas import keys
from services.common.bus import Bus, BusError
from services.common.config import CellConfig
from services.common.frames import inverse
from services.common.loop import RateMeter
from services.common.service import Health
from services.ft.backend import FtBackend, FtError, FtSample
from services.ft.compliance import AdmittanceLaw, ComplianceError
from services.ft.guard import Guard
from services.ft.load import G_WORLD, IdentificationError, Load, LoadStore, PayloadNotFound, fit_load, from_message, to_message
from services.ft.modal import ModeTracker
from services.ft.rdt import NetFtBackend, status_is_error

log = logging.getLogger("ft")

POLL_S = 0.005  # longest wait for a sample when no guard is armed [s]
STILL_RAD_S = 0.01  # joint speed below which the robot counts as still (tare) [rad/s]
TARE_STILL_WAIT_S = 2.0  # a tare waits this long for the robot to be still [s]


def wrench_transform(T_a_b: np.ndarray) -> np.ndarray:
    """6×6 map of a wrench [f; τ about b's origin] in frame b to frame a (τ about a's origin)."""
    R, p = T_a_b[:3, :3], T_a_b[:3, 3]
    X = np.zeros((6, 6))
    X[:3, :3] = R
    X[3:, 3:] = R
    X[3:, :3] = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]]) @ R
    return X


@dataclass
class Published:
    """What one step produced, to be published by the caller."""

    raw: schemas.Wrench | None = None
    sensor: schemas.Wrench | None = None
    tool: schemas.Wrench | None = None
    stop: schemas.ProtectiveStop | None = None
    mode: schemas.VibrationMode | None = None


@dataclass
class HistoryEntry:
    stamp: float  # robot time [s]
    raw: np.ndarray  # [N, N m] in ft_sensor
    g_sensor: np.ndarray | None  # gravity in ft_sensor [m/s^2]; None before any robot state


class FtCore:
    """The service's state and per-sample logic, without I/O (tests drive it directly)."""

    def __init__(self, config: CellConfig) -> None:
        cell = config.cell()
        self.config = config
        self.kin = cell.kinematics
        tool = config.description.tool
        self.T_tool_sensor = inverse(tool.T_flange_tool.matrix()) @ tool.T_flange_ft.matrix()
        self.X_tool_sensor = wrench_transform(self.T_tool_sensor)
        self.store = LoadStore(config.ft.path("data_dir"))
        self.lock = threading.RLock()
        self.guard = Guard()
        self.law: AdmittanceLaw | None = None
        ft = config.ft
        self.mode = ModeTracker(ft.mode_window_s, ft.mode_period_s, ft.mode_min_amplitude, ft.mode_min_confidence)
        self.history: collections.deque[HistoryEntry] = collections.deque(maxlen=max(100, int(ft.history_s * 2000)))
        self.samples = threading.Condition(self.lock)  # notified on every sample
        # robot
        self.stamp = 0.0
        self.q: np.ndarray | None = None
        self.dq = np.zeros(6)
        self.g_sensor: np.ndarray | None = None
        self.R_world_sensor: np.ndarray | None = None
        # sensor
        self.last_sample_at = -np.inf  # monotonic [s]
        self.last_seq = 0
        self.last_status = 0
        self.tool_wrench: np.ndarray | None = None  # latest compensated wrench, tool frame
        self.tool_wrench_at = -np.inf
        self.rate = RateMeter()
        self.counters: collections.Counter[str] = collections.Counter()
        # the load
        self.payload, self.load, self.identified = "", Load.zero(), False
        self.estimate: schemas.LoadEstimate | None = None
        self._initial_load(ft.payload)

    # ---- the load ------------------------------------------------------------------------------

    def _initial_load(self, payload: str) -> None:
        try:
            in_use = self.store.load_in_use()
        except FtError as exc:
            log.error("%s: starting from the configured payload", exc)
            in_use = None
        if in_use is not None:  # a restart: carry on compensating what the gripper held (the process re-tares later)
            self.use_estimate(in_use)
            log.warning("payload %s in use before the restart: compensating it (%.2f kg)", in_use.payload, in_use.mass)
            return
        try:
            self.use_estimate(self.store.load(payload))
        except FtError as exc:
            tool = self.config.description.tool
            self.payload, self.identified = f"nominal:{payload}", False
            self.load = Load(tool.mass, np.asarray(tool.com_in_ft, float), np.zeros(3), np.zeros(3))
            self.estimate = to_message(self.payload, self.load)
            log.warning("%s: compensating the nominal gripper (%.1f kg, no bias) until a load is identified", exc,
                        tool.mass)

    def use_estimate(self, est: schemas.LoadEstimate, remember: bool = False) -> None:
        """Compensate ``est`` from now on; ``remember`` (a selection or identification asked for on the bus): save it
        as the load in use, so a restarted ft carries on with it (a tared held panel's weight would otherwise read
        as a 343 N pull, and the process's press would push that much harder)."""
        with self.lock:
            self.payload, self.load, self.identified, self.estimate = est.payload, from_message(est), True, est
        if remember:
            try:
                self.store.save_in_use(est)
            except OSError as exc:
                log.error("could not save the payload in use (%s): a restart would start from the configured one", exc)

    # ---- inputs -------------------------------------------------------------------------------------

    def on_robot_state(self, js: schemas.JointState) -> tuple[schemas.ServoTwist, schemas.ComplianceState] | None:
        """New orientation; the compliance step for this state, if compliance runs."""
        q = np.asarray(js.position, dtype=float)
        T = self.kin.fk(q, "ft_sensor")  # only this callback thread uses kin
        R = T[:3, :3]
        with self.lock:
            if js.stamp < self.stamp - 1.0:  # the robot's clock restarted (a new controller session)
                self.history.clear()
            self.stamp, self.q, self.dq = js.stamp, q, np.asarray(js.velocity, dtype=float)
            self.R_world_sensor, self.g_sensor = R, R.T @ G_WORLD
            if self.law is None:
                return None
            fresh = time.monotonic() - self.tool_wrench_at <= self.config.ft.sample_timeout_s
            force = self.tool_wrench if fresh and self.tool_wrench is not None else None  # force and torque (levelling)
            if force is None:
                self.counters["compliance_stale"] += 1
            return self.law.update(force, js.stamp)

    def on_sample(self, sample: FtSample) -> Published:
        """Compensate, guard and track one sample (the guard sees the very sample it publishes)."""
        out = Published()
        with self.lock:
            self.rate.tick()
            self.counters["samples"] += 1
            self.last_sample_at = sample.received_at
            self.last_seq, self.last_status = sample.ft_sequence, sample.status
            stamp, seq = self.stamp, sample.ft_sequence
            w = sample.wrench
            out.raw = schemas.Wrench(stamp=stamp, frame="ft_sensor", force=w[:3].tolist(), torque=w[3:].tolist(), seq=seq)
            self.history.append(HistoryEntry(stamp, w, self.g_sensor))
            self.samples.notify_all()
            bad = status_is_error(sample.status)
            if bad:
                self.counters["status_errors"] += 1
            if self.g_sensor is None:
                return out  # no orientation yet: nothing to compensate with
            comp = w - self.load.wrench(self.g_sensor)
            tool = self.X_tool_sensor @ comp
            self.tool_wrench, self.tool_wrench_at = (None, -np.inf) if bad else (tool, sample.received_at)
            out.sensor = schemas.Wrench(stamp=stamp, frame="ft_sensor", force=comp[:3].tolist(), torque=comp[3:].tolist(),
                                        compensated=self.identified, seq=seq)
            out.tool = schemas.Wrench(stamp=stamp, frame="tool", force=tool[:3].tolist(), torque=tool[3:].tolist(),
                                      compensated=self.identified, seq=seq)
            out.stop = self.guard.check(tool, stamp, seq, status_error=bad)
            if out.stop is not None:
                self.counters["stops"] += 1
            if bad or self.law is not None or float(np.max(np.abs(self.dq))) > STILL_RAD_S:
                # the mode is the held panel's free swing: a window the robot moved in, or pressed on something in (or
                # a bad sample broke), fits the motion's or the contact's own dynamics (0.7 Hz and 1.8 Hz were seen on
                # the job, and motion shaped the transport for them)
                self.mode.restart()
            else:
                fit = self.mode.add(stamp, comp[3:])
                if fit is not None:
                    out.mode = schemas.VibrationMode(stamp=stamp, frequency_hz=fit.frequency_hz, damping=fit.damping,
                                                     amplitude=fit.amplitude, confidence=fit.confidence, cycles=fit.cycles)
        return out

    def check_stale(self, now: float) -> schemas.ProtectiveStop | None:
        with self.lock:
            stop = self.guard.check_stale(now - self.last_sample_at, self.stamp)
            if stop is not None:
                self.counters["stops"] += 1
            return stop

    # ---- queries ----------------------------------------------------------------------------------

    def set_guard(self, req: schemas.GuardSet) -> schemas.GuardReply:
        with self.lock:
            reply = self.guard.set(req)
        if reply.accepted:
            log.info("guard %s%s", "armed" if req.armed else "disarmed",
                     f" for {req.step}: |f| <= {req.force_limit} N, |t| <= {req.torque_limit} N m" if req.armed else "")
        return reply

    def set_compliance(self, req: schemas.ComplianceSet) -> schemas.ComplianceReply:
        with self.lock:
            if not req.enabled:
                self.law = None
                return schemas.ComplianceReply(accepted=True)
            try:
                self.law = AdmittanceLaw(req, settle_s=self.config.ft.compliance_settle_s,
                                         filter_hz=self.config.ft.compliance_filter_hz,
                                         max_acceleration=self.config.ft.compliance_max_acceleration)
            except ComplianceError as exc:
                return schemas.ComplianceReply(accepted=False, reason=str(exc))
            reason = "" if self.identified else f"compensating {self.payload}: identify the load for an accurate force"
        log.info("compliance on along %s: %.0f N, then %.0f N after contact", req.axis, req.force_before, req.force_after)
        return schemas.ComplianceReply(accepted=True, reason=reason)

    # ---- waiting for samples (worker threads) ---------------------------------------------------

    def collect(self, t0: float, duration: float, deadline: float, min_samples: int = 50) -> tuple[np.ndarray, np.ndarray, int]:
        """Mean raw wrench and mean gravity (sensor frame) of the samples stamped from robot time ``t0`` [s] on,
        once they span ``duration`` [s] of robot time and number at least ``min_samples`` (a stalled stream makes
        the window longer, never empty); FtError at ``deadline`` (monotonic [s])."""
        with self.lock:
            while True:
                entries = [e for e in self.history if e.stamp >= t0 and e.g_sensor is not None]
                if entries and entries[-1].stamp >= t0 + duration and len(entries) >= min_samples:
                    break
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise FtError(f"{len(entries)} F/T samples with robot state from robot time {t0:.3f} s before the "
                                  f"deadline (robot time now {self.stamp:.3f} s)")
                self.samples.wait(min(remaining, 0.1))
        w = np.mean([e.raw for e in entries], axis=0)
        g = np.mean([e.g_sensor for e in entries if e.g_sensor is not None], axis=0)
        return w, g, len(entries)

    def probe(self) -> dict[str, object]:
        with self.lock:
            age = time.monotonic() - self.last_sample_at
            problems = []
            if age > self.config.ft.sample_timeout_s:
                problems.append(f"no F/T sample for {age:.2f} s" if np.isfinite(age) else "no F/T sample yet")
            if status_is_error(self.last_status):
                problems.append(f"sensor status 0x{self.last_status:08x}")
            if self.g_sensor is None:
                problems.append("no robot state")
            notes = [f"payload {self.payload}"]
            if self.guard.tripped is not None:  # the guard did its job: reported, not a fault of the service
                notes.append(f"guard tripped: {self.guard.tripped.reason}")
            counters = {k: float(v) for k, v in self.counters.items()} | {
                "guard_armed": float(self.guard.armed), "compliance": float(self.law is not None),
                "identified": float(self.identified), "mass": self.load.mass, "last_seq": float(self.last_seq)}
            if self.mode.last is not None:
                counters |= {"mode_hz": self.mode.last.frequency_hz, "mode_damping": self.mode.last.damping}
            return {"ok": not problems, "detail": "; ".join(problems + notes), "loop_hz": self.rate.rate_hz,
                    "counters": counters}


class MotionLink:
    """Goals to motion and their end, for identification poses."""

    def __init__(self, bus: Bus, cell_id: str) -> None:
        self.bus, self.cell_id = bus, cell_id
        self.cond = threading.Condition()
        self.ended: dict[str, schemas.MotionStatus] = {}
        bus.subscribe(keys.motion_status(cell_id), schemas.MotionStatus, self._on_status)

    def _on_status(self, st: schemas.MotionStatus) -> None:
        if st.state not in (schemas.GoalState.ACTIVE, schemas.GoalState.IDLE):
            with self.cond:
                self.ended[st.goal_id] = st
                if len(self.ended) > 64:
                    self.ended.pop(next(iter(self.ended)))
                self.cond.notify_all()

    def move(self, q: list[float], speed_scale: float, deadline: float) -> None:
        """Move to joints ``q`` [rad] and wait for success; FtError otherwise."""
        goal_id = f"ft-{time.monotonic_ns() % 10**12}"
        goal = schemas.MoveJoints(target=list(q), speed_scale=speed_scale, goal_id=goal_id)
        try:
            reply = self.bus.query(keys.motion_goal(self.cell_id), goal, schemas.GoalReply,
                                   max(0.1, min(5.0, deadline - time.monotonic())))
        except BusError as exc:
            raise FtError(f"motion did not take the pose goal: {exc}") from None
        if not reply.accepted:
            raise FtError(f"motion refused pose {np.degrees(q).round(1).tolist()} deg: {reply.reason}")
        with self.cond:
            while goal_id not in self.ended:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise FtError(f"pose {np.degrees(q).round(1).tolist()} deg not reached before the deadline")
                self.cond.wait(min(remaining, 0.2))
            st = self.ended.pop(goal_id)
        if st.state != schemas.GoalState.SUCCEEDED:
            raise FtError(f"pose goal {goal_id} {st.state.value}: {st.reason}")


def identify(core: FtCore, move: Callable[[list[float], float, float], None], req: schemas.IdentifyRequest,
             default_poses_rad: list[list[float]], speed_scale: float) -> schemas.IdentifyReply:
    """Visit the poses, average the raw wrench at each, fit the load, save it and use it."""
    deadline = time.monotonic() + req.timeout_s
    poses = [list(p) for p in (req.poses or default_poses_rad)]
    if len(poses) < 3:
        return schemas.IdentifyReply(ok=False, reason=f"{len(poses)} poses: at least 3 are needed")
    with core.lock:
        start = None if core.q is None else core.q.tolist()
    if start is None:
        return schemas.IdentifyReply(ok=False, reason="no robot state")
    g_list, w_list = [], []
    try:
        for q in poses:
            move(q, speed_scale, deadline)
            with core.lock:
                t_arrived = core.stamp
            w, g, n = core.collect(t_arrived + req.settle_s, req.average_s, deadline)
            log.info("identification pose %s deg: %d samples, g_s %s", np.degrees(q).round(1).tolist(), n, g.round(3))
            g_list.append(g)
            w_list.append(w)
        fit = fit_load(np.array(g_list), np.array(w_list))
        move(start, speed_scale, deadline)
    except (FtError, IdentificationError) as exc:
        return schemas.IdentifyReply(ok=False, reason=str(exc))
    est = to_message(req.payload, fit, stamp=core.stamp)
    try:
        path = core.store.save(est)
    except (OSError, FtError) as exc:
        return schemas.IdentifyReply(ok=False, reason=f"identified but not saved: {exc}", load=est)
    core.use_estimate(est, remember=True)
    log.info("load %s identified: %.3f kg at %s m, residuals %.3f N / %.4f N m; saved to %s", req.payload, est.mass,
             np.round(est.com, 4).tolist(), est.residual_force_rms, est.residual_torque_rms, path)
    return schemas.IdentifyReply(ok=True, load=est)


def select_payload(core: FtCore, req: schemas.PayloadSelect) -> schemas.IdentifyReply:
    """Use a saved load; with ``tare``, re-zero its biases from the wrench at the current pose."""
    try:
        est = core.store.load(req.payload)
    except PayloadNotFound as exc:
        return schemas.IdentifyReply(ok=False, reason=str(exc))
    except FtError as exc:
        return schemas.IdentifyReply(ok=False, reason=str(exc))
    if req.tare:
        until = time.monotonic() + TARE_STILL_WAIT_S  # a move that just ended may still be settling in the servo
        while True:
            with core.lock:
                moving = core.q is None or float(np.max(np.abs(core.dq))) > STILL_RAD_S
                t0 = core.stamp
            if not moving or time.monotonic() > until:
                break
            time.sleep(0.01)
        if moving:
            return schemas.IdentifyReply(ok=False, reason=f"tare needs a still robot (and robot state): not still within "
                                                          f"{TARE_STILL_WAIT_S:.0f} s")
        tare_s = core.config.ft.tare_s
        try:
            w, g, _ = core.collect(t0, tare_s, time.monotonic() + 5.0 + 10 * tare_s)
        except FtError as exc:
            return schemas.IdentifyReply(ok=False, reason=f"tare: {exc}")
        load = from_message(est)
        grav = Load(load.mass, load.com, np.zeros(3), np.zeros(3)).wrench(g)
        est = to_message(est.payload, load.with_bias(w[:3] - grav[:3], w[3:] - grav[3:]), stamp=core.stamp)
    core.use_estimate(est, remember=True)
    log.info("payload %s in use (%.2f kg)%s", est.payload, est.mass, ", tared" if req.tare else "")
    return schemas.IdentifyReply(ok=True, load=est)


def run_samples(core: FtCore, backend: FtBackend, publish: Callable[[Published], None], stop: threading.Event) -> None:
    """The sample loop: read with a deadline, process, publish; check staleness when nothing comes."""
    while not stop.is_set():
        with core.lock:
            armed, stale_s, last = core.guard.armed, core.guard.stale_s, core.last_sample_at
        # wait at most until the guard would go stale, so a silent sensor is a stop on time
        timeout = POLL_S if not armed else max(0.0, min(POLL_S, last + stale_s - time.monotonic()) + 1e-4)
        sample = backend.read(timeout)
        if sample is None:
            stop_msg = core.check_stale(time.monotonic())
            if stop_msg is not None:
                log.error("protective stop: %s", stop_msg.reason)
                publish(Published(stop=stop_msg))
            continue
        out = core.on_sample(sample)
        if out.stop is None and armed:
            out.stop = core.check_stale(sample.received_at)  # a sample that came too late trips too
        publish(out)
        if out.stop is not None:
            log.error("protective stop: %s", out.stop.reason)


def make_backend(config: CellConfig) -> FtBackend:
    ft = config.ft
    return NetFtBackend(ft.rdt_address, ft.counts_per_force, ft.counts_per_torque, ft.restart_after_s)


def main(config: CellConfig, stop: threading.Event, backend: FtBackend | None = None) -> None:
    cid = config.cell_id
    core = FtCore(config)
    backend = backend or make_backend(config)
    worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="ft-query")
    with Bus(config, "ft") as bus, backend:
        pubs = {
            "raw": bus.publisher(keys.wrench_raw(cid)),
            "sensor": bus.publisher(keys.wrench_sensor(cid)),
            "tool": bus.publisher(keys.wrench(cid), express=True),
            "stop": bus.publisher(keys.protective_stop(cid, "ft"), express=True, drop=False),
            "mode": bus.publisher(keys.ft_mode(cid)),
        }
        twist_pub = bus.publisher(keys.motion_servo(cid, "compliance"), express=True)
        state_pub = bus.publisher(keys.ft_compliance_state(cid))

        # the wrench topics at the robot's rate, not the sensor's: a 1 kHz stream on three topics
        # costs the 2-core cell more than any reader gains (the guard and compliance see every sample)
        period = 1.0 / config.ft.publish_rate_hz
        last_put = {"tool": -np.inf, "sensor": -np.inf, "raw": -np.inf}

        def publish(out: Published) -> None:
            now = time.monotonic()
            for name in ("stop", "tool", "sensor", "raw", "mode"):  # the stop first
                msg = getattr(out, name)
                if msg is None:
                    continue
                if name in last_put:  # the sample that tripped the guard always goes out with its stop
                    if out.stop is None and now - last_put[name] < period * 0.9:
                        continue
                    last_put[name] = now
                pubs[name].put(msg)

        def on_state(js: schemas.JointState) -> None:
            step = core.on_robot_state(js)
            if step is not None:
                twist_pub.put(step[0])
                state_pub.put(step[1])

        bus.subscribe(keys.robot_state(cid), schemas.JointState, on_state)
        motion = MotionLink(bus, cid)
        poses = [np.radians(p).tolist() for p in config.ft.identify_poses_deg]
        bus.queryable(keys.ft_guard(cid), schemas.GuardSet, core.set_guard)
        bus.queryable(keys.ft_compliance(cid), schemas.ComplianceSet, core.set_compliance)
        bus.queryable(keys.ft_identify(cid), schemas.IdentifyRequest,
                      lambda req: identify(core, motion.move, req, poses, config.ft.identify_speed_scale), worker)
        bus.queryable(keys.ft_payload(cid), schemas.PayloadSelect, lambda req: select_payload(core, req), worker)

        def probe() -> dict[str, object]:
            fields = core.probe()
            fields["counters"] = fields["counters"] | backend.counters()  # type: ignore[operator]
            return fields

        loop = threading.Thread(target=run_samples, args=(core, backend, publish, stop), name="ft-samples", daemon=True)
        loop.start()
        with Health(bus, probe):
            log.info("F/T on %s (%s), payload %s", config.ft.rdt_address, backend.name, core.payload)
            stop.wait()
        loop.join(timeout=2.0)
    worker.shutdown(wait=False, cancel_futures=True)
