"""vision and sim_robot (cameras on) as processes on one router: localisation against the simulator's truth."""

from __future__ import annotations

import numpy as np
import pytest

import schemas
from schemas import keys
from services.vision import pose
from tests import cellkit

pytestmark = pytest.mark.slow


def test_localise_panel_matches_sim_truth(tmp_path) -> None:
    """The overhead camera's frames of the simulator (its true camera is off the nominal one vision knows by the seeded
    calibration error) localise the fed panel within 3 mm in x, y, 15 mm in z and 0.5° of sim/truth; the grasp pose is
    on it. (The error is the nominal model's: at seed 0 the true fx is +0.2 % and fy -0.26 % off, which a range error
    of ~10 mm and a tilt of ~0.3° absorb; with the true camera the same frames give 0.05 mm and 0.05°.)
    BoardDetections stream on vision/overhead/boards; a query for a nest the overhead camera cannot see says so."""
    env = cellkit.cell_env(CELL__SIM__MODE="realtime", CELL__VISION__DATA_DIR=str(tmp_path / "vision"))
    cfg = cellkit.load({k: v for k, v in env.items() if k.startswith("CELL__")})
    truth: list[schemas.SimTruth] = []
    boards: list[schemas.BoardDetections] = []
    with cellkit.router(cfg), cellkit.bus(cfg) as bus, \
            cellkit.services(["sim_robot", "vision"], env, tmp_path) as procs:
        bus.subscribe(keys.sim_truth(cfg.cell_id), schemas.SimTruth, truth.append)
        bus.subscribe(keys.board_detections(cfg.cell_id, "overhead"), schemas.BoardDetections, boards.append)
        cellkit.wait_until(lambda: {"sim_robot", "vision"} <= bus.alive_services(), 60, 0.2,
                           "sim_robot and vision alive")
        request = schemas.LocaliseRequest(target="panel", camera="overhead", frames=2, timeout_s=40.0)
        reply = bus.query(keys.vision_localise(cfg.cell_id), request, schemas.LocaliseReply, 45.0)
        assert reply.found and reply.panel is not None, reply.reason
        cellkit.wait_until(lambda: bool(truth), 5, what="sim truth")
        (true_pose,) = truth[-1].panels
        T_true, T = pose.from_msg(true_pose), pose.from_msg(reply.panel.T_world_panel)
        dx, dy, dz = np.abs(T[:3, 3] - T_true[:3, 3])
        angle = np.degrees(pose.angle(T[:3, :3] @ T_true[:3, :3].T))
        assert dx < 3e-3 and dy < 3e-3 and dz < 15e-3 and angle < 0.5, (dx, dy, dz, angle)
        assert reply.panel.panel == "tip" and reply.confidence > 0.3
        grasp = pose.from_msg(reply.panel.T_world_grasp)
        assert np.linalg.norm(grasp[:3, 3] - T[:3, 3]) < 0.01
        cellkit.wait_until(lambda: any(b.boards for b in boards), 30, what="streamed overhead detections")
        nest = bus.query(
            keys.vision_localise(cfg.cell_id),
            schemas.LocaliseRequest(target="nest", name="assembly_a", frames=1, timeout_s=20.0),
            schemas.LocaliseReply,
            25.0,
        )
        assert not nest.found and "nest 'assembly_a' not found" in nest.reason
        assert all(p.poll() is None for p in procs.values())
