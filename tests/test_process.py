"""The skeleton process: its command table, its steps driven by motion goals, pause/resume and faults."""

from __future__ import annotations

import threading

import pytest

import schemas
from schemas import ProcessCommandKind as Cmd
from services.common import config
from services.common.bus import QueryTimeout
from services.process import jobs, machine
from services.process.service import PACKML, Process
from tests import cellkit


class FakeBus:
    """Answers motion goals like motion would (accepting them) and records them."""

    def __init__(self) -> None:
        self.goals: list[schemas.MoveJoints | schemas.Halt] = []
        self.arrived = threading.Condition()
        self.motion_up = True

    def query(self, key, request, reply_type, timeout):
        if not self.motion_up:
            raise QueryTimeout(f"no answer on {key}")
        with self.arrived:
            self.goals.append(request)
            self.arrived.notify_all()
        return schemas.GoalReply(accepted=True, goal_id=request.goal_id or "halt", duration=0.1)

    def next_move(self, after: int) -> schemas.MoveJoints:
        with self.arrived:
            ok = self.arrived.wait_for(lambda: any(isinstance(g, schemas.MoveJoints) for g in self.goals[after:]), 5)
            assert ok, "no motion goal sent"
            return next(g for g in self.goals[after:] if isinstance(g, schemas.MoveJoints))


@pytest.fixture
def proc(tmp_path):
    bus = FakeBus()
    env = {"CELL__PROCESS__GOAL_TIMEOUT_S": "2", "CELL__PROCESS__DB": str(tmp_path / "process.db")}
    p = Process(config.load(environ=env), bus)  # type: ignore[arg-type]
    p.fake = bus  # type: ignore[attr-defined]
    return p


def cmd(p: Process, kind: Cmd) -> schemas.CommandReply:
    return p.command(schemas.ProcessCommand(command=kind))


def finish(p: Process, goal: schemas.MoveJoints, state=schemas.GoalState.SUCCEEDED, reason="") -> None:
    p.on_status(schemas.MotionStatus(stamp=0.0, goal_id=goal.goal_id, state=state, mode="hold", reason=reason))


def test_tables_are_complete() -> None:
    """Every state a command leads from or to has a PackML name (the machine validates the rest on import)."""
    commands = {(s, t): d for (s, t), d in machine.TABLE.items() if t in machine.COMMANDS}
    states = {p for p, _ in commands} | {t for t in commands.values() if not t.startswith("<")}
    assert states <= set(PACKML)
    assert {"idle", "held", "fault", "stopped", "complete", "home", "approach"} <= set(PACKML)


def test_illegal_command_is_refused_with_the_legal_ones(proc) -> None:
    """resume in idle is refused; the reason names the state and what is allowed."""
    reply = cmd(proc, Cmd.RESUME)
    assert not reply.accepted and "idle" in reply.reason and "start" in reply.reason


def test_unknown_job_is_refused(proc) -> None:
    reply = proc.command(schemas.ProcessCommand(command=Cmd.START, job="nope"))
    assert not reply.accepted and "skeleton" in reply.reason


def test_job_runs_its_steps_to_complete(proc) -> None:
    """start sends each step's goal in turn; each success advances the step; the last one completes."""
    assert cmd(proc, Cmd.START).accepted
    n = 0
    for _step in jobs.SKELETON:
        goal = proc.fake.next_move(n)
        n = len(proc.fake.goals)
        finish(proc, goal)
    cellkit.wait_until(lambda: proc.state().state == "complete", 5, what="complete")
    assert proc.state().packml == "Complete"


def test_pause_holds_and_resume_replans_the_same_step(proc) -> None:
    """pause halts motion and keeps the step; resume sends that step's goal again."""
    cmd(proc, Cmd.START)
    first = proc.fake.next_move(0)
    finish(proc, first)
    second = proc.fake.next_move(1)
    n = len(proc.fake.goals)
    assert cmd(proc, Cmd.PAUSE).accepted
    assert isinstance(proc.fake.goals[-1], schemas.Halt)
    st = proc.state()
    assert st.state == "held" and st.packml == "Held" and st.step == "approach" and st.step_index == 1
    finish(proc, second, schemas.GoalState.ABORTED, "halted")  # the halt's effect: no fault
    assert proc.state().state == "held"
    assert cmd(proc, Cmd.RESUME).accepted
    again = proc.fake.next_move(n + 1)
    assert again.target == second.target and again.goal_id != second.goal_id


def test_motion_failure_faults_and_keeps_the_step(proc) -> None:
    """A failed goal puts the process in fault with the reason; clear leads to held at the same step."""
    cmd(proc, Cmd.START)
    goal = proc.fake.next_move(0)
    finish(proc, goal, schemas.GoalState.FAILED, "did not settle")
    cellkit.wait_until(lambda: proc.state().state == "fault", 5, what="fault")
    st = proc.state()
    assert "did not settle" in st.reason and st.step_index == 0
    assert cmd(proc, Cmd.CLEAR).accepted and proc.state().state == "held"


def test_lost_service_faults(proc) -> None:
    """Losing motion's liveliness while running is a fault naming it."""
    cmd(proc, Cmd.START)
    proc.fake.next_move(0)
    proc.on_alive("motion", False)
    assert proc.state().state == "fault" and "motion" in proc.state().reason


def test_goal_deadline_faults(proc) -> None:
    """A goal whose result never comes faults when its deadline passes."""
    cmd(proc, Cmd.START)
    proc.fake.next_move(0)
    cellkit.wait_until(lambda: proc.state().state == "fault", 10, what="deadline fault")
    assert "deadline" in proc.state().reason


def test_unreachable_motion_faults(proc) -> None:
    """If motion does not answer the goal query, the step faults with the bus error."""
    proc.fake.motion_up = False
    cmd(proc, Cmd.START)
    cellkit.wait_until(lambda: proc.state().state == "fault", 5, what="fault")
    assert "motion did not take the goal" in proc.state().reason
