"""Where a simulated panel really lies after its placement, from ``sim/truth``: simulation truth, never a measurement.

The placed panel is the true panel nearest its nest's true centre; its error is its pose in the nest's true frame,
in the plane (x, y, yaw). A panel aligned to a board of a panel placed before it is also judged against that panel
as it truly lies: its true pose relative to it, minus the nominal relative pose of the two nests (what PBVS to the
earlier panel's board aligns). The process keeps it beside the panel's record on a simulated cell; the job
benchmark reports it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

import schemas
from services.common.cell import Cell
from services.common.frames import pose_to_matrix


def true_nest(truth: schemas.SimTruth, nest: str) -> np.ndarray | None:
    return next((pose_to_matrix(p.p, p.q) for p in truth.nests if p.child == nest), None)


def placed_panel(truth: schemas.SimTruth, nest: str) -> np.ndarray | None:
    """The true pose of the panel nearest the centre of ``nest`` (the one placed there); None if none or no nest."""
    T_nest = true_nest(truth, nest)
    if T_nest is None or not truth.panels:
        return None
    poses = [pose_to_matrix(p.p, p.q) for p in truth.panels]
    return min(poses, key=lambda T: float(np.linalg.norm((np.linalg.inv(T_nest) @ T)[:2, 3])))


def carrier_of(cell: Cell, panels: Sequence[schemas.JobPanel], i: int) -> int | None:
    """The index of the panel placed before ``i`` that carries ``i``'s reference board, if a panel's carries it."""
    for j in range(i - 1, -1, -1):
        if any(b.name == panels[i].reference for b in cell.panel(panels[j].panel).boards):
            return j
    return None


def _xy_yaw(T: np.ndarray) -> tuple[list[float], float]:
    return [float(T[0, 3]), float(T[1, 3])], float(np.arctan2(T[1, 0], T[0, 0]))


def placement(cell: Cell, truth: schemas.SimTruth, panels: Sequence[schemas.JobPanel],
              i: int) -> schemas.SimPlacement | None:
    """Panel ``i``'s true placement error in ``truth``; None when the truth does not show it placed."""
    T_true = placed_panel(truth, panels[i].nest)
    T_nest = true_nest(truth, panels[i].nest)
    if T_true is None or T_nest is None:
        return None
    xy, yaw = _xy_yaw(np.linalg.inv(T_nest) @ T_true)
    out = schemas.SimPlacement(stamp=truth.stamp, error_xy=xy, error_yaw=yaw)
    prev = carrier_of(cell, panels, i)
    T_prev = placed_panel(truth, panels[prev].nest) if prev is not None else None
    if prev is not None and T_prev is not None:
        T_prev_nest, T_nest_nominal = (cell.nest(panels[k].nest).T_world_nest.matrix() for k in (prev, i))
        E = np.linalg.inv(np.linalg.inv(T_prev_nest) @ T_nest_nominal) @ np.linalg.inv(T_prev) @ T_true
        out.relative_to = prev
        out.relative_error_xy, out.relative_error_yaw = _xy_yaw(E)
    return out
