"""ft: the Net F/T sensor, load compensation, guard, vibration mode and compliance.

Threads:

- the **sample loop** (``run_samples``) wakes at most every ``ft.batch_period_s`` (4 ms, a robot
  cycle; never past the guard's staleness deadline), waits for a sample with a deadline, takes
  every sample already queued with it (one batch), and processes the batch at once, numpy over its
  samples: compensation (one matrix product), the guard (a stop names the first sample beyond a
  limit, and is published at once with that sample's wrench), the vibration-mode tracker. The tool-frame
  wrench (``ft/wrench``) goes out once per batch, at most at ``ft.publish_rate_hz`` (250 Hz): the
  sample with the largest |force| since the last one published, so a peak is never decimated
  away. The raw wrench (``ft/wrench/raw``) and the compensated one in the sensor frame
  (``ft/wrench/sensor``) are diagnostics, at ``ft.diagnostic_rate_hz`` (25 Hz, the latest sample).
  When no sample comes in time it checks staleness;
- the **robot state** callback (250 Hz) stores the state (the sensor's orientation, forward
  kinematics of the measured joints, is computed by the sample loop, once per new state and only
  when a batch needs it) and, while compliance runs, steps the admittance law and publishes its
  twist and state, one per robot state;
- queries (guard, compliance) are answered at once; identification and payload selection wait
  for motion and for samples, so they run on a worker.

Samples are stamped with robot time: the stamp of the robot state received last.
"""

from __future__ import annotations

import collections
import logging
import math
import sys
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
from services.common.rdt import ERROR_MASK, status_is_error
from services.common.realtime import RealtimeThreads
from services.common.service import Health
from services.ft.backend import FtBackend, FtBatch, FtError, FtSample
from services.ft.compliance import AdmittanceLaw, ComplianceError
from services.ft.guard import Guard
from services.ft.load import (
    G_WORLD,
    IdentificationError,
    Load,
    LoadStore,
    PayloadNotFound,
    fit_load,
    from_message,
    to_message,
)
from services.ft.modal import ModeTracker
from services.ft.rdt import NetFtBackend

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
    """What one batch produced, to be published by the caller.

    ``tool`` is the batch's sample with the largest |force| (what the process records as the peak
    contact force), or, with a ``stop``, the sample that raised it; ``peak`` is then the batch's
    largest |force| if that is another sample. ``raw`` and ``sensor`` are the batch's last sample,
    or the stop's. ``peak_force`` is |force| of ``peak`` if there is one, else of ``tool`` [N].
    """

    raw: schemas.Wrench | None = None
    sensor: schemas.Wrench | None = None
    tool: schemas.Wrench | None = None
    stop: schemas.ProtectiveStop | None = None
    mode: schemas.VibrationMode | None = None
    peak: schemas.Wrench | None = None
    peak_force: float = 0.0


@dataclass
class HistoryEntry:
    """The raw samples of one batch."""

    stamp: float  # robot time [s]
    raw: np.ndarray  # n × 6 [N, N m] in ft_sensor
    g_sensor: np.ndarray | None  # gravity in ft_sensor [m/s^2]; None before any robot state


def _wrench(stamp: float, frame: str, row: list[float], seq: int, compensated: bool = False) -> schemas.Wrench:
    return schemas.Wrench(stamp=stamp, frame=frame, force=row[:3], torque=row[3:], compensated=compensated, seq=seq)


