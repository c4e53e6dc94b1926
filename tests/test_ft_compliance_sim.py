"""ft's compliance law driving motion's servo mode on the lock-step simulator: the cups pressed onto a panel."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

import schemas
from schemas import keys
from services.common.localcell import LOCKSTEP
from tests import cellkit
from tests.test_ft_service import SERVICES

pytestmark = pytest.mark.slow

DAMPING = 20_000.0  # [N/(m/s)]: gain 3 /s on the cups' 60 kN/m; 5000 (gain 12 /s) limit-cycles through the servo chain


def test_compliance_settles_at_200_n_and_never_exceeds_250(tmp_path) -> None:
    """From 3 cm above the panel on the pick-up nest, compliance (150 N before contact, 200 N after) through motion's
    servo mode presses the cups on: the true contact force (sim/truth) settles within 5 % of 200 N, never exceeds
    250 N, and ft reports the law settled."""
    data = tmp_path / "ft"
    data.mkdir()
    cfg0 = cellkit.load({})
    tool = cfg0.description.tool
    nominal = schemas.LoadEstimate(payload="gripper", mass=tool.mass, com=list(tool.com_in_ft), force_bias=[0.0] * 3,
                                   torque_bias=[0.0] * 3)
    (data / "gripper.json").write_text(json.dumps({f: getattr(nominal, f) for f in nominal.__struct_fields__}))
    # lock-step: the robot's clock stops while the loaded machine stalls, so motion's wall-clock
    # state timeout is widened here (it guards real-time cells)
    env = cellkit.cell_env(**LOCKSTEP, CELL__SIM__CAMERAS="false", CELL__FT__DATA_DIR=str(data))
    cfg = cellkit.load(env)
    cid = cfg.cell_id
    lock = threading.Lock()
    truth: list[schemas.SimTruth] = []
    states: list[schemas.ComplianceState] = []
    status: dict[str, schemas.MotionStatus] = {}
    health: dict[str, schemas.ServiceHealth] = {}

    def on_truth(t: schemas.SimTruth) -> None:
        with lock:
            truth.append(t)

    with cellkit.router(cfg), cellkit.bus(cfg) as bus, cellkit.services(SERVICES, env, tmp_path):
        bus.subscribe(keys.sim_truth(cid), schemas.SimTruth, on_truth)
        bus.subscribe(keys.ft_compliance_state(cid), schemas.ComplianceState, states.append)
        bus.subscribe(keys.motion_status(cid), schemas.MotionStatus, lambda s: status.__setitem__(s.goal_id, s))
        bus.subscribe(keys.health_all(cid), schemas.ServiceHealth, lambda h: health.__setitem__(h.service, h))
        cellkit.wait_until(lambda: set(SERVICES) <= bus.alive_services(), 30, 0.2, "all services alive")
        cellkit.wait_until(lambda: all(s in health and health[s].ok for s in ("motion", "ft")), 30,
                           what="motion and ft ok")

        def goal(g, gid: str, timeout: float = 60.0) -> None:
            reply = bus.query(keys.motion_goal(cid), g, schemas.GoalReply, 5.0)
            assert reply.accepted, reply.reason
            cellkit.wait_until(lambda: gid in status and status[gid].state != schemas.GoalState.ACTIVE, timeout,
                               what=f"goal {gid}")
            assert status[gid].state == schemas.GoalState.SUCCEEDED, status[gid].reason

        sel = bus.query(keys.ft_payload(cid), schemas.PayloadSelect(payload="gripper", tare=True),
                        schemas.IdentifyReply, 10.0)
        assert sel.ok, sel.reason
        goal(schemas.MoveJoints(target=cfg.cell().joint_pose("above_pickup").tolist(), goal_id="above"), "above")
        nest = cfg.cell().nest("pickup").T_world_nest.matrix()
        top = nest[2, 3] + cfg.description.panels[0].thickness
        p = [float(nest[0, 3]), float(nest[1, 3]), float(top + 0.03)]
        start = schemas.Pose(parent="world", child="tool", p=p, q=[0.0, 0.0, 1.0, 0.0])
        goal(schemas.MoveTool(target=start, speed_scale=0.3, goal_id="start", ignore_obstacles=["pickup"]), "start")

        on = bus.query(keys.ft_compliance(cid), schemas.ComplianceSet(enabled=True, damping=DAMPING, max_speed=0.01),
                       schemas.ComplianceReply, 5.0)
        assert on.accepted, on.reason
        reply = bus.query(keys.motion_goal(cid), schemas.Servo(sources=["compliance"], ignore_obstacles=["pickup"],
                                                               goal_id="press"), schemas.GoalReply, 5.0)
        assert reply.accepted, reply.reason
        try:
            cellkit.wait_until(lambda: any(s.settled for s in states), 60, 0.1, "compliance settled")
        except AssertionError:
            raise AssertionError(f"not settled: last state {states[-1] if states else None}, press "
                                 f"{status.get('press')}, peak true force "
                                 f"{max(np.linalg.norm(t.contact_force) for t in truth):.0f} N") from None
        with lock:
            t_settled = truth[-1].stamp
        cellkit.wait_until(lambda: truth[-1].stamp > t_settled + 1.0, 30, 0.1, "1 s more of robot time")
        bus.query(keys.ft_compliance(cid), schemas.ComplianceSet(enabled=False), schemas.ComplianceReply, 5.0)
        bus.query(keys.motion_goal(cid), schemas.Halt(goal_id="halt"), schemas.GoalReply, 5.0)
        with lock:
            force = np.array([np.linalg.norm(t.contact_force) for t in truth])
            stamps = np.array([t.stamp for t in truth])
    assert any(s.contact and s.set_point == 200.0 for s in states)
    assert force.max() < 250.0
    late = force[(stamps > t_settled) & (stamps <= t_settled + 1.0)]
    assert late.size > 10
    assert np.all(np.abs(late - 200.0) <= 0.05 * 200.0), (late.min(), late.mean(), late.max(), force.max())
