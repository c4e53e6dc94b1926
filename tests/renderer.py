"""An independent camera renderer for the vision tests and benchmark: not the simulator's
(services/sim_robot/cameras.py).

Each board is OpenCV's own board image (``cv2.aruco.GridBoard.generateImage`` at ``PX_PER_MM``), laid on its plane
and seen through the camera model (OpenCV's pinhole and distortion: each image pixel is sampled ``supersample`` ×
``supersample`` times, undistorted with ``cv2.undistortPoints``, cast as a ray onto the board's plane and looked up in
the board image), then the optics and the sensor: Gaussian blur, vignetting, a lighting gradient, motion blur and
noise, each a parameter; flat occluders on a board's print (:class:`Occluder`). Nothing here is imported from the
services but the cell description's numbers: what the detector and the simulator get wrong together cannot hide here.

Frames: ``T_camera_board`` is OpenCV's GridBoard frame (OpenCV >= 4.7): origin at the outer corner of the first
marker, drawn top left by ``generateImage``, x along the columns, y along the rows, z into the print (the printed
face is seen from the board's -z side).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

PX_PER_MM = 28.0  # the board images' resolution: a 25 mm marker is 700 px
MARGIN_MM = 10.0  # white paper around the markers
BLACK, WHITE = 20.0, 230.0  # grey levels of the print under full light


@dataclass(frozen=True)
class Occluder:
    """A flat rectangle lying on a board's print (a sheet, a tape, a part left on it), drawn into its image.

    ``box`` (x0, y0, x1, y1): its extent in shares of the board's markers' area (0..1 from the first marker's outer
    corner along the columns, x, and the rows, y; beyond 0..1 it covers the margin too). Its face is ``grey``, or with
    ``checker_mm`` a checker of that pitch [mm] alternating ``grey`` ± ``contrast`` (a textured object's edges)."""

    box: tuple[float, float, float, float]
    grey: float = 128.0
    checker_mm: float = 0.0
    contrast: float = 60.0

    @staticmethod
    def edge_on(share: float, side: str = "left", grey: float = 128.0) -> Occluder:
        """``share`` of the board hidden from one side ("left", "right", "top", "bottom") with its margin."""
        a, b = -0.5, 1.5  # well past the margin
        box = {"left": (a, a, share, b), "right": (1 - share, a, b, b), "top": (a, a, b, share),
               "bottom": (a, 1 - share, b, b)}[side]
        return Occluder(box, grey)

    @staticmethod
    def across(share: float, along: str = "x", grey: float = 128.0) -> Occluder:
        """A band hiding ``share`` of the board across its middle, running along its x (columns) or y (rows)."""
        lo, hi = 0.5 - share / 2, 0.5 + share / 2
        return Occluder((-0.5, lo, 1.5, hi) if along == "x" else (lo, -0.5, hi, 1.5), grey)


@dataclass(frozen=True)
class Board:
    """An ArUco grid board: (cols, rows) markers of ``marker_length`` [m], ``gap`` [m] apart, ids from ``first_id``;
    ``occluders`` lie on its print."""

    cols: int
    rows: int
    marker_length: float
    gap: float
    first_id: int
    dictionary: int = cv2.aruco.DICT_ARUCO_ORIGINAL
    occluders: tuple[Occluder, ...] = ()

    @property
    def size_m(self) -> tuple[float, float]:
        return (self.cols * self.marker_length + (self.cols - 1) * self.gap,
                self.rows * self.marker_length + (self.rows - 1) * self.gap)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with OpenCV's distortion: width, height [px], K (3x3), dist (5)."""

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))


@dataclass(frozen=True)
class Look:
    """How the frame is taken: optics, light and sensor."""

    blur_sigma_px: float = 0.7
    vignetting: float = 0.15  # light lost at the image corners (fraction)
    gradient: float = 0.0  # light across the image, left to right: 1 - g/2 .. 1 + g/2
    motion_px: float = 0.0  # length of a straight motion blur [px]
    motion_deg: float = 0.0  # its direction in the image
    noise_sigma: float = 2.0  # [grey levels]
    background: float = 80.0  # grey level where no board is
    paper: float = WHITE  # the board's margin
    supersample: int = 3


