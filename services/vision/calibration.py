"""Camera calibration: intrinsics from views of a target, a world camera's mounting from a reference board at a
known pose, and a tool camera's mounting from robot poses (hand-eye).

Targets give (object points [m], image points [px]) per image: an ArUco grid board (``matchImagePoints``, as the
cell's boards), a ChArUco board (its chessboard corners), or a plain checkerboard (its inner corners).
Every result carries its RMS reprojection error [px], which ``calibrate.py`` writes into the camera's file.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from services.common.boards import dictionary
from services.common.cell import BoardSpec
from services.common.frames import inverse
from services.vision import pose
from services.vision.errors import CalibrationFailed

Points = tuple[np.ndarray, np.ndarray]  # object points (N, 3) [m] in the target frame, image points (N, 2) [px]
Target = Callable[[np.ndarray], Points | None]  # image -> its points, None if the target is not found
MIN_VIEWS = 3


def _params() -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.minMarkerPerimeterRate = 0.01
    return params


def grid_target(spec: BoardSpec, min_markers: int = 4) -> Target:
    """An ArUco grid board: the corners of each marker found."""
    from services.common.boards import board_object

    board = board_object(spec)
    detector = cv2.aruco.ArucoDetector(board.getDictionary(), _params())

    def points(image: np.ndarray) -> Points | None:
        corners, ids, _ = detector.detectMarkers(image)
        if ids is None:
            return None
        obj, img = board.matchImagePoints(corners, ids)
        if obj is None or len(obj) < 4 * min_markers:
            return None
        return obj.reshape(-1, 3).astype(np.float32), img.reshape(-1, 2).astype(np.float32)

    return points


def charuco_target(
    cols: int, rows: int, square: float, marker: float, dictionary_name: str = "DICT_5X5_100", min_corners: int = 6
) -> Target:
    """A ChArUco board of cols x rows squares of ``square`` [m] with markers of ``marker`` [m]: its inner corners."""
    board = cv2.aruco.CharucoBoard((cols, rows), square, marker, dictionary(dictionary_name))
    detector = cv2.aruco.CharucoDetector(board)

    def points(image: np.ndarray) -> Points | None:
        corners, ids, _, _ = detector.detectBoard(image)
        if ids is None or len(ids) < min_corners:
            return None
        obj, img = board.matchImagePoints(corners, ids)  # type: ignore[call-overload]
        return obj.reshape(-1, 3).astype(np.float32), img.reshape(-1, 2).astype(np.float32)

    return points


def checkerboard_target(cols: int, rows: int, square: float) -> Target:
    """A checkerboard with cols x rows *inner* corners, ``square`` [m] apart (all corners must be seen)."""
    grid = np.zeros((rows * cols, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square

    def points(image: np.ndarray) -> Points | None:
        found, corners = cv2.findChessboardCornersSB(image, (cols, rows), flags=cv2.CALIB_CB_ACCURACY)
        return (grid.copy(), corners.reshape(-1, 2).astype(np.float32)) if found else None

    return points


def collect(target: Target, images: Sequence[np.ndarray]) -> tuple[list[Points], list[int]]:
    """The points of every image in which the target is found, and the indices of those images."""
    views, used = [], []
    for i, image in enumerate(images):
        found = target(image)
        if found is not None:
            views.append(found)
            used.append(i)
    return views, used


@dataclass(frozen=True)
class Intrinsics:
    K: np.ndarray
    distortion: np.ndarray  # k1 k2 p1 p2 k3
    rms_px: float
    per_view_px: list[float]
    T_camera_target: list[np.ndarray]  # the target's pose in each view


def calibrate_intrinsics(
    views: Sequence[Points], size: tuple[int, int], K_guess: np.ndarray | None = None, flags: int = 0
) -> Intrinsics:
    """cv2.calibrateCamera over the views; ``size`` is (width, height) [px].
    A guess helps with few or planar-ish views."""
    if len(views) < MIN_VIEWS:
        raise CalibrationFailed(f"intrinsics need at least {MIN_VIEWS} views of the target, got {len(views)}")
    obj = [v[0].astype(np.float32) for v in views]
    img = [v[1].astype(np.float32).reshape(-1, 1, 2) for v in views]
    K0 = np.eye(3) if K_guess is None else np.asarray(K_guess, dtype=np.float64).copy()
    if K_guess is not None:
        flags |= cv2.CALIB_USE_INTRINSIC_GUESS
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rms, K, dist, rvecs, tvecs, _, _, per_view = cv2.calibrateCameraExtended(  # type: ignore[call-overload]
        obj, img, size, K0, None, flags=flags, criteria=criteria
    )
    poses = [pose.matrix(r, t) for r, t in zip(rvecs, tvecs, strict=True)]
    return Intrinsics(K, dist.reshape(-1)[:5], float(rms), [float(e) for e in per_view.ravel()], poses)


def solve_view(points: Points, K: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
    """T_camera_target of one view (IPPE, the better of its solutions refined by LM) and its RMS error [px]."""
    obj, img = points
    ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationFailed("solvePnP found no pose of the target")
    best = None
    for rvec, tvec in zip(rvecs, tvecs, strict=True):
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec.copy(), tvec.copy())
        T = pose.matrix(rvec, tvec)
        err = pose.rms(pose.reprojection(obj, img, T, K, dist))
        if best is None or err < best[1]:
            best = (T, err)
    assert best is not None
    return best


def calibrate_extrinsics(
    views: Sequence[Points], K: np.ndarray, dist: np.ndarray, T_mount_target: np.ndarray
) -> tuple[np.ndarray, float]:
    """A fixed camera's T_mount_camera from views of a target at a known pose T_mount_target, and the RMS error [px].

    T_mount_camera = T_mount_target · T_camera_target⁻¹, averaged over the views.
    """
    if not views:
        raise CalibrationFailed("extrinsics need at least one view of the reference target")
    solved = [solve_view(v, K, dist) for v in views]
    T = pose.mean_pose([T_mount_target @ inverse(T_ct) for T_ct, _ in solved])
    residuals = [pose.reprojection(o, i, inverse(T) @ T_mount_target, K, dist) for o, i in views]
    return T, pose.rms(np.concatenate(residuals))


@dataclass(frozen=True)
class HandEye:
    T_tool_camera: np.ndarray
    T_world_target: np.ndarray  # the fixed target's pose implied by it (mean over the views)
    rms_px: float  # reprojection error of the target through robot pose, T_tool_camera and T_world_target
    spread_m: float  # largest distance of one view's T_world_target from the mean
    spread_rad: float


def calibrate_hand_eye(
    views: Sequence[Points],
    T_world_tool: Sequence[np.ndarray],
    K: np.ndarray,
    dist: np.ndarray,
    method: int = cv2.CALIB_HAND_EYE_PARK,
) -> HandEye:
    """A tool camera's T_tool_camera from views of a fixed target taken at robot poses T_world_tool
    (cv2.calibrateHandEye).

    The robot poses must differ in rotation about at least two axes, else the problem is degenerate.
    """
    if len(views) != len(T_world_tool):
        raise CalibrationFailed(f"{len(views)} views but {len(T_world_tool)} robot poses")
    if len(views) < MIN_VIEWS:
        raise CalibrationFailed(f"hand-eye needs at least {MIN_VIEWS} views, got {len(views)}")
    T_ct = [solve_view(v, K, dist)[0] for v in views]
    R_wt = [np.asarray(T[:3, :3]) for T in T_world_tool]
    t_wt = [np.asarray(T[:3, 3]).reshape(3, 1) for T in T_world_tool]
    R, t = cv2.calibrateHandEye(R_wt, t_wt, [T[:3, :3] for T in T_ct], [T[:3, 3].reshape(3, 1) for T in T_ct],
                                method=method)
    T_tool_camera = np.eye(4)
    T_tool_camera[:3, :3], T_tool_camera[:3, 3] = R, t.ravel()
    T_wb = [np.asarray(Tw) @ T_tool_camera @ Tc for Tw, Tc in zip(T_world_tool, T_ct, strict=True)]
    T_world_target = pose.mean_pose(T_wb)
    dp, dr = pose.spread(T_wb, T_world_target)
    residuals = [
        pose.reprojection(o, i, inverse(np.asarray(Tw) @ T_tool_camera) @ T_world_target, K, dist)
        for (o, i), Tw in zip(views, T_world_tool, strict=True)
    ]
    return HandEye(T_tool_camera, T_world_target, pose.rms(np.concatenate(residuals)), dp, dr)
