"""The cell layout lets PBVS run at the place pose: the gripper camera sees the held panel's 4x4 and the reference.

Geometry only (the nominal cell description, no rendering): each board's centre and outer corners projected through
the nominal gripper camera at the place pose T_world_nest · T_panel_grasp, on the printed side, and not behind the
gripper box's top face, the one thing between the camera and the panel.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.common import config as config_mod
from services.common.cell import BoardSpec
from services.vision import calibration_file

CFG = config_mod.load(environ={})
CELL = CFG.cell()
DESC = CFG.description
CAMERA = CELL.camera("gripper")


def _outline(b: BoardSpec) -> np.ndarray:
    """The board's centre and outer corners in its own frame, homogeneous columns (5)."""
    w = b.cols * b.marker_length + (b.cols - 1) * b.gap
    h = b.rows * b.marker_length + (b.rows - 1) * b.gap
    return np.array([[w / 2, h / 2, 0, 1], [0, 0, 0, 1], [w, 0, 0, 1], [w, h, 0, 1], [0, h, 0, 1]], dtype=float).T


def _boards_at(T_world_carrier: np.ndarray, boards: list[BoardSpec]) -> dict[str, tuple[BoardSpec, np.ndarray]]:
    return {b.name: (b, T_world_carrier @ b.T_carrier_board.matrix()) for b in boards}


def _place(panel: str, nest: str) -> np.ndarray:
    return CELL.nest(nest).T_world_nest.matrix() @ CELL.panel(panel).T_panel_grasp.matrix()


def _scene(panel: str, nest: str, placed: list[tuple[str, str]]) -> dict[str, tuple[BoardSpec, np.ndarray]]:
    """Every board's world pose with ``panel`` at its place pose in ``nest`` and ``placed`` (panel, nest) nominal."""
    out: dict[str, tuple[BoardSpec, np.ndarray]] = {}
    for n in DESC.nests:
        out |= _boards_at(n.T_world_nest.matrix(), n.boards)
    for p, n in [*placed, (panel, nest)]:
        out |= _boards_at(CELL.nest(n).T_world_nest.matrix(), CELL.panel(p).boards)
    return out


def _seen(T_world_tool: np.ndarray, boards: dict[str, tuple[BoardSpec, np.ndarray]]) -> set[str]:
    """Boards wholly in the gripper camera's image, printed face towards it, none of it behind the gripper's top."""
    T_camera_world = np.linalg.inv(T_world_tool @ CAMERA.T_mount_camera.matrix())
    K = CAMERA.K()
    bx, by, bz = DESC.tool.box_size
    seen = set()
    for name, (b, T_world_board) in boards.items():
        P_world = T_world_board @ _outline(b)
        P = (T_camera_world @ P_world)[:3]
        if not (P[2] > 0.05).all():
            continue
        cam_in_board = np.linalg.inv(T_world_board) @ np.linalg.inv(T_camera_world)[:, 3]
        if cam_in_board[2] >= 0:  # the printed face is the board's -z side
            continue
        uv = (K @ P)[:2] / P[2]
        if not ((uv[0] >= 0) & (uv[0] < CAMERA.width) & (uv[1] >= 0) & (uv[1] < CAMERA.height)).all():
            continue
        # the ray camera -> point crosses the gripper box's top face (tool z = -box height) inside the box?
        T_tool_world = np.linalg.inv(T_world_tool)
        c = (T_tool_world @ np.linalg.inv(T_camera_world)[:, 3])[:3]
        hidden = False
        for p in (T_tool_world @ P_world)[:3].T:
            s = (-bz - c[2]) / (p[2] - c[2])
            if 0 < s < 1:
                x = c + s * (p - c)
                hidden |= abs(x[0]) < bx / 2 and abs(x[1]) < by / 2
        if not hidden:
            seen.add(name)
    return seen


def test_panel_1_place_pose_sees_its_4x4_and_the_nest_reference() -> None:
    seen = _seen(_place("tip", "assembly_a"), _scene("tip", "assembly_a", []))
    assert {"tip_4x4", "nest_a_ref"} <= seen, seen


def test_panel_2_place_pose_sees_its_4x4_and_the_first_panels_3x8() -> None:
    seen = _seen(_place("mid", "assembly_b"), _scene("mid", "assembly_b", [("tip", "assembly_a")]))
    assert {"mid_4x4", "tip_3x8"} <= seen, seen


def test_the_job_boards_are_what_the_default_job_pairs() -> None:
    """The configured job's reference boards are the ones the camera sees (nest_a_ref, then the first panel's 3x8)."""
    assert [p[2] for p in CFG.process.panels] == ["nest_a_ref", "tip_3x8"]


@pytest.mark.parametrize("panel", [p.name for p in DESC.panels])
def test_panel_boards_lie_on_the_panel(panel: str) -> None:
    spec = CELL.panel(panel)
    for b in spec.boards:
        P = b.T_carrier_board.matrix() @ _outline(b)
        assert (np.abs(P[0]) < spec.size[0] / 2).all() and (np.abs(P[1]) < spec.size[1] / 2).all(), b.name
        assert b.T_carrier_board.matrix()[2,
                                          2] == pytest.approx(-1.0), f"{b.name}: z into the carrier (printed face up)"


def test_nest_reference_boards_are_on_the_nest_outside_the_panel() -> None:
    half = CELL.panel("tip").size[0] / 2
    for nest in ("assembly_a", "assembly_b"):
        spec = CELL.nest(nest)
        for b in spec.boards:
            P = b.T_carrier_board.matrix() @ _outline(b)
            assert (np.abs(P[0]) < spec.size[0] / 2).all() and (np.abs(P[1]) < spec.size[1] / 2).all(), b.name
            assert (P[0] < -half).all(), f"{b.name} is under the panel"


def test_gripper_clears_the_first_panel_when_placing_the_second() -> None:
    """The gripper box (longer than the panel) over panel 2 stays clear of panel 1 by motion's nest/panel security
    distance, so its barrier does not hold the second panel off its nest."""
    bx = DESC.tool.box_size[0]
    gripper_min_x = _place("mid", "assembly_b")[0, 3] - bx / 2
    panel_1_max_x = CELL.nest("assembly_a").T_world_nest.matrix()[0, 3] + CELL.panel("tip").size[0] / 2
    assert gripper_min_x - panel_1_max_x >= CFG.motion.nest_security_distance


def test_gripper_calibration_file_is_the_nominal_mount() -> None:
    calib = calibration_file.load(calibration_file.path_of(CFG.vision.path("calibration_dir"), "gripper"), CAMERA)
    np.testing.assert_allclose(calib.T, CAMERA.T_mount_camera.matrix(), atol=1e-9)
