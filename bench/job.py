"""A two-panel assembly job on the lock-step simulator: time per step and panel, placement error against
sim/truth, peak force. Prints JSON.

    .venv/bin/python -m bench.job [--timeout 1200] [--out docs/bench/job.json]

The cell is private (its own router, ports and databases under a temporary directory): egm_gateway,
motion, sim_robot (cameras on), ft, vision and process. tests/test_process_sim.py runs the same
function. Placement error is the placed panel's true pose in its nest's true frame, in the plane (x, y [mm],
yaw [deg]); for a panel placed against the one before it, also its true pose relative to that panel minus the
nominal relative pose (what PBVS to the previous panel's board aligns).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

import schemas
from bench._cell import emit
from schemas import keys
from services.common import bus_security, sim_placement
from services.common.bus import Bus, BusError
from services.common.localcell import LOCKSTEP, cell_env, load, router, services, tls_env

SERVICES = ["egm_gateway", "motion", "sim_robot", "ft", "vision", "process"]
SETTLED_TAIL_S = 0.2  # a step's settled force: the mean over its last this long [s]


# the api's answers after a job read its records and recording: seconds on a loaded 2-core host
READ_TIMEOUT_S = 60.0


def lockstep_env(work: Path, realtime: bool = False, **extra: str) -> dict[str, str]:
    """A private cell's environment, its ft load and data in ``work``: lock-step, or with ``realtime`` the
    simulated controller against the wall clock, never waiting (the cell's own deadlines)."""
    ft = work / "ft"
    ft.mkdir(parents=True, exist_ok=True)
    cfg0 = load({})
    tool = cfg0.description.tool
    nominal = {"payload": "gripper", "mass": tool.mass, "com": list(tool.com_in_ft), "force_bias": [0.0] * 3,
               "torque_bias": [0.0] * 3, "residual_force_rms": 0.0, "residual_torque_rms": 0.0, "poses": 0,
               "stamp": 0.0}
    (ft / "gripper.json").write_text(json.dumps(nominal))
    # lock-step, the F/T guard's staleness included (localcell.LOCKSTEP)
    env = cell_env("job", **({} if realtime else LOCKSTEP), CELL__FT__DATA_DIR=str(ft),
                   CELL__VISION__DATA_DIR=str(work / "vision"), CELL__PROCESS__DB=str(work / "process.db"), **extra)
    return env


def run(work: Path, timeout: float = 1200.0, until: str = "complete", trace_on: bool = False, api: bool = False,
        tls: bool = False, **extra: str) -> dict[str, Any]:
    """Run the configured assembly job; returns figures (and ``final`` state) when it completes, faults or times out.

    With ``api`` the api and opcua services run too: the job is created through ``/api/v1/jobs`` and started with
    the OPC UA server's ``StartJob``, as a plant would; ``out["api"]`` then holds what the API and its recording say
    of it at the end (the job, its records as JSON and CSV, the last record of each panel in the job's MCAP) and
    what an OPC UA client subscribed to the PackML state saw (``out["api"]["opcua"]``). With ``tls`` the bus runs on
    Zenoh's TLS and access control, certificates made in ``work/certs`` (services/common/bus_security.py)."""
    if api:
        extra = {"CELL__API__RECORDINGS_DIR": str(work / "recordings"),
                 "CELL__API__AUDIT_LOG": str(work / "audit.jsonl"),
                 "CELL__API__AUTH": "dev", "CELL__OPCUA__DATA_DIR": str(work / "opcua"), "CELL__OPCUA__AUTH": "dev",
                 **extra}
    env = lockstep_env(work, **extra)
    if tls:
        bus_security.issue(work / "certs")
        env = tls_env(env, work / "certs")
    cfg = load(env)
    cid = cfg.cell_id
    lock = threading.Lock()
    states: list[tuple[float, schemas.ProcessState]] = []
    records: dict[int, schemas.PanelRecord] = {}
    truth: dict[str, Any] = {"peak": 0.0, "last": None}
    events: list[str] = []

    trace: list[list[float]] = []
    comp: list[list[float]] = []
    where = {"step": -1}  # the process step the latest state names (truth samples are tagged with it)
    # every truth sample: robot time, step index, |contact force| [N], true clearance [m], panel edge deflection [m],
    # true tool position x, y, z [m]
    samples: list[tuple[float, ...]] = []
    pairs: dict[int, tuple[float, str]] = {}  # per step: the smallest true clearance and its pair
    step_last: dict[int, schemas.SimTruth] = {}  # per step: its last truth sample

    def on_truth(t: schemas.SimTruth) -> None:
        with lock:
            force = float(np.linalg.norm(t.contact_force))
            truth["peak"] = max(truth["peak"], force)
            truth["last"] = t
            step = where["step"]
            samples.append((t.stamp, step, force, t.clearance, t.panel_vibration, *t.T_world_tool.p))
            step_last[step] = t
            if t.clearance < pairs.get(step, (np.inf, ""))[0]:
                pairs[step] = (t.clearance, t.clearance_pair)
            if not trace or t.stamp - trace[-1][0] >= 0.1:
                trace.append([round(t.stamp, 2), round(force, 1), round(t.T_world_tool.p[2], 4)])

    def on_comp(c: schemas.ComplianceState) -> None:
        with lock:
            if not comp or c.stamp - comp[-1][0] >= 0.1:
                comp.append([round(c.stamp, 2), round(c.force, 1), float(c.contact), float(c.settled),
                             round(c.speed, 4)])

    modes: list[list[float]] = []  # ft's identified panel modes: robot time, step, frequency [Hz], damping, confidence
    pbvs: list[list[float]] = []  # robot time, step, translation error x, y [m], rotation error about z [rad]

    def on_pbvs(e: schemas.PbvsError) -> None:
        if e.valid:
            with lock:
                pbvs.append([e.stamp, where["step"], *e.translation_error[:2], e.rotation_error[2]])

    def on_state(s: schemas.ProcessState) -> None:
        with lock:
            if not states or states[-1][1].state != s.state or states[-1][1].step_index != s.step_index:
                states.append((time.monotonic(), s))
            where["step"] = s.step_index if s.state == s.step and s.steps else -1  # -1: held, fault, idle, ...

    names = SERVICES + (["api", "opcua"] if api else [])
    base = f"http://127.0.0.1:{cfg.api.port}/api/v1"
    with router(cfg), Bus(cfg, "bench") as bus, services(names, env, work):
        bus.subscribe(keys.sim_truth(cid), schemas.SimTruth, on_truth)
        bus.subscribe(keys.process_state(cid), schemas.ProcessState, on_state)
        if trace_on:
            bus.subscribe(keys.ft_compliance_state(cid), schemas.ComplianceState, on_comp)
            bus.subscribe(keys.pbvs_error(cid), schemas.PbvsError, on_pbvs)
            bus.subscribe(keys.ft_mode(cid), schemas.VibrationMode,
                          lambda m: modes.append([round(m.stamp, 2), where["step"], round(m.frequency_hz, 3),
                                                  round(m.damping, 4),
                                                  round(m.confidence, 2)]))
        bus.subscribe(keys.process_panels(cid), schemas.PanelRecord, lambda r: records.__setitem__(r.panel_index, r))
        bus.subscribe(keys.process_events(cid), schemas.ProcessEvent, lambda e: events.append(f"{e.kind}: {e.text}"))
        health: dict[str, schemas.ServiceHealth] = {}
        bus.subscribe(keys.health_all(cid), schemas.ServiceHealth, lambda h: health.__setitem__(h.service, h))
        end = time.monotonic() + 120
        while not (set(names) <= bus.alive_services() and all(s in health and health[s].ok for s in ("motion", "ft"))):
            if time.monotonic() > end:
                raise RuntimeError(f"cell not up: alive {bus.alive_services()}, health {sorted(health)}")
            time.sleep(0.5)
        # one overhead frame before the job: the simulator's renderer sets up its 20 MP frame buffer on the first one
        # (seconds of wall, and robot time runs on meanwhile), which is not the cell's cycle; vision is not asked
        warm_until = time.monotonic() + 120
        while True:  # the camera's queryable comes up after the simulator's liveliness token
            try:
                bus.query(keys.camera_trigger(cid, "overhead"), schemas.CameraTrigger(publish=False),
                          schemas.CameraFrame, 60.0)
                break
            except BusError:
                if time.monotonic() > warm_until:
                    raise
                time.sleep(0.5)
        t0 = time.monotonic()
        # the OPC UA client's thread is not a daemon: it is disconnected whatever ends the run (a timeout, a refusal),
        # or the run's process could never exit
        with contextlib.ExitStack() as stack:
            watcher = None
            if api:
                watcher = stack.enter_context(
                    PackmlWatcher(f"opc.tcp://127.0.0.1:{cfg.opcua.port}{cfg.opcua.endpoint_path}"))
            job_id = _create_by_api(base, cfg) if api else _start_by_bus(bus, cid)
            if watcher is not None:
                watcher.start(job_id)
            final = ""
            while time.monotonic() < t0 + timeout:
                with lock:
                    last = states[-1][1] if states else None
                if last is not None and last.state in (until, "complete", "fault", "stopped"):
                    final = last.state
                    break
                time.sleep(0.5)
            wall = time.monotonic() - t0
            seen_by_api = _api_view(base, work / "recordings", job_id) if api else None
            if watcher is not None and seen_by_api is not None:
                seen_by_api["opcua"] = watcher.seen()
        with lock:
            last_truth = truth["last"]
            trail = [(round(t - t0, 1), s.state, s.step_index, s.reason) for t, s in states]
            peak = truth["peak"]
            series = np.asarray(samples, dtype=float).reshape(-1, 8)
            closest = dict(pairs)
            plan = states[-1][1].steps if states else []
    reason = states[-1][1].reason if states else ""
    out: dict[str, Any] = {"final": final or "timeout", "wall_s": round(wall, 1), "reason": reason,
                           "peak_contact_force_n": round(peak, 1), "trail": trail[-60:], "events": events[-40:]}
    if last_truth is not None:
        out["truth_at_end"] = {"contact_force_n": [round(x, 1) for x in last_truth.contact_force],
                               "vacuum_kpa": [round(x, 1) for x in last_truth.vacuum_kpa],
                               "held": last_truth.held_panel,
                               "T_world_tool_p": [round(x, 4) for x in last_truth.T_world_tool.p],
                               "panels_p": [[p.child, *[round(x, 4) for x in p.p]] for p in last_truth.panels]}
    if trace_on:
        out["trace"], out["compliance"] = trace, comp
        out["truth_series"] = series
        out["pbvs_series"] = np.asarray(pbvs, dtype=float).reshape(-1, 5)
        out["modes"] = modes
    out["plan"] = plan
    out["steps"] = step_figures(series, closest, plan)
    panels = []
    for i, rec in sorted(records.items()):
        entry: dict[str, Any] = {
            "panel": rec.panel, "nest": rec.nest, "reference": rec.reference, "status": rec.status,
            "step_times_s": rec.step_times, "total_s": round(sum(rec.step_times.values()), 2),
            "peak_force_n": rec.peak_force,
            "pbvs_error_m": rec.placement_error, "pbvs_rotation_error_rad": rec.rotation_error, "note": rec.note,
            **placement_errors(cfg, last_truth, records, i)}
        # the same at the end of each of the panel's last steps (the k-th 'place' of the plan is panel k's): where an
        # error arose, in the alignment or as the panel was let go
        entry["errors_after_step"] = {name: placement_errors(cfg, step_last[s], records, i)
                                      for name in ("place", "release", "retreat")
                                      if (s := _nth(plan, name, i)) is not None and s in step_last}
        panels.append(entry)
    out["panels"] = panels
    if seen_by_api is not None:
        out["api"] = seen_by_api
    return out


def _start_by_bus(bus: Bus, cid: str) -> str:
    reply = bus.query(keys.process_command(cid), schemas.ProcessCommand(command=schemas.ProcessCommandKind.START,
                                                                       job="assembly", user="bench"),
                      schemas.CommandReply, 10.0)
    if not reply.accepted:
        raise RuntimeError(f"start refused: {reply.reason}")
    return ""


class PackmlWatcher:
    """An OPC UA client of the cell's PackML object (asyncua; the development mode's None policy on loopback): starts
    the job with ``StartJob`` and keeps every notification of ExecuteState's current state."""

    def __init__(self, url: str) -> None:
        from asyncua.sync import Client

        self.client = Client(url, timeout=10)
        try:
            end = time.monotonic() + 60
            while True:  # the server comes up after its liveliness token (the nodeset import takes a second)
                try:
                    self.client.connect()
                    break
                except Exception:  # noqa: BLE001 - not serving yet
                    if time.monotonic() > end:
                        raise
                    time.sleep(0.5)
            self.states: list[str] = []
            pns = self.client.get_namespace_index("http://opcfoundation.org/UA/PackML/")
            self.ns = self.client.get_namespace_index("urn:panel-cell")
            self.root = self.client.nodes.objects.get_child([f"{self.ns}:PanelCell"])
            self.admin = self.root.get_child([f"{pns}:Admin"])
            self.pns = pns
            self.execute = self.root.get_child([f"{pns}:BaseStateMachine", f"{pns}:MachineState", f"{pns}:ExecuteState",
                                                "0:CurrentState"])
            self.sub = self.client.create_subscription(100, self)
            self.sub.subscribe_data_change(self.execute)
        except BaseException:
            self.client.disconnect()  # its thread stopped, else the process never exits
            raise

    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        self.states.append(val.Text)

    def start(self, job_id: str) -> None:
        from asyncua import ua

        self.root.call_method(f"{self.ns}:StartJob", ua.Variant(job_id, ua.VariantType.String))

    def seen(self) -> dict[str, Any]:
        """The states notified so far, the panels PackML counts and the job the server names."""
        self.client.load_data_type_definitions()
        counted = self.admin.get_child([f"{self.pns}:ProdProcessedCount"]).read_value()
        return {"execute_states": list(self.states), "placed_count": counted[0].Count,
                "job": self.root.get_child([f"{self.ns}:JobId"]).read_value()}

    def __enter__(self) -> PackmlWatcher:
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.sub.delete()
        except Exception:  # noqa: BLE001 - the server may be gone; the disconnect below still stops the client's thread
            pass
        finally:
            self.client.disconnect()


def _create_by_api(base: str, cfg: Any) -> str:
    """The configured panels as a job created through the API (the api may still be coming up)."""
    body = {"order": "bench", "panels": [{"panel": p[0], "nest": p[1], "reference": p[2] if len(p) > 2 else ""}
                                         for p in cfg.process.panels]}
    end = time.monotonic() + 60
    while True:
        try:
            r = httpx.post(f"{base}/jobs", json=body, timeout=10.0)
            break
        except httpx.TransportError:
            if time.monotonic() > end:
                raise
            time.sleep(0.5)
    if r.status_code != 201:
        raise RuntimeError(f"job refused: {r.status_code} {r.text}")
    return str(r.json()["id"])


def _api_view(base: str, recordings: Path, job_id: str) -> dict[str, Any]:
    """The job as the API has it once its recording is closed, and the last record of each panel in that MCAP."""
    from services.api.recorder import PANELS_TOPIC, messages

    end = time.monotonic() + 30
    job: dict[str, Any] = {}
    while time.monotonic() < end:  # the recorder closes the file on the Complete state it hears after the job's end
        job = httpx.get(f"{base}/jobs/{job_id}", timeout=READ_TIMEOUT_S).json()
        names = set(job.get("recordings", []))
        listed = httpx.get(f"{base}/recordings", timeout=READ_TIMEOUT_S).json()["data"]
        if names and not any(r["active"] for r in listed if r["name"] in names):
            break
        time.sleep(0.5)
    mcap: dict[int, Any] = {}
    for name in job.get("recordings", []):
        for topic, _schema, msg in messages(recordings / name):
            if topic == PANELS_TOPIC and msg["job"] == job_id:
                mcap[int(msg["panel_index"])] = msg
    per_step = {name: httpx.get(f"{base}/recordings/{name}/panels.csv",
                                timeout=READ_TIMEOUT_S) for name in job.get("recordings", [])}
    return {"job": job, "records": httpx.get(f"{base}/jobs/{job_id}/records", timeout=READ_TIMEOUT_S).json(),
            "recording_csv": {name: (r.status_code, r.text) for name, r in per_step.items()},
            "csv": httpx.get(f"{base}/jobs/{job_id}/records", params={"format": "csv"}, timeout=READ_TIMEOUT_S).text,
            "mcap_last": [mcap[i] for i in sorted(mcap)]}


def step_figures(series: np.ndarray, closest: dict[int, tuple[float, str]], plan: list[str]) -> list[dict[str, Any]]:
    """Per step of the plan, from the truth samples taken while it ran: robot time, peak true contact force, the
    settled force (mean and range over the step's last 0.2 s), the smallest true clearance and its pair, the held
    panel's largest edge deflection, and its modal amplitude sqrt(u² + (u̇/ω)²) at the step's start and end (what
    swing the step was handed and what it leaves)."""
    out = []
    for i, name in enumerate(plan):
        rows = series[series[:, 1] == i]
        if not len(rows):
            continue
        t, force, vib = rows[:, 0], rows[:, 2], rows[:, 4]
        tail = force[t >= t[-1] - SETTLED_TAIL_S]
        out.append({"index": i, "step": name, "t0": round(float(t[0]), 3), "t1": round(float(t[-1]), 3),
                    "peak_force_n": round(float(force.max()), 1), "settled_force_n": round(float(tail.mean()), 1),
                    "settled_range_n": [round(float(tail.min()), 1), round(float(tail.max()), 1)],
                    "min_clearance_m": round(float(closest.get(i, (np.inf, ""))[0]), 4),
                    "min_clearance_pair": closest.get(i, (np.inf, ""))[1],
                    "max_vibration_mm": round(float(np.abs(vib).max()) * 1000, 3),
                    "start_amplitude_mm": round(modal_amplitude(t, vib, 0) * 1000, 3),
                    "end_amplitude_mm": round(modal_amplitude(t, vib, -1) * 1000, 3)})
    return out


def modal_amplitude(t: np.ndarray, u: np.ndarray, i: int, mode_hz: float = 2.23) -> float:
    """The amplitude of the panel's mode at sample ``i``: sqrt(u² + (u̇/ω)²), u̇ by finite differences [m]."""
    if len(t) < 3:
        return 0.0
    du = np.gradient(u, t)
    return float(np.hypot(u[i], du[i] / (2 * np.pi * mode_hz)))


def placement_errors(cfg: Any, truth: schemas.SimTruth | None, records: dict[int, schemas.PanelRecord],
                     i: int) -> dict[str, Any]:
    """Panel ``i``'s placement error in one truth sample (:func:`services.common.sim_placement.placement`): in its
    nest's true frame, and, placed against the panel before it, relative to that panel as it lies then, minus the
    nominal relative pose."""
    rec = records[i]
    out: dict[str, Any] = {"placement_error_xy_mm": None, "placement_error_yaw_deg": None}
    if truth is None or rec.status != "placed" or set(records) != set(range(len(records))):
        return out
    panels = [schemas.JobPanel(panel=r.panel, nest=r.nest, reference=r.reference) for _, r in sorted(records.items())]
    got = sim_placement.placement(cfg.cell(), truth, panels, i)
    if got is None:
        return out
    out["placement_error_xy_mm"] = [round(x * 1000, 2) for x in got.error_xy]
    out["placement_error_yaw_deg"] = round(float(np.degrees(got.error_yaw)), 4)
    if got.relative_to >= 0 and records[got.relative_to].status == "placed":
        out["relative_to_panel"] = got.relative_to
        out["relative_error_xy_mm"] = [round(x * 1000, 2) for x in got.relative_error_xy]
        out["relative_error_yaw_deg"] = round(float(np.degrees(got.relative_error_yaw)), 4)
    return out


def _nth(plan: list[str], name: str, k: int) -> int | None:
    """The plan index of the k-th step called ``name``."""
    hits = [j for j, n in enumerate(plan) if n == name]
    return hits[k] if k < len(hits) else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--timeout", type=float, default=1200.0)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="job-") as d:
        result = run(Path(d), args.timeout)
    emit(result, args.out)


if __name__ == "__main__":
    main()
