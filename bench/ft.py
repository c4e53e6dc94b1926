"""F/T figures (services/ft), as one JSON document on stdout.

- ``identification``: the load identification query on the lock-step simulated cell (simulator, gateway, motion,
  ft as processes; the configured poses): mass and centre-of-mass error against the cell description (what the
  simulator's physics uses), bias error against the simulator's seeded sensor bias, fit residuals, wall time.
- ``compensation``: then, at ``--poses`` random joint configurations (seeded; wrist and arm turned, no contact),
  the compensated wrench ft publishes in the tool and sensor frames: per-sample RMS and max |.|, and the per-pose
  mean force (the part that is not sensor noise).
- ``guard``: in-process, the simulator's RDT server -> ft's Net F/T client -> the sample loop: a step of fz to
  300 N against a 250 N guard, ``--trials`` times; samples between the crossing sample and the stop (0 = the stop
  is raised on the crossing sample), and the time from the server sampling the crossing value to the stop being
  handed to the publisher [ms]. And the stale stop: the stream is stopped; the time from the last sample to the
  stop, against the 20 ms limit; the client then requests the stream again by itself.
- ``force_settling``: the compliance law (150 N before contact, 200 N after) against a plant: a first-order
  12 Hz servo plus two cycles of transport delay pressing the six cups (60 kN/m, their damping) 2 cm below the
  start, with the sensor's noise: time from contact to within 5 % of 200 N for good, overshoot, peak. (Motion's
  servo mode, which runs the law on the simulator, had not landed when this was written.)

    .venv/bin/python bench/ft.py [--poses 10] [--trials 100]
"""

from __future__ import annotations

import argparse
import json
import socket
import tempfile
import threading
import time
from pathlib import Path

import _cell  # bench/_cell.py (the script directory is on sys.path)
import numpy as np

import schemas
from schemas import keys
from services.common import config as config_mod
from services.common.bus import Bus
from services.common.rdt import Command, request
from services.ft.compliance import AdmittanceLaw
from services.ft.load import Load, to_message
from services.ft.rdt import NetFtBackend
from services.ft.service import FtCore, Published, run_samples
from services.sim_robot.rdt import RdtServer

SERVICES = ["egm_gateway", "motion", "sim_robot", "ft"]


def _r(x: float, n: int = 4) -> float:
    return round(float(x), n)


# ---- the simulated cell: identification and compensation -------------------------------------------------

class Recorder:
    def __init__(self, bus: Bus) -> None:
        self.lock = threading.Lock()
        self.tool: list[schemas.Wrench] = []
        self.sensor: list[schemas.Wrench] = []
        self.status: dict[str, schemas.MotionStatus] = {}
        self.truth: list[schemas.SimTruth] = []
        cid = bus.cell_id
        bus.subscribe(keys.sim_truth(cid), schemas.SimTruth, self._on_truth)
        bus.subscribe(keys.wrench(cid), schemas.Wrench, lambda w: self._add(self.tool, w))
        bus.subscribe(keys.wrench_sensor(cid), schemas.Wrench, lambda w: self._add(self.sensor, w))
        bus.subscribe(keys.motion_status(cid), schemas.MotionStatus, self._on_status)

    def _add(self, dest: list[schemas.Wrench], w: schemas.Wrench) -> None:
        with self.lock:
            dest.append(w)
            if len(dest) > 20000:
                del dest[:5000]

    def _on_truth(self, t: schemas.SimTruth) -> None:
        with self.lock:
            self.truth.append(t)
            if len(self.truth) > 5000:
                del self.truth[:1000]

    def contact(self, t0: float, t1: float) -> float:
        """Largest true contact force on the gripper between robot times t0 and t1 [N] (sim/truth)."""
        with self.lock:
            forces = [float(np.linalg.norm(t.contact_force)) for t in self.truth if t0 <= t.stamp <= t1]
        return max(forces, default=0.0)

    def _on_status(self, st: schemas.MotionStatus) -> None:
        with self.lock:
            self.status[st.goal_id] = st

    def window(self, dest: list[schemas.Wrench], t0: float, t1: float) -> list[schemas.Wrench]:
        with self.lock:
            return [w for w in dest if t0 <= w.stamp <= t1]


