"""Jobs as the plant's resource (process/jobs) and the per-panel records they keep, on the fake cell."""

from __future__ import annotations

import json
import sqlite3

import msgspec
import numpy as np
import pytest

import schemas
from schemas import ProcessCommandKind as Cmd
from services.common import config, sim_placement
from services.common.frames import matrix_to_pose
from services.process import machine as m
from services.process import service
from services.process.store import Store
from tests.test_process_job import cmd, make, until


@pytest.fixture
def env(tmp_path):
    return {"CELL__PROCESS__DB": str(tmp_path / "p.db"), "CELL__PROCESS__GOAL_TIMEOUT_S": "10",
            "CELL__PROCESS__SERVICE_TIMEOUT_S": "10", "CELL__PROCESS__VACUUM_WAIT_S": "0.3"}


TIP = schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref")
MID = schemas.JobPanel(panel="mid", nest="assembly_b", reference="tip_3x8")


def create(proc, *panels: schemas.JobPanel, order: str = "WO-1") -> schemas.JobReply:
    return proc.jobs_request(schemas.JobCreate(panels=list(panels), order=order, user="mes"))


def test_a_created_job_is_listed_started_by_id_and_completes(env) -> None:
    """create → created (records pending, in the store); start by id runs exactly its panels; then complete, with
    the machine's times; listing is newest first and filters by state."""
    proc, _ = make(env)
    reply = create(proc, TIP, MID)
    assert reply.ok, reply.reason
    job = reply.job
    assert job is not None and job.state == "created" and job.order == "WO-1" and job.created_by == "mes"
    assert job.started is None and job.ended is None and job.step_count == 2 * len(m.CYCLE) + 1
    assert [r.status for r in job.records] == ["pending", "pending"] and job.panels == [TIP, MID]
    other = create(proc, TIP, order="WO-2").job
    assert [j.id for j in proc.jobs_request(schemas.JobList()).jobs] == [other.id, job.id]
    assert [j.id for j in proc.jobs_request(schemas.JobList(state="created", limit=1)).jobs] == [other.id]
    assert proc.state_name == m.IDLE  # creating starts nothing

    assert cmd(proc, Cmd.START, job_id=job.id, user="op").accepted
    assert proc.job.id == job.id
    running = proc.jobs_request(schemas.JobGet(id=job.id)).job
    assert running.state == "active" and running.machine_state in m.STEP_STATES and running.started is not None
    until(proc, m.COMPLETE)
    done = proc.jobs_request(schemas.JobGet(id=job.id)).job
    assert done.state == "complete" and done.machine_state == "" and done.ended >= done.started
    assert done.step_index == done.step_count
    assert [r.status for r in done.records] == ["placed", "placed"]
    assert proc.jobs_request(schemas.JobGet(id=other.id)).job.state == "created"


def test_an_impossible_job_is_refused_at_creation_with_the_reason(env) -> None:
    """Unknown panel type, a nest that does not exist, a reference not placed before it: refused, nothing stored."""
    proc, _ = make(env)
    cases = [
        ([schemas.JobPanel(panel="door", nest="assembly_a")], "door"),
        ([schemas.JobPanel(panel="tip", nest="assembly_z")], "assembly_z"),
        ([schemas.JobPanel(panel="tip", nest="pickup")], "not an assembly nest"),
        ([MID, TIP], "tip_3x8"),  # mid aligned to tip's board, but tip comes after it
    ]
    for panels, words in cases:
        reply = create(proc, *panels)
        assert not reply.ok and reply.error == "invalid" and words in reply.reason, reply
    assert proc.jobs_request(schemas.JobList()).jobs == []
    missing = proc.jobs_request(schemas.JobGet(id="assembly-00000000"))
    assert not missing.ok and missing.error == "not_found"


def test_cancel_only_a_job_not_started(env) -> None:
    """A created job cancels (and can no longer start); the active job is refused with what to do instead."""
    proc, fake = make(env)
    a, b = create(proc, TIP).job, create(proc, TIP).job
    reply = proc.jobs_request(schemas.JobCancel(id=a.id, user="op"))
    assert reply.ok and reply.job.state == "cancelled" and reply.job.ended is not None
    r = cmd(proc, Cmd.START, job_id=a.id)
    assert not r.accepted and "cancelled" in r.reason
    fake.hang_steps = {"localize"}
    assert cmd(proc, Cmd.START, job_id=b.id).accepted
    until(proc, "localize")
    reply = proc.jobs_request(schemas.JobCancel(id=b.id))
    assert not reply.ok and reply.error == "conflict" and "abort" in reply.reason
    r = cmd(proc, Cmd.START, job_id=b.id)
    assert not r.accepted  # not in a state that starts
    assert cmd(proc, Cmd.ABORT).accepted
    fake.released.set()
    assert proc.jobs_request(schemas.JobGet(id=b.id)).job.state == "aborted"
    r = cmd(proc, Cmd.START, job_id=b.id)
    assert not r.accepted and "aborted" in r.reason
    r = cmd(proc, Cmd.START, job_id="nope")
    assert not r.accepted and "no job" in r.reason
    r = cmd(proc, Cmd.START, job_id=a.id, job="assembly")
    assert not r.accepted and "not both" in r.reason


