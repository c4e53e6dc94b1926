"""Board detection and pose (services/vision/detector.py, pose.py) on frames rendered by the simulator's camera model.

The gripper camera is the reference cell's (2448 x 2048, no distortion), the overhead camera has its distortion;
unless a test says otherwise the frame is rendered with the camera vision is told (no calibration error), with the
renderer's default blur and noise.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.common import config
from services.common.cell import BoardSpec, PoseSpec
from services.common.config import VisionConfig
from services.sim_robot.cameras import CameraModel, render
from services.vision import pose
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import FRAME, BoardDetector

CELL = config.load(environ={}).description
PANEL_4X4 = CELL.panels[0].boards[0]  # tip_4x4, ids 0..15
PANEL_3X8 = CELL.panels[0].boards[1]  # tip_3x8, ids 16..39
NEST = CELL.nests[1].boards[0]  # nest_a_ref: 2 x 4 markers of 25 mm, ids 200..207
BOARDS = [b for p in CELL.panels for b in p.boards] + [b for n in CELL.nests for b in n.boards]


def calib(name: str) -> CameraCalibration:
    return CameraCalibration.nominal(next(c for c in CELL.cameras if c.name == name))


def model(c: CameraCalibration) -> CameraModel:
    return CameraModel(c.K, c.dist, c.width, c.height)


def centred(
    spec: BoardSpec, xyz: tuple[float, float, float], rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> np.ndarray:
    """T_camera_board of a board whose centre is at xyz [m], turned by rpy [deg] about its centre
    (print facing the camera)."""
    T = np.eye(4)
    T[:2, 3] = [
        -(spec.cols * spec.marker_length + (spec.cols - 1) * spec.gap) / 2,
        -(spec.rows * spec.marker_length + (spec.rows - 1) * spec.gap) / 2,
    ]
    return PoseSpec(xyz=list(xyz), rpy_deg=list(rpy_deg)).matrix() @ T


def errors(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Translation error [mm] and rotation angle [deg]."""
    return float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]) * 1e3), float(
        np.degrees(pose.angle(T_est[:3, :3] @ T_true[:3, :3].T))
    )


@pytest.fixture(scope="module")
def gripper() -> CameraCalibration:
    return calib("gripper")


@pytest.mark.parametrize(
    ("spec", "xyz", "rpy", "tilt_deg"),
    [
        (PANEL_4X4, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), 0.1),
        (PANEL_4X4, (0.1, -0.05, 0.52), (12.0, -8.0, 35.0), 0.1),
        (PANEL_3X8, (-0.08, 0.02, 0.48), (-6.0, 10.0, -100.0), 0.1),
        # 57.5 mm across: its tilt about its long (y) axis is seen over a third of the 4x4's width (0.12° off-axis)
        (NEST, (0.15, 0.05, 0.55), (3.0, 3.0, 180.0), 0.2),
    ],
)
def test_known_poses_are_recovered(gripper: CameraCalibration, spec: BoardSpec, xyz, rpy, tilt_deg) -> None:
    """Boards at known poses 0.5 m from the gripper camera: every marker found, pose within 0.3 mm and 0.1° (about
    the board's normal, the angle PBVS aligns; the tilt within 0.1°, the narrow nest board's 0.2°), RMS < 0.5 px."""
    T = centred(spec, xyz, rpy)
    image = render(model(gripper), np.eye(4), [(spec, T)], [], np.random.default_rng(1))
    found = BoardDetector(BOARDS, gripper, VisionConfig()).detect(image)
    assert set(found.poses) == {spec.name} and not found.rejected
    bp = found.poses[spec.name]
    assert bp.markers == spec.cols * spec.rows
    dt_mm, dr_deg = errors(bp.T_camera_board, T)
    rv = cv2.Rodrigues(T[:3, :3].T @ bp.T_camera_board[:3, :3])[0].ravel()  # the error in the board's axes
    about_normal, tilt = abs(np.degrees(rv[2])), float(np.degrees(np.hypot(rv[0], rv[1])))
    assert dt_mm < 0.3 and about_normal < 0.1 and tilt < tilt_deg, (dt_mm, about_normal, tilt)
    assert dr_deg < max(0.1, tilt_deg)
    assert bp.reprojection_error_px < 0.5


