"""Planning in a process of its own: the same answers as in motion's process, never on the loop's interpreter,
and a planner that dies is replaced with the scene it had."""

from __future__ import annotations

import os

import numpy as np
import pytest

import schemas
from services.common import config
from services.common.frames import matrix_to_pose
from services.common.transport import default_transport
from services.motion.planner import PlanningError
from services.motion.planning import Planning, PlanningProcess

CFG = config.load(environ={})
CELL = CFG.cell()
Q0 = CELL.joint_pose("above_pickup")


def _request() -> schemas.PlanRequest:
    wps = default_transport(CELL, CELL.kinematics.fk(Q0, "tool"), "assembly_a", "tip")
    poses = []
    for T in wps:
        p, q = matrix_to_pose(T)
        poses.append(schemas.Pose(parent="world", child="tool", p=list(p), q=list(q)))
    return schemas.PlanRequest(waypoints=poses)


def _attach() -> schemas.SceneUpdate:
    p, q = matrix_to_pose(np.linalg.inv(CELL.panel("tip").T_panel_grasp.matrix()))
    return schemas.SceneUpdate(attach="tip",
                               T_tool_panel=schemas.Pose(parent="tool", child="panel", p=list(p), q=list(q)))


@pytest.fixture(scope="module")
def process():
    proc = PlanningProcess(CFG)
    yield proc
    proc.close()


def test_a_plan_runs_in_another_process_and_matches_the_local_one(process: PlanningProcess) -> None:
    """The planner's process is not the caller's, and its plan (path, timing, shaping) is the one planned locally."""
    assert process.pid is not None and process.pid != os.getpid()
    local = Planning(CFG)
    for planning in (process, local):
        planning.scene(_attach())
        planning.set_mode(2.1, 0.03)
    (remote_reply, remote_timing), (local_reply, local_timing) = process.plan(_request(),
                                                                              Q0), local.plan(_request(), Q0)
    assert remote_reply.feasible and remote_reply.path_id == local_reply.path_id
    assert remote_reply.mode_hz == pytest.approx(2.1) and remote_reply.shaping == local_reply.shaping
    assert remote_timing is not None and local_timing is not None
    assert remote_timing.duration == pytest.approx(local_timing.duration)
    for t in np.linspace(0.0, local_timing.duration, 7):
        assert np.allclose(remote_timing.sample(t)[0], local_timing.sample(t)[0])


def test_a_refusal_crosses_the_process_as_its_own_error(process: PlanningProcess) -> None:
    """A scene change the planner refuses raises the same error as it would in motion's process."""
    with pytest.raises(Exception, match="no obstacle 'nowhere'"):
        process.scene(schemas.SceneUpdate(remove=["nowhere"]))


def test_a_killed_planner_is_replaced_with_its_scene(process: PlanningProcess) -> None:
    """Killing the planner's process fails the call under way with a reason; the next call is answered by a new
    process that holds the panel attached before and shapes for the mode identified before."""
    process.scene(_attach())
    process.set_mode(2.1, 0.03)
    before, _ = process.plan(_request(), Q0)
    bare, _ = Planning(CFG).plan(_request(), Q0)
    assert bare.path_id != before.path_id  # the held panel changes the path
    old = process.pid
    assert old is not None
    os.kill(old, 9)
    with pytest.raises(PlanningError, match="restarted"):
        process.plan(_request(), Q0)
    assert process.pid != old and process.restarts >= 1
    reply, _ = process.plan(_request(), Q0)
    assert reply.feasible and reply.mode_hz == pytest.approx(2.1)
    assert reply.path_id == before.path_id  # the held panel is in the new process's scene
