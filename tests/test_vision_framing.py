"""The gripper camera's framing at the place step (issue 17, item 6): every board PBVS uses there is at least 5 % of the
image inside its edges, so a pose error or a tilt of the held panel does not push a marker out of the frame.

Geometry only (the nominal cell description, the nominal gripper camera, no rendering): each board's outer corners
projected at the seated place pose and 5 cm above it (pre_place), the held panel moving with the tool."""

from __future__ import annotations

import numpy as np
import pytest

from services.common import config as config_mod
from services.common.cell import BoardSpec

CFG = config_mod.load(environ={})
CELL = CFG.cell()
CAMERA = CELL.camera("gripper")
MARGIN = 0.05  # of the image's width and height
PRE_PLACE_M = 0.05  # pre_place: 5 cm above the nest (services/process/tables.py)


def _corners(b: BoardSpec) -> np.ndarray:
    """The board's outer corners in its own frame, homogeneous columns (4)."""
    w = b.cols * b.marker_length + (b.cols - 1) * b.gap
    h = b.rows * b.marker_length + (b.rows - 1) * b.gap
    return np.array([[0, 0, 0, 1], [w, 0, 0, 1], [w, h, 0, 1], [0, h, 0, 1]], dtype=float).T


def margin(T_world_tool: np.ndarray, T_world_board: np.ndarray, b: BoardSpec) -> float:
    """The board's least distance inside the image's edges, as a share of the image's width or height."""
    T_camera_world = np.linalg.inv(T_world_tool @ CAMERA.T_mount_camera.matrix())
    P = (T_camera_world @ T_world_board @ _corners(b))[:3]
    assert (P[2] > 0).all(), f"{b.name} is behind the camera"
    uv = (CAMERA.K() @ P)[:2] / P[2]
    return float(min(uv[0].min() / CAMERA.width, 1.0 - uv[0].max() / CAMERA.width,
                     uv[1].min() / CAMERA.height, 1.0 - uv[1].max() / CAMERA.height))


def _cases() -> list[tuple[str, str, str, list[tuple[str, str]]]]:
    """The job's placements: (panel, nest, reference board, panels placed before with their nests)."""
    job = [tuple(p) for p in CFG.process.panels]
    return [(panel, nest, ref, [(p, n) for p, n, _ in job[:i]]) for i, (panel, nest, ref) in enumerate(job)]


@pytest.mark.parametrize("height_m", [0.0, PRE_PLACE_M])
@pytest.mark.parametrize(("panel", "nest", "reference", "placed"), _cases())
def test_every_place_board_is_well_inside_the_gripper_image(panel: str, nest: str, reference: str,
                                                            placed: list[tuple[str, str]], height_m: float) -> None:
    """The held panel's 4x4 (the moving board) and the reference board are each ≥ 5 % of the image inside its edges,
    seated and at pre_place (the 4x4 was 0.3 %, 8 px, ~2 mm at 0.5 m, when centred at panel x -0.85)."""
    T_world_place = CELL.nest(nest).T_world_nest.matrix() @ CELL.panel(panel).T_panel_grasp.matrix()
    T_world_tool = T_world_place.copy()
    T_world_tool[2, 3] += height_m
    T_world_panel = T_world_tool @ np.linalg.inv(CELL.panel(panel).T_panel_grasp.matrix())
    moving = next(b for b in CELL.panel(panel).boards if b.cols == 4 and b.rows == 4)
    carriers = {b.name: (CELL.nest(n).T_world_nest.matrix(), b) for p, n in placed for b in CELL.panel(p).boards}
    carriers |= {b.name: (CELL.nest(nest).T_world_nest.matrix(), b) for b in CELL.nest(nest).boards}
    T_world_carrier, ref = carriers[reference]
    margins = {moving.name: margin(T_world_tool, T_world_panel @ moving.T_carrier_board.matrix(), moving),
               ref.name: margin(T_world_tool, T_world_carrier @ ref.T_carrier_board.matrix(), ref)}
    assert min(margins.values()) >= MARGIN, margins
