"""The aspect refinement (detector.py, ``vision.refine_aspect``) and the pose covariance, issue 17 item 3: on an exact
calibration the estimate stays within 50 ppm, enabling it never makes a pose worse, and the covariance's Mahalanobis²
of the true error is what its dimension says. The cases are bench/vision.py --aspect's, fewer frames."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from services.common import config
from services.common.cell import BoardSpec, PoseSpec
from services.common.config import VisionConfig
from services.common.frames import inverse
from services.vision import pose
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import BoardDetector, BoardPose
from tests.renderer import Board, Camera, Look, expose, scene

CFG = config.load(environ={})
PANEL = CFG.description.panels[0]


def _placed(camera: str) -> list[tuple[BoardSpec, np.ndarray]]:
    """bench/vision.py's scenes: the gripper's PBVS pair at 0.5 m, the overhead's tip panel on the pick-up nest."""
    if camera == "gripper":
        nest_b = next(n for n in CFG.description.nests if n.name == "assembly_b")
        return [(PANEL.boards[0], PoseSpec(xyz=[-0.2, -0.05, 0.5], rpy_deg=[0.0, 0.0, 10.0]).matrix()),
                (nest_b.boards[0], PoseSpec(xyz=[0.05, -0.02, 0.55], rpy_deg=[1.0, -1.0, 5.0]).matrix())]
    spec = CFG.cell().camera("overhead")
    pickup = next(n for n in CFG.description.nests if n.kind == "pickup")
    T_camera_panel = inverse(spec.T_mount_camera.matrix()) @ pickup.T_world_nest.matrix() @ PoseSpec(
        xyz=[0.01, -0.02, 0.0], rpy_deg=[0.5, -0.3, 2.0]).matrix()
    return [(b, T_camera_panel @ b.T_carrier_board.matrix()) for b in PANEL.boards]


def _detector(camera: str, placed: list[tuple[BoardSpec, np.ndarray]], on: bool) -> BoardDetector:
    settings = msgspec.structs.replace(CFG.vision, refine_aspect=on, refine_aspect_by_camera={})
    return BoardDetector([b for b, _ in placed], CameraCalibration.nominal(CFG.cell().camera(camera)), settings)