def simulated_cell(n_poses: int) -> dict[str, object]:
    data_dir = Path(tempfile.mkdtemp(prefix="bench-ft-"))
    env = _cell.cell_env(CELL__SIM__MODE="lockstep", CELL__SIM__CAMERAS="false", CELL__EGM__ANSWER_DEADLINE_S="0.1",
                         CELL__FT__DATA_DIR=str(data_dir))
    cfg = _cell.load(env)
    cid = cfg.cell_id
    with _cell.router(cfg), Bus(cfg, "bench") as bus:
        health = _cell.HealthLog(bus, SERVICES)
        rec = Recorder(bus)
        with _cell.services(SERVICES, env) as procs:
            _cell.wait_until(lambda: all((h := health.latest(s)) is not None and h.ok for s in ("motion", "ft")), 60,
                             "motion armed and ft streaming", procs)
            t = time.monotonic()
            reply = bus.query(keys.ft_identify(cid), schemas.IdentifyRequest(payload="gripper", timeout_s=300.0),
                              schemas.IdentifyReply, 310.0)
            wall = time.monotonic() - t
            if not reply.ok or reply.load is None:
                raise _cell.BenchError(f"identification failed: {reply.reason}")
            est = reply.load
            tool = cfg.description.tool
            sim = cfg.sim
            bias_rng = np.random.default_rng(sim.seed + 1)  # how the simulator draws its sensor bias
            bias = np.concatenate([bias_rng.uniform(-sim.ft_bias_force, sim.ft_bias_force, 3),
                                   bias_rng.uniform(-sim.ft_bias_torque, sim.ft_bias_torque, 3)])
            com_true = np.asarray(tool.com_in_ft)
            identification = {
                "mass_kg": _r(est.mass), "mass_true_kg": tool.mass,
                "mass_error_pct": _r(100 * (est.mass - tool.mass) / tool.mass),
                "com_m": [_r(c, 5) for c in est.com], "com_true_m": list(com_true),
                "com_error_mm": _r(1e3 * np.linalg.norm(np.asarray(est.com) - com_true)),
                "com_error_pct": _r(100 * np.linalg.norm(np.asarray(est.com) - com_true) / np.linalg.norm(com_true)),
                "force_bias_error_n": _r(np.linalg.norm(np.asarray(est.force_bias) - bias[:3])),
                "torque_bias_error_nm": _r(np.linalg.norm(np.asarray(est.torque_bias) - bias[3:]), 5),
                "residual_force_rms_n": _r(est.residual_force_rms),
                "residual_torque_rms_nm": _r(est.residual_torque_rms, 5),
                "poses": est.poses, "settle_s": 0.5, "average_s": 0.5, "wall_s": _r(wall, 1),
            }
            rng = np.random.default_rng(1)
            tool_samples, sensor_samples, pose_means = [], [], []
            in_contact = 0
            for k in range(n_poses):
                q = np.radians([0.0, rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-90, 90),
                                rng.uniform(25, 110), rng.uniform(-90, 90)])
                goal_id = f"bench-ft-{k}"
                r = bus.query(keys.motion_goal(cid),
                              schemas.MoveJoints(target=q.tolist(), speed_scale=0.3, goal_id=goal_id),
                              schemas.GoalReply, 5.0)
                if not r.accepted:
                    raise _cell.BenchError(f"pose {k} refused: {r.reason}")
                _cell.wait_until(lambda gid=goal_id: gid in rec.status
                                 and rec.status[gid].state != schemas.GoalState.ACTIVE, 60, f"pose {k} reached", procs)
                st = rec.status[goal_id]
                if st.state != schemas.GoalState.SUCCEEDED:
                    raise _cell.BenchError(f"pose {k}: {st.state} {st.reason}")
                t0 = st.stamp + 0.3
                _cell.wait_until(lambda t0=t0: bool(rec.window(rec.tool, t0 + 0.3, 1e9)), 30, "samples after settling")
                if rec.contact(t0, t0 + 0.3) > 1.0:  # the gripper touches something there: not a compensation figure
                    in_contact += 1
                    continue
                tw = rec.window(rec.tool, t0, t0 + 0.3)
                sw = rec.window(rec.sensor, t0, t0 + 0.3)
                tool_samples += [w.force + w.torque for w in tw]
                sensor_samples += [w.force + w.torque for w in sw]
                pose_means.append(np.mean([w.force for w in tw], axis=0))
            cell_press = press_on_cell(bus, cfg, rec, procs)
    ts, ss = np.asarray(tool_samples), np.asarray(sensor_samples)
    compensation = {
        "poses": n_poses, "poses_in_contact_left_out": in_contact, "samples": int(ts.shape[0]),
        "tool_force_rms_n": _r(np.sqrt(np.mean(ts[:, :3] ** 2))), "tool_force_max_n": _r(np.abs(ts[:, :3]).max()),
        "tool_torque_rms_nm": _r(np.sqrt(np.mean(ts[:, 3:] ** 2)), 5),
        "tool_torque_max_nm": _r(np.abs(ts[:, 3:]).max()),
        "sensor_force_rms_n": _r(np.sqrt(np.mean(ss[:, :3] ** 2))),
        "sensor_torque_rms_nm": _r(np.sqrt(np.mean(ss[:, 3:] ** 2)), 5),
        "pose_mean_force_max_n": _r(max(np.linalg.norm(m) for m in pose_means)),
        "sensor_noise_n": cfg.sim.ft_noise_force, "sensor_noise_nm": cfg.sim.ft_noise_torque,
    }
    return {"identification": identification, "compensation": compensation, "force_settling_on_cell": cell_press}