class FtCore:
    """The service's state and per-batch logic, without I/O (tests drive it directly)."""

    def __init__(self, config: CellConfig) -> None:
        cell = config.cell()
        self.config = config
        self.kin = cell.kinematics
        tool = config.description.tool
        self.T_tool_sensor = inverse(tool.T_flange_tool.matrix()) @ tool.T_flange_ft.matrix()
        self.X_tool_sensor = wrench_transform(self.T_tool_sensor)
        # a batch's raw rows (n × 6) @ this, minus _offsets(): raw | compensated | tool frame side by side (n × 18)
        self.M_batch = np.hstack([np.eye(6), np.eye(6), self.X_tool_sensor.T])
        self.store = LoadStore(config.ft.path("data_dir"))
        self.lock = threading.RLock()
        self.guard = Guard()
        self.law: AdmittanceLaw | None = None
        ft = config.ft
        self.mode = ModeTracker(ft.mode_window_s, ft.mode_period_s, ft.mode_min_amplitude, ft.mode_min_confidence)
        self.history: collections.deque[HistoryEntry] = collections.deque()  # batches, oldest first
        self.history_samples = 0  # samples in it
        self.history_max = max(100, int(ft.history_s * 2000))  # samples kept at most (whole batches go)
        self.samples = threading.Condition(self.lock)  # notified on every batch
        # robot
        self.stamp = 0.0
        self.moving = False  # a joint faster than STILL_RAD_S
        self._position: list[float] | None = None  # the latest state's joints [rad] and speeds [rad/s], as received
        self._velocity: list[float] = [0.0] * 6
        self.g_sensor: np.ndarray | None = None  # for the joints ``_oriented`` (the sample loop computes it)
        self.R_world_sensor: np.ndarray | None = None
        self._oriented: list[float] | None = None
        self._offsets: tuple[Load, np.ndarray, np.ndarray] | None = None  # (load, g_sensor, what M_batch takes off)
        # sensor
        self.last_sample_at = -np.inf  # monotonic [s]
        self.last_seq = 0
        self.last_status = 0
        self.tool_wrench: list[float] | None = None  # latest compensated wrench, tool frame
        self.tool_wrench_at = -np.inf
        self.rate_hz = 0.0  # samples per second, over about 1 s
        self._rate_count, self._rate_t0 = 0, time.monotonic()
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
        """Store the state (its orientation is computed when a batch needs it); the compliance step for this
        state, if compliance runs."""
        moving = max(map(abs, js.velocity), default=0.0) > STILL_RAD_S  # plain floats: no numpy at 250 Hz
        with self.lock:
            if js.stamp < self.stamp - 1.0:  # the robot's clock restarted (a new controller session)
                self.history.clear()
                self.history_samples = 0
            self.stamp, self._position, self._velocity, self.moving = js.stamp, js.position, js.velocity, moving
            if self.law is None:
                return None
            fresh = time.monotonic() - self.tool_wrench_at <= self.config.ft.sample_timeout_s
            force = self.tool_wrench if fresh and self.tool_wrench is not None else None  # force and torque (levelling)
            if force is None:
                self.counters["compliance_stale"] += 1
            return self.law.update(None if force is None else np.array(force), js.stamp)

    @property
    def q(self) -> np.ndarray | None:
        """The latest state's joints [rad], None before any."""
        with self.lock:
            return None if self._position is None else np.array(self._position, dtype=float)

    @property
    def dq(self) -> np.ndarray:
        """The latest state's joint speeds [rad/s]."""
        with self.lock:
            return np.array(self._velocity, dtype=float)

    def _gravity(self) -> np.ndarray | None:
        """Gravity in ft_sensor for the latest robot state, None before any: the forward kinematics once per new
        state, and not again for the same joints (a still robot), on the sample loop's thread only and outside the
        lock (the state callback does not wait for it)."""
        with self.lock:
            position, g = self._position, self.g_sensor
            if position is None or position is self._oriented or position == self._oriented:
                return g
        R = self.kin.fk(np.array(position, dtype=float), "ft_sensor")[:3, :3]
        g = R.T @ G_WORLD
        with self.lock:
            self._oriented, self.R_world_sensor, self.g_sensor = position, R, g
        return g

    def _offset(self, g: np.ndarray) -> np.ndarray:
        """What a batch's product takes off for gravity ``g``: 0 | the load's wrench | it in the tool frame (once per
        new state or load)."""
        cached = self._offsets
        if cached is None or cached[0] is not self.load or cached[1] is not g:
            lw = self.load.wrench(g)
            cached = self._offsets = (self.load, g, np.concatenate([np.zeros(6), lw, self.X_tool_sensor @ lw]))
        return cached[2]

    def on_sample(self, sample: FtSample) -> Published:
        """One sample as a batch of one (tests, tools)."""
        return self.on_batch(FtBatch.of([sample]))

    def on_batch(self, batch: FtBatch) -> Published:
        """Compensate, guard and track a batch of samples (the guard sees every sample; its stop carries the first
        one beyond a limit, and that sample is the tool wrench published with it)."""
        # a batch is a few samples and the loop sleeps between batches, so what costs is each numpy call (cold
        # after the sleep: ~20 µs each on the cell's 2 cores), not the samples: one matrix product for the batch
        # (raw, compensated and tool frame side by side), the rest on its rows as plain floats
        out = Published()
        g = self._gravity()
        w = batch.wrench
        seqs, status = batch.ft_sequence, batch.status
        n = len(seqs)
        bad = [i for i, word in enumerate(status) if word & ERROR_MASK] if any(status) else []  # untrusted samples
        with self.lock:
            self._tick(n)
            counters = self.counters
            counters["samples"] += n
            counters["batches"] += 1
            if bad:
                counters["status_errors"] += len(bad)
            self.last_sample_at = batch.received_at
            self.last_seq, self.last_status = seqs[-1], status[-1]
            stamp = self.stamp
            self._remember(HistoryEntry(stamp, w, g))
            self.samples.notify_all()
            if g is None:  # no orientation yet: nothing to compensate with
                out.raw = _wrench(stamp, "ft_sensor", w[-1].tolist(), seqs[-1])
                return out
            rows = (w @ self.M_batch - self._offset(g)).tolist()  # [raw | compensated | tool] per sample
            # the state after the batch is its last sample's (an untrusted one leaves compliance without a force)
            if bad and bad[-1] == n - 1:
                self.tool_wrench, self.tool_wrench_at = None, -np.inf
            else:
                self.tool_wrench, self.tool_wrench_at = rows[-1][12:], batch.received_at
            i_stop = -1
            if self.guard.armed:
                untrusted = np.zeros(n, dtype=bool)
                untrusted[bad] = True
                out.stop, i_stop = self.guard.check_batch(np.array([r[12:] for r in rows]), stamp, seqs, untrusted)
            i_peak, f2 = 0, -1.0
            for i, r in enumerate(rows):
                v = r[12] * r[12] + r[13] * r[13] + r[14] * r[14]
                if not v <= f2:  # NaN too: a sample that is not finite is shown
                    i_peak, f2 = i, v
            out.peak_force = math.sqrt(f2)
            i_diag = n - 1
            ident = self.identified
            if out.stop is not None:
                counters["stops"] += 1
                i_diag = i_stop
                if i_peak != i_stop:
                    out.peak = _wrench(stamp, "tool", rows[i_peak][12:], seqs[i_peak], ident)
                i_peak = i_stop
            out.tool = _wrench(stamp, "tool", rows[i_peak][12:], seqs[i_peak], ident)
            out.raw = _wrench(stamp, "ft_sensor", rows[i_diag][:6], seqs[i_diag])
            out.sensor = _wrench(stamp, "ft_sensor", rows[i_diag][6:12], seqs[i_diag], ident)
            if self.law is not None or self.moving:
                # the mode is the held panel's free swing: a window the robot moved in, or pressed on something in (or
                # a bad sample broke), fits the motion's or the contact's own dynamics (docs/design.md, Force/torque)
                self.mode.restart()
            else:
                first = 0
                if bad:
                    self.mode.restart()
                    first = bad[-1] + 1  # the window starts after the last bad sample
                fit = self.mode.add_batch(stamp, [r[9:12] for r in rows[first:]]) if first < n else None
                if fit is not None:
                    out.mode = schemas.VibrationMode(stamp=stamp, frequency_hz=fit.frequency_hz, damping=fit.damping,
                                                     amplitude=fit.amplitude, confidence=fit.confidence,
                                                     cycles=fit.cycles)
        return out

    def _tick(self, n: int) -> None:
        self._rate_count += n
        now = time.monotonic()
        if now - self._rate_t0 >= 1.0:
            self.rate_hz = self._rate_count / (now - self._rate_t0)
            self._rate_count, self._rate_t0 = 0, now

    def _remember(self, entry: HistoryEntry) -> None:
        """Keep a batch's raw samples for averaging; the oldest batches go once more than history_max are kept."""
        self.history.append(entry)
        self.history_samples += len(entry.raw)
        while len(self.history) > 1 and self.history_samples - len(self.history[0].raw) >= self.history_max:
            self.history_samples -= len(self.history.popleft().raw)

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
        log.info("compliance on along %s: %.0f N, then %.0f N after contact", req.axis, req.force_before,
                 req.force_after)
        return schemas.ComplianceReply(accepted=True, reason=reason)

    # ---- waiting for samples (worker threads) ---------------------------------------------------

    def collect(self, t0: float, duration: float, deadline: float,
                min_samples: int = 50) -> tuple[np.ndarray, np.ndarray, int]:
        """Mean raw wrench and mean gravity (sensor frame) of the samples stamped from robot time ``t0`` [s] on,
        once they span ``duration`` [s] of robot time and number at least ``min_samples`` (a stalled stream makes
        the window longer, never empty); FtError at ``deadline`` (monotonic [s])."""
        with self.lock:
            while True:
                entries = [e for e in self.history if e.stamp >= t0 and e.g_sensor is not None]
                n = sum(len(e.raw) for e in entries)
                if entries and entries[-1].stamp >= t0 + duration and n >= min_samples:
                    break
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise FtError(f"{n} F/T samples with robot state from robot time {t0:.3f} s before the "
                                  f"deadline (robot time now {self.stamp:.3f} s)")
                self.samples.wait(min(remaining, 0.1))
        w = np.concatenate([e.raw for e in entries]).mean(axis=0)
        g = np.sum([len(e.raw) * np.asarray(e.g_sensor) for e in entries], axis=0) / n  # per sample, as w
        return w, g, n

    def probe(self) -> dict[str, object]:
        with self.lock:
            age = time.monotonic() - self.last_sample_at
            problems = []
            if age > self.config.ft.sample_timeout_s:
                problems.append(f"no F/T sample for {age:.2f} s" if np.isfinite(age) else "no F/T sample yet")
            if status_is_error(self.last_status):
                problems.append(f"sensor status 0x{self.last_status:08x}")
            if self._position is None:
                problems.append("no robot state")
            notes = [f"payload {self.payload}"]
            if self.guard.tripped is not None:  # the guard did its job: reported, not a fault of the service
                notes.append(f"guard tripped: {self.guard.tripped.reason}")
            counters = {k: float(v) for k, v in self.counters.items()} | {
                "guard_armed": float(self.guard.armed), "compliance": float(self.law is not None),
                "identified": float(self.identified), "mass": self.load.mass, "last_seq": float(self.last_seq)}
            if self.mode.last is not None:
                counters |= {"mode_hz": self.mode.last.frequency_hz, "mode_damping": self.mode.last.damping}
            return {"ok": not problems, "detail": "; ".join(problems + notes), "loop_hz": self.rate_hz,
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
    q_now = core.q
    start = None if q_now is None else q_now.tolist()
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
    """Use a saved load; with ``tare``, re-zero its biases from the wrench at the current pose; with ``select`` false,
    only look it up."""
    try:
        est = core.store.load(req.payload)
    except PayloadNotFound as exc:
        return schemas.IdentifyReply(ok=False, reason=str(exc))
    except FtError as exc:
        return schemas.IdentifyReply(ok=False, reason=str(exc))
    if not req.select:
        return schemas.IdentifyReply(ok=True, load=est)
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
            return schemas.IdentifyReply(ok=False,
                                         reason=f"tare needs a still robot (and robot state): not still within "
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


def run_samples(core: FtCore, backend: FtBackend, publish: Callable[[Published], None], stop: threading.Event,
                period_s: float | None = None) -> None:
    """The sample loop: wait for a sample with a deadline, take the batch, process, publish; check staleness when
    nothing comes. A batch is taken at most every ``period_s`` [s] (``ft.batch_period_s``; 0: each sample as it
    comes), never later than the guard's staleness deadline."""
    period = core.config.ft.batch_period_s if period_s is None else period_s
    next_at = -np.inf

    def guard_state() -> tuple[bool, float]:
        with core.lock:
            return core.guard.armed, core.last_sample_at + core.guard.stale_s + 1e-4

    while not stop.is_set():
        armed, stale_at = guard_state()
        # the samples of this cycle queue in the socket meanwhile: one wake-up for them all (in slices of at most
        # POLL_S, so a guard armed meanwhile is seen as soon as without the pacing)
        while (hold := min(next_at, stale_at if armed else np.inf) - time.monotonic()) > 0 and not stop.is_set():
            time.sleep(min(hold, POLL_S))
            armed, stale_at = guard_state()
        # wait at most until the guard would go stale, so a silent sensor is a stop on time
        timeout = POLL_S if not armed else max(0.0, min(POLL_S, stale_at - time.monotonic()))
        batch = backend.read_batch(timeout)
        if batch is None:
            stop_msg = core.check_stale(time.monotonic())
            if stop_msg is not None:
                log.error("protective stop: %s", stop_msg.reason)
                publish(Published(stop=stop_msg))
            continue
        next_at = time.monotonic() + period
        out = core.on_batch(batch)
        publish(out)
        if out.stop is not None:
            log.error("protective stop: %s", out.stop.reason)


class Decimator:
    """At most ``rate_hz`` messages; of those offered in between, the latest, or with ``peak`` the one with the
    largest value (a peak is held back, never dropped)."""

    def __init__(self, rate_hz: float, peak: bool = False) -> None:
        self.min_gap = 0.9 / rate_hz if rate_hz > 0 else np.inf  # 10 % slack: jitter does not halve the rate; 0: none
        self.peak = peak
        self.last = -np.inf
        self.held: schemas.Wrench | None = None
        self.held_value = -np.inf

    def offer(self, msg: schemas.Wrench, value: float, now: float) -> schemas.Wrench | None:
        """The message to publish now, if one is due."""
        if not self.peak or self.held is None or not value <= self.held_value:  # NaN: held, it is news
            self.held, self.held_value = msg, value
        if now - self.last < self.min_gap or self.min_gap == np.inf:
            return None
        out, self.held, self.held_value, self.last = self.held, None, -np.inf, now
        return out


def make_backend(config: CellConfig) -> FtBackend:
    ft = config.ft
    return NetFtBackend(ft.rdt_address, ft.counts_per_force, ft.counts_per_torque, ft.restart_after_s)


def main(config: CellConfig, stop: threading.Event, backend: FtBackend | None = None) -> None:
    # the sample loop must not wait out a 5 ms GIL slice behind the robot-state subscriber, the mode fit or a
    # query, several in a row: a real-time fault campaign's stale stop (21 ms) came with the api restarting
    sys.setswitchinterval(5e-4)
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

        # the tool wrench at most at the robot's rate, the peak kept; raw and sensor are diagnostics at a low rate:
        # the guard and compliance see every sample, and every message costs the 2-core cell on both ends
        tool_rate = Decimator(config.ft.publish_rate_hz, peak=True)
        diag_rate = {"raw": Decimator(config.ft.diagnostic_rate_hz), "sensor": Decimator(config.ft.diagnostic_rate_hz)}

        def publish(out: Published) -> None:
            now = time.monotonic()
            if out.stop is not None:  # the stop first, and the sample that tripped the guard with it
                pubs["stop"].put(out.stop)
                for name in ("tool", "sensor", "raw"):
                    msg = getattr(out, name)
                    if msg is not None:
                        pubs[name].put(msg)
                if out.peak is not None:
                    tool_rate.offer(out.peak, out.peak_force, now)
            else:
                if out.tool is not None and (msg := tool_rate.offer(out.tool, out.peak_force, now)) is not None:
                    pubs["tool"].put(msg)
                for name, rate in diag_rate.items():
                    msg = getattr(out, name)
                    if msg is not None and (msg := rate.offer(msg, 0.0, now)) is not None:
                        pubs[name].put(msg)
            if out.mode is not None:
                pubs["mode"].put(out.mode)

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

        # the guard's 20 ms staleness and the compliance twist per robot state: real-time like the loop's
        # services (below them), or a vision frame or an API burst starves the sample loop into a stale stop.
        # Every thread, the ones that come later too (the health thread, the query worker, Zenoh's as links come
        # up): an ordinary thread preempted while it holds the GIL would hold the sample loop with it
        realtime = RealtimeThreads(config.ft.realtime, "ft")

        def probe() -> dict[str, object]:
            policy = realtime.apply()
            fields = core.probe()
            fields["counters"] = (fields["counters"] | backend.counters()  # type: ignore[operator]
                                  | {"realtime_fifo": float(policy == "fifo")})
            return fields

        loop = threading.Thread(target=run_samples, args=(core, backend, publish, stop), name="ft-samples", daemon=True)
        loop.start()
        realtime.apply()
        with Health(bus, probe):
            log.info("F/T on %s (%s), payload %s", config.ft.rdt_address, backend.name, core.payload)
            stop.wait()
        loop.join(timeout=2.0)
    worker.shutdown(wait=False, cancel_futures=True)
