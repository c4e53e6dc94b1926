"""The declared state machine: its validation, its generated docs, and every transition taken by a Process."""

from __future__ import annotations

from pathlib import Path

import pytest

import schemas
from schemas import ProcessCommandKind as Cmd
from services.common import config
from services.process import machine as m
from services.process import tables
from services.process.service import Process
from services.process.store import Change, Snapshot, Store
from tests import cellkit
from tests.test_process_fakes import Q0, FakeCell

ROOT = Path(__file__).resolve().parents[1]
ROWS = sorted(m.TABLE.items())


def test_docs_are_current() -> None:
    """docs/process.md is what `python -m services.process.tables docs/process.md` writes now."""
    assert (ROOT / "docs/process.md").read_text() == tables.render(), \
        "run python -m services.process.tables docs/process.md"


def test_validation_catches_an_unreachable_state_and_a_dead_end() -> None:
    """A table without the way into teleop leaves it unreachable; one without a way out of stopped is refused."""
    no_teleop = {k: v for k, v in m.TABLE.items() if v != m.TELEOP}
    with pytest.raises(m.MachineError, match="unreachable.*teleop"):
        m.validate(no_teleop)
    stuck = {k: v for k, v in m.TABLE.items() if k[0] != m.STOPPED}
    with pytest.raises(m.MachineError, match="no way out.*stopped"):
        m.validate(stuck)
    with pytest.raises(m.MachineError, match="unknown target"):
        m.validate({**m.TABLE, ("idle", "start"): "nowhere"})
    with pytest.raises(m.MachineError, match="PackML"):
        m.validate(m.TABLE, {k: v for k, v in m.PACKML.items() if k != m.HELD})


def test_every_state_has_packml_and_every_step_can_stop() -> None:
    """The PackML table names every state; every step can be paused, aborted and faulted."""
    assert set(m.PACKML) == set(m.STATES)
    for s in m.STEP_STATES:
        assert {"pause", "abort", "teleop"} <= set(m.allowed(s))


@pytest.mark.parametrize("step", sorted(m.STEP_STATES))
def test_every_step_stops_pauses_faults_and_hands_over_as_an_operator_expects(step: str) -> None:
    """What each trigger means in every step, stated apart from the table: abort stops, a fault is a fault, pause,
    a single step's end and a restarted process all hold (nothing resumes by itself), teleop takes over, and a
    step that is done goes on to the next."""
    assert m.target(step, "abort") == m.STOPPED
    assert m.target(step, "fault") == m.FAULT
    for held in ("pause", "stepped", "restarted"):
        assert m.target(step, held) == m.HELD, held
    assert m.target(step, "teleop") == m.TELEOP
    assert m.target(step, "done") == m.NEXT
    for command in ("start", "reset", "clear", "resume"):
        assert (step, command) not in m.TABLE, f"{command} in {step}"  # a running step only stops, pauses or hands over


def test_a_job_starts_at_home_only_from_rest_and_nothing_resumes_a_fault_directly() -> None:
    """start only from idle, stopped or complete, always at home; a fault is cleared to held (then resumed) or
    stopped, never resumed as it stands; resume goes back into the interrupted step from held or teleop only."""
    assert {s for (s, t) in m.TABLE if t == "start"} == {m.IDLE, m.STOPPED, m.COMPLETE}
    assert {m.target(s, "start") for s in (m.IDLE, m.STOPPED, m.COMPLETE)} == {"home"}
    assert (m.FAULT, "resume") not in m.TABLE and m.target(m.FAULT, "clear") == m.HELD
    assert {s for (s, t) in m.TABLE if t == "resume"} == {m.HELD, m.TELEOP}


@pytest.mark.parametrize("state", m.STATES)
def test_commands_not_in_the_table_are_refused(state) -> None:
    """Every command the table does not list for a state raises Refused naming the state and the legal ones."""
    for c in m.COMMANDS:
        if (state, c) not in m.TABLE:
            with pytest.raises(m.Refused, match=f"not allowed in '{state}'"):
                m.target(state, c)


# ---- every transition, taken by a Process on a fake cell --------------------------------------


@pytest.fixture
def env(tmp_path):
    return {"CELL__PROCESS__DB": str(tmp_path / "p.db"), "CELL__PROCESS__GOAL_TIMEOUT_S": "30",
            "CELL__PROCESS__SERVICE_TIMEOUT_S": "30"}


def make(env) -> tuple[Process, FakeCell]:
    cfg = config.load(environ=env)
    fake = FakeCell(cfg)
    proc = Process(cfg, fake)
    fake.attach(proc)
    return proc, fake


def put_in(proc: Process, fake: FakeCell, state: str, index: int) -> None:
    """Make ``state`` at plan step ``index`` of an assembly job current (stored too), nothing running."""
    from services.process import jobs

    job = jobs.build("assembly", [], proc.pc, proc.cell)
    with proc.lock:
        proc.generation += 1
        proc.store.commit(Change(source="test", trigger="test", after=Snapshot(state, job.id, index, "auto", ""),
                                 new_job=(job.id, job.name, job.spec())))
        proc.job, proc.state_name, proc.step_index, proc.mode = job, state, index, "auto"
        proc.records = {i: proc._new_record(job, i) for i in range(len(job.panels))}
    for k in (index - 1, index):
        if k >= 0:
            proc.store.record_start(job.id, k, [k / 10] * 6)


