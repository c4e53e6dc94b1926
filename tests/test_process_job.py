"""The assembly job on a fake cell: all steps in order, step mode, faults injected, kill and restart at every step."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import schemas
from schemas import ProcessCommandKind as Cmd
from services.common import config
from services.process import machine as m
from services.process import steps
from services.process.service import Process
from tests import cellkit
from tests.test_process_fakes import FakeCell

ROOT = Path(__file__).resolve().parents[1]
CYCLE_STEPS = list(m.CYCLE)


@pytest.fixture
def env(tmp_path):
    return {"CELL__PROCESS__DB": str(tmp_path / "p.db"), "CELL__PROCESS__GOAL_TIMEOUT_S": "10",
            "CELL__PROCESS__SERVICE_TIMEOUT_S": "10", "CELL__PROCESS__VACUUM_WAIT_S": "0.3"}


def make(env) -> tuple[Process, FakeCell]:
    cfg = config.load(environ=env)
    fake = FakeCell(cfg)
    proc = Process(cfg, fake)
    fake.attach(proc)
    return proc, fake


def cmd(proc: Process, kind: Cmd, **kw) -> schemas.CommandReply:
    return proc.command(schemas.ProcessCommand(command=kind, **kw))


def until(proc: Process, state: str, what: str = "") -> None:
    cellkit.wait_until(lambda: proc.state_name == state, 20,
                       what=what or f"state {state} (now {proc.state_name}: {proc.reason})")


def test_a_job_on_a_cell_with_no_identified_gripper_is_refused_at_start(env) -> None:
    """A fresh cell (ft has no identified load of the empty gripper) refuses to start a job that handles panels, with
    what to do, and stays idle: not a fault at approach. A job without panels starts; once the load is identified
    the assembly job starts."""
    proc, fake = make(env)
    fake.loads = set()
    reply = cmd(proc, Cmd.START, job="assembly")
    assert not reply.accepted and proc.state_name == m.IDLE
    assert "no identified load 'gripper'" in reply.reason and "Identify it first" in reply.reason, reply.reason
    asked = [r for _, r in fake.requests if isinstance(r, schemas.PayloadSelect)]
    assert asked == [schemas.PayloadSelect(payload="gripper", select=False)]  # asked only: nothing selected, no tare
    assert not any(isinstance(r, (schemas.MoveJoints, schemas.MoveTool)) for _, r in fake.requests)
    assert cmd(proc, Cmd.START, job="skeleton").accepted
    until(proc, m.COMPLETE)
    fake.loads = {"gripper"}
    assert cmd(proc, Cmd.START, job="assembly").accepted
    until(proc, m.COMPLETE)


def test_two_panel_job_runs_every_step_to_complete(env) -> None:
    """start runs both panels' cycles in order on the fake cell; panel records say placed, with step times."""
    proc, fake = make(env)
    seen: list[str] = []
    orig = proc._commit

    def spy(trigger, target, **kw):
        seen.append(target)
        orig(trigger, target, **kw)

    proc._commit = spy  # type: ignore[method-assign]
    assert cmd(proc, Cmd.START, job="assembly").accepted
    until(proc, m.COMPLETE)
    assert seen == list(m.CYCLE) * 2 + ["home", "complete"]
    st = proc.state()
    assert st.packml == "Complete" and st.percent == 100.0
    for i in (0, 1):
        rec = proc.store.panel(st.job, i)
        assert rec is not None and rec["status"] == "placed"
        assert set(rec["step_times"]) == set(m.CYCLE) and rec["grip_attempts"] == 1
        assert "taught from the cell's geometry" in rec["note"]  # the fake vision has no taught pair at first
        assert rec["placement_error"] == fake.pbvs_error and len(rec["rotation_error"]) == 3
    assert fake.scene == [f"panel-{st.job}-0", f"panel-{st.job}-1"] and fake.attached == ""
    servos = [r for _, r in fake.requests if isinstance(r, schemas.Servo)]
    place = ["compliance", "pbvs"]  # contact, grip, place, release; twice
    assert [s.sources for s in servos] == [["compliance"], ["compliance"], place, ["compliance"]] * 2
    assert [s.timeout_s for s in servos if "pbvs" in s.sources] == [steps.PBVS_SERVO_TIMEOUT_S] * 2
    tracks = [r for _, r in fake.requests if isinstance(r, schemas.PbvsTrack) and r.moving]
    assert {(t.moving, t.reference) for t in tracks} == {("tip_4x4", "nest_a_ref"), ("mid_4x4", "tip_3x8")}
    assert all(t.gain == proc.pc.pbvs_gain and t.axes == [True, True, False, False, False, True] for t in tracks)
    assert len(proc.panel_updates) > 0 and all(isinstance(p, schemas.PanelRecord) for p in proc.panel_updates)