def test_overhead_distorted_poses(gripper: CameraCalibration) -> None:
    """The overhead camera (distorted, 3.2 m): both panel boards found off-axis, within 5 mm and 0.5° (the 25 mm
    markers too)."""
    c = calib("overhead")
    boards = [
        (PANEL_4X4, centred(PANEL_4X4, (0.9, -0.5, 3.2), (2.0, -3.0, 20.0))),
        (PANEL_3X8, centred(PANEL_3X8, (-1.0, 0.6, 3.2), (-2.0, 1.0, 80.0))),
    ]
    image = render(model(c), np.eye(4), boards, [], np.random.default_rng(2))
    found = BoardDetector(BOARDS, c, VisionConfig()).detect(image)
    for spec, T in boards:
        dt_mm, dr_deg = errors(found.poses[spec.name].T_camera_board, T)
        assert dt_mm < 5.0 and dr_deg < 0.5, (spec.name, dt_mm, dr_deg)


def test_flipped_solution_is_not_chosen(gripper: CameraCalibration) -> None:
    """A small board (one 30 mm marker) 2 m away, facing the camera: IPPE's two solutions fit its corners within the
    noise and the *wrong* one (tilted ~19°) fits best; the prior normal picks the right one (within 4°). With
    cornerSubPix's corners: the fitted edges' are close enough that the wrong one no longer fits best."""
    spec = BoardSpec(name="small", cols=1, rows=1, marker_length=0.03, first_id=300)
    T = centred(spec, (0.25, 0.2, 2.0))
    settings = VisionConfig(min_markers=1, corner_refinement="subpix", corner_refinement_by_camera={})
    detector = BoardDetector([spec], gripper, settings)
    wrong_fits_best = 0
    for seed in range(4):
        image = render(model(gripper), np.eye(4), [(spec, T)], [], np.random.default_rng(seed))
        found = detector.detect(image)
        bp = found.poses["small"]
        assert bp.ambiguous
        assert errors(bp.T_camera_board, T)[1] < 4.0
        ok, rvecs, tvecs, reproj = cv2.solvePnPGeneric(bp.obj, bp.img, gripper.K, gripper.dist, flags=cv2.SOLVEPNP_IPPE)
        best = pose.matrix(rvecs[int(np.argmin(reproj))], tvecs[int(np.argmin(reproj))])
        wrong_fits_best += errors(best, T)[1] > 10.0
    assert wrong_fits_best >= 2  # so the test would fail if the detector chose by reprojection error alone


def test_partial_occlusion_by_the_panel(gripper: CameraCalibration) -> None:
    """A panel 5 mm above a 4x4 board (another panel's) hides its left half: the visible 8 markers still give its pose
    (0.5 mm, 0.2°)."""
    T = centred(PANEL_4X4, (0.0, 0.0, 0.5))
    split_x = T[0, 3] + 2 * 0.040 + 1.5 * 0.0075
    panel = np.array([[-0.6, -0.6, 0.495], [split_x, -0.6, 0.495], [split_x, 0.6, 0.495], [-0.6, 0.6, 0.495]])
    image = render(model(gripper), np.eye(4), [(PANEL_4X4, T)], [panel], np.random.default_rng(3))
    bp = BoardDetector(BOARDS, gripper, VisionConfig()).detect(image).poses[PANEL_4X4.name]
    assert bp.markers == 8
    dt_mm, dr_deg = errors(bp.T_camera_board, T)
    assert dt_mm < 0.5 and dr_deg < 0.2


def test_too_few_markers_are_rejected_with_a_reason(gripper: CameraCalibration) -> None:
    """With all but two markers of a 4x4 board covered, the board is rejected, naming the count;
    nothing is reported as a pose."""
    T = centred(PANEL_4X4, (0.0, 0.0, 0.5))
    cut = T[0, 3] + 3 * 0.040 + 2.5 * 0.0075  # covers columns 0..2
    cover = np.array([[-0.6, -0.6, 0.495], [cut, -0.6, 0.495], [cut, 0.6, 0.495], [-0.6, 0.6, 0.495]])
    # and its lower half
    cover2 = np.array([[cut, 0.0, 0.495], [0.6, 0.0, 0.495], [0.6, 0.6, 0.495], [cut, 0.6, 0.495]])
    image = render(model(gripper), np.eye(4), [(PANEL_4X4, T)], [cover, cover2], np.random.default_rng(4))
    found = BoardDetector(BOARDS, gripper, VisionConfig()).detect(image)
    assert not found.poses
    assert found.rejected[PANEL_4X4.name] == "2 markers seen, 3 needed"


