"""The simulator's fault injection (``sim/fault``): checked requests, cameras lost and back, obstacles in the truth."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest

import schemas
from services.common import config
from services.sim_robot.service import CLEARANCE_EVERY, SimController


@pytest.fixture
def sim() -> Iterator[SimController]:
    cfg = config.load(environ={"CELL__SIM__EGM_REMOTE": "127.0.0.1:9", "CELL__SIM__EGM_BIND": "127.0.0.1:0"})
    s = SimController(cfg)
    yield s
    s.close()


def _box(name: str, p: list[float], size: float = 0.4) -> schemas.SceneObject:
    return schemas.SceneObject(name=name, size=[size] * 3, pose=schemas.Pose(parent="world", child="box", p=p,
                                                                             q=[1.0, 0.0, 0.0, 0.0]))


def _fault(sim: SimController, req: schemas.SimFault) -> schemas.SimFaultReply:
    """The query as the bus runs it (its own thread), while the tick loop runs here until it is answered."""
    out: list[schemas.SimFaultReply] = []
    t = threading.Thread(target=lambda: out.append(sim.fault(req)))
    t.start()
    while t.is_alive():
        sim.advance()
        t.join(0.001)
    return out[0]


def test_bad_requests_are_refused_and_change_nothing(sim: SimController) -> None:
    """An unknown camera, a cell obstacle's name, a flat box or an unknown removal is refused naming it."""
    for req, word in ((schemas.SimFault(camera="nope", camera_lost=True), "nope"),
                      (schemas.SimFault(add=[_box("wall_back", [1.0, 0.0, 1.0])]), "wall_back"),
                      (schemas.SimFault(add=[_box("flat", [1.0, 0.0, 1.0], size=0.0)]), "flat"),
                      (schemas.SimFault(remove=["ghost"]), "ghost")):
        reply = _fault(sim, req)
        assert not reply.accepted and word in reply.reason
        assert reply.cameras_lost == [] and reply.obstacles == []


def test_camera_lost_and_back_reaches_the_cameras_before_the_reply(sim: SimController) -> None:
    """Losing a camera and bringing it back is handed to the camera process before the query is answered."""
    seen: list[frozenset[str]] = []
    sim.on_cameras_lost = seen.append
    assert _fault(sim, schemas.SimFault(camera="overhead", camera_lost=True)).cameras_lost == ["overhead"]
    assert seen == [{"overhead"}]
    assert _fault(sim, schemas.SimFault(camera="overhead", camera_lost=False)).cameras_lost == []
    assert seen == [{"overhead"}, frozenset()]


def test_an_injected_obstacle_counts_in_the_truths_clearance(sim: SimController) -> None:
    """A box put right under the tool becomes the nearest obstacle of the truth's clearance; taken out, it is not."""
    p = sim.T_world_tool[:3, 3] - [0.0, 0.0, 0.5]
    assert _fault(sim, schemas.SimFault(add=[_box("fault_box", [float(x) for x in p])])).obstacles == ["fault_box"]
    for _ in range(CLEARANCE_EVERY):
        sim.advance()
    t = sim.truth()
    assert t.clearance_pair.endswith("fault_box") and t.clearance < 0.5
    assert _fault(sim, schemas.SimFault(remove=["fault_box"])).obstacles == []
    for _ in range(CLEARANCE_EVERY):
        sim.advance()
    t = sim.truth()
    assert not t.clearance_pair.endswith("fault_box") and np.isfinite(t.clearance)


def test_bad_vacuum_faults_are_refused(sim: SimController) -> None:
    for req, word in ((schemas.SimFault(vacuum_leak=[1.0]), "3 finite leaks"),
                      (schemas.SimFault(vacuum_leak=[1.0, -1.0, 0.0]), "3 finite leaks"),
                      (schemas.SimFault(vacuum_lost=[5]), "cup pairs are 0..2")):
        reply = _fault(sim, req)
        assert not reply.accepted and word in reply.reason and reply.vacuum_leak == [0.0, 0.0, 0.0]


def test_vacuum_faults_are_taken_by_the_tick_loop_and_mended(sim: SimController) -> None:
    assert _fault(sim, schemas.SimFault(vacuum_leak=[0.0, 4.0, 0.0], vacuum_lost=[2])).vacuum_leak == [0.0, 4.0, -1.0]
    assert sim.contact.faults() == [0.0, 4.0, -1.0]
    assert _fault(sim, schemas.SimFault(vacuum_leak=[0.0, 0.0, 0.0])).vacuum_leak == [0.0, 0.0, 0.0]


def _robot_message(sim: SimController):
    """The EgmRobot the simulated controller sends now, decoded with ABB's protobuf."""
    from services.common.egm_proto import egm_pb2

    sent: list[bytes] = []
    sim.egm.send = sent.append  # type: ignore[method-assign]
    sim.send_state()
    msg = egm_pb2.EgmRobot()
    msg.ParseFromString(sent[-1])
    return msg


@pytest.mark.parametrize("kind, state, motors", [("emergency_stop", "emergencystop", False),
                                                 ("guard_stop", "guardstop", False), ("rapid_stop", "motoron", True)])
def test_a_controller_stop_brakes_the_robot_ends_egm_and_a_restart_starts_a_new_session(sim, kind, state,
                                                                                        motors) -> None:
    """The controller's own stop: the robot brakes where it is and takes no more targets, its packets say motors
    off (or on, for a RAPID stop), RAPID stopped and the EGM motion stopped, RWS says the same; the restart switches
    the motors on, runs RAPID and starts the EGM sequence again."""
    from services.common.egm_proto import egm_pb2

    sim.servo.set_target(sim.servo.q + np.radians([20.0, 0, 0, 0, 0, 0]))
    for _ in range(100):
        sim.advance()
    assert abs(sim.servo.v[0]) > 0.1
    assert _fault(sim, schemas.SimFault(controller=kind)).accepted
    for _ in range(200):
        sim.advance()
    assert np.all(sim.servo.v == 0.0)
    q_stopped = sim.servo.q.copy()
    msg = _robot_message(sim)
    assert (msg.motorState.state == egm_pb2.EgmMotorState.MOTORS_ON) == motors
    assert msg.rapidExecState.state == egm_pb2.EgmRapidCtrlExecState.RAPID_STOPPED
    assert msg.mciState.state == egm_pb2.EgmMCIState.MCI_STOPPED
    assert sim.io.controller_state == state and not sim.io.rapid_running
    # an answer while stopped is received, not followed
    from services.egm_gateway.egm import build_sensor

    assert sim.take_answers([build_sensor(1, 0, q_stopped + 0.1, None)], 0.0)
    for _ in range(50):
        sim.advance()
    assert np.allclose(sim.servo.q, q_stopped)
    assert _fault(sim, schemas.SimFault(controller="restart")).accepted
    msg = _robot_message(sim)
    assert msg.header.seqno == 1 and msg.motorState.state == egm_pb2.EgmMotorState.MOTORS_ON
    assert msg.rapidExecState.state == egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
    assert sim.take_answers([build_sensor(2, 0, q_stopped, None)], 0.0)
    assert _robot_message(sim).mciState.state == egm_pb2.EgmMCIState.MCI_RUNNING