@lru_cache(maxsize=16)
def board_image(board: Board) -> tuple[np.ndarray, float]:
    """OpenCV's image of the board (float32 grey levels, BLACK/WHITE) and its margin [px]."""
    markers = cv2.aruco.getPredefinedDictionary(board.dictionary)
    ids = np.arange(board.first_id, board.first_id + board.cols * board.rows, dtype=np.int32)
    grid = cv2.aruco.GridBoard((board.cols, board.rows), board.marker_length, board.gap, markers, ids)
    w_m, h_m = board.size_m
    margin = round(MARGIN_MM * PX_PER_MM)
    exact = np.array([w_m, h_m, board.marker_length, board.gap]) * 1e3 * PX_PER_MM
    if not np.allclose(exact, np.rint(exact), atol=1e-6):  # the image's scale must be exactly PX_PER_MM
        raise ValueError(f"{board}: marker and gap are not whole pixels at {PX_PER_MM} px/mm")
    size = (round(w_m * 1e3 * PX_PER_MM) + 2 * margin, round(h_m * 1e3 * PX_PER_MM) + 2 * margin)
    image = grid.generateImage(size, marginSize=margin, borderBits=1)
    out = np.where(image > 127, WHITE, BLACK).astype(np.float32)
    grid_px = np.array([w_m, h_m]) * 1e3 * PX_PER_MM
    for occ in board.occluders:
        # pixel (i, j) of the image is the print's square [i, i + 1) x [j, j + 1) from its outer corner
        (x0, y0), (x1, y1) = (np.clip(margin + np.asarray(corner) * grid_px, 0, [size[0], size[1]]).round().astype(int)
                              for corner in ((occ.box[0], occ.box[1]), (occ.box[2], occ.box[3])))
        face = np.full((y1 - y0, x1 - x0), occ.grey, np.float32)
        if occ.checker_mm > 0:
            pitch = occ.checker_mm * PX_PER_MM
            jj, ii = np.mgrid[y0:y1, x0:x1]
            face += np.where((ii // pitch + jj // pitch) % 2 == 0, occ.contrast, -occ.contrast).astype(np.float32)
        out[y0:y1, x0:x1] = face
    return out, float(margin)


@lru_cache(maxsize=32)
def _level(board: Board, level: float) -> np.ndarray:
    texture, _ = board_image(board)
    return cv2.resize(texture, None, fx=level, fy=level, interpolation=cv2.INTER_AREA)


def render(camera: Camera, boards: list[tuple[Board, np.ndarray]], look: Look = Look(),
           rng: np.random.Generator | None = None) -> np.ndarray:
    """A mono8 frame of ``boards`` ((board, T_camera_board) pairs), nearest drawn last, as ``look`` says."""
    return expose(scene(camera, boards, look), camera, look, rng or np.random.default_rng(0))


def scene(camera: Camera, boards: list[tuple[Board, np.ndarray]], look: Look = Look()) -> np.ndarray:
    """The light reaching the sensor (float32 grey levels) before the optics: drawn once, exposed many times."""
    light = np.full((camera.height, camera.width), look.background, np.float32)
    for board, T in sorted(boards, key=lambda bt: -bt[1][2, 3]):
        _draw(light, camera, board, np.asarray(T, dtype=float), look)
    return light


def expose(light: np.ndarray, camera: Camera, look: Look, rng: np.random.Generator) -> np.ndarray:
    """A mono8 frame of ``scene``'s light: blur, vignetting, gradient, motion blur, and ``rng``'s noise."""
    return _optics(light, camera, look, rng)


def _draw(canvas: np.ndarray, camera: Camera, board: Board, T: np.ndarray, look: Look) -> None:
    R, t = T[:3, :3], T[:3, 3]
    normal = R[:, 2]
    if float(normal @ -t) >= 0.0:
        return  # the camera is behind the print
    texture, margin = board_image(board)
    w_m, h_m = board.size_m
    m = margin / (PX_PER_MM * 1e3)
    corners = np.array([[-m, -m, 0], [w_m + m, -m, 0], [w_m + m, h_m + m, 0], [-m, h_m + m, 0]], float)
    rvec, _ = cv2.Rodrigues(R)
    uv, _ = cv2.projectPoints(corners, rvec, t, camera.K, camera.dist)
    uv = uv.reshape(-1, 2)
    u0, v0 = np.floor(uv.min(axis=0)).astype(int) - 2
    u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + 2
    u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, camera.width), min(v1, camera.height)
    if u1 <= u0 or v1 <= v0:
        return
    s = look.supersample
    if not np.any(camera.dist):
        _draw_pinhole(canvas, camera, board, R, t, (u0, v0, u1, v1), s)
        return
    offsets = (np.arange(s) + 0.5) / s - 0.5
    us = (np.arange(u0, u1)[:, None] + offsets[None, :]).reshape(-1)
    vs = (np.arange(v0, v1)[:, None] + offsets[None, :]).reshape(-1)
    grid_u, grid_v = np.meshgrid(us, vs)
    if np.any(camera.dist):
        pts = np.stack([grid_u.ravel(), grid_v.ravel()], axis=1).astype(np.float64).reshape(-1, 1, 2)
        rays = cv2.undistortPoints(pts, camera.K, camera.dist).reshape(-1, 2)
    else:  # the pinhole alone: K⁻¹ (u, v, 1)
        K = camera.K
        y = (grid_v.ravel() - K[1, 2]) / K[1, 1]
        rays = np.column_stack([(grid_u.ravel() - K[0, 2] - K[0, 1] * y) / K[0, 0], y])
    d = np.column_stack([rays, np.ones(len(rays))])
    lam = float(normal @ t) / (d @ normal)
    P = d * lam[:, None] - t  # on the plane, relative to the board's origin, in the camera frame
    b = P @ R  # board coordinates (x, y, ~0) [m]
    map_x = (b[:, 0] * 1e3 * PX_PER_MM + margin - 0.5).astype(np.float32).reshape(grid_u.shape)
    map_y = (b[:, 1] * 1e3 * PX_PER_MM + margin - 0.5).astype(np.float32).reshape(grid_u.shape)
    inside = (map_x >= -0.5) & (map_y >= -0.5) & (map_x <= texture.shape[1] - 0.5) & (map_y <= texture.shape[0] - 0.5)
    inside &= (lam > 0).reshape(grid_u.shape)
    # the board image filtered down to about two of its pixels per sample (an area average, as a mipmap level):
    # a bilinear look-up then sees every part of the print a sample stands for, not one point of it
    step = float(np.median(np.abs(np.diff(map_x, axis=1)))) if map_x.shape[1] > 1 else 1.0
    level = min(1.0, 2.0 ** np.ceil(np.log2(2.0 / max(step, 1e-9))))  # levels by powers of two, each made once
    if level < 1.0:
        small = _level(board, level)
        sx, sy = small.shape[1] / texture.shape[1], small.shape[0] / texture.shape[0]
        sampled = cv2.remap(small, (map_x + 0.5) * sx - 0.5, (map_y + 0.5) * sy - 0.5, cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE)
    else:
        sampled = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    h, w = v1 - v0, u1 - u0
    coverage = inside.reshape(h, s, w, s).mean(axis=(1, 3))
    value = np.where(inside, sampled, 0.0).reshape(h, s, w, s).sum(axis=(1, 3)) / np.maximum(inside.reshape(
        h, s, w, s).sum(axis=(1, 3)), 1)
    region = canvas[v0:v1, u0:u1]
    region[:] = region * (1 - coverage) + value * coverage


def _draw_pinhole(canvas: np.ndarray, camera: Camera, board: Board, R: np.ndarray, t: np.ndarray,
                  box: tuple[int, int, int, int], s: int) -> None:
    """A distortion-free camera sees the board's plane through a homography: warp the board image straight into an
    ``s`` times finer canvas of the box and average it down (what the ray path does sample by sample)."""
    texture, margin = board_image(board)
    u0, v0, u1, v1 = box
    w, h = u1 - u0, v1 - v0
    P = camera.K @ np.column_stack([R[:, 0], R[:, 1], t])  # board plane [m] -> image (pixel centres at integers)
    # texture pixel (i, j), centres at integers -> board [m]; a coarser level of the texture where one image pixel
    # covers many of its pixels (as the ray path's mipmap)
    mm_per_px = 1e3 * float(t[2]) / camera.K[0, 0]
    level = min(1.0, 2.0 ** np.ceil(np.log2(2.0 / max(PX_PER_MM * mm_per_px / s, 1e-9))))
    image = _level(board, level) if level < 1.0 else texture
    per_m = PX_PER_MM * 1e3 * image.shape[1] / texture.shape[1]
    m_m = margin / (PX_PER_MM * 1e3)
    A = np.array([[1 / per_m, 0, 0.5 / per_m - m_m], [0, 1 / per_m, 0.5 / per_m - m_m], [0, 0, 1]])
    S = np.array([[s, 0, (s - 1) / 2 - s * u0], [0, s, (s - 1) / 2 - s * v0], [0, 0, 1]])
    M = S @ P @ A
    size = (w * s, h * s)
    warped = cv2.warpPerspective(image, M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    mask = cv2.warpPerspective(np.ones(image.shape, np.float32), M, size, flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    value = cv2.resize(warped, (w, h), interpolation=cv2.INTER_AREA)
    coverage = cv2.resize(mask, (w, h), interpolation=cv2.INTER_AREA)
    region = canvas[v0:v1, u0:u1]
    region[:] = region * (1 - coverage) + value  # value is the print times its coverage already


def _optics(light: np.ndarray, camera: Camera, look: Look, rng: np.random.Generator) -> np.ndarray:
    image = light
    if look.motion_px > 0:
        n = max(3, int(np.ceil(look.motion_px)) | 1)
        kernel = np.zeros((n, n), np.float32)
        c = n // 2
        a = np.radians(look.motion_deg)
        for s in np.linspace(-look.motion_px / 2, look.motion_px / 2, 8 * n):
            kernel[int(round(c + s * np.sin(a))), int(round(c + s * np.cos(a)))] += 1.0
        image = cv2.filter2D(image, -1, kernel / kernel.sum(), borderType=cv2.BORDER_REPLICATE)
    if look.blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), look.blur_sigma_px)
    gain = _gain(image.shape, float(camera.K[0, 2]), float(camera.K[1, 2]), look.vignetting, look.gradient)
    image = image * gain + rng.normal(0.0, look.noise_sigma, image.shape).astype(np.float32)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


@lru_cache(maxsize=4)
def _gain(shape: tuple[int, int], cx: float, cy: float, vignetting: float, gradient: float) -> np.ndarray:
    """The light's share reaching each pixel: vignetting about the principal point, a gradient left to right."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((u - cx) ** 2 + (v - cy) ** 2) / (cx ** 2 + cy ** 2)
    return (1.0 - vignetting * r2) * (1.0 + gradient * (u / w - 0.5))