def test_pbvs_pairs_are_taught_from_the_nominal_geometry(env) -> None:
    """Without a taught pair the place step teaches T_ref_moving = inv(T_world_ref) · T_world_moving: the panel in
    its nest; panel 2's reference is panel 1's 3x8 with panel 1 nominally in its own nest."""
    proc, fake = make(env)
    assert cmd(proc, Cmd.START, job="assembly").accepted
    until(proc, m.COMPLETE)
    cell = fake.cell

    def board(carrier_nest: str, carrier, name: str) -> np.ndarray:
        spec = next(b for b in carrier.boards if b.name == name)
        return cell.nest(carrier_nest).T_world_nest.matrix() @ spec.T_carrier_board.matrix()

    want = {
        ("tip_4x4", "nest_a_ref"): np.linalg.inv(board("assembly_a", cell.nest("assembly_a"), "nest_a_ref"))
        @ board("assembly_a", cell.panel("tip"), "tip_4x4"),
        ("mid_4x4", "tip_3x8"): np.linalg.inv(board("assembly_a", cell.panel("tip"), "tip_3x8"))
        @ board("assembly_b", cell.panel("mid"), "mid_4x4"),
    }
    assert set(fake.taught) == set(want)
    for (moving, ref), T in want.items():
        pose = fake.taught[(moving, ref)]
        assert (pose.parent, pose.child) == (ref, moving)
        np.testing.assert_allclose(steps.pose_matrix(pose), T, atol=1e-9)


def test_place_waits_until_pbvs_aligns(env) -> None:
    """Seated is not enough: with the PBVS error above process.pbvs_tolerance_m the place step does not end (its
    deadline faults it there)."""
    proc, fake = make({**env, "CELL__PROCESS__STEP_DEADLINES_S": '{"place": 1.5}'})
    fake.pbvs_error = [0.004, 0.0, 0.0]
    assert cmd(proc, Cmd.START, job="assembly").accepted
    until(proc, m.FAULT)
    assert proc.state().step == "place" and "deadline" in proc.reason, proc.reason
    assert proc.store.panel(proc.state().job, 0)["status"] != "placed"
    assert len(proc.panel_updates) > 0 and all(isinstance(p, schemas.PanelRecord) for p in proc.panel_updates)


def test_place_fails_when_the_gripper_camera_is_lost(env) -> None:
    """No new PBVS frame for PBVS_STALE_S while placing: the step fails saying so (not at its deadline), the panel is
    not placed."""
    proc, fake = make(env)
    fake.pbvs_error = [0.004, 0.0, 0.0]  # not aligned yet when the camera goes
    assert cmd(proc, Cmd.START, job="assembly").accepted
    cellkit.wait_until(lambda: proc.state_name == "place", 20, what="place")
    fake.camera_lost = True
    until(proc, m.FAULT)
    assert proc.state().step == "place" and "no new valid frame" in proc.reason and "not aligned" in proc.reason
    assert proc.store.panel(proc.state().job, 0)["status"] != "placed"


def test_step_mode_holds_after_each_step(env) -> None:
    """step runs one step and holds at the next; step again runs that one."""
    proc, fake = make(env)
    assert cmd(proc, Cmd.STEP, job="assembly").accepted
    until(proc, m.HELD)
    assert proc.step_index == 1 and proc.state().step == "localize"
    assert cmd(proc, Cmd.STEP).accepted
    until(proc, m.HELD)
    assert proc.step_index == 2
    assert cmd(proc, Cmd.RESUME).accepted  # and back to autonomous
    until(proc, m.COMPLETE)


