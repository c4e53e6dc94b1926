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

The coarse corners sit inside the marker (0.5 px at blur σ 1.5 on the overhead's 39 px markers), and a profile shorter
than the blur finds only part of that distance: the profiles are sampled again centred on the edge found, each edge's
step scaled by the share found on the pass before (a secant), until its mean step is under ``CONVERGED_PX``; centred
on the edge, eq. 1 holds whether or not the profile reaches the plateaus. It does not where a white bit's blur reaches
the profile's inner end: a 5.5 px border at blur σ 1.5 (the overhead's 3x8 at 3.2 m) reads ~0.03 px large. Profiles of
the full ``HALF_WIDTH_PX`` (the gripper's markers) reach past the blur either side: one pass, as before the passes.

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
# R at least [px]: the profiles, centred on the edge (PASSES), need not reach the plateaus; at 2 px the overhead's 3x8
# at 3.2 m (R 2.5) is fitted: +1630 -> 0..-25 ppm of range over blur 0.5-1 px, -280 at 1.5 (bench/vision.py --blur)
MIN_HALF_WIDTH_PX = 2.0
BORDER_SHARE = 0.45  # R at most this share of the black border (the marker's side / (bits + 2)): the bits are inside
END_SHARE = 0.12  # each edge's share at either end left out
PLATEAU_PX = 1.0  # a profile's levels b and w: the mean of its samples this close to its ends [px]
# passes at most, an edge's until its mean step is under CONVERGED_PX [px]: a profile shorter than the blur pulls eq. 1
# towards its middle (0.16 px of 0.3 at R 2.5 px, blur σ 1.5), one centred on the edge has b and w alike either side.
# Profiles of HALF_WIDTH_PX (the gripper's markers) take one pass: 3-4 cost 20 -> 60 ms a PBVS frame, and PBVS's
# twists came too far apart for the place to converge before the press settled (test_vision_edges.py)
PASSES = 8
CONVERGED_PX = 0.002
MIN_GAIN = 0.1  # a profile much shorter than the blur finds a tenth of the distance at least (the secant's gain)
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
    # per edge (E = 4M): its profiles' bases (E, N, 2), outward normal (E, 2), half-width R and plateau samples
    base_e, normal_e, R_e = base.reshape(4 * m, NORMALS, 2), normal.reshape(4 * m, 2), np.repeat(R, 4)
    plateau = np.abs(u) >= 1.0 - PLATEAU_PX / np.maximum(R_e, 1e-9)[:, None]  # (E, S)
    inner, outer = plateau & (u < 0), plateau & (u > 0)
    centre = np.zeros((4 * m, NORMALS))  # each profile's middle along the normal from the coarse edge [px]
    e, keep, step, last = np.zeros_like(centre), np.zeros(centre.shape, bool), np.zeros_like(centre), centre.copy()
    inside_e, active, first = np.ones(4 * m, bool), np.ones(4 * m, bool), np.ones(4 * m, bool)
    for _ in range(PASSES):  # only the edges that still move
        a = np.flatnonzero(active)
        s = (centre[a][..., None] + R_e[a, None, None] * u)  # (A, N, S) along the normal [px]
        px = base_e[a, :, None, 0] + s * normal_e[a, None, None, 0]
        py = base_e[a, :, None, 1] + s * normal_e[a, None, None, 1]
        inside_e[a] &= ((px >= 0) & (px <= w - 1) & (py >= 0) & (py <= h - 1)).all(axis=(1, 2))
        profile = _bilinear(image, px, py)
        b = (profile * inner[a, None, :]).sum(axis=-1) / inner[a].sum(axis=1)[:, None]
        bright = (profile * outer[a, None, :]).sum(axis=-1) / outer[a].sum(axis=1)[:, None]
        contrast = bright - b
        share = (profile - b[..., None]) / np.where(contrast > 0, contrast, 1.0)[..., None]
        offset = R_e[a, None] * (1.0 - np.trapezoid(share, u, axis=-1))  # eq. 1, from the profile's middle (A, N)
        keep[a] = (contrast >= MIN_CONTRAST) & (np.abs(offset) < R_e[a, None])
        raw = np.where(keep[a], offset, 0.0)
        # eq. 1 finds this share of the edge's distance from the profiles' middle: the secant along each edge, its
        # raw offset fell by gain x the step taken
        gain = np.where(first[a], 1.0, np.clip(((last[a] - raw) * step[a]).sum(axis=1)
                                               / np.maximum((step[a] * step[a]).sum(axis=1), 1e-12), MIN_GAIN, 1.0))
        step[a], last[a], first[a] = raw / gain[:, None], raw, False
        e[a] = centre[a] + step[a]
        # the line moves about its mean step; a profile of the full half-width reaches past the blur either side of
        # the edge found on the first pass (eq. 1 holds uncentred): sampling it again only costs time
        active[a] = (np.abs(step[a]).mean(axis=1) >= CONVERGED_PX) & (R_e[a] < HALF_WIDTH_PX)
        if not active.any():
            break
        centre[a] = np.clip(e[a], -MAX_MOVE_PX, MAX_MOVE_PX)
    inside = np.asarray(inside_e.reshape(m, 4).all(axis=1))
    points = base + e.reshape(m, 4, NORMALS)[..., None] * normal[:, :, None, :]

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
