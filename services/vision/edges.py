"""Marker corners from their four outer edges (``vision.corner_refinement = "edges"``).

cornerSubPix puts an ArUco marker's outer corners inside its black square (an L-corner pulls its window inwards, more
with blur), so every marker reads small and the range long. Here each corner is where two fitted edge lines meet.

Per marker, along each edge between the coarse corners (its ends left out: near a corner the other edge's blur reaches
in), ``NORMALS`` short profiles I(s) across the edge, s [px] along the outward normal, bilinear in the image (OpenCV's
convention: pixel centres at integer coordinates). A step from the black square (level b, s < e) to the white paper
(level w), blurred by any symmetric kernel, has

    ∫_{-R}^{R} (I(s) - b) / (w - b) ds = R - e                                              (eq. 1)

so the edge's offset e is the profile's area: no threshold and no peak search, the noise averaged over the profile.
b and w are the profile's own ends (lighting varies along an edge). Each edge's points get a total-least-squares line,
fitted again without the points more than 3 MADs off it; neighbouring lines meet at the corners. With lens distortion
the points are undistorted first (the edges are straight there) and the corners distorted back.

A marker keeps its coarse corners, with the reason, when a profile leaves the image, its edges are too short for the
profiles (far small markers: their black border narrower than a profile), or the fit is poor.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

NORMALS = 32  # profiles per edge
SAMPLES = 25  # samples per profile, over [-R, R]
HALF_WIDTH_PX = 6.0  # R at most [px]: 3σ of a 1.5 px blur (and the pixel) plus the coarse corners' error
MIN_HALF_WIDTH_PX = 3.0  # R at least [px]: shorter profiles do not reach the plateaus
BORDER_SHARE = 0.45  # R at most this share of the black border (the marker's side / (bits + 2)): the bits are inside
END_SHARE = 0.12  # each edge's share at either end left out
PLATEAU_PX = 1.0  # a profile's levels b and w: the mean of its samples this close to its ends [px]
MIN_CONTRAST = 25.0  # w - b below this [grey levels]: the profile is not across the edge
MAX_RMS_PX = 0.25  # an edge's points further from their line than this (RMS) [px]: a poor fit
MAX_MOVE_PX = 2.0  # a corner moved further than this from the coarse one [px]: a poor fit

IMAGE_EDGE = "at the image edge"
TOO_SMALL = "too small for edge profiles"
POOR_FIT = "poor edge fit"


def _bilinear(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The image at (x, y) [px], bilinear; the caller keeps (x, y) inside [0, w - 1] x [0, h - 1]."""
    h, w = image.shape[:2]
    x0 = np.clip(np.floor(x).astype(np.intp), 0, w - 2)
    y0 = np.clip(np.floor(y).astype(np.intp), 0, h - 2)
    fx, fy = x - x0, y - y0
    a, b = image[y0, x0].astype(np.float32), image[y0, x0 + 1].astype(np.float32)
    c, d = image[y0 + 1, x0].astype(np.float32), image[y0 + 1, x0 + 1].astype(np.float32)
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def _lines(points: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total-least-squares lines n·p = c of (E, N, 2) points where ``keep``: (unit normals n (E, 2), c (E,), each
    point's signed distance (E, N))."""
    w = keep.astype(float)
    count = np.maximum(w.sum(axis=1), 1.0)
    centre = (points * w[..., None]).sum(axis=1) / count[:, None]
    d = (points - centre[:, None, :]) * w[..., None]
    cov = np.einsum("eni,enj->eij", d, d)
    normal = np.linalg.eigh(cov)[1][:, :, 0]  # the eigenvector of the smaller eigenvalue
    c = np.einsum("ei,ei->e", normal, centre)
    return normal, c, np.einsum("eni,ei->en", points, normal) - c[:, None]


def refine_edges(image: np.ndarray, corners: Sequence[np.ndarray], bits: int, K: np.ndarray,
                 dist: np.ndarray) -> tuple[tuple[np.ndarray, ...], list[str | None]]:
    """Each marker's corners (as detectMarkers gives them, (1, 4, 2) float32, pixels) from its fitted edges, and per
    marker None or why it kept its coarse corners. ``bits``: the dictionary's marker size (its black border is one
    bit of the marker's bits + 2); K, dist: the camera's model (distortion is undone before the lines are fitted)."""
    if len(corners) == 0:
        return tuple(corners), []
    h, w = image.shape[:2]
    coarse = np.stack([np.asarray(c, float).reshape(4, 2) for c in corners])  # (M, 4, 2)
    m = len(coarse)
    start, end = coarse, np.roll(coarse, -1, axis=1)  # edge k from corner k to corner k + 1
    along = end - start
    length = np.linalg.norm(along, axis=2)  # (M, 4)
    tangent = along / np.maximum(length, 1e-9)[..., None]
    normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
    outward = np.sign(np.einsum("mki,mki->mk", normal, (start + end) / 2 - coarse.mean(axis=1, keepdims=True)))
    normal *= np.where(outward == 0, 1.0, outward)[..., None]
    R = np.minimum(HALF_WIDTH_PX, BORDER_SHARE * length.min(axis=1) / (bits + 2))  # (M,)

    t = np.linspace(END_SHARE, 1 - END_SHARE, NORMALS)
    u = np.linspace(-1.0, 1.0, SAMPLES)
    base = start[:, :, None, :] + t[None, None, :, None] * along[:, :, None, :]  # (M, 4, N, 2)
    s = R[:, None, None, None] * u  # (M, 1, 1, S)
    px = base[..., 0:1] + s * normal[:, :, None, 0:1]  # (M, 4, N, S)
    py = base[..., 1:2] + s * normal[:, :, None, 1:2]
    inside = ((px >= 0) & (px <= w - 1) & (py >= 0) & (py <= h - 1)).reshape(m, -1).all(axis=1)
    profile = _bilinear(image, px, py)

    plateau = np.abs(u) >= 1.0 - PLATEAU_PX / np.maximum(R, 1e-9)[:, None]  # (M, S)
    inner, outer = plateau & (u < 0), plateau & (u > 0)
    b = (profile * inner[:, None, None, :]).sum(axis=-1) / inner.sum(axis=1)[:, None, None]
    white = (profile * outer[:, None, None, :]).sum(axis=-1) / outer.sum(axis=1)[:, None, None]
    contrast = white - b
    share = (profile - b[..., None]) / np.where(contrast > 0, contrast, 1.0)[..., None]
    area = R[:, None, None] * np.trapezoid(share, u, axis=-1)  # (M, 4, N) [px]
    e = R[:, None, None] - area  # eq. 1
    points = base + e[..., None] * normal[:, :, None, :]
    keep = (contrast >= MIN_CONTRAST) & (np.abs(e) < R[:, None, None])

    if np.any(dist):
        flat = points.reshape(-1, 1, 2)
        points = cv2.undistortPoints(flat, K, dist, P=K).reshape(points.shape)
    pts = points.reshape(m * 4, NORMALS, 2)
    kept = keep.reshape(m * 4, NORMALS)
    n, c, r = _lines(pts, kept)
    ordered = np.sort(np.where(kept, np.abs(r), np.inf), axis=1)
    mad = ordered[np.arange(len(ordered)), np.maximum(kept.sum(axis=1) - 1, 0) // 2]  # the kept points' median
    kept &= np.abs(r) <= np.maximum(3.0 * 1.4826 * mad[:, None], 0.05)
    n, c, r = _lines(pts, kept)
    rms = np.sqrt((np.where(kept, r, 0.0) ** 2).sum(axis=1) / np.maximum(kept.sum(axis=1), 1))

    n, c = n.reshape(m, 4, 2), c.reshape(m, 4)
    A = np.stack([np.roll(n, 1, axis=1), n], axis=2)  # corner k: edges k - 1 and k, (M, 4, 2, 2)
    rhs = np.stack([np.roll(c, 1, axis=1), c], axis=2)
    ok_det = np.abs(np.linalg.det(A)) > 1e-6
    fine = np.linalg.solve(np.where(ok_det[..., None, None], A, np.eye(2)), rhs[..., None])[..., 0]
    if np.any(dist):
        Kinv = np.linalg.inv(K)
        rays = np.column_stack([fine.reshape(-1, 2), np.ones(m * 4)]) @ Kinv.T
        fine = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K, dist)[0].reshape(m, 4, 2)

    enough = (kept.reshape(m, 4, NORMALS).sum(axis=2) >= NORMALS // 2).all(axis=1)
    good = (enough & (rms.reshape(m, 4) <= MAX_RMS_PX).all(axis=1) & ok_det.all(axis=1)
            & (np.linalg.norm(fine - coarse, axis=2) <= MAX_MOVE_PX).all(axis=1))
    out, reasons = [], []
    for i in range(m):
        reason = (IMAGE_EDGE if not inside[i] else TOO_SMALL if R[i] < MIN_HALF_WIDTH_PX
                  else None if good[i] else POOR_FIT)
        reasons.append(reason)
        out.append(np.asarray(corners[i]) if reason else fine[i].reshape(1, 4, 2).astype(np.float32))
    return tuple(out), reasons