def press_on_cell(bus: Bus, cfg, rec: Recorder, procs) -> dict[str, object]:
    """Compliance through motion's servo mode pressing the cups onto the pick-up panel (the true force, sim/truth)."""
    cid = cfg.cell_id

    def goal(g, gid: str) -> None:
        r = bus.query(keys.motion_goal(cid), g, schemas.GoalReply, 10.0)
        if not r.accepted:
            raise _cell.BenchError(f"{gid} refused: {r.reason}")
        _cell.wait_until(lambda: gid in rec.status and rec.status[gid].state != schemas.GoalState.ACTIVE, 60, gid,
                         procs)
        if rec.status[gid].state != schemas.GoalState.SUCCEEDED:
            raise _cell.BenchError(f"{gid}: {rec.status[gid].reason}")

    cell = cfg.cell()
    goal(schemas.MoveJoints(target=cell.joint_pose("above_pickup").tolist(), goal_id="press-above"), "press-above")
    nest = cell.nest("pickup").T_world_nest.matrix()
    top = nest[2, 3] + cfg.description.panels[0].thickness
    start = schemas.Pose(parent="world", child="tool", p=[float(nest[0, 3]), float(nest[1, 3]), float(top + 0.03)],
                         q=[0.0, 0.0, 1.0, 0.0])
    goal(schemas.MoveTool(target=start, speed_scale=0.3, goal_id="press-start", ignore_obstacles=["pickup"]),
         "press-start")
    sel = bus.query(keys.ft_payload(cid), schemas.PayloadSelect(payload="gripper", tare=True), schemas.IdentifyReply,
                    10.0)
    if not sel.ok:
        raise _cell.BenchError(f"tare: {sel.reason}")
    law = schemas.ComplianceSet(enabled=True)  # the defaults: 150 N, then 200 N after contact
    settled: list[schemas.ComplianceState] = []
    bus.subscribe(keys.ft_compliance_state(cid), schemas.ComplianceState,
                  lambda st: settled.append(st) if st.settled else None)
    on = bus.query(keys.ft_compliance(cid), law, schemas.ComplianceReply, 5.0)
    if not on.accepted:
        raise _cell.BenchError(f"compliance: {on.reason}")
    with rec.lock:
        t_start = rec.truth[-1].stamp if rec.truth else 0.0
    bus.query(keys.motion_goal(cid),
              schemas.Servo(sources=["compliance"], ignore_obstacles=["pickup"], goal_id="press"),
              schemas.GoalReply, 5.0)
    _cell.wait_until(lambda: bool(settled), 90, "compliance settled", procs)
    t_settled = settled[0].stamp
    _cell.wait_until(lambda: bool(rec.truth) and rec.truth[-1].stamp > t_settled + 2.0, 60, "2 s more", procs)
    bus.query(keys.ft_compliance(cid), schemas.ComplianceSet(enabled=False), schemas.ComplianceReply, 5.0)
    bus.query(keys.motion_goal(cid), schemas.Halt(goal_id="press-halt"), schemas.GoalReply, 5.0)
    with rec.lock:
        truth = [(t.stamp, float(np.linalg.norm(t.contact_force))) for t in rec.truth if t.stamp >= t_start]
    t, f = np.array([x[0] for x in truth]), np.array([x[1] for x in truth])
    touching = np.flatnonzero(f > 1.0)
    t_contact = float(t[touching[0]]) if touching.size else float("nan")
    outside = np.flatnonzero(np.abs(f - 200.0) > 0.05 * 200.0)
    t_in = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else float(t[0])
    late = f[t > t_settled]
    return {
        "source": "motion's servo mode + ft's compliance on the lock-step simulator; true force from sim/truth",
        "damping_ns_per_m": law.damping, "max_speed_m_s": law.max_speed, "approach_gap_m": 0.03,
        "time_to_contact_s": _r(t_contact - t_start, 3), "time_contact_to_5pct_s": _r(t_in - t_contact, 3),
        "peak_n": _r(float(f.max()), 2), "overshoot_pct": _r(max(0.0, 100 * (float(f.max()) - 200.0) / 200.0), 2),
        "settled_mean_n": _r(float(late.mean()), 2), "settled_min_n": _r(float(late.min()), 2),
        "settled_max_n": _r(float(late.max()), 2),
    }


