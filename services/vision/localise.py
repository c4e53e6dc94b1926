"""Panels and nests in the world from board poses: T_world_panel = T_world_camera · T_camera_board · T_board_panel.

A target seen through several boards is one rigid object: its pose in the camera is fitted to the corners of all
its boards at once (Levenberg-Marquardt from the boards' weighted mean), so the boards' separation (1.65 m on a
panel) constrains the tilt that one small board leaves loose, and a board's tilt error does not swing the panel's
origin a metre away. Frames are then averaged. The confidence is a heuristic in 0..1: the fraction of frames in which
the target was seen, times the fraction of its markers seen, divided by 1 + RMS/``RMS_SCALE_PX`` + the frames'
spread over ``SPREAD_SCALE_M`` and ``SPREAD_SCALE_RAD``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from services.common.cell import BoardSpec, CellDescription, CellError
from services.common.frames import inverse
from services.vision import pose
from services.vision.detector import Detections

RMS_SCALE_PX = 1.0
SPREAD_SCALE_M = 0.003
SPREAD_SCALE_RAD = np.radians(0.3)


@dataclass(frozen=True)
class Target:
    """A panel type or a nest, and its boards with T_carrier_board."""

    kind: str  # "panel" or "nest"
    name: str
    boards: dict[str, np.ndarray]  # board name -> T_target_board
    markers: int  # markers on all its boards


def targets(description: CellDescription, kind: str) -> list[Target]:
    carriers = description.panels if kind == "panel" else [n for n in description.nests if n.boards]
    return [_target(kind, c.name, c.boards) for c in carriers]


def _target(kind: str, name: str, boards: Sequence[BoardSpec]) -> Target:
    return Target(kind, name, {b.name: b.T_carrier_board.matrix() for b in boards},
                  sum(b.cols * b.rows for b in boards))


def find_target(description: CellDescription, kind: str, name: str) -> Target:
    for t in targets(description, kind):
        if t.name == name:
            return t
    known = [t.name for t in targets(description, kind)]
    raise CellError(f"no {kind} {name!r} with boards in the cell description; known: {known}")


@dataclass(frozen=True)
class Estimate:
    """The target's pose from one frame."""

    T_world_target: np.ndarray
    boards: list[str]
    markers: int
    rms_px: float  # of the joint fit
    spread_m: float  # of the single boards' estimates from the joint one
    spread_rad: float
    board_rms_px: dict[str, float]  # each board's corners under the joint fit: a board where the geometry does not
    # put it (a different panel, a board moved or stuck on wrong) shows here, however well it fits alone
    gap_m: dict[str, float]  # each pair of boards: their distance across the line of sight from what the geometry says