def test_teleop_and_back_to_automatic(env) -> None:
    """teleop sends a Jog goal (PackML Suspended); resume re-plans the interrupted step and goes on."""
    proc, fake = make(env)
    fake.hang_steps = {"transport"}
    assert cmd(proc, Cmd.START, job="assembly").accepted
    until(proc, "transport")
    assert cmd(proc, Cmd.TELEOP).accepted
    assert proc.state().packml == "Suspended"
    cellkit.wait_until(lambda: fake.count(schemas.Jog) == 1, 5, what="jog goal")
    fake.hang_steps = set()
    fake.released.set()
    assert cmd(proc, Cmd.RESUME).accepted and proc.state_name == "transport"
    until(proc, m.COMPLETE)


def test_illegal_unknown_and_malformed_commands_change_nothing(env) -> None:
    """resume in idle, an unknown job, a bad panel and undecodable bytes are refused with a reason;
    nothing is stored."""
    proc, _ = make(env)
    before = proc.store.transitions()
    r = cmd(proc, Cmd.RESUME)
    assert not r.accepted and "idle" in r.reason and "start" in r.reason
    r = cmd(proc, Cmd.START, job="nope")
    assert not r.accepted and "unknown job" in r.reason
    r = cmd(proc, Cmd.START, panels=[schemas.JobPanel(panel="tip", nest="pickup")])
    assert not r.accepted and "not an assembly nest" in r.reason
    r = cmd(proc, Cmd.START, panels=[schemas.JobPanel(panel="tip", nest="assembly_a", reference="nope")])
    assert not r.accepted and "reference" in r.reason
    r = proc.command_bytes(b"\x81\xa7command\xa4jump")
    assert not r.accepted and "malformed" in r.reason
    r = proc.command_bytes(b"not msgpack")
    assert not r.accepted and "malformed" in r.reason
    assert proc.state_name == m.IDLE and proc.store.transitions() == before


# ---- faults -----------------------------------------------------------------------------------


def test_panel_not_found_faults_at_localize(env) -> None:
    proc, fake = make(env)
    fake.panel_found = False
    cmd(proc, Cmd.START, job="assembly")
    until(proc, m.FAULT)
    assert proc.state().step == "localize" and "not found" in proc.reason
    rec = proc.store.panel(proc.job.id, 0)
    assert rec["status"] == "failed" and "not found" in rec["note"]


def test_a_panel_localised_with_low_confidence_is_not_grasped(env) -> None:
    """Vision finds the panel but with a confidence under process.localise_min_confidence: the job faults at localize
    saying so, before any move towards the panel."""
    proc, fake = make(env)
    fake.localise_confidence = 0.1
    cmd(proc, Cmd.START, job="assembly")
    until(proc, m.FAULT)
    assert proc.state().step == "localize" and "confidence 0.10, below 0.20: not grasped" in proc.reason, proc.reason
    assert "only one board seen" in proc.reason
    rec = proc.store.panel(proc.job.id, 0)
    assert rec["status"] == "failed" and "T_world_grasp" not in rec.get("context", {})  # nothing to grasp by


def test_grip_retries_once_then_faults(env) -> None:
    """No vacuum: two attempts (vacuum cycled), then a grip fault keeping the step."""
    proc, fake = make(env)
    fake.vacuum_rises = False
    cmd(proc, Cmd.START, job="assembly")
    until(proc, m.FAULT)
    assert proc.state().step == "grip" and "grip failed" in proc.reason and "2 attempts" in proc.reason
    writes = [r.value for _, r in fake.requests if isinstance(r, schemas.IoRequest) and r.op == "write"]
    assert writes == [1.0, 0.0, 1.0, 0.0]
    assert cmd(proc, Cmd.CLEAR).accepted and proc.state_name == m.HELD and proc.state().step == "grip"
    fake.vacuum_rises = True
    assert cmd(proc, Cmd.RESUME).accepted
    until(proc, m.COMPLETE)