# ---- the guard, in process ----------------------------------------------------------------------------------

class StepSource:
    """The simulated sensor's sample function: zero, or a 300 N push once ``step`` is set
    (records when it sampled it)."""

    def __init__(self) -> None:
        self.step = threading.Event()
        self.sampled_at: float | None = None

    def __call__(self) -> tuple[np.ndarray, int]:
        if self.step.is_set():
            if self.sampled_at is None:
                self.sampled_at = time.perf_counter()
            return np.array([0.0, 0.0, -300.0, 0.0, 0.0, 0.0]), 0
        return np.zeros(6), 0


def guard(trials: int) -> dict[str, object]:
    cfg = config_mod.load(environ={})
    source = StepSource()
    stops: list[tuple[float, schemas.ProtectiveStop]] = []
    seq_of_first_crossing: list[int] = []
    cond = threading.Condition()

    def publish(out: Published) -> None:
        if out.tool is not None and abs(out.tool.force[2]) > 250 and len(seq_of_first_crossing) <= len(stops):
            seq_of_first_crossing.append(out.tool.seq)
        if out.stop is not None:
            with cond:
                stops.append((time.perf_counter(), out.stop))
                cond.notify_all()

    core = FtCore(cfg)
    core.use_estimate(to_message("none", Load.zero()))
    core.on_robot_state(schemas.JointState(stamp=0.0, seq=0, position=np.radians([0, 0, 0, 0, 90, 0]).tolist(),
                                           velocity=[0.0] * 6))
    reactions, sample_lags, stale_excess = [], [], []
    with RdtServer(source, port=0) as server:
        backend = NetFtBackend(f"127.0.0.1:{server.port}", 1e6, 1e6, restart_after_s=0.1)
        backend.start()
        stop_loop = threading.Event()
        loop = threading.Thread(target=run_samples, args=(core, backend, publish, stop_loop), daemon=True)
        loop.start()
        try:
            for _ in range(trials):
                source.step.clear()
                source.sampled_at = None
                time.sleep(0.01)
                with cond:
                    n = len(stops)
                core.set_guard(schemas.GuardSet(armed=True, force_limit=[250.0] * 3, stale_s=0.02))
                time.sleep(0.005)
                source.step.set()
                with cond:
                    if not cond.wait_for(lambda n=n: len(stops) > n, 2.0):
                        raise _cell.BenchError("no stop within 2 s of the step")
                    t_stop, stop = stops[-1]
                assert source.sampled_at is not None
                reactions.append(t_stop - source.sampled_at)
                sample_lags.append(stop.seq - seq_of_first_crossing[len(stops) - 1])
            source.step.clear()
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as ctl:
                for _ in range(max(5, trials // 5)):
                    time.sleep(0.2)  # the stream is back (re-requested by the client)
                    with cond:
                        n = len(stops)
                    core.set_guard(schemas.GuardSet(armed=True, stale_s=0.02))
                    ctl.sendto(request(Command.STOP_STREAMING), ("127.0.0.1", server.port))
                    with cond:
                        if not cond.wait_for(lambda n=n: len(stops) > n, 2.0):
                            raise _cell.BenchError("no stale stop within 2 s")
                        stop = stops[-1][1]
                    if stop.kind != "stale":
                        raise _cell.BenchError(f"expected a stale stop, got {stop.kind}")
                    stale_excess.append(stop.value - stop.limit)
                core.set_guard(schemas.GuardSet(armed=False))
        finally:
            stop_loop.set()
            loop.join(2.0)
            backend.close()
    return {
        "trials": trials,
        "samples_after_crossing": {"max": int(max(sample_lags)), "mean": _r(np.mean(sample_lags))},
        "reaction_from_sensor_sample": _cell.distribution_ms(reactions),
        "stale_stop_after_limit": _cell.distribution_ms(stale_excess),
        "stale_limit_ms": 20.0,
        "stream_restarts": backend.stats["restarts"],
    }


# ---- force settling ------------------------------------------------------------------------------------------

def force_settling(dt: float = 0.004, seconds: float = 8.0) -> dict[str, object]:
    k, c = 6 * 10_000.0, 6 * 2 * 0.7 * np.sqrt(10_000.0 * 5.0)  # the simulator's cups: stiffness, damping
    servo_hz, delay, gap = 12.0, 2, 0.02
    law = AdmittanceLaw(schemas.ComplianceSet(enabled=True), settle_s=0.3)
    rng = np.random.default_rng(0)
    x_ref = x = v = 0.0
    queue = [0.0] * delay
    t_contact = None
    forces = []
    for i in range(int(seconds / dt)):
        pen = x - gap
        f = max(0.0, k * pen + c * v) if pen > 0 else 0.0
        if f > 0 and t_contact is None:
            t_contact = i * dt
        twist, _ = law.update(np.array([0.0, 0.0, -(f + 0.3 * rng.standard_normal())]), i * dt)
        queue.append(twist.linear[2])
        x_ref += queue.pop(0) * dt
        x_new = x + (x_ref - x) * (1 - np.exp(-2 * np.pi * servo_hz * dt))
        v, x = (x_new - x) / dt, x_new
        forces.append(f)
    f = np.asarray(forces)
    t = np.arange(f.size) * dt
    outside = np.flatnonzero(np.abs(f - 200.0) > 0.05 * 200.0)
    t_in = t[outside[-1] + 1] if outside.size and outside[-1] + 1 < f.size else t[0]
    return {
        "source": "plant model: 12 Hz first-order servo + 2 cycles delay, 60 kN/m cups with damping, 0.3 N noise",
        "damping_ns_per_m": law.req.damping, "max_speed_m_s": law.req.max_speed,
        "approach_gap_m": gap, "time_to_contact_s": _r(t_contact or 0.0, 3),
        "time_to_5pct_s": _r(t_in - (t_contact or 0.0), 3),
        "overshoot_pct": _r(max(0.0, 100 * (f.max() - 200.0) / 200.0), 2), "peak_n": _r(f.max(), 2),
        "settled_mean_n": _r(f[-250:].mean(), 2), "settled_std_n": _r(f[-250:].std(), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=10)
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--skip-cell", action="store_true", help="leave out the simulated-cell figures")
    args = parser.parse_args()
    out: dict[str, object] = {}
    if not args.skip_cell:
        out |= simulated_cell(args.poses)
    out["guard"] = guard(args.trials)
    out["force_settling"] = force_settling()
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