def estimate(
    target: Target, detections: Detections, T_world_camera: np.ndarray, K: np.ndarray, dist: np.ndarray
) -> Estimate | None:
    """The target's pose in the world from one frame's board poses; None if none of its boards was accepted."""
    singles, w_p, w_r, names, obj, img = [], [], [], [], [], []
    for name, T_target_board in target.boards.items():
        bp = detections.poses.get(name)
        if bp is None:
            continue
        T_board_target = inverse(T_target_board)
        cov_p = pose.point_covariance(bp.T_camera_board, bp.covariance, T_board_target[:3, 3])
        singles.append(bp.T_camera_board @ T_board_target)
        w_p.append(1.0 / max(float(np.trace(cov_p)), 1e-18))
        w_r.append(1.0 / max(float(np.trace(bp.covariance[3:, 3:])), 1e-18))
        names.append(name)
        obj.append(bp.obj @ T_target_board[:3, :3].T + T_target_board[:3, 3])
        img.append(bp.img)
    if not singles:
        return None
    T = pose.mean_pose(singles, w_r)
    T[:3, 3] = sum(w * P[:3, 3] for w, P in zip(w_p, singles, strict=True)) / sum(w_p)
    obj_all, img_all = np.concatenate(obj), np.concatenate(img)
    if len(singles) > 1:
        rvec, tvec = pose.rvec_tvec(T)
        rvec, tvec = cv2.solvePnPRefineLM(obj_all, img_all, K, dist, rvec, tvec)
        T = pose.matrix(rvec, tvec)
    # each pair of boards: where one sees the other, across the line of sight, against where the geometry (turned as
    # the joint fit has the target) puts it. Depth is left out (a single board's is the loosest); across the line of
    # sight a board's position is good to a fraction of a millimetre, and no turn of the target absorbs a wrong length
    gap = {}
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            seen = detections.poses[names[j]].T_camera_board[:3, 3] - detections.poses[names[i]].T_camera_board[:3, 3]
            meant = T[:3, :3] @ (target.boards[names[j]][:3, 3] - target.boards[names[i]][:3, 3])
            gap[f"{names[i]}-{names[j]}"] = float(np.linalg.norm((seen - meant)[:2]))
    residuals = pose.reprojection(obj_all, img_all, T, K, dist)
    sizes = np.cumsum([0] + [len(o) for o in obj])
    per_board = {n: pose.rms(residuals[a:b]) for n, a, b in zip(names, sizes[:-1], sizes[1:], strict=True)}
    dp, dr = pose.spread(singles, T)
    return Estimate(T_world_camera @ T, names, len(obj_all) // 4, pose.rms(residuals), dp, dr, per_board, gap)


def contradiction(target: Target, est: Estimate, max_board_px: float, max_gap_m: float) -> str:
    """Why the boards seen contradict the target's geometry ('' if they agree): a board whose corners the target
    fitted to all its boards misses by more than ``max_board_px`` RMS, or two boards further apart across the line
    of sight than the geometry puts them by more than ``max_gap_m``."""
    if len(est.boards) < 2:
        return ""
    off = [f"{b} {r:.1f} px off the pose fitted to all its "
           "boards" for b, r in est.board_rms_px.items() if r > max_board_px]
    off += [f"{pair.replace('-', ' and ')} {1e3 * g:.1f} mm further apart than its geometry says"
            for pair, g in est.gap_m.items() if g > max_gap_m]
    if not off:
        return ""
    return (f"the boards of {target.kind} {target.name!r} disagree with its geometry: {'; '.join(off)} (at most "
            f"{max_board_px:.1f} px, {1e3 * max_gap_m:.1f} mm): another panel, or a board moved")


def tilt_deg(est: Estimate) -> float:
    """The angle between the target's z (out of a panel's top face) and the world's up [deg]."""
    return float(np.degrees(np.arccos(np.clip(est.T_world_target[2, 2], -1.0, 1.0))))


def others_seen(description: CellDescription, kind: str, name: str, detections: Sequence[Detections]) -> list[str]:
    """The other targets of ``kind`` whose boards were accepted in these frames (a wrong panel on the nest)."""
    return [t.name for t in targets(description, kind)
            if t.name != name and any(b in d.poses for d in detections for b in t.boards)]


@dataclass(frozen=True)
class Localisation:
    T_world_target: np.ndarray
    confidence: float
    frames: int
    boards: list[str]
    spread_m: float  # boards and frames
    spread_rad: float


def combine(target: Target, estimates: Sequence[Estimate], frames_asked: int) -> Localisation:
    """The mean of the frames' estimates, with its confidence and spread."""
    if not estimates:
        raise ValueError("no estimates to combine")
    T = pose.mean_pose([e.T_world_target for e in estimates])
    dp, dr = pose.spread([e.T_world_target for e in estimates], T)
    seen = min(float(np.mean([e.markers for e in estimates])) / max(target.markers, 1), 1.0)
    rms = float(np.mean([e.rms_px for e in estimates]))
    penalty = 1.0 + rms / RMS_SCALE_PX + dp / SPREAD_SCALE_M + dr / SPREAD_SCALE_RAD
    confidence = len(estimates) / frames_asked * seen / penalty
    boards = sorted({b for e in estimates for b in e.boards})
    return Localisation(
        T,
        float(confidence),
        len(estimates),
        boards,
        max([dp] + [e.spread_m for e in estimates]),
        max([dr] + [e.spread_rad for e in estimates]),
    )


def best_target(description: CellDescription, kind: str, detections: Sequence[Detections]) -> Target | None:
    """The panel type (or nest) with the most markers accepted over the frames;
    None if none of their boards was seen."""
    best, most = None, 0
    for target in targets(description, kind):
        count = sum(d.poses[b].markers for d in detections for b in target.boards if b in d.poses)
        if count > most:
            best, most = target, count
    return best
