"""Simulated cameras: mono8 frames rendered from the true scene, for testing the vision service honestly.

A frame is drawn in an undistorted pinhole *canvas*: occluding polygons (a panel's face) as uniform grey,
then each planar board as its printed texture (``generateImage`` of the board, in pixel units so that
every marker corner falls on a texel edge) warped by the board-to-canvas homography, on its bounding box
only. The lens distortion is applied by remapping the canvas: each distorted pixel reads the canvas at its
undistorted point (``undistortPoints``, computed once per camera). Then optics blur, exposure gain and
sensor noise. Pure numpy/OpenCV: no bus, no pybullet.

Cost: everything stays uint8, and only where something was drawn is remapped and blurred (a uniform canvas
remaps and blurs to the same uniform grey, exactly: both are fixed-point with weights summing to one). The
noise is read from a bank of Gaussian noise drawn once, at places drawn from the frame's rng; the gain and
the noise are one ``cv2.addWeighted`` pass. The heavy calls are OpenCV's, which release the GIL.

Pixel coordinates follow OpenCV: the centre of pixel (i, j) is at (u, v) = (i, j).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property, lru_cache

import cv2
import numpy as np

from services.common.boards import board_object
from services.common.cell import BoardSpec, CameraSpec

Board = tuple[BoardSpec, np.ndarray]  # a board and its pose T_world_board
Box = tuple[int, int, int, int]  # x0, y0, x1, y1 [px], exclusive ends

_INK, _PAPER = 25, 225  # grey levels of a board's black and white print at exposure 1
_OVERSAMPLE = 1.5  # texels per image pixel, at least (below twice that, unless the coarsest exact pitch is finer)
_MAX_MARKER_TEXELS = 1024
_PREFILTER = 0.45  # [image px] sigma of the texture's anti-aliasing blur, close to a pixel's area integration (0.29)
_PREFILTER_STEP = 0.25  # [texels] its quantisation, so that a few textures per board are cached
_NEAR = 1e-3  # [m] nothing nearer to the camera than this is drawn
# [m] an occluder hides a board only where it is this much nearer than the board's plane (along its normal)
_ON_SURFACE = 1e-3
_MAP_STEP = 8  # [px] the undistortion is exact on this grid, bilinear in between (~1e-3 px off)
_COARSE_STEP = 16  # [px] pitch of the coarse copy of the remap maps, to find the pixels that read a canvas region
_AA_REACH = 2  # [px] how far outside its vertices' bounding box an anti-aliased polygon may touch, at most
_SHIFT = 4  # fractional bits of polygon vertices given to cv2.fillPoly
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
_NOISE_SEED = 20240611  # the bank is the same in every process: a frame depends on its rng only
_NOISE_ROWS, _NOISE_PAD = 1024, 1024  # the bank's rows, and its columns beyond the image width
_NOISE_BLOCK = 256  # [rows] a frame's noise is read in blocks of rows, each at its own random place in the bank
_NOISE_SCALE = 16.0  # bank units per sigma: int8 holds +-7.9 sigma; the noise is quantised to sigma / 16


@dataclass(frozen=True, eq=False)
class Canvas:
    """The undistorted pinhole image a frame is drawn in before the distortion is applied."""

    K: np.ndarray  # the camera's K shifted by the canvas margin
    width: int
    height: int
    maps: tuple[np.ndarray, np.ndarray] | None  # cv2.remap maps image -> canvas; None without distortion
    coarse: np.ndarray | None = None  # (ny, nx, 2) float32: the canvas point read by image pixel (j, i) x _COARSE_STEP
    # [canvas px] bound on the distance between the points read by a pixel and by its cell's first node
    reach: float = 0.0


@dataclass(eq=False)
class CameraModel:
    """A pinhole camera with OpenCV's 5-coefficient distortion (k1, k2, p1, p2, k3) and its image size [px]."""

    K: np.ndarray  # 3x3 intrinsics [px]
    distortion: np.ndarray  # (5,)
    width: int
    height: int

    def __post_init__(self) -> None:
        self.K = np.asarray(self.K, dtype=float).reshape(3, 3)
        self.distortion = np.asarray(self.distortion, dtype=float).reshape(5)

    @classmethod
    def from_spec(cls, spec: CameraSpec) -> CameraModel:
        return cls(spec.K(), np.asarray(spec.distortion, dtype=float), spec.width, spec.height)

    def project(self, p_in_camera: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) [px] of points (N, 3) in the optical frame [m], z > 0, distortion included."""
        p = np.asarray(p_in_camera, dtype=float).reshape(-1, 3)
        uv, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), self.K, self.distortion)
        return uv.reshape(-1, 2)

    @cached_property
    def canvas(self) -> Canvas:
        """The undistorted canvas covering every pixel of the image, and the remap maps into it (cached)."""
        if not self.distortion.any():
            return Canvas(self.K, self.width, self.height, None)
        undistorted = _undistortion_map(self.K, self.distortion, self.width, self.height)
        lo = np.floor(undistorted.reshape(-1, 2).min(axis=0)) - 2.0
        hi = np.ceil(undistorted.reshape(-1, 2).max(axis=0)) + 3.0
        K = self.K.copy()
        K[:2, 2] -= lo
        undistorted -= lo.astype(np.float32)
        maps = cv2.convertMaps(undistorted[..., 0], undistorted[..., 1], cv2.CV_16SC2)
        coarse = np.ascontiguousarray(undistorted[::_COARSE_STEP, ::_COARSE_STEP])
        # a pixel is less than a step from its cell's first node along each axis, so its point is less than twice the
        # largest canvas distance between neighbouring nodes from that node's; +2 px for the maps' curvature and their
        # 1/32 px
        step_reach = max(np.linalg.norm(np.diff(coarse, axis=k), axis=-1).max() for k in (0, 1))
        width, height = (hi - lo).astype(int)
        return Canvas(K, int(width), int(height), maps, coarse, 2.0 * float(step_reach) + 2.0)


def warm(camera: CameraModel) -> None:
    """Build a camera's caches (its canvas and remap maps, its noise bank) ahead of its first frame: 2.4 s for the
    overhead camera, which a trigger would otherwise wait for inside its deadline."""
    _ = camera.canvas
    _noise_bank(camera.width)


def render(
    camera: CameraModel,
    T_camera_world: np.ndarray,
    boards: list[Board],
    occluders: list[np.ndarray],
    rng: np.random.Generator,
    blur_sigma_px: float = 0.8,
    noise_sigma: float = 2.0,
    exposure: float = 1.0,
    background: float = 80.0,
    surface: float = 150.0,
) -> np.ndarray:
    """A mono8 frame (height, width) of boards and occluders seen by the camera at T_camera_world.

    Args:
        boards: (spec, T_world_board) pairs; a board is drawn when its printed face (−z) faces the camera,
            all of it is in front of the camera and some of it is in the image.
        occluders: planar polygons (N, 3) in the world [m], drawn as uniform ``surface`` grey; they hide the
            boards behind them (boards on their plane, within 1 mm, stay visible: a panel's own boards).
        rng: source of the sensor noise (same state, same frame).
        blur_sigma_px: optics blur, Gaussian sigma [px] in the image.
        noise_sigma: sensor noise, Gaussian sigma [grey levels] added after the exposure gain.
        exposure: gain on the scene's grey levels (the print is 25 black, 225 white at 1).
        background, surface: grey levels of empty space and of occluders.
    """
    drawn, boxes = _draw(camera.canvas, T_camera_world, boards, occluders, round(background), round(surface))
    image = _optics(camera, drawn, boxes, round(background), blur_sigma_px)
    return _sensor(image, rng, noise_sigma, exposure)


def _draw(
    canvas: Canvas, T_camera_world: np.ndarray, boards: list[Board], occluders: list[np.ndarray], background: int,
    surface: int
) -> tuple[np.ndarray, list[Box]]:
    """The canvas (uint8) with the occluders and boards drawn on the uniform background,
    and boxes covering what was drawn."""
    image: np.ndarray = np.full((canvas.height, canvas.width), background, np.uint8)
    polygons = [p for p in (_Polygon.seen(canvas, T_camera_world, o) for o in occluders) if p is not None]
    polygons.sort(key=lambda p: -p.depth)
    boxes: list[Box] = []
    for polygon in polygons:
        cv2.fillPoly(image, [polygon.vertices], surface, cv2.LINE_AA, _SHIFT)
        boxes.append(_dilated(polygon.bbox, _AA_REACH, canvas.width, canvas.height))
    views = [(T_camera_world @ T_world_board, spec) for spec, T_world_board in boards]
    for T_camera_board, spec in sorted(views, key=lambda v: -v[0][2, 3]):
        box = _draw_board(image, canvas, spec, T_camera_board, polygons)
        if box is not None:
            boxes.append(box)
    return image, [b for b in boxes if b[0] < b[2] and b[1] < b[3]]


def _optics(camera: CameraModel, drawn: np.ndarray, boxes: list[Box], background: int,
            blur_sigma_px: float) -> np.ndarray:
    """The image of the drawn canvas through the lens: distortion (remap), then blur, both computed on the boxes only.

    Outside them the canvas is uniform ``background``, and so is its image: OpenCV's uint8 remap and blur are fixed
    point with weights summing to one, so the result is the same as remapping and blurring the whole canvas.
    """
    canvas = camera.canvas
    image = drawn
    if canvas.maps is not None:
        image = np.full((camera.height, camera.width), background, np.uint8)
        seen = (_image_box(canvas, box, camera.width, camera.height) for box in boxes)
        boxes = _merged([box for box in seen if box is not None])
        map1, map2 = canvas.maps
        for x0, y0, x1, y1 in boxes:
            cv2.remap(drawn, map1[y0:y1, x0:x1], map2[y0:y1, x0:x1], cv2.INTER_LINEAR, dst=image[y0:y1, x0:x1])
    if blur_sigma_px > 0.0:
        # what cv2.GaussianBlur picks for uint8 (+-3 sigma), explicit for its reach
        ksize = round(6.0 * blur_sigma_px + 1.0) | 1
        # In place, on disjoint boxes grown by twice the kernel's reach: a box's outer ring reads only uniform grey,
        # reflected at its edge or not (where it meets the image's edge, the same reflection), and no box reads
        # another's pixels.
        height, width = image.shape
        for x0, y0, x1, y1 in _merged([_dilated(b, 2 * (ksize // 2), width, height) for b in boxes]):
            part = image[y0:y1, x0:x1]
            cv2.GaussianBlur(part, (ksize, ksize), blur_sigma_px, dst=part)
    return image


def _image_box(canvas: Canvas, box: Box, width: int, height: int) -> Box | None:
    """A box of the image holding every pixel that reads (bilinearly) a canvas pixel of ``box``; None if none does."""
    assert canvas.coarse is not None
    x0, y0, x1, y1 = box
    r = canvas.reach
    nodes = cv2.inRange(canvas.coarse, (x0 - 1.0 - r, y0 - 1.0 - r), (x1 + r, y1 + r))
    i, j, n, m = cv2.boundingRect(nodes)
    if n == 0:
        return None
    s = _COARSE_STEP
    return i * s, j * s, min((i + n) * s, width), min((j + m) * s, height)


def _dilated(box: Box, r: int, width: int, height: int) -> Box:
    """The box grown by r [px] on each side, within (0, 0, width, height)."""
    return max(box[0] - r, 0), max(box[1] - r, 0), min(box[2] + r, width), min(box[3] + r, height)


def _merged(boxes: list[Box]) -> list[Box]:
    """Boxes covering the pixels of ``boxes``, none overlapping another:
    overlapping ones replaced by their bounding box."""
    merged: list[Box] = []
    for box in boxes:
        while hit := next((m for m in merged if m[0] < box[2] and box[0] < m[2] and m[1] < box[3] and box[1] < m[3]),
                          None):
            merged.remove(hit)
            box = (min(box[0], hit[0]), min(box[1], hit[1]), max(box[2], hit[2]), max(box[3], hit[3]))
        merged.append(box)
    return merged


@dataclass(frozen=True, eq=False)
class _Polygon:
    """An occluder as seen: its vertices in the canvas (fixed point), and in the camera frame (within the frustum)."""

    vertices: np.ndarray  # (N, 2) int32, _SHIFT fractional bits
    bbox: Box  # [px] in the canvas
    points: np.ndarray  # (N, 3) [m] in the camera frame
    depth: float  # [m] mean z of its vertices, for drawing far to near

    @classmethod
    def seen(cls, canvas: Canvas, T_camera_world: np.ndarray, polygon_in_world: np.ndarray) -> _Polygon | None:
        p = _transform(T_camera_world, np.asarray(polygon_in_world, dtype=float).reshape(-1, 3))
        normal = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)  # Newell's method
        if len(p) < 3 or not np.linalg.norm(normal) > 0.0:
            return None
        clipped = _clip(p, _frustum(canvas))
        if len(clipped) < 3:
            return None
        uv = _pinhole(canvas.K, clipped)
        x0, y0 = np.floor(uv.min(axis=0)).astype(int)
        x1, y1 = np.ceil(uv.max(axis=0)).astype(int) + 1
        vertices = np.round(uv * (1 << _SHIFT)).astype(np.int32)
        return cls(vertices, (int(x0), int(y0), int(x1), int(y1)), clipped, float(p[:, 2].mean()))


def _draw_board(
    image: np.ndarray, canvas: Canvas, spec: BoardSpec, T_camera_board: np.ndarray, polygons: list[_Polygon]
) -> Box | None:
    """Warp the board's texture into the canvas on its bounding box,
    except where a nearer occluder covers it; that box."""
    R, t = T_camera_board[:3, :3], T_camera_board[:3, 3]
    if R[:, 2] @ t <= 0.0:  # the camera is behind the print
        return None
    width_m = spec.cols * spec.marker_length + (spec.cols - 1) * spec.gap
    height_m = spec.rows * spec.marker_length + (spec.rows - 1) * spec.gap
    area = np.array([[0.0, 0.0, 0.0], [width_m, 0.0, 0.0], [width_m, height_m, 0.0], [0.0, height_m, 0.0]])
    p = _transform(T_camera_board, area)
    if (p[:, 2] <= _NEAR).any():
        return None
    uv = _pinhole(canvas.K, p)
    px_per_m = max(np.linalg.norm(uv[1] - uv[0]) / width_m, np.linalg.norm(uv[3] - uv[0]) / height_m)
    marker_texels, gap_texels = _texture_pitch(spec, float(px_per_m * spec.marker_length))
    texels_per_px = marker_texels / (px_per_m * spec.marker_length)
    prefilter = round(_PREFILTER * texels_per_px / _PREFILTER_STEP) * _PREFILTER_STEP
    texture = _texture(spec.dictionary, spec.cols, spec.rows, spec.first_id, marker_texels, gap_texels, prefilter)
    s = marker_texels / spec.marker_length  # [texel/m]
    margin = _margin(marker_texels)
    tex_h, tex_w = texture.shape
    # texel centre (u, v) is board point ((u + 0.5 - margin) / s, (v + 0.5 - margin) / s)
    A_board_texture = np.array([[1 / s, 0.0, (0.5 - margin) / s], [0.0, 1 / s, (0.5 - margin) / s], [0.0, 0.0, 1.0]])
    outer = np.array([[-0.5, -0.5, 1.0], [tex_w - 0.5, -0.5, 1.0], [tex_w - 0.5, tex_h - 0.5, 1.0],
                      [-0.5, tex_h - 0.5, 1.0]])
    outer_xy = (A_board_texture @ outer.T).T[:, :2]
    p = _transform(T_camera_board, np.column_stack([outer_xy, np.zeros(4)]))
    if (p[:, 2] <= _NEAR).any():
        return None
    uv = _pinhole(canvas.K, p)
    x0, y0 = np.maximum(np.floor(uv.min(axis=0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(uv.max(axis=0)).astype(int) + 1, (canvas.width, canvas.height))
    if x0 >= x1 or y0 >= y1:
        return None
    H_canvas_board = canvas.K @ np.column_stack([R[:, 0], R[:, 1], t])
    H_roi_texture = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ H_canvas_board @ A_board_texture
    roi = image[y0:y1, x0:x1]
    covering = [q for q in polygons if q.bbox[0] < x1 and q.bbox[2] > x0 and q.bbox[1] < y1 and q.bbox[3] > y0]
    before = roi.copy() if covering else None
    cv2.warpPerspective(
        texture, H_roi_texture, (x1 - x0, y1 - y0), dst=roi, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT
    )
    if before is not None:
        # What hides the board: the occluders' parts nearer than its plane n·p = n·t by _ON_SURFACE (the camera is on
        # the side n·p < n·t), a polygon again since the planes are; drawn as the occluders were, less the
        # anti-aliasing.
        nearer = [(-R[:, 2], float(R[:, 2] @ t) - _ON_SURFACE)]
        hidden = np.zeros(roi.shape, np.uint8)
        for q in covering:
            part = _clip(q.points, nearer)
            if len(part) >= 3:
                vertices = np.round((_pinhole(canvas.K, part) - (x0, y0)) * (1 << _SHIFT)).astype(np.int32)
                cv2.fillPoly(hidden, [vertices], 1, cv2.LINE_8, _SHIFT)
        cv2.copyTo(before, hidden, roi)
    return int(x0), int(y0), int(x1), int(y1)


def _texture_pitch(spec: BoardSpec, marker_px: float) -> tuple[int, int]:
    """Texels of a marker and of a gap: in the exact ratio gap/marker_length, whole bits,
    >= _OVERSAMPLE x the image's."""
    ratio = Fraction(spec.gap / spec.marker_length).limit_denominator(64)
    bits = board_object(spec).getDictionary().markerSize + 2
    marker = math.lcm(ratio.denominator, bits)
    while marker < _OVERSAMPLE * marker_px and 2 * marker <= _MAX_MARKER_TEXELS:
        marker *= 2
    return marker, marker * ratio.numerator // ratio.denominator


def _margin(marker_texels: int) -> int:
    """White margin around the markers [texels]: a quarter of a marker."""
    return marker_texels // 4


@lru_cache(maxsize=16)
def _texture(
    dictionary: str, cols: int, rows: int, first_id: int, marker_texels: int, gap_texels: int, prefilter: float
) -> np.ndarray:
    """The printed board in texels (uint8 _INK.._PAPER), markers at whole texels from the margin's edge.

    Blurred by a Gaussian of sigma ``prefilter`` [texels] so that sampling it every few texels does not alias.
    """
    spec = BoardSpec(
        name="texture",
        dictionary=dictionary,
        cols=cols,
        rows=rows,
        marker_length=float(marker_texels),
        gap=float(gap_texels),
        first_id=first_id,
    )
    margin = _margin(marker_texels)
    size = (
        cols * marker_texels + (cols - 1) * gap_texels + 2 * margin,
        rows * marker_texels + (rows - 1) * gap_texels + 2 * margin,
    )
    printed = board_object(spec).generateImage(size, marginSize=margin, borderBits=1)
    printed = cv2.convertScaleAbs(printed, alpha=(_PAPER - _INK) / 255.0, beta=_INK)
    if prefilter > 0.0:
        printed = cv2.GaussianBlur(printed, (0, 0), prefilter, borderType=cv2.BORDER_REPLICATE)
    printed.flags.writeable = False  # shared by the cache
    return printed


def _sensor(image: np.ndarray, rng: np.random.Generator, noise_sigma: float, exposure: float) -> np.ndarray:
    """Exposure gain, then Gaussian noise, saturated to uint8, in place:
    blocks of rows read at random places in the bank."""
    if noise_sigma <= 0.0:
        return image if exposure == 1.0 else cv2.convertScaleAbs(image, dst=image, alpha=exposure)
    height, width = image.shape
    bank = _noise_bank(width)
    starts = range(0, height, _NOISE_BLOCK)
    offsets = rng.integers(0, (bank.shape[0] - _NOISE_BLOCK + 1, bank.shape[1] - width + 1), size=(len(starts), 2))
    for y, (i, j) in zip(starts, offsets.tolist(), strict=True):
        rows = image[y : y + _NOISE_BLOCK]
        noise = bank[i : i + len(rows), j : j + width]
        cv2.addWeighted(rows, exposure, noise, noise_sigma / _NOISE_SCALE, 0.0, dst=rows, dtype=cv2.CV_8U)
    return image


@lru_cache(maxsize=4)
def _noise_bank(width: int) -> np.ndarray:
    """Standard Gaussian noise (_NOISE_ROWS, width + _NOISE_PAD), int8 in units of sigma / _NOISE_SCALE, from a fixed
    seed.

    Read at random offsets, neighbouring pixels and successive frames get independent samples; a frame of more pixels
    than the bank repeats some of its samples elsewhere in the frame, which no local image measurement can see.
    """
    z = np.random.default_rng(_NOISE_SEED).standard_normal((_NOISE_ROWS, width + _NOISE_PAD), dtype=np.float32)
    bank = np.clip(np.rint(z * np.float32(_NOISE_SCALE)), -127, 127).astype(np.int8)
    bank.flags.writeable = False  # shared by the cache
    return bank


def _undistortion_map(K: np.ndarray, distortion: np.ndarray, width: int, height: int) -> np.ndarray:
    """Undistorted pinhole pixel (height, width, 2) float32 of each distorted pixel: exact on a grid, bilinear between.

    Grid node i sits at u = (i - pad) * step + (step - 1) / 2, so that resizing the grid by ``step`` puts output
    pixel x at u = x - pad * step (cv2.resize samples node (x + 0.5) / step - 0.5).
    """
    step, pad = _MAP_STEP, 3
    nx, ny = -(-width // step) + 2 * pad, -(-height // step) + 2 * pad
    u = (np.arange(nx) - pad) * step + (step - 1) / 2
    v = (np.arange(ny) - pad) * step + (step - 1) / 2
    nodes = np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 1, 2)
    exact = cv2.undistortPointsIter(nodes, K, distortion, np.eye(3), K, _UNDISTORT_CRITERIA).reshape(ny, nx, 2)
    full = cv2.resize(exact.astype(np.float32), (nx * step, ny * step), interpolation=cv2.INTER_LINEAR)
    return full[pad * step : pad * step + height, pad * step : pad * step + width]


def _frustum(canvas: Canvas) -> list[tuple[np.ndarray, float]]:
    """Half-spaces n·p + d >= 0 (camera frame) of the points in front of the camera that project into the canvas."""
    fx, fy, cx, cy = canvas.K[0, 0], canvas.K[1, 1], canvas.K[0, 2], canvas.K[1, 2]
    u0, v0, u1, v1 = -1.0, -1.0, canvas.width + 1.0, canvas.height + 1.0
    planes = [(0.0, 0.0, 1.0), (fx, 0.0, cx - u0), (-fx, 0.0, u1 - cx), (0.0, fy, cy - v0), (0.0, -fy, v1 - cy)]
    return [(np.array(n), -_NEAR if i == 0 else 0.0) for i, n in enumerate(planes)]


def _clip(polygon: np.ndarray, half_spaces: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """Sutherland-Hodgman: the part of a convex or concave planar polygon (N, 3) inside all half-spaces."""
    for n, d in half_spaces:
        if len(polygon) == 0:
            break
        s = polygon @ n + d
        out = []
        for i in range(len(polygon)):
            j = (i + 1) % len(polygon)
            if s[i] >= 0.0:
                out.append(polygon[i])
            if (s[i] >= 0.0) != (s[j] >= 0.0):
                out.append(polygon[i] + (polygon[j] - polygon[i]) * (s[i] / (s[i] - s[j])))
        polygon = np.array(out).reshape(-1, 3)
    return polygon


def _transform(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def _pinhole(K: np.ndarray, p: np.ndarray) -> np.ndarray:
    return (p[:, :2] / p[:, 2:3]) * np.diag(K)[:2] + K[:2, 2]