def _exact_corners(detector: BoardDetector, name: str, T: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    obj = np.array(detector.boards[name][1].getObjPoints()).reshape(-1, 3)
    return obj, -pose.reprojection(obj, np.zeros((len(obj), 2)), T, K, detector.dist)


def _frames(camera: str, placed: list[tuple[BoardSpec, np.ndarray]], frames: int,
            true_ppm: float = 0.0) -> list[np.ndarray]:
    """``frames`` noise seeds of the scene on tests/renderer.py,
    the true camera's fy/fx ``true_ppm`` above the cell's."""
    spec = CFG.cell().camera(camera)
    K = np.asarray(spec.K(), float)
    K[0, 0] /= np.sqrt(1.0 + 1e-6 * true_ppm)
    K[1, 1] *= np.sqrt(1.0 + 1e-6 * true_ppm)
    cam = Camera(spec.width, spec.height, K, np.asarray(spec.distortion, float))
    light = scene(cam, [(Board(b.cols, b.rows, b.marker_length, b.gap, b.first_id), T) for b, T in placed])
    return [expose(light, cam, Look(), np.random.default_rng(seed)) for seed in range(frames)]


def _xi(T: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    return np.r_[T[:3, 3] - T_true[:3, 3], pose.rotation_vector(T[:3, :3] @ T_true[:3, :3].T)]


@pytest.mark.parametrize("camera", ["gripper", "overhead"])
def test_the_aspect_stays_on_an_exact_calibration(camera: str) -> None:
    """Exact corners with 0.05 px of noise, 30 frames, the refinement on (whatever the camera's default): the
    estimate of fy/fx stays within 50 ppm of the calibration's at every frame (it wandered ±470 ppm on the
    overhead camera, whose small far boards tell it to 0.15-0.3 % a frame)."""
    placed = _placed(camera)
    detector = _detector(camera, placed, on=True)
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(30):
        poses: dict[str, BoardPose] = {}
        for spec, T in placed:
            obj, img = _exact_corners(detector, spec.name, T, detector.K_nominal)
            found = detector.board_pose(spec.name, obj, img + rng.normal(0.0, 0.05, img.shape))
            assert isinstance(found, BoardPose), found
            poses[spec.name] = found
        detector.update_aspect(poses)
        worst = max(worst, abs(detector.aspect - 1.0))
    assert worst <= 50e-6, f"{worst * 1e6:.0f} ppm"


def test_the_aspect_still_finds_a_real_error() -> None:
    """Exact corners of a true camera whose fy/fx is 0.1 % above the calibration's, 0.05 px of noise: the gripper's
    estimate is within 100 ppm of the truth after 10 frames (the evidence gate only holds back noise)."""
    placed = _placed("gripper")
    detector = _detector("gripper", placed, on=True)
    K_true = detector._K(1.001)
    rng = np.random.default_rng(2)
    for _ in range(10):
        poses = {}
        for spec, T in placed:
            obj, img = _exact_corners(detector, spec.name, T, K_true)
            found = detector.board_pose(spec.name, obj, img + rng.normal(0.0, 0.05, img.shape))
            assert isinstance(found, BoardPose), found
            poses[spec.name] = found
        detector.update_aspect(poses)
    assert abs(detector.aspect - 1.001) < 100e-6, detector.aspect


def test_the_overhead_camera_does_not_refine_its_aspect_by_default() -> None:
    """vision.refine_aspect_by_camera: the gripper camera refines it, the overhead camera does not."""
    calib = {name: CameraCalibration.nominal(CFG.cell().camera(name)) for name in ("gripper", "overhead")}
    on = {name: BoardDetector(PANEL.boards, c, VisionConfig()).refine_aspect for name, c in calib.items()}
    assert on == {"gripper": True, "overhead": False}


def test_enabling_the_aspect_never_makes_the_gripper_pose_worse() -> None:
    """The gripper's PBVS pair on tests/renderer.py, exact calibration, 4 frames: with the refinement each board's
    error across the line of sight, and the pair's relative one, is within 0.5 µm of what it is without (it was
    1.5 µm worse); with a true fy/fx 0.1 % above the calibration's, the pair's error is at most 0.7 of it after 6."""
    placed = _placed("gripper")
    for true_ppm, frames in ((0.0, 4), (1000.0, 6)):
        detectors = {on: _detector("gripper", placed, on) for on in (False, True)}
        lateral: dict[bool, list[float]] = {False: [], True: []}
        for image in _frames("gripper", placed, frames, true_ppm):
            for on, detector in detectors.items():
                found = detector.detect(image).poses
                errors = [1e3 * float(np.hypot(*_xi(found[b.name].T_camera_board, T)[:2])) for b, T in placed]
                (a, Ta), (r, Tr) = placed
                rel = inverse(found[r.name].T_camera_board) @ found[a.name].T_camera_board
                errors.append(1e3 * float(np.hypot(*(rel[:2, 3] - (inverse(Tr) @ Ta)[:2, 3]))))
                lateral[on] = errors
        off, on_ = np.array(lateral[False]), np.array(lateral[True])
        if true_ppm == 0.0:
            assert np.all(on_ <= off + 5e-4), (on_, off)
        else:
            assert on_[-1] <= 0.7 * off[-1], (on_, off)


def test_the_gripper_covariance_covers_its_error() -> None:
    """The gripper's PBVS pair on tests/renderer.py, exact calibration, 4 frames: the mean Mahalanobis² of the boards'
    true position error against their reported covariance is within 1.5-5 (3 if honest, the goal 2-5; 2.3 over 16
    frames; it was 9: cornerSubPix's inward pull and what the fit absorbs were not in it)."""
    placed = _placed("gripper")
    detector = _detector("gripper", placed, on=True)
    m2 = []
    for image in _frames("gripper", placed, 4):
        found = detector.detect(image).poses
        for b, T in placed:
            xi = _xi(found[b.name].T_camera_board, T)[:3]
            m2.append(float(xi @ np.linalg.solve(found[b.name].covariance[:3, :3], xi)))
    assert 1.5 <= np.mean(m2) <= 5.0, m2


def test_the_overhead_covariance_covers_its_error() -> None:
    """The overhead camera's tip panel on tests/renderer.py at 3.2 m, 6 frames, its default refinement (the fitted
    edges, no aspect): the mean Mahalanobis² of the two boards' true error against their reported covariance is within
    1.5-5 for the position (3 if honest, the goal 2-5; 2.2 over 8 frames) and 2-12 for the whole pose (6). It was 1.0
    with AprilTag's edges per marker and 0.7-1.0 with the gripper's floor and shift for the fitted edges (0.006, 0.005
    px; a board with one marker that kept cornerSubPix's corners took cornerSubPix's, ten times those)."""
    placed = _placed("overhead")
    detector = BoardDetector([b for b, _ in placed], CameraCalibration.nominal(CFG.cell().camera("overhead")),
                             CFG.vision)
    position, whole = [], []
    for image in _frames("overhead", placed, 6):
        found = detector.detect(image).poses
        for b, T in placed:
            xi = _xi(found[b.name].T_camera_board, T)
            position.append(float(xi[:3] @ np.linalg.solve(found[b.name].covariance[:3, :3], xi[:3])))
            whole.append(float(xi @ np.linalg.solve(found[b.name].covariance, xi)))
    assert 1.5 <= np.mean(position) <= 5.0 and 2.0 <= np.mean(whole) <= 12.0, (position, whole)
