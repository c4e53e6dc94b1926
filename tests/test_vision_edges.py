"""services/vision/edges.py: marker corners from fitted edges, on tests/renderer.py's frames (issue 17, item 2)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.common.boards import dictionary
from services.common.cell import PoseSpec
from services.common.config import VisionConfig
from services.vision import edges
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import BoardDetector, detector_parameters
from services.vision.edges import IMAGE_EDGE, POOR_FIT, refine_edges
from tests.renderer import Look, render
from tests.test_vision_renderer import CFG, _board, _camera, _error_mm

T_045 = PoseSpec(xyz=[-0.05, -0.04, 0.45], rpy_deg=[4.0, -3.0, 12.0]).matrix()


def _corners(blur: float) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...], np.ndarray]:
    """(image, K, cornerSubPix's corners, the true corners in the same order (M, 4, 2)) of the gripper's 4x4 at 0.45
    m."""
    camera = _camera("gripper")
    board, spec = _board("tip_4x4")
    image = render(camera, [(board, T_045)], Look(blur_sigma_px=blur), np.random.default_rng(0))
    detector = cv2.aruco.ArucoDetector(dictionary(spec.dictionary),  # type: ignore[attr-defined]
                                       detector_parameters(VisionConfig()))
    corners, ids, _ = detector.detectMarkers(image)
    grid = cv2.aruco.GridBoard((board.cols, board.rows), board.marker_length, board.gap,
                               cv2.aruco.getPredefinedDictionary(board.dictionary),
                               np.arange(board.first_id, board.first_id + board.cols * board.rows, dtype=np.int32))
    obj, _ = grid.matchImagePoints(corners, ids)
    rvec, _ = cv2.Rodrigues(T_045[:3, :3])
    truth = cv2.projectPoints(obj.reshape(-1, 3), rvec, T_045[:3, 3], camera.K, camera.dist)[0].reshape(-1, 4, 2)
    return image, camera.K, corners, truth


def _offsets(corners: tuple[np.ndarray, ...], truth: np.ndarray) -> tuple[np.ndarray, float]:
    """(mean corner error (u, v) [px], mean error outwards from each marker's centre [px])."""
    c = np.stack([np.asarray(x, float).reshape(4, 2) for x in corners])
    outward = truth - truth.mean(axis=1, keepdims=True)
    outward /= np.linalg.norm(outward, axis=2, keepdims=True)
    return (c - truth).reshape(-1, 2).mean(axis=0), float(np.mean(np.sum((c - truth) * outward, axis=2)))


@pytest.mark.parametrize("blur", [0.5, 1.5])
def test_edge_corners_sit_on_the_true_corners_in_opencvs_pixel_convention(blur: float) -> None:
    """At blur σ 0.5 and 1.5 px the fitted corners are on the projected true corners: no shift (a pixel-convention
    slip would be 0.5 px) and no pull inwards (cornerSubPix's is 0.1-0.4 px, growing with blur), each within 0.02 px
    on average over the board's 64 corners."""
    image, K, coarse, truth = _corners(blur)
    fine, reasons = refine_edges(image, coarse, 5, K, np.zeros(5))
    assert reasons == [None] * len(coarse)
    shift, outwards = _offsets(fine, truth)
    _, subpix_outwards = _offsets(coarse, truth)
    assert np.all(np.abs(shift) < 0.02) and abs(outwards) < 0.02, (shift, outwards)
    assert subpix_outwards < -0.1, subpix_outwards  # what the refinement removes is there to remove


@pytest.mark.parametrize("blur", [0.5, 1.5])
def test_edges_take_the_range_bias_away(blur: float) -> None:
    """The gripper's 4x4 at 0.45 m: the range error with "edges" is within 40 ppm (18 µm) and under a quarter of
    cornerSubPix's (+130 to +340 ppm over blur 0.5-1.5 px); across the line of sight within 5 µm."""
    edges = _error_mm("gripper", "tip_4x4", T_045, Look(blur_sigma_px=blur),
                      settings=VisionConfig(corner_refinement="edges", corner_refinement_by_camera={}))
    subpix = _error_mm("gripper", "tip_4x4", T_045, Look(blur_sigma_px=blur),
                       settings=VisionConfig(corner_refinement="subpix", corner_refinement_by_camera={}))
    assert edges is not None and subpix is not None
    assert abs(edges[2]) < 40e-6 * 450 and abs(edges[2]) < 0.25 * abs(subpix[2]), (edges, subpix)
    assert np.hypot(*edges[:2]) < 0.005, edges


def test_markers_it_cannot_fit_keep_their_coarse_corners_with_the_reason() -> None:
    """A marker whose profiles leave the image keeps its corners (at the image edge); one on a blank image has no
    edges to fit (a poor fit)."""
    image, K, coarse, _ = _corners(0.7)
    square = np.array([[[2.0, 100.0], [102.0, 100.0], [102.0, 200.0], [2.0, 200.0]]], np.float32)
    out, reasons = refine_edges(image, (square, coarse[0]), 5, K, np.zeros(5))
    assert reasons == [IMAGE_EDGE, None] and np.array_equal(out[0], square)
    blank = np.full_like(image, 128)
    out, reasons = refine_edges(blank, coarse[:1], 5, K, np.zeros(5))
    assert reasons == [POOR_FIT] and np.array_equal(out[0], coarse[0])


def test_a_board_with_coarse_corners_keeps_cornersubpixs_covariance(monkeypatch: pytest.MonkeyPatch) -> None:
    """The covariance's floor and board-wide shift are the fitted edges' (0.006, 0.005 px) on a board whose markers were
    all fitted, and cornerSubPix's (0.07, 0.03 px) on one with markers that kept cornerSubPix's corners (here all of
    them: profiles longer than any marker's border), so that its covariance is not ten times too narrow."""
    board, spec = _board("tip_4x4")
    image = render(_camera("gripper"), [(board, T_045)], Look(), np.random.default_rng(0))
    settings = VisionConfig(corner_refinement="edges", corner_refinement_by_camera={})
    calib = CameraCalibration.nominal(CFG.cell().camera("gripper"))
    fitted = BoardDetector([spec], calib, settings)  # type: ignore[list-item]
    assert fitted.detect(image).poses["tip_4x4"].sigma_px == (0.006, 0.005) and not fitted.edge_fallbacks
    monkeypatch.setattr(edges, "MIN_HALF_WIDTH_PX", 1e3)
    coarse = BoardDetector([spec], calib, settings)  # type: ignore[list-item]
    assert coarse.detect(image).poses["tip_4x4"].sigma_px == (0.07, 0.03)
    assert coarse.edge_fallbacks == {edges.TOO_SMALL: 16}


@pytest.mark.parametrize("blur", [0.7, 1.0])
def test_the_overhead_3x8_at_3_2_m_is_fitted_without_range_bias(blur: float) -> None:
    """The overhead camera's 3x8 at 3.2 m (39 px markers, a 5.5 px border: profiles of R 2.5 px, shorter than the blur
    reaches), its default refinement: every marker's edges are fitted and the range error is within 60 ppm (today -8 and
    -25 ppm over 5 seeds). Profiles of under 3 px were refused (cornerSubPix's corners: +1400-2000 ppm), and uncentred
    they found only part of the coarse corners' 0.3-0.5 px error (+660 ppm at blur 1)."""
    board, spec = _board("tip_3x8")
    T = PoseSpec(xyz=[0.3, -0.2, 3.2], rpy_deg=[2.0, -1.0, 30.0]).matrix()
    image = render(_camera("overhead"), [(board, T)], Look(blur_sigma_px=blur), np.random.default_rng(0))
    calib = CameraCalibration.nominal(CFG.cell().camera("overhead"))
    detector = BoardDetector([spec], calib, CFG.vision)  # type: ignore[list-item]
    bp = detector.detect(image).poses["tip_3x8"]
    assert detector.refinement == "edges" and not detector.edge_fallbacks and bp.markers == 24
    assert abs(bp.T_camera_board[2, 3] - T[2, 3]) < 60e-6 * 3.2, 1e3 * (bp.T_camera_board[:3, 3] - T[:3, 3])



def _passes(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """A list that gets one entry per sampling of the image by refine_edges (one a pass)."""
    calls: list[int] = []
    bilinear = edges._bilinear

    def counted(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        calls.append(len(x))  # the edges still moving
        return bilinear(image, x, y)

    monkeypatch.setattr(edges, "_bilinear", counted)
    return calls


@pytest.mark.parametrize("blur", [0.5, 1.5])
def test_the_gripper_markers_profiles_are_sampled_once(monkeypatch: pytest.MonkeyPatch, blur: float) -> None:
    """The gripper's 4x4 at 0.45 m (its markers' profiles of the full HALF_WIDTH_PX, past a 1.5 px blur either side of
    the edge): one pass samples the image, and its corners are on the true ones as above. Sampled again until every
    edge stopped moving (3-4 passes, 0.002 px) they were no better and a PBVS frame's fit took 60 ms instead of 20:
    vision's twists came further apart, PBVS converged at 0.4/s where its gain is 1/s, and the place step's press
    settled with the second panel of tests/test_process_sim.py 0.1-0.2 mm from the first (0.01 mm converged)."""
    image, K, coarse, truth = _corners(blur)
    passes = _passes(monkeypatch)
    fine, reasons = refine_edges(image, coarse, 5, K, np.zeros(5))
    assert reasons == [None] * len(coarse) and passes == [4 * len(coarse)], passes
    shift, outwards = _offsets(fine, truth)
    assert np.all(np.abs(shift) < 0.02) and abs(outwards) < 0.02, (shift, outwards)


def test_short_profiles_are_still_sampled_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """The overhead's 3x8 at 3.2 m (profiles of R 2.5 px, shorter than a blurred edge is wide) still takes the passes:
    its range error (test_the_overhead_3x8_at_3_2_m_is_fitted_without_range_bias) rests on them."""
    board, spec = _board("tip_3x8")
    T = PoseSpec(xyz=[0.3, -0.2, 3.2], rpy_deg=[2.0, -1.0, 30.0]).matrix()
    camera = _camera("overhead")
    image = render(camera, [(board, T)], Look(blur_sigma_px=1.0), np.random.default_rng(0))
    detector = cv2.aruco.ArucoDetector(dictionary(spec.dictionary),  # type: ignore[attr-defined]
                                       detector_parameters(VisionConfig()))
    coarse, _, _ = detector.detectMarkers(image)
    passes = _passes(monkeypatch)
    _, reasons = refine_edges(image, coarse, 5, camera.K, camera.dist)
    assert reasons == [None] * len(coarse) and len(passes) >= 2, passes