def index_of(state: str) -> int:
    return m.CYCLE.index(state) if state in m.STEP_STATES else 3  # held/fault/... at 'contact'


@pytest.mark.parametrize("row", ROWS, ids=[f"{s}-{t}" for (s, t), _ in ROWS])
def test_process_takes_each_transition(env, row) -> None:
    """From each declared source state, the trigger leads the Process to the declared target (resolved from its job)."""
    (src, trig), dst = row
    proc, fake = make(env)
    fake.hang.set()  # nothing the step starts ever answers: the state stays where the transition put it
    try:
        index = index_of(src)
        if src == m.IDLE:
            pass
        elif src in (m.REWINDING,):
            put_in(proc, fake, m.HELD, index)
            assert proc.command(schemas.ProcessCommand(command=Cmd.REWIND)).accepted
            assert proc.state_name == m.REWINDING
            index = proc.step_index
        else:
            put_in(proc, fake, src, index)
        if trig in m.COMMANDS:
            reply = proc.command(schemas.ProcessCommand(command=Cmd(trig)))
            assert reply.accepted, reply.reason
        elif trig == m.FAULTED:
            proc.fault("injected")
        elif trig in (m.DONE, m.FINISHED, m.STEPPED):
            if trig == m.FINISHED:
                put_in(proc, fake, src, len(proc.plan) - 1)
                index = len(proc.plan) - 1
            if trig == m.STEPPED:
                proc.mode = "step"
            with proc.lock:
                proc._step_done(proc.plan[index], index)
        elif trig == m.ARRIVED:
            cellkit.wait_until(lambda: fake.count(schemas.MoveJoints) > 0, 5, what="rewind goal")
            goal = next(r for _, r in reversed(fake.requests) if isinstance(r, schemas.MoveJoints))
            proc.on_status(schemas.MotionStatus(stamp=0.0, goal_id=goal.goal_id, state="succeeded", mode="hold"))
            cellkit.wait_until(lambda: proc.state_name == m.HELD, 5, what="arrived")
        elif trig == m.RESTARTED:
            proc.generation += 1
            proc.store.close()
            proc, fake = make(env)
        if dst == m.NEXT:
            want = proc.plan[index + 1].name
        elif dst == m.RESUMED:
            want = proc.plan[proc.step_index].name
        else:
            want = dst
        assert proc.state_name == want
        assert proc.store.snapshot().state == want  # committed
    finally:
        fake.released.set()
        proc.generation += 1


def test_start_records_the_job_and_progress(env) -> None:
    """start builds the configured two-panel job: 23 steps named in the state, panel 0 of 2, 0 %."""
    proc, fake = make(env)
    fake.hang.set()
    try:
        assert proc.command(schemas.ProcessCommand(command=Cmd.START, job="assembly")).accepted
        st = proc.state()
        assert st.step_count == 23 and st.steps[:3] == ["home", "localize", "approach"] and st.steps[-1] == "home"
        assert st.panel_count == 2 and st.panel_index == 0 and st.percent == 0.0 and st.mode == "auto"
        assert Store(env["CELL__PROCESS__DB"]).job(st.job) is not None
    finally:
        fake.released.set()
        proc.generation += 1


def test_rewind_goes_to_the_step_start_then_the_previous(env) -> None:
    """Away from the step's start pose rewind goes there; at it, to the previous step's (index back by one)."""
    proc, fake = make(env)
    fake.hang.set()
    try:
        put_in(proc, fake, m.HELD, 6)  # transport; start poses of 5 and 6 recorded
        fake.q = list(Q0)
        fake.attach(proc)
        assert proc.command(schemas.ProcessCommand(command=Cmd.REWIND)).accepted
        cellkit.wait_until(lambda: fake.count(schemas.MoveJoints) == 1, 5, what="rewind goal")
        goal = [r for _, r in fake.requests if isinstance(r, schemas.MoveJoints)][-1]
        assert goal.target == [0.6] * 6 and proc.step_index == 6
        proc.command(schemas.ProcessCommand(command=Cmd.PAUSE))
        fake.q = [0.6] * 6
        fake.attach(proc)
        assert proc.command(schemas.ProcessCommand(command=Cmd.REWIND)).accepted
        cellkit.wait_until(lambda: fake.count(schemas.MoveJoints) == 2, 5, what="second rewind goal")
        goal = [r for _, r in fake.requests if isinstance(r, schemas.MoveJoints)][-1]
        assert goal.target == [0.5] * 6 and proc.step_index == 5
    finally:
        fake.released.set()
        proc.generation += 1


def test_rewind_does_not_cross_the_grip(env) -> None:
    """At the start of lift, rewinding to grip's start would undo the grip: refused, nothing changes."""
    proc, fake = make(env)
    put_in(proc, fake, m.HELD, 4)  # grip, started at [0.4]*6
    fake.q = [0.4] * 6
    fake.attach(proc)
    reply = proc.command(schemas.ProcessCommand(command=Cmd.REWIND))
    assert not reply.accepted and "grip" in reply.reason
    assert proc.state_name == m.HELD and proc.step_index == 4