def test_grip_retries_pressing_harder(env) -> None:
    """Cups that do not seal at the contact force (a tilted panel): the second attempt presses with the retry force,
    seals, and the job goes on; the record says two attempts and why."""
    proc, fake = make(env)
    fake.seal_force = proc.pc.grip_retry_force_n
    cmd(proc, Cmd.START, job="assembly",
        panels=[schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref")])
    until(proc, m.COMPLETE)
    sets = [r.force_after for _, r in fake.requests if isinstance(r, schemas.ComplianceSet) and r.enabled]
    # contact, grip 1, 2
    assert sets[:3] == [proc.pc.contact_force_n, proc.pc.contact_force_n, proc.pc.grip_retry_force_n]
    rec = proc.store.panel(proc.state().job, 0)
    assert rec["grip_attempts"] == 2 and f"attempt 1 at {proc.pc.contact_force_n:.0f} N" in rec["note"]


def held_before(proc: Process, step: str) -> None:
    """A one-panel job in step mode, stepped until it is held before ``step``."""
    one = [schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref")]
    assert cmd(proc, Cmd.STEP, job="assembly", panels=one).accepted
    until(proc, m.HELD)
    while proc.state().step != step:
        assert cmd(proc, Cmd.STEP).accepted
        cellkit.wait_until(lambda: proc.state_name == m.HELD and proc.state().reason.startswith("step mode"), 20,
                           what="held")


def test_grip_holds_still_while_the_vacuum_rises(env) -> None:
    """The law is off before the vacuum goes on: the moment the panel hangs on the cups moves nothing."""
    proc, fake = make(env)
    cmd(proc, Cmd.START, job="assembly",
        panels=[schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref")])
    until(proc, m.COMPLETE)
    reqs = [r for _, r in fake.requests]
    on = next(i for i, r in enumerate(reqs) if isinstance(r, schemas.IoRequest) and r.op == "write" and r.value == 1.0)
    last_set = max(i for i, r in enumerate(reqs[:on]) if isinstance(r, schemas.ComplianceSet))
    assert not reqs[last_set].enabled  # the grip's press, then off, then the vacuum


def test_grip_re_run_with_the_vacuum_holding(env) -> None:
    """A grip re-run with the vacuum holding the panel already (the cell stopped after the vacuum rose): no press
    again, no vacuum cycled; the lift takes the panel and the job completes."""
    proc, fake = make(env)
    held_before(proc, "grip")
    fake.vacuum_on = True  # it went on before the stop
    n = len(fake.requests)
    assert cmd(proc, Cmd.RESUME).accepted
    until(proc, m.COMPLETE)
    after = [r for _, r in fake.requests[n:]]
    attach = next(i for i, r in enumerate(after) if isinstance(r, schemas.SceneUpdate) and r.attach == "tip")
    assert not any(isinstance(r, schemas.ComplianceSet) and r.enabled for r in after[:attach])
    assert not any(isinstance(r, schemas.IoRequest) and r.op == "write" for r in after[:attach])
    rec = proc.store.panel(proc.state().job, 0)
    assert rec["status"] == "placed" and "holds the panel already" in rec["note"]


def test_grip_re_run_after_a_partial_seal(env) -> None:
    """A grip re-run with the vacuum on but short of its seal (the cell stopped while it rose): the vacuum goes off
    first, then the cups are pressed and the vacuum switched on again."""
    proc, fake = make(env)
    held_before(proc, "grip")
    fake.vacuum_on, fake.partial_kpa = True, 30.0  # on before the stop, some pairs short of their seal
    n = len(fake.requests)
    assert cmd(proc, Cmd.RESUME).accepted
    until(proc, m.COMPLETE)
    after = [r for _, r in fake.requests[n:]]
    writes = [(i, r.value) for i, r in enumerate(after) if isinstance(r, schemas.IoRequest) and r.op == "write"]
    assert [v for _, v in writes[:2]] == [0.0, 1.0]
    # pressed between
    assert any(isinstance(r, schemas.ComplianceSet) and r.enabled for r in after[writes[0][0]:writes[1][0]])


def test_a_press_waits_for_its_own_law_to_settle(env) -> None:
    """The law before's settled state still in flight as a press starts does not end it: the release's vacuum goes
    off only once the ease to its light touch has settled (and the grip's only after its own press)."""
    proc, fake = make(env)
    fake.stale_compliance = True
    cmd(proc, Cmd.START, job="assembly",
        panels=[schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref")])
    until(proc, m.COMPLETE)
    off = next(t for t, v in reversed(fake.vacuum_writes) if v == 0.0)
    eased = next(t for t, f in fake.settled_at if f == proc.pc.release_force_n)
    assert off >= eased


def test_release_re_run_after_the_vacuum_went_off(env) -> None:
    """A release re-run with the vacuum already off (the cell stopped between the vacuum off and the step's end):
    it does not press for the held panel's set point again; the empty gripper's load goes back in, the cups settle
    on the light touch, and the job completes with the panel placed."""
    proc, fake = make(env)
    held_before(proc, "release")
    fake.vacuum_on = False  # it went off before the stop
    n = len(fake.requests)
    assert cmd(proc, Cmd.RESUME).accepted
    until(proc, m.COMPLETE)
    after = [r for _, r in fake.requests[n:]]
    assert not any(isinstance(r, schemas.IoRequest) and r.op == "write" for r in after)  # the vacuum is not touched
    payloads = [r.payload for r in after if isinstance(r, schemas.PayloadSelect)]
    assert payloads[0] == proc.pc.payload_gripper
    sets = [r.force_after for r in after if isinstance(r, schemas.ComplianceSet) and r.enabled]
    assert sets == [proc.pc.release_force_n]
    rec = proc.store.panel(proc.state().job, 0)
    assert rec["status"] == "placed" and "vacuum is off already" in rec["note"]


def test_release_not_checked_faults(env) -> None:
    proc, fake = make(env)
    fake.vacuum_falls = False
    cmd(proc, Cmd.START, job="assembly")
    until(proc, m.FAULT)
    assert proc.state().step == "release" and "release failed" in proc.reason


def test_protective_stop_faults_and_halts(env) -> None:
    """A protective stop during contact faults with its reason and sends Halt; step and start pose kept."""
    proc, fake = make(env)
    fake.hang_steps = {"contact"}
    cmd(proc, Cmd.START, job="assembly")
    until(proc, "contact")
    halts = fake.count(schemas.Halt)
    proc.on_stop(schemas.ProtectiveStop(stamp=0.0, source="ft", kind="force", reason="fz 612 N > 450 N in contact",
                                        axis="fz", value=612.0, limit=450.0))
    assert proc.state_name == m.FAULT and "612" in proc.reason and proc.state().step == "contact"
    assert fake.count(schemas.Halt) == halts + 1
    assert proc.store.start_pose(proc.job.id, 3) is not None
    fake.released.set()


def test_needed_service_lost_faults(env) -> None:
    """Losing vision during an assembly job faults naming it; losing the api does not."""
    proc, fake = make(env)
    fake.hang_steps = {"localize"}
    cmd(proc, Cmd.START, job="assembly")
    until(proc, "localize")
    proc.on_alive("api", False)
    assert proc.state_name == "localize"
    proc.on_alive("vision", False)
    assert proc.state_name == m.FAULT and "vision" in proc.reason
    fake.released.set()


def test_step_deadline_faults(env) -> None:
    """A step that outlives its deadline (compliance never settles) faults saying so."""
    env = env | {"CELL__PROCESS__STEP_DEADLINES_S": '{"contact": 0.5}'}
    proc, fake = make(env)
    fake.proc = None  # nobody reports compliance: contact waits
    proc.on_joints(schemas.JointState(stamp=0.0, seq=0, position=fake.q, velocity=[0.0] * 6))
    orig = fake.query

    def query(key, request, reply_type, timeout):
        if isinstance(request, schemas.ComplianceSet):
            return schemas.ComplianceReply(accepted=True)
        if isinstance(request, (schemas.MoveJoints, schemas.MoveTool)):
            fake.proc = proc
        return orig(key, request, reply_type, timeout)

    fake.query = query  # type: ignore[method-assign]
    cmd(proc, Cmd.START, job="assembly")
    until(proc, m.FAULT)
    assert proc.state().step == "contact" and "deadline" in proc.reason


def test_motion_failure_faults(env) -> None:
    proc, fake = make(env)
    fake.goal_outcome = schemas.GoalState.FAILED
    cmd(proc, Cmd.START, job="assembly")
    until(proc, m.FAULT)
    assert proc.state().step == "home" and "injected" in proc.reason


# ---- kill and restart at every step ---------------------------------------------------------------


@pytest.mark.parametrize("step", CYCLE_STEPS)
def test_killed_in_a_step_comes_back_held_there_and_finishes(env, step) -> None:
    """A process that never gets past ``step`` of the first panel is abandoned; a new one on the same database comes
    back held at that step of that job (Halt sent), and resume finishes the job."""
    proc, fake = make(env)
    fake.hang_steps = {step}
    cmd(proc, Cmd.START, job="assembly")
    index = m.CYCLE.index(step) if step != "home" else 0
    until(proc, step)
    job, at = proc.job.id, proc.step_index
    assert at == index
    proc.generation += 1  # 'killed': its worker never acts again; nothing is written on the way out
    fake.released.set()

    proc2, fake2 = make(env)
    st = proc2.state()
    assert st.state == m.HELD and st.job == job and st.step_index == at and st.step == step
    assert "restarted" in st.reason
    proc2.after_restart()
    assert fake2.count(schemas.Halt) == 1
    assert cmd(proc2, Cmd.RESUME).accepted and proc2.state_name == step
    until(proc2, m.COMPLETE)
    assert proc2.store.panel(job, 0)["status"] == "placed"


CHILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {root!r})
    from services.common import config
    from services.process.service import Process
    import schemas
    from tests.test_process_fakes import FakeCell
    cfg = config.load(environ={env!r})
    fake = FakeCell(cfg)
    fake.hang_steps = {{{step!r}}}
    proc = Process(cfg, fake)
    fake.attach(proc)
    proc.command(schemas.ProcessCommand(command=schemas.ProcessCommandKind.START, job="assembly"))
    time.sleep(600)
""")


@pytest.mark.parametrize("step", ["grip", "transport"])
def test_sigkill_loses_nothing(env, step, tmp_path) -> None:
    """A process service SIGKILLed mid-job (a real kill: a child process) comes back held at the step it was in,
    with every transition it had committed."""
    code = CHILD.format(root=str(ROOT), env=env, step=step)
    child = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    db = env["CELL__PROCESS__DB"]

    def state() -> str:
        try:
            with sqlite3.connect(db) as c:
                row = c.execute("SELECT state FROM current").fetchone()
                return row[0] if row else ""
        except sqlite3.Error:
            return ""

    try:
        cellkit.wait_until(lambda: state() == step or child.poll() is not None, 60, what=f"child in {step}")
        assert child.poll() is None, "the child process ended by itself"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    proc, _ = make(env)
    st = proc.state()
    assert st.state == m.HELD and st.step == step
    trail = [t["target"] for t in proc.store.transitions(st.job)]
    i = m.CYCLE.index(step)
    assert trail == list(m.CYCLE[: i + 1]) + [m.HELD]
    rec = proc.store.panel(st.job, 0)  # the panel's record as its last finished step left it, and the restart in it
    assert rec["status"] == "in progress" and set(rec["step_times"]) == set(m.CYCLE[:i])
    assert [e["kind"] for e in rec["events"]] == ["restarted"]
    if step == "transport":
        assert rec["grip_kpa"] and rec["settled_force"]["grip"] > 0


def test_home_between_panels_is_skipped_when_out_of_the_overhead_view(env, monkeypatch) -> None:
    """The second panel's home step moves nowhere when the robot is already out of the overhead camera's footprint
    (retreated over an assembly nest), and it goes home when it is over it (the first panel's home always does)."""
    proc, fake = make(env)
    cell = proc.cell
    over_a = np.radians([122.2, 34.7, -13.0, 0.0, 68.2, -57.8])  # retreated over assembly nest A
    fake.q = over_a.tolist()
    fake._joints()
    ctx = steps.Context(proc, proc.generation, steps.PlanStep("home", panel=1), 11)
    assert steps.out_of_overhead_view(ctx)
    fake.q = cell.joint_pose("above_pickup").tolist()
    fake._joints()
    assert not steps.out_of_overhead_view(ctx)
    # a two-panel job out of view throughout: the second panel's home moves nowhere, the job's last home goes home
    monkeypatch.setattr(steps, "out_of_overhead_view", lambda ctx: True)
    assert cmd(proc, Cmd.START, job="assembly").accepted
    until(proc, m.COMPLETE)
    homes = [r for _, r in fake.requests if isinstance(r, schemas.MoveJoints)
             and np.allclose(r.target, cell.joint_pose("home"))]
    assert len(homes) == 2  # the first panel's (panel 0 always goes home) and the job's last