@pytest.mark.parametrize(
    "other", [BoardSpec(name="x", first_id=500), BoardSpec(name="x", dictionary="DICT_4X4_1000", first_id=0)]
)
def test_boards_of_other_ids_or_dictionaries_are_not_ours(gripper: CameraCalibration, other: BoardSpec) -> None:
    """A board with ids of no cell board, or of another dictionary (even with ids 0..15), yields no pose, and the frame
    says why; the cell's board beside it is still found."""
    image = render(model(gripper), np.eye(4), [(other, centred(other, (0.0, 0.0, 0.5)))], [], np.random.default_rng(5))
    found = BoardDetector(BOARDS, gripper, VisionConfig()).detect(image)
    assert not found.poses
    assert FRAME in found.rejected
    both = render(
        model(gripper),
        np.eye(4),
        [(other, centred(other, (-0.15, 0.0, 0.5))), (PANEL_4X4, centred(PANEL_4X4, (0.15, 0.0, 0.5)))],
        [],
        np.random.default_rng(6),
    )
    assert set(BoardDetector(BOARDS, gripper, VisionConfig()).detect(both).poses) == {PANEL_4X4.name}


def test_empty_frame_says_no_markers(gripper: CameraCalibration) -> None:
    """A frame without markers is rejected as such."""
    image = render(model(gripper), np.eye(4), [], [], np.random.default_rng(0))
    assert BoardDetector(BOARDS, gripper, VisionConfig()).detect(image).rejected == {FRAME: "no markers in the frame"}


