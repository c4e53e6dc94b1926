"""Boards partly hidden (issue 17): a flat occluder on a board's print (tests/renderer.py's Occluder), 10-50 % of the
board at its edge or across its middle. Each board is measured within twice the goals or rejected with a reason the
service logs, never a silently wrong pose. bench/vision.py --occlusion prints the whole table (more faces, seeds)."""

from __future__ import annotations

import numpy as np
import pytest

from services.common.cell import BoardSpec, PoseSpec
from services.vision import pbvs, pose
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import BoardDetector, Detections
from tests.renderer import Board, Occluder, expose, scene
from tests.renderer import Look as RenderLook
from tests.test_vision_aspect import _placed
from tests.test_vision_renderer import CFG, _board, _camera

PAIR = _placed("gripper")  # the PBVS pair at 0.5 m: the held panel's 4x4 and the nest's 2x4 reference board
PAIR_GOAL_2X = (0.1, 0.04, 0.2)  # in plane [mm], about the normal [deg], depth [mm]: twice issue 17's
FACES = {"grey": 128.0, "black": 20.0}  # black: the occluder's edge merges with the markers' borders


PLACES = [("edge", 0.1), ("edge", 0.3), ("edge", 0.5), ("middle", 0.1), ("middle", 0.3), ("middle", 0.5),
          ("sliver", 0.0)]  # sliver: the occluder's edge 1 mm into the second column's markers


def _occluder(spec: BoardSpec, where: str, share: float, face: str) -> Occluder:
    """bench/vision.py's occluders: hiding ``share`` of the board from its left edge or across its middle, or its
    first column and 1 mm of the second's markers (their contours then follow the occluder's edge)."""
    if where == "sliver":
        share = (spec.marker_length + spec.gap + 1e-3) / (spec.cols * spec.marker_length + (spec.cols - 1) * spec.gap)
    shape = Occluder.across(share) if where == "middle" else Occluder.edge_on(share)
    return Occluder(shape.box, FACES[face])


def _why(det: Detections, board: str) -> str:
    return det.rejected.get(board) or det.rejected.get("frame") or ""


@pytest.mark.parametrize("face", list(FACES))
@pytest.mark.parametrize(("where", "share"), PLACES)
@pytest.mark.parametrize("hidden", [0, 1])
def test_a_partly_hidden_pbvs_board_is_measured_or_rejected(hidden: int, where: str, share: float, face: str) -> None:
    """The gripper's PBVS pair with the held 4x4 (0) or the reference 2x4 (1) partly hidden, the cell's settings: the
    pair's relative pose is within twice the goals, or it is refused naming the board and why; the other board is
    found whole. Before markers cut by the occluder's edge were left out and boards seen in one column refused, the
    slivers put the pair 0.4 mm off in plane and 3.9 mm in depth (the 4x4), 5.6 and 39 mm (the 2x4)."""
    cam = CFG.cell().camera("gripper")
    camera = _camera("gripper")
    drawn = [(Board(b.cols, b.rows, b.marker_length, b.gap, b.first_id,
                    occluders=(_occluder(b, where, share, face),) if i == hidden else ()), T)
             for i, (b, T) in enumerate(PAIR)]
    (moving, T_moving), (reference, T_ref) = PAIR
    truth = np.linalg.inv(T_ref) @ T_moving
    detector = BoardDetector([b for b, _ in PAIR], CameraCalibration.nominal(cam), CFG.vision)
    det = detector.detect(expose(scene(camera, drawn), camera, RenderLook(), np.random.default_rng(0)))
    other = PAIR[1 - hidden][0]
    assert det.poses[other.name].markers == other.cols * other.rows
    rel = pbvs.relative(det, moving.name, reference.name)
    if isinstance(rel, str):
        assert PAIR[hidden][0].name in rel and rel.split(": ", 1)[1], rel
        return
    e = (rel[:3, 3] - truth[:3, 3]) * 1e3
    about = float(np.degrees(pose.rotation_vector(rel[:3, :3] @ truth[:3, :3].T)[2]))
    errors = (float(np.hypot(e[0], e[1])), abs(about), abs(float(e[2])))
    assert all(x <= g for x, g in zip(errors, PAIR_GOAL_2X, strict=True)), (errors, det.poses[PAIR[hidden][0].name])


@pytest.mark.parametrize("face", list(FACES))
@pytest.mark.parametrize(("where", "share"), PLACES)
def test_a_partly_hidden_overhead_board_is_measured_or_rejected(where: str, share: float, face: str) -> None:
    """The overhead camera's 3x8 at 3.2 m (its distortion, "apriltag_roi"), partly hidden: within twice the unhidden
    board's error (0.05 mm across the line of sight; along it 0.15 mm, under 100 ppm of range, 0.32 mm) or 3 of the σ
    it reports, whichever is larger (a single frame tells the board's range to 0.38 mm, 1 σ, unhidden; 0.57 mm with
    half its columns hidden, and it is 0.70 mm off then), or rejected with a reason. Before markers cut by the
    occluder's edge were left out, 1 mm of one column hidden put it 2.4 mm off."""
    board, spec = _board("tip_3x8")
    cam = CFG.cell().camera("overhead")
    camera = _camera("overhead")
    T = PoseSpec(xyz=[0.3, -0.2, 3.2], rpy_deg=[2.0, -1.0, 30.0]).matrix()
    hidden = Board(board.cols, board.rows, board.marker_length, board.gap, board.first_id,
                   occluders=(_occluder(spec, where, share, face),))  # type: ignore[arg-type]
    detector = BoardDetector([spec], CameraCalibration.nominal(cam), CFG.vision)  # type: ignore[list-item]
    det = detector.detect(expose(scene(camera, [(hidden, T)]), camera, RenderLook(), np.random.default_rng(0)))
    bp = det.poses.get("tip_3x8")
    if bp is None:
        assert _why(det, "tip_3x8"), det
        return
    e = (bp.T_camera_board[:3, 3] - T[:3, 3]) * 1e3
    sigma = 1e3 * np.sqrt([max(bp.covariance[0, 0], bp.covariance[1, 1]), bp.covariance[2, 2]])
    assert np.hypot(e[0], e[1]) <= max(0.1, 3 * sigma[0]) and abs(e[2]) <= max(0.32, 3 * sigma[1]), (e, sigma)
