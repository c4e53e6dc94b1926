"""Markers found on a reduced frame, corners refined at full resolution (detector.py, ``vision.detect_downscale``;
issue 17, the gripper camera's rate), on tests/renderer.py's frames: the same markers as the full-resolution search,
the same corners within a small tolerance, and so the same poses."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from services.common.cell import BoardSpec, PoseSpec
from services.common.config import VisionConfig
from services.vision import detector as detector_mod
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import BoardDetector
from tests.renderer import Board, Look, render
from tests.test_vision_aspect import _frames, _placed
from tests.test_vision_renderer import CFG, _board, _camera

GRIPPER = CameraCalibration.nominal(CFG.cell().camera("gripper"))
BOARDS = [b for p in CFG.description.panels for b in p.boards] + [b for n in CFG.description.nests for b in n.boards]


def _settings(refinement: str, downscale: int) -> VisionConfig:
    return VisionConfig(corner_refinement=refinement, corner_refinement_by_camera={},  # type: ignore[arg-type]
                        detect_downscale=downscale, detect_downscale_by_camera={})


def _corners(detector: BoardDetector, image: np.ndarray) -> dict[int, np.ndarray]:
    """Every marker's refined corners (4, 2) [px] by id."""
    corners, ids, _ = detector.markers(image, "DICT_ARUCO_ORIGINAL")
    return {} if ids is None else {int(i): c.reshape(4, 2) for i, c in zip(ids.ravel(), corners, strict=True)}


def _far(spec: BoardSpec, z: float) -> tuple[list[tuple[BoardSpec, np.ndarray]], np.ndarray]:
    """The board ``z`` [m] from the gripper camera, a little off-axis and turned, and its frame."""
    T = PoseSpec(xyz=[-0.05, -0.04, z], rpy_deg=[4.0, -3.0, 12.0]).matrix()
    board = Board(spec.cols, spec.rows, spec.marker_length, spec.gap, spec.first_id)
    return [(spec, T)], render(_camera("gripper"), [(board, T)], Look(), np.random.default_rng(0))


def test_the_gripper_reduces_by_default_and_the_overhead_does_not() -> None:
    """The cell's settings: the gripper camera (PBVS, ~10-20 Hz) finds markers on the half frame; the overhead
    (localise on trigger, 25 mm markers ~40 px wide at 3.2 m) on the full one; "apriltag"'s whole-frame search is
    never reduced."""
    overhead = CameraCalibration.nominal(CFG.cell().camera("overhead"))
    assert BoardDetector(BOARDS, GRIPPER, CFG.vision).downscale == 2
    assert BoardDetector(BOARDS, overhead, CFG.vision).downscale == 1
    april = msgspec.structs.replace(CFG.vision, corner_refinement="apriltag", corner_refinement_by_camera={})
    assert BoardDetector(BOARDS, GRIPPER, april).downscale == 1


@pytest.mark.parametrize("refinement", ["subpix", "edges"])
def test_the_pbvs_pair_gives_the_same_markers_and_corners(refinement: str) -> None:
    """The gripper's PBVS pair at 0.5 m (3 noise seeds): the half frame finds every marker the full one does, and the
    corners refined at full resolution agree, RMS and worst: within 0.005 and 0.03 px for the fitted edges (their
    profiles start from the coarse corners; today 0.003 and 0.022 px), 0.02 and 0.1 px for cornerSubPix (it stops
    once a step is under 0.1 px; today 0.009 and 0.04 px)."""
    placed = _placed("gripper")
    full = BoardDetector([b for b, _ in placed], GRIPPER, _settings(refinement, 1))
    half = BoardDetector([b for b, _ in placed], GRIPPER, _settings(refinement, 2))
    rms, worst = (0.005, 0.03) if refinement == "edges" else (0.02, 0.1)
    for image in _frames("gripper", placed, 3):
        a, b = _corners(full, image), _corners(half, image)
        assert len(a) == sum(s.cols * s.rows for s, _ in placed) and set(b) == set(a), (sorted(a), sorted(b))
        d = np.array([a[i] - b[i] for i in a])
        assert np.sqrt(np.mean(d**2)) < rms and np.abs(d).max() < worst, (np.sqrt(np.mean(d**2)), np.abs(d).max())
    assert not half.edge_fallbacks


def test_the_pbvs_pair_keeps_its_accuracy() -> None:
    """The relative pose PBVS uses, from the half frame's markers with the gripper's fitted edges, is the full frame's
    within 2 µm in position and 0.001° (a twentieth of the issue's goals, 0.05 mm and 0.02°; 0.0001-0.0007° today)."""
    placed = _placed("gripper")
    (moving, _), (reference, _) = placed
    detectors = [BoardDetector([b for b, _ in placed], GRIPPER, _settings("edges", s)) for s in (1, 2)]
    for image in _frames("gripper", placed, 2):
        rel = []
        for detector in detectors:
            poses = detector.detect(image).poses
            rel.append(np.linalg.inv(poses[reference.name].T_camera_board) @ poses[moving.name].T_camera_board)
        assert np.abs(rel[0][:3, 3] - rel[1][:3, 3]).max() < 2e-6
        assert np.degrees(np.abs(rel[0][:3, :3] - rel[1][:3, :3]).max()) < 1e-3


@pytest.mark.parametrize(("board", "z"), [("tip_4x4", 0.3), ("tip_4x4", 0.6), ("tip_3x8", 0.6), ("tip_3x8", 1.5),
                                        ("tip_3x8", 2.0), ("tip_3x8", 2.5)])
def test_no_marker_is_lost_near_or_far(board: str, z: float, monkeypatch: pytest.MonkeyPatch) -> None:
    """Single boards from the nearest (0.3 m) through the smallest markers the gripper sees at work (25 mm at 0.6 m,
    ~100 px wide) to far beyond (2.5 m, ~25 px): the reduced search finds every marker the full one does. Markers
    under 48 px (from ~1.3 m) send the frame to the full search; without it the half frame finds all 24 at 1.5 m
    (~40 px) but loses 5 and 12 at 2 and 2.5 m, which this test sees."""
    _, spec = _board(board)
    _, image = _far(spec, z)  # type: ignore[arg-type]

    def found(downscale: int) -> tuple[set[int], int]:
        detector = BoardDetector([spec], GRIPPER, _settings("edges", downscale))  # type: ignore[list-item]
        return set(_corners(detector, image)), detector.full_searches

    (full, _), (half, searched_again) = found(1), found(2)
    in_view = 10 if z < 0.5 else spec.cols * spec.rows  # type: ignore[attr-defined]  # at 0.3 m the 4x4 leaves the image
    assert len(full) >= in_view and half == full, (sorted(full), sorted(half))
    assert searched_again == (z > 1.0)
    if z > 1.5:
        monkeypatch.setattr(detector_mod, "MIN_REDUCED_SIDE_PX", 0.0)
        assert len(found(2)[0]) < len(full)


def test_a_frame_without_markers_is_searched_again_at_full_resolution() -> None:
    """Nothing found on the half frame is not taken as nothing there: the full frame is searched (and counted)."""
    detector = BoardDetector(BOARDS, GRIPPER, _settings("edges", 2))
    blank = np.full((2048, 2448), 128, np.uint8)
    assert detector.detect(blank).markers == 0 and detector.full_searches == 1