def test_projection_jacobian_matches_finite_differences(gripper: CameraCalibration) -> None:
    """d(pixels)/dξ of pose.projection_jacobian equals central differences of projectPoints under
    T ← (exp(δθ)R, p + δp)."""
    c = calib("overhead")  # with distortion
    T = centred(PANEL_4X4, (0.3, -0.2, 1.5), (10.0, -5.0, 30.0))
    obj = np.random.default_rng(0).uniform(0.0, 0.2, (10, 3)) * [1, 1, 0]
    J = pose.projection_jacobian(obj, T, c.K, c.dist)

    def project(xi: np.ndarray) -> np.ndarray:
        Tp = T.copy()
        Tp[:3, :3] = cv2.Rodrigues(xi[3:])[0] @ T[:3, :3]
        Tp[:3, 3] += xi[:3]
        return -pose.reprojection(obj, np.zeros((len(obj), 2)), Tp, c.K, c.dist).reshape(-1)

    h = 1e-6
    numeric = np.column_stack([(project(h * e) - project(-h * e)) / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(J, numeric, rtol=1e-4, atol=1e-3)


def test_covariance_predicts_the_scatter(gripper: CameraCalibration) -> None:
    """With Gaussian corner noise of σ = 0.2 px on exact projections, the scatter of 300 fitted poses matches the
    covariance σ²(JᵀJ)⁻¹ the detector reports (each of the 6 standard deviations within ±20 %)."""
    T = centred(PANEL_4X4, (0.05, 0.02, 0.5), (8.0, 5.0, 10.0))
    obj = np.array(BoardDetector([PANEL_4X4], gripper,
                                 VisionConfig()).boards[PANEL_4X4.name][1].getObjPoints()).reshape(-1, 3)
    exact = -pose.reprojection(obj, np.zeros((len(obj), 2)), T, gripper.K, gripper.dist)
    detector = BoardDetector([PANEL_4X4], gripper, VisionConfig(sigma_floor_px=0.0))
    rng = np.random.default_rng(0)
    estimates, covariances = [], []
    for _ in range(300):
        bp = detector.board_pose(PANEL_4X4.name, obj, exact + rng.normal(0.0, 0.2, exact.shape))
        assert not isinstance(bp, str)
        estimates.append(
            np.r_[bp.T_camera_board[:3, 3] - T[:3, 3], pose.rotation_vector(bp.T_camera_board[:3, :3] @ T[:3, :3].T)]
        )
        covariances.append(bp.covariance)
    scatter = np.std(estimates, axis=0)
    predicted = np.sqrt(np.diag(np.mean(covariances, axis=0)))
    np.testing.assert_allclose(scatter, predicted, rtol=0.2)


@pytest.mark.parametrize("refine", [False, True])
def test_aspect_is_refined_from_the_boards(gripper: CameraCalibration, refine: bool) -> None:
    """A true camera whose fy is 0.15 % above the calibration's: the PBVS pair's relative position across the
    image is 0.24 mm off with the calibration as told (0.4 mm with cornerSubPix's inward corners); refined from the
    boards over a few frames, within 0.1 mm, and the estimate of fy/fx within 0.03 % of the truth."""
    true = CameraCalibration.nominal(next(c for c in CELL.cameras if c.name == "gripper"))
    K = true.K.copy()
    K[1, 1] *= 1.0015
    cam = CameraModel(K, true.dist, true.width, true.height)
    T_move = centred(PANEL_4X4, (0.02, 0.15, 0.5), (0.0, 0.0, 0.0))
    T_ref = centred(PANEL_3X8, (0.0, -0.17, 0.5), (0.0, 0.0, 90.0))
    detector = BoardDetector(BOARDS, gripper, VisionConfig(refine_aspect=refine))
    rng = np.random.default_rng(4)
    for _ in range(4):
        found = detector.detect(render(cam, np.eye(4), [(PANEL_4X4, T_move), (PANEL_3X8, T_ref)], [], rng))
    est = np.linalg.inv(found.poses[PANEL_3X8.name].T_camera_board) @ found.poses[PANEL_4X4.name].T_camera_board
    true_rel = np.linalg.inv(T_ref) @ T_move
    off_mm = float(np.linalg.norm(est[:2, 3] - true_rel[:2, 3]) * 1e3)
    if refine:
        assert off_mm < 0.1
        assert abs(detector.aspect - 1.0015) < 3e-4
    else:
        assert off_mm > 0.2 and detector.aspect == 1.0


def test_an_outlying_marker_is_left_out(gripper: CameraCalibration) -> None:
    """A false decode of one of the board's ids far from the board (as DICT_ARUCO_ORIGINAL gives now and then inside
    another board): the fit leaves that marker out and the pose is as good as without it; with too few markers left
    the rejection says what was tried."""
    T = centred(PANEL_4X4, (0.05, 0.02, 0.5))
    image = render(model(gripper), np.eye(4), [(PANEL_4X4, T)], [], np.random.default_rng(3))
    detector = BoardDetector([PANEL_4X4], gripper, VisionConfig(refine_aspect=False))
    clean = detector.detect(image).poses[PANEL_4X4.name]
    obj = np.vstack([clean.obj, clean.obj[:4]])  # marker 0 again ...
    img = np.vstack([clean.img, clean.img[:4] + [600.0, -300.0]])  # ... decoded 600 px away
    bp = detector.board_pose(PANEL_4X4.name, obj, img)
    assert not isinstance(bp, str)
    assert bp.outliers == 1 and bp.markers == 16 and bp.reprojection_error_px < 0.5
    assert errors(bp.T_camera_board, clean.T_camera_board)[0] < 0.01
    few = detector.board_pose(PANEL_4X4.name, np.vstack([obj[:8], obj[-4:]]), np.vstack([img[:8], img[-4:]]))
    assert isinstance(few, str) and "reprojection error" in few
    strict = BoardDetector([PANEL_4X4], gripper, VisionConfig(refine_aspect=False, min_markers=2))
    # two markers in different rows and columns (two in one row are refused: the tilt about it is not measured)
    first = obj[0, :2]
    other = next(4 * i for i in range(1, 16) if np.all(np.abs(obj[4 * i, :2] - first) > 0.01))
    pick = np.r_[0:4, other:other + 4, len(obj) - 4:len(obj)]
    few = strict.board_pose(PANEL_4X4.name, obj[pick], img[pick])
    assert not isinstance(few, str) and few.outliers == 1
    in_a_row = next(4 * i for i in range(1, 16) if abs(obj[4 * i, 1] - first[1]) < 0.01)
    pick = np.r_[0:4, in_a_row:in_a_row + 4, len(obj) - 4:len(obj)]
    assert "all in one row" in str(strict.board_pose(PANEL_4X4.name, obj[pick], img[pick]))
