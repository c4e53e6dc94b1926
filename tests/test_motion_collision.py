"""The collision model: distances against geometry, gradients against finite differences, the scene."""

from __future__ import annotations

import numpy as np
import pytest

from services.common import config
from services.motion.collision import CollisionError, CollisionModel

CFG = config.load(environ={})
CELL = CFG.cell()


@pytest.fixture(scope="module")
def model() -> CollisionModel:
    return CollisionModel(CELL)


def test_distance_gradient_matches_finite_differences(model: CollisionModel) -> None:
    """∂d/∂q from the witness point's Jacobian equals the finite difference of coal's distance,
    for every near pair."""
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(20):
        q = CELL.joint_pose("above_pickup") + rng.uniform(-0.3, 0.3, 6)
        for p in model.proximities(q, 1.0):
            h = 1e-6
            for k in range(6):
                qk = q.copy()
                qk[k] += h
                again = [r for r in model.proximities(qk, 1.5) if r.pair == p.pair]
                fd = (again[0].distance - p.distance) / h
                assert abs(fd - p.gradient[k]) < 1e-3 * max(1.0, abs(fd)), (p.pair, k, fd, p.gradient[k])
            checked += 1
    assert checked >= 10


def test_distance_to_the_floor_is_the_height_of_the_lowest_point(model: CollisionModel) -> None:
    """Moving a box obstacle straight up under the tool changes its distance by exactly the move."""
    q = CELL.joint_pose("home")
    T = np.eye(4)
    T[:3, 3] = CELL.kinematics.fk(q, "tool")[:3, 3] + [0.0, 0.0, -1.0]
    model.add_box("probe", [0.2, 0.2, 0.2], T)
    try:
        d1 = next(p.distance for p in model.proximities(q, 2.0) if p.pair == "gripper - probe")
        T2 = T.copy()
        T2[2, 3] += 0.1
        model.add_box("probe", [0.2, 0.2, 0.2], T2)
        d2 = next(p.distance for p in model.proximities(q, 2.0) if p.pair == "gripper - probe")
        assert d1 - d2 == pytest.approx(0.1, abs=1e-9)
    finally:
        model.remove("probe")


def test_scene_rejects_changes_to_the_cell_description(model: CollisionModel) -> None:
    """The cell's own obstacles can be neither replaced nor removed; unknown names are refused by name."""
    with pytest.raises(CollisionError, match="cell description"):
        model.add_box("wall_left", [1.0, 1.0, 1.0], np.eye(4))
    with pytest.raises(CollisionError, match="cannot be removed"):
        model.remove("floor")
    with pytest.raises(CollisionError, match="no obstacle 'nope'"):
        model.remove("nope")
    with pytest.raises(CollisionError, match="positive"):
        model.add_box("bad", [1.0, -1.0, 1.0], np.eye(4))


def test_attached_panel_is_a_moving_body(model: CollisionModel) -> None:
    """With a panel attached, its box is checked against the obstacles; detached, it is not."""
    q = CELL.joint_pose("above_pickup")
    spec = CELL.panel("tip")
    model.attach("tip", np.linalg.inv(spec.T_panel_grasp.matrix()))
    try:
        assert any(p.body == "panel" for p in model.proximities(q, 1.0))
    finally:
        model.detach()
    assert not any(p.body == "panel" for p in model.proximities(q, 1.0))
