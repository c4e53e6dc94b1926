"""process: the assembly state machine driving motion, vision, ft and the gateway through a job.

The machine is the table in :mod:`services.process.machine` (states × triggers → target, the
PackML names a second table); a command or event not in it is refused with the state and the
legal commands named, and changes nothing. Every change is committed to SQLite
(:mod:`services.process.store`) before it is acted on, so a process killed at any instant comes
back ``held`` at the same step of the same job; ``resume`` re-plans that step from where the
robot is. Steps run in a worker thread (:mod:`services.process.steps`); every command bumps a
generation counter so a superseded worker stops at its next look, and goals are sent through a
gate that a halt also takes, so no goal can slip out after a pause.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import msgspec
import numpy as np

import schemas
from schemas import ProcessCommandKind as Cmd
from schemas import keys
from services.common import sim_placement
from services.common.bus import Bus, BusError
from services.common.config import CellConfig
from services.common.service import Health
from services.process import jobs, machine
from services.process.errors import Interrupted, StepFailed
from services.process.jobs import Job, JobError, PlanStep
from services.process.machine import FAULT, HELD, IDLE, REWINDING, STEP_STATES, TELEOP, Refused
from services.process.requests import (
    guard_request,
    held_panel_pose,
    panel_obstacle_name,
    placed_panel_obstacle,
    select_held_payload,
)
from services.process.store import Change, JobRow, Snapshot, Store, panel_statement
from services.process.vacuum import CARRIED, VacuumWatch

log = logging.getLogger("process")

# kept for the walking skeleton's users: the skeleton job, and the commands table as (state, command) -> target
PACKML = machine.PACKML

MAX_STATUSES = 64
TRUTH_FRESH_S = 0.5  # sim/truth further than this from the robot's time does not judge a placement [s]
MAX_PANEL_EVENTS = 100  # a panel's record keeps its last this many faults and interventions
AT_POSE_RAD = 0.01  # rewind: the robot is at a recorded pose when every joint is this close [rad]
VACUUM_STEPS = ("grip", "release")  # rewinding back across these would change what the gripper holds
HOLDING = ("transport", "pre_place", "place", "release")  # steps that begin with the panel held (and attached)
GUARD_INHERITED = ("grip", "release")  # steps that run under the guard an earlier step armed (contact, place)


class Process:
    """The machine's state, its persistence, and the worker that executes the job's steps."""

    def __init__(self, config: CellConfig, bus: Any, store: Store | None = None) -> None:
        self.config = config
        self.pc = config.process
        self.bus = bus
        self.cell = config.cell()
        self.store = store if store is not None else Store(self.pc.path("db"))
        self.lock = threading.RLock()
        self.news = threading.Condition(self.lock)  # anything a waiting step may be waiting for
        self.goal_gate = threading.Lock()  # a goal is sent, or a halt, never one racing the other
        self.state_name = IDLE
        self.job: Job | None = None
        self.step_index = 0
        self.mode = ""
        self.reason = ""
        self.generation = 0
        self.worker: threading.Thread | None = None
        self.statuses: OrderedDict[str, schemas.MotionStatus] = OrderedDict()
        self.joints: schemas.JointState | None = None
        self.compliance: schemas.ComplianceState | None = None
        self.compliance_seq = 0
        self.pbvs: schemas.PbvsError | None = None
        self.peak_force = 0.0
        self.records: dict[int, dict[str, Any]] = {}
        self.changed = threading.Event()
        self.events: list[schemas.ProcessEvent] = []
        self.panel_updates: list[schemas.PanelRecord] = []
        self.truth: schemas.SimTruth | None = None  # the latest sim/truth, on a simulated cell
        self.restarted_mid_job = False
        self.ft_restarted = False  # ft was lost since the last step set its payload: see _sync_services
        self._restore()

    # ---- restore -------------------------------------------------------------------------------

    def _restore(self) -> None:
        snap = self.store.snapshot()
        if snap is None or not snap.job:
            return
        found = self.store.job(snap.job)
        if found is None:
            log.error("stored state names job %s, which is not stored: starting idle", snap.job)
            return
        _, spec = found
        self.job = Job.from_spec(snap.job, spec)
        self.state_name, self.step_index, self.mode, self.reason = snap.state, snap.step_index, snap.mode, snap.reason
        for i in range(len(self.job.panels)):
            rec = self.store.panel(snap.job, i)
            if rec is not None:
                self.records[i] = rec
        with self.lock:
            if (self.state_name, machine.RESTARTED) in machine.TABLE:
                why = f"the process service restarted during {self.state_name}"
                self._commit(machine.RESTARTED, HELD, reason=why, mode="", extra=self._panel_event("restarted", why))
                self.restarted_mid_job = True
            self._event("info", f"restored job {snap.job} in {self.state_name} at step {self.step_index}")

    def after_restart(self) -> None:
        """On a restart mid-job: make sure the robot holds and nothing the killed step started keeps going."""
        if not self.restarted_mid_job:
            return
        self._halt()
        for key, req, reply in ((keys.ft_compliance, schemas.ComplianceSet(enabled=False), schemas.ComplianceReply),
                                (keys.ft_guard, schemas.GuardSet(armed=False), schemas.GuardReply)):
            try:
                self.bus.query(key(self.config.cell_id), req, reply, self.pc.service_timeout_s)
            except BusError as exc:
                log.warning("after restart: %s", exc)

    # ---- views ---------------------------------------------------------------------------------

    @property
    def plan(self) -> list[PlanStep]:
        return self.job.plan if self.job is not None else []

    @property
    def current_step(self) -> PlanStep | None:
        plan = self.plan
        return plan[self.step_index] if self.step_index < len(plan) else None

    def state(self) -> schemas.ProcessState:
        with self.lock:
            plan, step = self.plan, self.current_step
            done = len(plan) if self.state_name == machine.COMPLETE else self.step_index
            return schemas.ProcessState(
                stamp=time.monotonic(), state=self.state_name, packml=PACKML[self.state_name],
                step=step.name if step else "", job=self.job.id if self.job else "", step_index=self.step_index,
                step_count=len(plan), reason=self.reason, steps=[s.name for s in plan],
                panel_index=max(step.panel, 0) if step else 0, panel_count=len(self.job.panels) if self.job else 0,
                percent=round(100.0 * done / len(plan), 1) if plan else 0.0, mode=self.mode,
            )

    def carried(self) -> tuple[str, str] | None:
        """(the step, the machine's state) while a panel is on the cups: its step carries one, whatever the state."""
        with self.lock:
            step = self.current_step
            if self.job is None or step is None or step.name not in CARRIED \
                    or self.state_name in (IDLE, machine.COMPLETE):
                return None
            return step.name, self.state_name

    def note_event(self, text: str) -> None:
        """An information event of a step, in the job's event log."""
        with self.lock:
            self._event("info", text)

    def _event(self, kind: str, text: str) -> None:
        step = self.current_step
        self.events.append(schemas.ProcessEvent(stamp=time.monotonic(), kind=kind, text=text, state=self.state_name,
                                                step=step.name if step else ""))
        self.changed.set()
        log.info("%s: %s", kind, text)

    def _commit(self, trigger: str, target: str, *, reason: str = "", user: str = "", mode: str | None = None,
                step_index: int | None = None, new_job: Job | None = None, forget_starts_after: int | None = None,
                extra: list[tuple[str, tuple[Any, ...]]] | None = None) -> None:
        """Persist the transition, then make it the current state (the lock is held)."""
        job = new_job if new_job is not None else self.job
        after = Snapshot(state=target, job=job.id if job else "",
                         step_index=self.step_index if step_index is None else step_index,
                         mode=self.mode if mode is None else mode, reason=reason)
        job_state = {machine.COMPLETE: "complete", machine.STOPPED: "aborted"}.get(target, "") if job else ""
        self.store.commit(Change(source=self.state_name, trigger=trigger, after=after, user=user,
                                 new_job=(new_job.id, new_job.name, new_job.spec()) if new_job is not None else None,
                                 job_state=job_state, forget_starts_after=forget_starts_after, extra=extra or []))
        old = self.state_name
        if new_job is not None:
            self.job, self.records = new_job, {}
        self.state_name, self.step_index, self.mode, self.reason = target, after.step_index, after.mode, reason
        self._event("transition", f"{old} -> {target} on {trigger}" + (f" ({reason})" if reason else ""))
        self.news.notify_all()

    # ---- commands ------------------------------------------------------------------------------

    def command_bytes(self, payload: msgspec.Raw | bytes) -> schemas.CommandReply:
        """A command as it came off the bus: a malformed one is refused with the decoder's reason."""
        try:
            cmd = schemas.decode(bytes(payload), schemas.ProcessCommand)
        except schemas.DecodeError as exc:
            with self.lock:
                self._event("command", f"malformed command refused: {exc}")
                return schemas.CommandReply(accepted=False, state=self.state_name, reason=f"malformed command: {exc}")
        return self.command(cmd)

    def command(self, cmd: schemas.ProcessCommand) -> schemas.CommandReply:
        then: Callable[[], None] | None = None
        try:
            self._check_loads(cmd)  # a query: outside the lock
        except Refused as exc:
            with self.lock:
                self._event("command", f"{cmd.command.value} refused: {exc}")
                return schemas.CommandReply(accepted=False, state=self.state_name, reason=str(exc))
        with self.lock:
            try:
                then = self._command(cmd)
            except (Refused, JobError, StepFailed) as exc:
                self._event("command", f"{cmd.command.value} refused: {exc}")
                return schemas.CommandReply(accepted=False, state=self.state_name, reason=str(exc))
            reply = schemas.CommandReply(accepted=True, state=self.state_name)
        if then is not None:
            then()  # outside the lock: a query must not hold up the bus callbacks
        return reply

    def _command(self, cmd: schemas.ProcessCommand) -> Callable[[], None] | None:
        c, by = cmd.command, cmd.user
        target = machine.target(self.state_name, c.value)
        self._event("command", c.value + (f" by {by}" if by else ""))
        if c in (Cmd.START, Cmd.STEP) and target != machine.RESUMED:
            job = self._created_job(cmd) if cmd.job_id else jobs.build(cmd.job, list(cmd.panels), self.pc, self.cell)
            self.generation += 1
            self._commit(c.value, target, user=by, mode="auto" if c == Cmd.START else "step", step_index=0, new_job=job,
                         extra=[panel_statement(job.id, i, self._new_record(job, i)) for i in range(len(job.panels))])
            self.records = {i: self._new_record(job, i) for i in range(len(job.panels))}
            self._event("info", f"job {job.id}: {len(job.panels)} panels, {len(job.plan)} steps")
            self._start_worker()
            return None
        if c in (Cmd.START, Cmd.STEP) and (cmd.job_id or cmd.job or cmd.panels):
            raise Refused(f"{c.value} resumes the held job {self.job.id if self.job else ''} here: a job to start "
                          "cannot be given (abort this one first)")
        if target == machine.RESUMED:
            step = self.current_step
            self.generation += 1
            if step is None:  # the last step was done when it stopped
                self._commit(c.value, machine.COMPLETE, user=by, mode="")
                return None
            self._commit(c.value, step.name, user=by, mode="step" if c == Cmd.STEP else "auto",
                         extra=self._panel_event(c.value, "", by))
            self._start_worker()
            return None
        if c == Cmd.REWIND:
            index, q = self._rewind_target()
            self.generation += 1
            why = f"to the start of step {index} ({self.plan[index].name})"
            self._commit(c.value, target, user=by, step_index=index, forget_starts_after=index, reason=why,
                         extra=self._panel_event(c.value, why, by))
            self._start_worker(rewind_to=q)
            return None
        self.generation += 1  # any running worker stops at its next look
        reason = {Cmd.PAUSE: "paused by command", Cmd.TELEOP: "operator in control"}.get(c, "")
        if c == Cmd.RESET:
            self._commit(c.value, target, user=by, mode="", step_index=0)
            self.job, self.records = None, {}
            return None
        mode = {Cmd.TELEOP: "teleop", Cmd.ABORT: ""}.get(c, self.mode)
        self._commit(c.value, target, user=by, reason=reason, mode=mode, extra=self._panel_event(c.value, reason, by))
        if target == TELEOP:
            return self._jog
        if target in (HELD, machine.STOPPED):
            return self._halt
        return None

    def _check_loads(self, cmd: schemas.ProcessCommand) -> None:
        """A new job that handles panels needs ft's identified load of the empty gripper (approach tares it before
        contact): asked before the job starts, so a fresh cell is refused with what to do, not faulted at approach."""
        if cmd.command not in (Cmd.START, Cmd.STEP):
            return
        with self.lock:
            try:
                if machine.target(self.state_name, cmd.command.value) == machine.RESUMED:
                    return
                job = self._created_job(cmd) if cmd.job_id \
                    else jobs.build(cmd.job, list(cmd.panels), self.pc, self.cell)
            except (Refused, JobError):
                return  # refused by _command, with the machine's or the job's own reason
        if not any(step.panel >= 0 for step in job.plan):
            return
        gripper = self.pc.payload_gripper
        try:
            reply = self.bus.query(keys.ft_payload(self.config.cell_id),
                                   schemas.PayloadSelect(payload=gripper, select=False),
                                   schemas.IdentifyReply, self.pc.service_timeout_s)
        except BusError as exc:
            raise Refused(f"ft did not say whether the load {gripper!r} is identified: {exc}") from None
        if not reply.ok:
            raise Refused(f"this job needs ft's identified load {gripper!r} (approach tares it before contact): "
                          f"{reply.reason}. Identify it first, with the cell clear (the robot visits "
                          f"{len(self.config.ft.identify_poses_deg)} poses): Identify on the operator page, POST "
                          "/api/v1/ft/identify, or `cell up --identify`")

    def _created_job(self, cmd: schemas.ProcessCommand) -> Job:
        if cmd.job or cmd.panels:
            raise JobError("give a created job's id or a job to build (name, panels), not both")
        row = self.store.job_row(cmd.job_id)
        if row is None:
            raise JobError(f"no job {cmd.job_id!r}")
        if row.state != "created":
            raise JobError(f"job {cmd.job_id} is {row.state}: only a created job can start")
        return Job.from_spec(row.id, row.spec)

    # ---- jobs (process/jobs) -------------------------------------------------------------------------

    def jobs_request(self, req: schemas.JobCreate | schemas.JobList | schemas.JobGet | schemas.JobCancel
                     ) -> schemas.JobReply:
        """Create (validated against the cell), list, get or cancel jobs; every refusal says why."""
        with self.lock:
            if isinstance(req, schemas.JobCreate):
                try:
                    job = jobs.build("assembly", list(req.panels), self.pc, self.cell)
                except JobError as exc:
                    return schemas.JobReply(ok=False, error="invalid", reason=str(exc))
                self.store.create_job(job.id, job.name, job.spec(),
                                      [self._new_record(job, i) for i in range(len(job.panels))],
                                      order=req.order, user=req.user)
                self._event("info", f"job {job.id} created" + (f" by {req.user}" if req.user else "")
                            + (f" for order {req.order}" if req.order else "") + f": {len(job.panels)} panels")
                return schemas.JobReply(ok=True, job=self._job_info(job.id))
            if isinstance(req, schemas.JobList):
                return schemas.JobReply(ok=True, jobs=[self._info_of(r, records=False)
                                                       for r in self.store.jobs(req.limit, req.state)])
            info = self._job_info(req.id)
            if info is None:
                return schemas.JobReply(ok=False, error="not_found", reason=f"no job {req.id!r}")
            if isinstance(req, schemas.JobGet):
                return schemas.JobReply(ok=True, job=info)
            if not self.store.cancel_job(req.id):
                how = " (abort it with the process command)" if info.state == "active" else ""
                return schemas.JobReply(ok=False, error="conflict", job=info,
                                        reason=f"job {req.id} is {info.state}: only a created job can be "
                                               f"cancelled{how}")
            self._event("info", f"job {req.id} cancelled" + (f" by {req.user}" if req.user else ""))
            return schemas.JobReply(ok=True, job=self._job_info(req.id))

    def _job_info(self, job_id: str) -> schemas.JobInfo | None:
        row = self.store.job_row(job_id)
        return None if row is None else self._info_of(row)

    def _info_of(self, row: JobRow, records: bool = True) -> schemas.JobInfo:
        job_id = row.id
        job = Job.from_spec(row.id, row.spec)
        active = self.job is not None and self.job.id == job_id and row.state == "active"
        saved = self.store.panels(job_id) if records else {}
        if active:
            saved |= {i: r for i, r in self.records.items() if records}  # the current job's: as it is now
        recs = [self._as_message(job_id, i, saved[i]) for i in sorted(saved)]
        done = (self.step_index if active else len(job.plan) if row.state == "complete" else
                self._steps_done(job_id))
        return schemas.JobInfo(id=row.id, kind=row.name, order=row.order, state=row.state,  # type: ignore[arg-type]
                               machine_state=self.state_name if active else "", created=row.created,
                               started=row.started,
                               ended=row.ended, created_by=row.created_by, panels=list(job.panels), step_index=done,
                               step_count=len(job.plan), records=recs)

    def _steps_done(self, job_id: str) -> int:
        trail = self.store.transitions(job_id)
        return int(trail[-1]["step_index"]) if trail else 0

    def _as_message(self, job_id: str, i: int, rec: dict[str, Any]) -> schemas.PanelRecord:
        fields = {k: v for k, v in rec.items() if k not in ("context", "stamp")}
        # stamped with its last change: the store's, the published and the fetched record are one
        return msgspec.convert({"stamp": rec.get("stamp", 0.0), "job": job_id, "panel_index": i, **fields},
                               schemas.PanelRecord)

    def _rewind_target(self) -> tuple[int, list[float]]:
        """The step whose recorded start pose rewind goes to: this one's, or the previous one's when there already."""
        if self.job is None:
            raise Refused("no job to rewind")
        i = min(self.step_index, len(self.plan) - 1)
        here = self.measured_q()
        start = self.store.start_pose(self.job.id, i)
        if start is not None and (here is None or float(np.max(np.abs(np.subtract(here, start)))) > AT_POSE_RAD):
            return i, start
        if i == 0:
            raise Refused("already at the start pose of the first step")
        k = i - 1
        crossed = [s.name for s in self.plan[k + 1:i + 1] if s.name in VACUUM_STEPS]
        if crossed:
            raise Refused(f"rewinding from {self.plan[i].name} to {self.plan[k].name} would cross {crossed[0]} (the "
                          "gripper's load would not match the step): use teleop or abort")
        start = self.store.start_pose(self.job.id, k)
        if start is None:
            raise Refused(f"no recorded start pose of step {k} ({self.plan[k].name})")
        return k, start

    def measured_q(self) -> list[float] | None:
        js = self.joints
        return list(js.position) if js is not None else None

    # ---- talking to motion ------------------------------------------------------------------------

    def send_goal(self, goal: Any, generation: int | None = None) -> schemas.GoalReply:
        """Send a motion goal; with ``generation``, only while that worker is current (else Interrupted)."""
        with self.goal_gate:
            if generation is not None and not self.is_current(generation):
                raise Interrupted
            return self.bus.query(keys.motion_goal(self.config.cell_id), goal, schemas.GoalReply,
                                  self.pc.service_timeout_s)

    def _halt(self) -> None:
        try:
            self.send_goal(schemas.Halt())
        except BusError as exc:
            log.warning("could not halt motion: %s", exc)

    def _jog(self) -> None:
        try:
            reply = self.send_goal(schemas.Jog(frame="tool"))
        except BusError as exc:
            self.fault(f"teleop: motion did not take the jog goal: {exc}")
            return
        if not reply.accepted:
            self.fault(f"teleop: motion refused the jog goal: {reply.reason}")

    # ---- inputs (bus callbacks) ---------------------------------------------------------------------

    def on_status(self, status: schemas.MotionStatus) -> None:
        with self.news:
            self.statuses[status.goal_id] = status
            self.statuses.move_to_end(status.goal_id)
            while len(self.statuses) > MAX_STATUSES:  # a cell that runs for months keeps only recent goals
                self.statuses.popitem(last=False)
            self.news.notify_all()

    def on_joints(self, js: schemas.JointState) -> None:
        self.joints = js  # one reference swap: no lock at 250 Hz

    def on_wrench(self, w: schemas.Wrench) -> None:
        f = float(np.linalg.norm(w.force))
        if f > self.peak_force:
            self.peak_force = f

    def on_compliance(self, cs: schemas.ComplianceState) -> None:
        with self.news:
            self.compliance, self.compliance_seq = cs, self.compliance_seq + 1
            self.news.notify_all()

    def on_pbvs(self, err: schemas.PbvsError) -> None:
        with self.news:
            self.pbvs = err
            self.news.notify_all()

    def on_stop(self, stop: schemas.ProtectiveStop) -> None:
        self.fault(f"protective stop from {stop.source} ({stop.kind}): {stop.reason}")

    def on_alive(self, service: str, alive: bool) -> None:
        needed = self.job.needs if self.job is not None else ("motion", "egm_gateway")
        if not alive and service == "ft":
            self.ft_restarted = True  # its load compensation (the held panel's tare) is gone with it
        if not alive and service in needed:
            self.fault(f"service {service} lost")

    def fault(self, reason: str) -> None:
        """A fault from anywhere: where the machine has a fault transition, take it and halt the robot."""
        with self.lock:
            if (self.state_name, machine.FAULTED) not in machine.TABLE:
                return
            self.generation += 1
            self._save_record_of_current(status="failed", note=reason)
            self._commit(machine.FAULTED, FAULT, reason=reason)
        self._halt()

    def shutdown(self) -> None:
        """The service stops: the worker stops, the robot holds; the stored state stays,
        so a restart comes back held."""
        with self.lock:
            self.generation += 1
            running = self.state_name in STEP_STATES or self.state_name == REWINDING
        if running:
            self._halt()

    # ---- the worker ------------------------------------------------------------------------------

    def is_current(self, generation: int) -> bool:
        return self.generation == generation and (self.state_name in STEP_STATES or self.state_name == REWINDING)

    def _start_worker(self, rewind_to: list[float] | None = None) -> None:
        previous = self.worker
        self.worker = threading.Thread(target=self._run, args=(self.generation, previous, rewind_to), name="job",
                                       daemon=True)
        self.worker.start()

    def _run(self, generation: int, previous: threading.Thread | None, rewind_to: list[float] | None) -> None:
        if previous is not None:
            previous.join()  # its clean-up (compliance off, ...) must not land in this worker's step
        if rewind_to is not None:
            self._rewind(generation, rewind_to)
            return
        from services.process.steps import Context, run_step

        synced = False
        while True:
            with self.lock:
                if not self.is_current(generation):
                    return
                step, index = self.current_step, self.step_index
                job = self.job
            if step is None or job is None:
                return
            here = self.measured_q()
            if here is not None:
                self.store.record_start(job.id, index, here)  # committed before the step acts
            with self.lock:
                rec = self.records.get(step.panel)
                if rec is not None and rec.get("status") == "failed":
                    rec["status"] = "in progress"  # resumed after its fault: the panel is being worked on again
            ctx = Context(self, generation, step, index)
            t0, self.peak_force = self.robot_time(), 0.0
            try:
                if not synced:
                    self._sync_services(step, index)
                    synced = True
                run_step(ctx)
                error = ""
            except Interrupted:
                error = None
            except (StepFailed, BusError) as exc:
                error = f"step {step.name}: {exc}"
            with self.lock:
                self._account(step, t0)
                if error is None or not self.is_current(generation):
                    self._save_record_of_current()
                    return  # paused, aborted or faulted meanwhile: the step stays current
                if error:
                    self.generation += 1
                    self._save_record_of_current(status="failed", note=error)
                    self._commit(machine.FAULTED, FAULT, reason=error)
                    threading.Thread(target=self._halt, daemon=True).start()
                    return
                self._step_done(step, index)

    def _sync_services(self, step: PlanStep, index: int) -> None:
        """What a restarted motion or ft has forgotten, restored when a worker starts (start, resume, step)."""
        self._sync_scene(step)
        if self.ft_restarted:
            self._sync_ft(step, index)

    def _sync_ft(self, step: PlanStep, index: int) -> None:
        """ft came back with the empty gripper's compensation: while the panel is held, the panel's weight would read
        as a push (the guard trips, compliance regulates the wrong force). The held payload is selected and tared
        again as lift does, which needs the panel in the air and still: in transport and pre_place, or at place's
        start pose (5 cm above the nest, where rewind takes it); seated (place, release) it cannot be, and the step
        fails saying how to go on. In release the panel rests on the nest: it goes on. A step without the panel held
        (re)sets ft itself (approach and retreat tare). grip and release run under the guard contact or place armed:
        it is armed again first."""
        job = self.job
        if job is not None and step.name in GUARD_INHERITED:  # the guard lived in the ft that died: armed again
            guard = self.bus.query(keys.ft_guard(self.config.cell_id), guard_request(self.pc, step.name),
                                   schemas.GuardReply,
                                   self.pc.service_timeout_s)
            if not guard.accepted:
                raise StepFailed(f"ft restarted and refused the guard again: {guard.reason}")
        if job is None or step.panel < 0 or step.name not in HOLDING or step.name == "release":
            self.ft_restarted = False
            return
        start = self.store.start_pose(job.id, index)
        here = self.measured_q()
        at_start = start is not None and here is not None \
            and float(np.max(np.abs(np.subtract(here, start)))) <= AT_POSE_RAD
        if step.name == "place" and not at_start:
            raise StepFailed("ft restarted while the panel was held and it cannot be tared again near the nest: rewind "
                             "to the start of place (above the nest), then resume")
        cid, timeout = self.config.cell_id, self.pc.service_timeout_s + 10.0

        def select(name: str) -> schemas.IdentifyReply:
            return self.bus.query(keys.ft_payload(cid), schemas.PayloadSelect(payload=name, tare=True),
                                  schemas.IdentifyReply, timeout)

        _held, reply, fallback = select_held_payload(self.pc, job.panels[step.panel].panel, select)  # as lift does
        reply = fallback if fallback is not None else reply
        if not reply.ok:
            raise StepFailed(f"ft restarted while the panel was held and could not be tared again: {reply.reason}")
        with self.lock:
            self.ft_restarted = False
            self._event("info", f"ft restarted while the panel was held: tared again in {step.name}")

    def _sync_scene(self, step: PlanStep) -> None:
        """Motion's collision model as the job has left the cell, sent when a worker starts (start, resume, step).

        A motion service restarted mid-job comes back with an empty scene: without this the resumed steps would
        move the held panel, and past the panels placed, with barriers that know neither. The update is idempotent
        (an obstacle added again is moved to where it is): placed panels (where release recorded them) are
        obstacles, and the panel is attached from lift's end until release has placed it (lift attaches it itself).
        """
        job = self.job
        if job is None or not job.panels or step.panel < 0:
            return
        add = []
        held = ""
        T_tool_panel = None
        for i, jp in enumerate(job.panels):
            spec = self.cell.panel(jp.panel)
            placed = self.records.get(i, {}).get("context", {}).get("T_world_panel_placed")
            if placed is not None:
                add.append(placed_panel_obstacle(panel_obstacle_name(job.id, i), spec, np.array(placed, dtype=float)))
            elif i == step.panel and step.name in HOLDING:
                held, T_tool_panel = jp.panel, held_panel_pose(spec)
        update = schemas.SceneUpdate(add=add, attach=held or "-", T_tool_panel=T_tool_panel)
        reply = self.bus.query(keys.motion_scene(self.config.cell_id), update, schemas.SceneReply,
                               self.pc.service_timeout_s)
        if not reply.accepted:
            raise StepFailed(f"motion refused the job's scene: {reply.reason}")

    def _step_done(self, step: PlanStep, index: int) -> None:
        assert self.job is not None
        nxt = index + 1
        if step.panel >= 0 and step.name == "release":
            self.records.setdefault(step.panel, {})["status"] = "placed"
            self._judge_by_truth(step.panel)
        if step.panel in self.records:
            self.records[step.panel]["stamp"] = round(self.robot_time(), 4)
        extra = [panel_statement(self.job.id, step.panel,
                                 self.records[step.panel])] if step.panel in self.records else []
        self._publish_record(step.panel)
        if nxt >= len(self.plan):
            self._commit(machine.FINISHED, machine.COMPLETE, step_index=nxt, mode="", extra=extra)
            self._event("info", "job complete")
        elif self.mode == "step":
            self._commit(machine.STEPPED, HELD, step_index=nxt, reason="step mode: step done", extra=extra)
        else:
            self._commit(machine.DONE, self.plan[nxt].name, step_index=nxt, extra=extra)

    def _rewind(self, generation: int, q: list[float]) -> None:
        goal = schemas.MoveJoints(target=q, speed_scale=min(self.config.motion.speed_scale, 0.3),
                                  goal_id=_gid("rewind"))
        try:
            self.wait_goal(goal, generation, self.pc.goal_timeout_s)
        except Interrupted:
            return
        except (StepFailed, BusError) as exc:
            with self.lock:
                if self.is_current(generation):
                    self.generation += 1
                    self._commit(machine.FAULTED, FAULT, reason=f"rewind: {exc}")
            self._halt()
            return
        with self.lock:
            if self.is_current(generation):
                self._commit(machine.ARRIVED, HELD, reason="rewound: resume re-runs the step")

    def wait_goal(self, goal: Any, generation: int, timeout: float,
                  deadline: float | None = None) -> schemas.MotionStatus:
        """Send a goal and wait for its end; StepFailed on refusal, failure or deadline; Interrupted when superseded."""
        try:
            reply = self.send_goal(goal, generation)
        except BusError as exc:
            raise StepFailed(f"motion did not take the goal: {exc}") from None
        if not reply.accepted:
            raise StepFailed(f"motion refused the {type(goal).__name__} goal: {reply.reason}")
        limit = time.monotonic() + reply.duration + timeout
        end = min(limit, deadline) if deadline is not None else limit
        with self.news:
            while True:
                status = self.statuses.get(reply.goal_id)
                if status is not None and status.state == schemas.GoalState.SUCCEEDED:
                    return status
                if not self.is_current(generation):
                    raise Interrupted
                if status is not None and status.state in (schemas.GoalState.ABORTED, schemas.GoalState.FAILED):
                    raise StepFailed(f"motion {status.state.value}: {status.reason}")
                remaining = end - time.monotonic()
                if remaining <= 0:
                    if deadline is not None and end == deadline:
                        raise StepFailed("the step's deadline passed")
                    raise StepFailed(f"no result within its deadline ({reply.duration + timeout:.1f} s)")
                self.news.wait(min(remaining, 0.05))

    def robot_time(self) -> float:
        js = self.joints
        return js.stamp if js is not None else time.monotonic()

    # ---- panel records ------------------------------------------------------------------------------

    def _new_record(self, job: Job, i: int) -> dict[str, Any]:
        jp = job.panels[i]
        return {"panel": jp.panel, "nest": jp.nest, "reference": jp.reference, "status": "pending", "step_times": {},
                "peak_force": {}, "placement_error": [], "rotation_error": [], "grip_kpa": [], "grip_attempts": 0,
                "note": "", "step_start": {}, "step_end": {}, "settled_force": {}, "carry_min_kpa": [],
                "release_kpa": [], "events": [], "sim_truth": None, "context": {}}

    def record(self, panel: int) -> dict[str, Any]:
        if self.job is None or panel < 0:
            return {}
        return self.records.setdefault(panel, self._new_record(self.job, panel))

    def _account(self, step: PlanStep, t0: float) -> None:
        if step.panel < 0 or self.job is None:
            return
        rec = self.record(step.panel)
        if rec.get("status") == "pending":
            rec["status"] = "in progress"
        now = self.robot_time()
        rec["step_times"][step.name] = round(rec["step_times"].get(step.name, 0.0) + now - t0, 4)
        rec.setdefault("step_start", {}).setdefault(step.name, round(t0, 4))
        rec.setdefault("step_end", {})[step.name] = round(now, 4)
        rec["peak_force"][step.name] = round(max(rec["peak_force"].get(step.name, 0.0), self.peak_force), 1)

    def _save_record_of_current(self, status: str = "", note: str = "") -> None:
        step = self.current_step
        if step is None or step.panel < 0 or self.job is None:
            return
        rec = self.record(step.panel)
        if status and not (status == "failed" and rec.get("status") == "placed"):
            rec["status"] = status  # a fault after release (retreat, home) leaves the panel placed
        if note:
            rec["note"] = (rec["note"] + "; " if rec["note"] else "") + note
        if status == "failed":
            self._panel_event("fault", note)
        rec["stamp"] = round(self.robot_time(), 4)
        self.store.save_panel(self.job.id, step.panel, rec)
        self._publish_record(step.panel)

    def _panel_event(self, kind: str, text: str, user: str = "") -> list[tuple[str, tuple[Any, ...]]]:
        """A fault or an intervention, kept in the record of the panel the current step works on (the lock is held);
        the statement that stores the record, for the transition's own commit."""
        step = self.current_step
        if step is None or step.panel < 0 or self.job is None or self.state_name in (IDLE, machine.COMPLETE):
            return []
        rec = self.record(step.panel)
        events = rec.setdefault("events", [])
        rec["stamp"] = round(self.robot_time(), 4)
        events.append({"stamp": rec["stamp"], "wall": round(time.time(), 3), "kind": kind, "step": step.name,
                       "text": text, "user": user})
        del events[:-MAX_PANEL_EVENTS]
        return [panel_statement(self.job.id, step.panel, rec)]

    def note_vacuum(self, kpa: list[float]) -> None:
        """The watch's reading while a panel is carried: the record keeps each pair's lowest."""
        with self.lock:
            step = self.current_step
            if step is None or step.panel < 0 or self.job is None:
                return
            rec = self.record(step.panel)
            low = rec.get("carry_min_kpa") or []
            rec["carry_min_kpa"] = ([round(min(a, b), 1) for a, b in zip(low, kpa, strict=True)] if len(low) == len(kpa)
                                    else [round(v, 1) for v in kpa])

    def _judge_by_truth(self, panel: int) -> None:
        """On a simulated cell, the placed panel's true error beside vision's estimate (marked as truth)."""
        truth, job = self.truth, self.job
        if truth is None or job is None or abs(truth.stamp - self.robot_time()) > TRUTH_FRESH_S:
            return
        got = sim_placement.placement(self.cell, truth, job.panels, panel)
        self.records[panel]["sim_truth"] = msgspec.to_builtins(got) if got is not None else None

    def on_truth(self, truth: schemas.SimTruth) -> None:
        self.truth = truth  # a simulated cell only: one reference swap

    def _publish_record(self, panel: int) -> None:
        if self.job is None or panel not in self.records:
            return
        self.panel_updates.append(self._as_message(self.job.id, panel, self.records[panel]))
        self.changed.set()


def _gid(kind: str) -> str:
    import uuid

    return f"process-{kind}-{uuid.uuid4().hex[:8]}"


def publish(proc: Process, stop: threading.Event, state: Callable[[Any], None], event: Callable[[Any], None],
            panel: Callable[[Any], None]) -> None:
    """Until ``stop``: the events and panel records as they come, then the state, on each change and at 2 Hz."""
    while not stop.is_set():
        proc.changed.wait(0.5)
        proc.changed.clear()
        with proc.lock:
            events, proc.events = proc.events, []
            panels, proc.panel_updates = proc.panel_updates, []
        for e in events:
            event(e)
        for rec in panels:
            panel(rec)
        state(proc.state())


def main(config: CellConfig, stop: threading.Event) -> None:
    with Bus(config, "process") as bus, ThreadPoolExecutor(1, thread_name_prefix="command") as commands:
        proc = Process(config, bus)
        cid = config.cell_id
        state_pub = bus.publisher(keys.process_state(cid))
        event_pub = bus.publisher(keys.process_events(cid))
        panel_pub = bus.publisher(keys.process_panels(cid))
        bus.subscribe(keys.motion_status(cid), schemas.MotionStatus, proc.on_status)
        bus.subscribe(keys.robot_state_decimated(cid), schemas.JointState, proc.on_joints)
        bus.subscribe(keys.wrench(cid), schemas.Wrench, proc.on_wrench)
        bus.subscribe(keys.ft_compliance_state(cid), schemas.ComplianceState, proc.on_compliance)
        bus.subscribe(keys.pbvs_error(cid), schemas.PbvsError, proc.on_pbvs)
        bus.subscribe(keys.protective_stop_all(cid), schemas.ProtectiveStop, proc.on_stop)
        # commands one at a time, off Zenoh's threads: pausing waits on a query to motion; raw, so a
        # malformed command gets a refusal with its reason rather than an error reply
        bus.queryable(keys.process_command(cid), msgspec.Raw, proc.command_bytes, executor=commands)
        bus.queryable(keys.process_jobs(cid), schemas.JobRequest, proc.jobs_request, executor=commands)
        bus.subscribe(keys.sim_truth(cid), schemas.SimTruth, proc.on_truth)  # only a simulated cell publishes it
        bus.watch_alive(proc.on_alive)
        watch = VacuumWatch(bus, cid, proc.pc, list(proc.cell.description.tool.pressure_inputs), proc.carried,
                            on_reading=proc.note_vacuum)
        counters = lambda: {"step_index": float(proc.step_index), "vacuum_trips": float(watch.trips),  # noqa: E731
                            "vacuum_cap": watch.cap}
        with Health(bus, lambda: {"detail": proc.reason, "counters": counters()}):
            threading.Thread(target=proc.after_restart, name="restart", daemon=True).start()
            threading.Thread(target=watch.run, args=(stop,), name="vacuum", daemon=True).start()
            publish(proc, stop, state_pub.put, event_pub.put, panel_pub.put)
            proc.shutdown()
        proc.store.close()
