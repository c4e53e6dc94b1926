"""The simulated cell's world as a whole: fed panels, true nests, the overhead camera's view of them."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.common import config
from services.common.boards import board_object, dictionary
from services.common.frames import inverse
from services.sim_robot.camera_rig import CameraRig
from services.sim_robot.service import SimController


@pytest.fixture
def sim():
    cfg = config.load(environ={"CELL__SIM__EGM_REMOTE": "127.0.0.1:9", "CELL__SIM__EGM_BIND": "127.0.0.1:0"})
    s = SimController(cfg)
    yield s
    s.close()


def test_panel_is_fed_loosely_and_seeded(sim) -> None:
    """The first panel lies on the pick-up nest within ±50 mm and ±5°; the same seed gives the same pose."""
    (pid, ptype, T), = sim.snapshot.panels
    T_nest_panel = inverse(sim.nests["pickup"]) @ T
    assert np.all(np.abs(T_nest_panel[:2, 3]) <= 0.05)
    assert abs(np.degrees(np.arctan2(T_nest_panel[1, 0], T_nest_panel[0, 0]))) <= 5.0
    again = SimController(sim.config)
    try:
        assert np.allclose(again.snapshot.panels[0][2], T)
    finally:
        again.close()


def test_overhead_camera_sees_the_true_board_pose(sim) -> None:
    """A rendered overhead frame, detected with OpenCV and the nominal camera model, gives the panel board's
    true pose within the calibration error's reach (10 mm, 0.5° at 3.2 m)."""
    rig = CameraRig(sim.config, sim.nests, np.random.default_rng(0))
    cam = next(c for c in rig.cameras if c.name == "overhead")
    image = rig.render(cam, sim.snapshot)
    spec = sim.config.cell().panel("tip").boards[0]
    board = board_object(spec)
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.minMarkerPerimeterRate = 0.01
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary(spec.dictionary), params).detectMarkers(image)
    assert ids is not None
    obj, img = board.matchImagePoints(corners, ids)
    assert len(obj) == 4 * spec.rows * spec.cols
    ok, rvec, tvec = cv2.solvePnP(obj, img, cam.spec.K(), np.asarray(cam.spec.distortion))
    assert ok
    T_camera_board = np.eye(4)
    T_camera_board[:3, :3] = cv2.Rodrigues(rvec)[0]
    T_camera_board[:3, 3] = tvec.ravel()
    measured = cam.spec.T_mount_camera.matrix() @ T_camera_board  # what vision would conclude
    _, _, T_panel = sim.snapshot.panels[0]
    truth = T_panel @ spec.T_carrier_board.matrix()
    assert np.linalg.norm(measured[:3, 3] - truth[:3, 3]) < 0.010
    angle = np.degrees(np.arccos(np.clip((np.trace(measured[:3, :3].T @ truth[:3, :3]) - 1) / 2, -1, 1)))
    assert angle < 0.5


def test_warming_the_rig_builds_every_cameras_caches_and_changes_no_frame(sim) -> None:
    """CameraRig.warm builds each camera's canvas (the overhead's takes seconds) before any frame is asked for, and
    draws nothing from the rig's random stream: a warmed rig renders the same frame as a cold one of the same seed."""
    cold, warmed = (CameraRig(sim.config, sim.nests, np.random.default_rng(0)) for _ in range(2))
    assert not any("canvas" in cam.model.__dict__ for cam in warmed.cameras)
    warmed.warm()
    assert all("canvas" in cam.model.__dict__ for cam in warmed.cameras)
    gripper = [next(c for c in rig.cameras if c.name == "gripper") for rig in (cold, warmed)]
    assert np.array_equal(cold.render(gripper[0], sim.snapshot), warmed.render(gripper[1], sim.snapshot))
