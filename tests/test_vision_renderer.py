"""The detector on frames our simulator did not make: tests/renderer.py (OpenCV's own board images through the camera
model), issue 17. The bounds are today's accuracy with room for noise, not the issue's goals (bench/vision.py
--independent prints the figures beside the goals): a change that makes the detector worse fails here."""

from __future__ import annotations

import numpy as np
import pytest

from services.common import config
from services.common.cell import PoseSpec
from services.common.config import VisionConfig
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import BoardDetector
from tests.renderer import Board, Camera, Look, render

CFG = config.load(environ={})
STILL = Look()


def _camera(name: str, dist: list[float] | None = None) -> Camera:
    spec = CFG.cell().camera(name)
    return Camera(spec.width, spec.height, np.asarray(spec.K(), float),
                  np.asarray(spec.distortion if dist is None else dist, float))


def _board(name: str) -> tuple[Board, object]:
    spec = next(b for p in CFG.description.panels for b in p.boards if b.name == name)
    return Board(spec.cols, spec.rows, spec.marker_length, spec.gap, spec.first_id), spec


def _error_mm(camera_name: str, board_name: str, T: np.ndarray, look: Look = STILL, seed: int = 0,
              settings: VisionConfig = CFG.vision) -> np.ndarray | None:
    board, spec = _board(board_name)
    cam = CFG.cell().camera(camera_name)
    detector = BoardDetector([spec], CameraCalibration.nominal(cam), settings)  # type: ignore[list-item]
    found = detector.detect(render(_camera(camera_name), [(board, T)], look, np.random.default_rng(seed))).poses
    bp = found.get(board_name)
    return None if bp is None else (bp.T_camera_board[:3, 3] - T[:3, 3]) * 1e3


def test_the_renderers_two_projections_agree() -> None:
    """The homography path (a distortion-free camera) and the ray path (any camera: undistorted rays onto the board's
    plane) draw the same board alike: they check each other."""
    board, _ = _board("tip_4x4")
    T = PoseSpec(xyz=[-0.05, -0.04, 0.5], rpy_deg=[4.0, -3.0, 12.0]).matrix()
    quiet = Look(noise_sigma=0.0)
    a = render(_camera("gripper", [0.0] * 5), [(board, T)], quiet).astype(float)
    b = render(_camera("gripper", [1e-12, 0.0, 0.0, 0.0, 0.0]), [(board, T)], quiet).astype(float)
    assert np.mean(np.abs(a - b)) < 0.5 and np.percentile(np.abs(a - b), 99.9) < 12


@pytest.mark.parametrize("z", [0.3, 0.6])
def test_a_gripper_board_on_the_independent_renderer(z: float) -> None:
    """The gripper camera's 4x4 board at 0.3 and 0.6 m, its default refinement (the fitted edges): across the line of
    sight within 0.01 mm, along it within 0.03 mm (today: within 0.003 mm, 10 ppm of range; cornerSubPix's corners
    read it long by 0.03-0.14 mm, 100-230 ppm, issue 17)."""
    err = _error_mm("gripper", "tip_4x4", PoseSpec(xyz=[-0.05, -0.04, z], rpy_deg=[4.0, -3.0, 12.0]).matrix())
    assert err is not None, "the board was not found"
    assert np.all(np.abs(err[:2]) < 0.01) and abs(err[2]) < 0.03, err


def test_an_overhead_board_on_the_independent_renderer() -> None:
    """The overhead camera's 3x8 board at 3.2 m (its distortion drawn by the ray path): across the line of sight
    within 1 mm, along it within 7 mm (today: 0.4 mm and 4.6 mm long, 1400 ppm)."""
    err = _error_mm("overhead", "tip_3x8", PoseSpec(xyz=[0.3, -0.2, 3.2], rpy_deg=[2.0, -1.0, 30.0]).matrix())
    assert err is not None, "the board was not found"
    assert np.all(np.abs(err[:2]) < 1.0) and abs(err[2]) < 7.0, err


def test_motion_blur_is_measured_or_rejected_never_silently_wrong() -> None:
    """2 px of motion blur on the gripper's board at 0.45 m: the board is either measured within twice the still
    frame's bounds or not given at all."""
    err = _error_mm("gripper", "tip_4x4", PoseSpec(xyz=[-0.05, -0.04, 0.45], rpy_deg=[4.0, -3.0, 12.0]).matrix(),
                    Look(motion_px=2.0, motion_deg=30.0))
    assert err is None or (np.all(np.abs(err[:2]) < 0.02) and abs(err[2]) < 0.06), err


def test_apriltag_refinement_in_opencvs_pixel_convention() -> None:
    """vision.corner_refinement "apriltag" fits the marker's edges: its depth error on a gripper board is a fraction of
    cornerSubPix's inward bias, and, its corners moved to OpenCV's pixel centres (AprilTag's sit at +0.5), its lateral
    error stays as small as cornerSubPix's (without the move it is ten times larger)."""
    T = PoseSpec(xyz=[-0.05, -0.04, 0.45], rpy_deg=[4.0, -3.0, 12.0]).matrix()
    subpix = _error_mm("gripper", "tip_4x4", T, settings=VisionConfig(corner_refinement_by_camera={}))
    april = _error_mm("gripper", "tip_4x4", T, settings=VisionConfig(corner_refinement="apriltag",
                                                                       corner_refinement_by_camera={}))
    assert subpix is not None and april is not None
    assert abs(april[2]) < 0.3 * abs(subpix[2]), (april, subpix)
    assert np.hypot(*april[:2]) < 0.03, april  # mm; 0.12 mm with AprilTag's own convention
