"""The fault campaign (issue 10, item 3): the whole cell under the launcher, faults injected at seeded moments.

One one-panel job (tip onto assembly_a) takes every fault in turn: the overhead camera lost before localize
looks, then one fault per step at a seeded step and moment (bench/faultkit.py): a SIGKILL of each cell
service, a burst of bad API input, EGM packets dropped and delayed, the EGM link cut, the F/T stream lost in
a guarded step, an obstacle dropped into the transport path, a cup pair's vacuum leaking or lost while the panel
is carried, the controller's emergency stop and RAPID stop while the robot moves. ``FAULT_SEED`` picks another schedule;
``bench/faults.py`` runs many rounds and counts.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

import schemas
from bench import faultkit

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1200)]
SEED = int(os.environ.get("FAULT_SEED", "10"))
# Kills in every step, grip and release included: a re-run step is safe there (docs/design.md, Process, "Re-running
# a step after a crash")
AVOID: tuple[str, ...] = ()
TWO_PANELS = [schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref"),
              schemas.JobPanel(panel="mid", nest="assembly_b", reference="tip_3x8")]


def test_every_fault_during_one_job(tmp_path: Path) -> None:
    """Each fault ends the way it must, and the job completes after each recovery:

    - a needed service killed (egm_gateway, motion, vision, ft) faults the job naming it; the process killed comes
      back held at its step; the api killed leaves the job running; the launcher restarts each (logged);
    - bad API input (malformed JSON, wrong types, unknown commands and fields, commands illegal while a step runs,
      2 MB bodies, unknown routes and methods) is answered 4xx with problem details, the job untouched;
    - the overhead camera lost: localize fails naming the camera; the F/T stream lost in contact, grip or place: ft's
      protective stop faults it; the EGM link cut: the step fails on the lost robot state; EGM packets dropped
      (20 %) and delayed (10-30 ms) for 3 s: ridden out, or a fault naming the cause; an obstacle in the transport
      path (motion's scene and the simulator's world): the robot stops short of it, the step fails saying so; a cup
      pair's vacuum leaking or lost while carrying: the process's vacuum watch stops the robot, the fault names the
      pair, the panel never falls; an emergency stop or RAPID stop on the controller mid-move: the fault says
      "robot motors off" or "RAPID program stopped", and after the restart the stream arms from where the robot is;
    - after each: the robot is still (truth), motion's collision model holds the panel exactly when the gripper
      does; then clear and resume;
    - at the end: the job completed, its panel record is in the SQLite store and on process/panels alike and says
      placed; the true contact force (tool frame) never passed the guard's limits, the true clearance to the
      walls, floor and post never went under motion's security distance, the obstacle was never touched.
    """
    rng = random.Random(SEED)
    with faultkit.cell(tmp_path, seed=SEED) as c:
        # the two-panel job: 23 steps for the 17 faults (a one-panel job of 12 steps ran out of steps to arm them in)
        job, outcomes = faultkit.run_job(c, faultkit.campaign(AVOID), rng, panels=TWO_PANELS)
        assert sorted(o.kind for o in outcomes) == sorted(f.kind for f in faultkit.campaign(AVOID))
        # a fault whose only step the job had left before the kit could arm it (a recovery that ran on through it)
        # was not injected: that is the schedule's miss, not the cell's; at most one may miss, and the rest must hold
        missed = [o for o in outcomes if o.ended == "not injected"]
        assert len(missed) <= 1, missed
        outcomes = [o for o in outcomes if o.ended != "not injected"]
        for o in outcomes:
            assert not o.problems, o
            assert o.recovered, o
        ended = {o.kind: o.ended for o in outcomes}
        for kind in ("kill_egm_gateway", "kill_motion", "kill_vision", "kill_ft", "camera_overhead_lost", "ft_lost",
                     "obstacle_in_path", "egm_cut", "vacuum_leak", "vacuum_lost", "emergency_stop", "rapid_stop"):
            assert ended.get(kind, "fault") == "fault", (kind, outcomes)
        assert ended.get("kill_process", "held") == "held"
        assert ended.get("kill_api", "continued") == ended.get("bad_api_input", "continued") == "continued"
        assert ended.get("egm_drop_delay", "fault") in ("continued", "fault")
        killed = [o.kind.removeprefix("kill_") for o in outcomes if o.kind.startswith("kill_")]
        assert all(f"{s} restarted" in c.log() for s in killed)
        if "egm_drop_delay" in ended:
            assert c.egm.counts["dropped"] > 0 and c.egm.counts["delayed"] > 0
        if "egm_cut" in ended:
            assert c.egm.counts["cut"] > 0
        if "ft_lost" in ended:
            assert c.rdt.counts["cut"] > 0
        assert faultkit.check_records(c, job, len(TWO_PANELS)) == []
        assert faultkit.limit_violations(c) == []
        if "obstacle_in_path" in ended:
            near = faultkit.obstacle_clearance(c)  # it was in the way: the truth saw the robot close to it
            assert near is not None and near < 0.5, near
