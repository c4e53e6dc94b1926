"""Shared pieces of the motion benchmarks: the default transport as a plan request, a perfect robot."""

from __future__ import annotations

import numpy as np

import schemas
from services.common.cell import Cell
from services.common.frames import matrix_to_pose
from services.common.transport import default_transport


def pose(T: np.ndarray, child: str = "tool") -> schemas.Pose:
    p, q = matrix_to_pose(T)
    return schemas.Pose(parent="world", child=child, p=list(p), q=list(q))


def transport_request(cell: Cell, nest: str = "assembly_a", panel: str = "tip",
                      **kw) -> tuple[np.ndarray, schemas.PlanRequest]:
    """Start configuration (above the pick-up nest) and the six-waypoint transport to above ``nest``."""
    q0 = cell.joint_pose("above_pickup")
    wps = default_transport(cell, cell.kinematics.fk(q0, "tool"), nest, panel)
    return q0, schemas.PlanRequest(waypoints=[pose(T) for T in wps], **kw)


def grasp(cell: Cell, panel: str = "tip") -> np.ndarray:
    """T_tool_panel of a panel held at its grasp pose."""
    return np.linalg.inv(cell.panel(panel).T_panel_grasp.matrix())


def stats_ms(samples_s: list[float]) -> dict[str, float]:
    a = np.asarray(samples_s) * 1e3
    return {"p50": round(float(np.percentile(a, 50)), 4), "p99": round(float(np.percentile(a, 99)), 4),
            "max": round(float(a.max()), 4), "mean": round(float(a.mean()), 4)}