def test_jobs_and_their_state_survive_a_restart(env) -> None:
    """The store keeps created jobs and the states of ended ones; a new process lists them the same."""
    proc, _ = make(env)
    kept = create(proc, TIP).job
    done = create(proc, TIP).job
    assert cmd(proc, Cmd.START, job_id=done.id).accepted
    until(proc, m.COMPLETE)
    before = proc.jobs_request(schemas.JobList()).jobs
    proc2, _ = make(env)
    assert proc2.jobs_request(schemas.JobList()).jobs == before
    assert {j.id: j.state for j in before} == {kept.id: "created", done.id: "complete"}


def test_a_start_replacing_a_stopped_job_leaves_it_aborted(env) -> None:
    """A job started with its panels (no create) is a job too; the stopped one before it ends aborted."""
    proc, fake = make(env)
    fake.hang_steps = {"localize"}
    assert cmd(proc, Cmd.START, job="assembly").accepted
    first = proc.job.id
    until(proc, "localize")
    assert cmd(proc, Cmd.ABORT).accepted
    fake.hang_steps = set()
    fake.released.set()
    assert cmd(proc, Cmd.START, panels=[TIP]).accepted
    until(proc, m.COMPLETE)
    states = {j.id: j.state for j in proc.jobs_request(schemas.JobList()).jobs}
    assert states == {first: "aborted", proc.job.id: "complete"}


def test_an_older_database_gains_the_job_columns(tmp_path) -> None:
    """A store written before jobs had a state opens with each job's state taken from its transitions."""
    db = tmp_path / "old.db"
    with sqlite3.connect(db) as c:
        c.executescript("""
            CREATE TABLE jobs (id TEXT PRIMARY KEY, name TEXT NOT NULL, spec TEXT NOT NULL, created REAL NOT NULL);
            CREATE TABLE transitions (seq INTEGER PRIMARY KEY AUTOINCREMENT, stamp REAL NOT NULL, job TEXT NOT NULL,
                source TEXT NOT NULL, trigger TEXT NOT NULL, target TEXT NOT NULL, step_index INTEGER NOT NULL,
                reason TEXT NOT NULL, user TEXT NOT NULL);
            CREATE TABLE current (id INTEGER PRIMARY KEY CHECK (id = 1), state TEXT NOT NULL, job TEXT NOT NULL,
                step_index INTEGER NOT NULL, mode TEXT NOT NULL, reason TEXT NOT NULL, updated REAL NOT NULL);
        """)
        for i, last in enumerate(("complete", "stopped", "held")):
            c.execute("INSERT INTO jobs VALUES (?, 'assembly', '{}', ?)", (f"j{i}", float(i)))
            c.execute("INSERT INTO transitions (stamp, job, source, trigger, target, step_index, reason, user) "
                      "VALUES (0, ?, 'x', 'y', ?, 0, '', '')", (f"j{i}", last))
        c.execute("INSERT INTO current VALUES (1, 'held', 'j2', 0, '', '', 0)")
    store = Store(db)
    assert {r.id: r.state for r in store.jobs()} == {"j0": "complete", "j1": "aborted", "j2": "active"}
    store.close()


# ---- the records ------------------------------------------------------------------------------------------------


def test_a_record_holds_times_forces_vacuum_and_interventions(env) -> None:
    """Each step's start and end in robot time, the settled pushes, the release's vacuum, and a pause and resume
    with who did it and when; the store's record and the published one agree."""
    proc, fake = make(env)
    fake.hang_steps = {"transport"}
    job = create(proc, TIP).job
    assert cmd(proc, Cmd.START, job_id=job.id).accepted
    until(proc, "transport")
    assert cmd(proc, Cmd.PAUSE, user="ann").accepted
    fake.hang_steps = set()
    fake.released.set()
    assert cmd(proc, Cmd.RESUME, user="ann").accepted
    until(proc, m.COMPLETE)
    rec = proc.jobs_request(schemas.JobGet(id=job.id)).job.records[0]
    assert set(rec.step_start) == set(rec.step_end) == set(m.CYCLE)
    for step in m.CYCLE:
        assert rec.step_end[step] >= rec.step_start[step]
    assert rec.step_start["transport"] <= rec.step_start["place"]
    assert {"contact", "grip", "place", "release"} <= set(rec.settled_force)
    assert rec.release_kpa and max(rec.release_kpa) < proc.pc.release_kpa
    assert [(e.kind, e.step, e.user) for e in rec.events] == [("pause", "transport", "ann"),
                                                              ("resume", "transport", "ann")]
    assert rec.events[0].wall <= rec.events[1].wall and rec.sim_truth is None  # the fake cell has no truth
    stored = proc.store.panel(job.id, 0)
    assert {k: v for k, v in stored.items() if k != "context"} == {
        k: v for k, v in msgspec.to_builtins(rec).items() if k not in ("job", "panel_index")}
    published = [p for p in proc.panel_updates if p.panel_index == 0][-1]
    assert published == rec


def test_a_fault_is_in_the_record_and_kept_with_it(env) -> None:
    """A fault while a panel is worked on is an event of its record, stored at once."""
    proc, fake = make(env)
    fake.panel_found = False
    job = create(proc, TIP).job
    assert cmd(proc, Cmd.START, job_id=job.id).accepted
    until(proc, m.FAULT)
    events = proc.store.panel(job.id, 0)["events"]
    assert [e["kind"] for e in events] == ["fault"] and events[0]["step"] == "localize" and events[0]["text"]


def test_killed_mid_panel_keeps_the_partial_record_and_completes_it(env) -> None:
    """A process abandoned in transport of the first panel: a new one on the same database has that panel's record
    as it was (the steps done, the grip's vacuum), says the restart in it, and completes it after resume."""
    proc, fake = make(env)
    fake.hang_steps = {"transport"}
    job = create(proc, TIP, MID).job
    assert cmd(proc, Cmd.START, job_id=job.id).accepted
    until(proc, "transport")
    proc.generation += 1  # 'killed': its worker never acts again, and nothing it does lands in the store
    proc.store = Killed()
    fake.released.set()

    proc2, _ = make(env)
    partial = proc2.jobs_request(schemas.JobGet(id=job.id)).job
    assert partial.state == "active" and partial.machine_state == m.HELD
    rec = partial.records[0]
    assert rec.status == "in progress" \
        and set(rec.step_times) == {"home", "localize", "approach", "contact", "grip", "lift"}
    assert rec.grip_kpa and rec.grip_attempts == 1 and "transport" not in rec.step_end
    assert [e.kind for e in rec.events] == ["restarted"]
    assert partial.records[1].status == "pending"
    proc2.after_restart()
    assert cmd(proc2, Cmd.RESUME).accepted
    until(proc2, m.COMPLETE)
    done = proc2.jobs_request(schemas.JobGet(id=job.id)).job
    assert done.state == "complete" and [r.status for r in done.records] == ["placed", "placed"]
    first = done.records[0]
    assert set(first.step_times) == set(m.CYCLE) and first.step_times["grip"] == rec.step_times["grip"]
    assert [e.kind for e in first.events] == ["restarted", "resume"]


class Killed:
    """The store of a killed process: whatever its zombie worker writes goes nowhere."""

    def __getattr__(self, name: str):
        return lambda *args, **kwargs: None


def test_carried_vacuum_keeps_each_pairs_lowest(env) -> None:
    """The watch's readings while carried: the record keeps the lowest of each pair."""
    proc, fake = make(env)
    fake.hang_steps = {"transport"}
    assert cmd(proc, Cmd.START, panels=[TIP]).accepted
    until(proc, "transport")
    for kpa in ([70.0, 66.0, 68.0], [69.0, 67.0, 61.5], [72.0, 72.0, 72.0]):
        proc.note_vacuum(kpa)
    assert proc.records[0]["carry_min_kpa"] == [69.0, 66.0, 61.5]
    fake.released.set()


def test_sim_truth_judges_a_placed_panel(env, monkeypatch) -> None:
    """With a truth sample at the release's end, the placed panel's record carries its true error, marked as truth;
    the function is the one the job benchmark uses."""
    cfg = config.load(environ=env)
    cell = cfg.cell()
    T_nest = cell.nest("assembly_a").T_world_nest.matrix()
    T_off = np.eye(4)
    T_off[:3, 3] = [0.0003, -0.0002, 0.0]
    p_n, q_n = matrix_to_pose(T_nest)
    p_p, q_p = matrix_to_pose(T_nest @ T_off)
    tool = schemas.Pose(parent="world", child="tool", p=[0.0] * 3, q=[1.0, 0.0, 0.0, 0.0])
    truth = schemas.SimTruth(stamp=0.0, q=[0.0] * 6, T_world_tool=tool,
                             nests=[schemas.Pose(parent="world", child="assembly_a", p=p_n.tolist(), q=q_n.tolist())],
                             panels=[schemas.Pose(parent="world", child="tip-1", p=p_p.tolist(), q=q_p.tolist())])
    got = sim_placement.placement(cell, truth, [TIP], 0)
    np.testing.assert_allclose(got.error_xy, [0.0003, -0.0002], atol=1e-9)
    assert abs(got.error_yaw) < 1e-9 and got.relative_to == -1

    monkeypatch.setattr(service, "TRUTH_FRESH_S", float("inf"))  # the fake cell's robot time is not the sample's
    proc, fake = make(env)
    proc.on_truth(truth)
    assert cmd(proc, Cmd.START, panels=[TIP]).accepted
    until(proc, m.COMPLETE)
    rec = proc.store.panel(proc.job.id, 0)
    assert rec["sim_truth"] is not None
    np.testing.assert_allclose(rec["sim_truth"]["error_xy"], [0.0003, -0.0002], atol=1e-9)
    assert json.dumps(rec)  # stored as JSON
