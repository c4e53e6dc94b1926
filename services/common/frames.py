"""Pure rigid-transform helpers (numpy only).

Conventions:
    * ``T_a_b`` is the 4x4 homogeneous pose of frame ``b`` expressed in frame ``a``;
      a point maps as ``p_a = T_a_b @ p_b``, and poses compose as
      ``T_a_c = T_a_b @ T_b_c``.
    * Positions are in [m].
    * Quaternions are unit quaternions ordered ``(w, x, y, z)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["pose_to_matrix", "matrix_to_pose", "inverse"]

_QUAT_NORM_EPS = 1e-12


def _as_transform(T: FloatArray | Sequence[Sequence[float]]) -> FloatArray:
    """Return ``T`` as a float 4x4 array, raising ``ValueError`` on a wrong shape."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"expected a 4x4 homogeneous transform, got shape {T.shape}")
    return T


def pose_to_matrix(
    p: FloatArray | Sequence[float], quat_wxyz: FloatArray | Sequence[float]
) -> FloatArray:
    """Build ``T_a_b`` from a position and an orientation.

    Args:
        p: position of frame b's origin in frame a [m], shape (3,).
        quat_wxyz: orientation of b in a as a quaternion (w, x, y, z); it is
            normalised here, so it must not be (close to) zero.

    Returns:
        The 4x4 homogeneous transform ``T_a_b``.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(quat_wxyz, dtype=float)
    if p.shape != (3,):
        raise ValueError(f"position must have shape (3,), got {p.shape}")
    if q.shape != (4,):
        raise ValueError(f"quaternion must have shape (4,) as (w, x, y, z), got {q.shape}")
    norm = np.linalg.norm(q)
    if not np.isfinite(norm) or norm < _QUAT_NORM_EPS:
        raise ValueError(f"quaternion {q} cannot be normalised")
    w, x, y, z = q / norm
    T = np.eye(4)
    T[:3, :3] = [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
    T[:3, 3] = p
    return T


def matrix_to_pose(T: FloatArray | Sequence[Sequence[float]]) -> tuple[FloatArray, FloatArray]:
    """Split ``T_a_b`` into position and quaternion.

    Args:
        T: 4x4 homogeneous transform ``T_a_b`` (its rotation block must be a
            rotation matrix; it is not re-orthonormalised).

    Returns:
        ``(p, quat_wxyz)``: position of b in a [m], shape (3,), and the unit
        quaternion (w, x, y, z) of b in a, sign chosen so that ``w >= 0``.
    """
    T = _as_transform(T)
    R = T[:3, :3]
    trace = np.trace(R)
    # Shepperd's method: divide by the largest of the four candidate terms.
    if trace > max(R[0, 0], R[1, 1], R[2, 2]):
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array(
            [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
        )
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array(
            [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
        )
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array(
            [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
        )
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array(
            [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    if q[0] < 0.0:
        q = -q
    return T[:3, 3].copy(), q


def inverse(T: FloatArray | Sequence[Sequence[float]]) -> FloatArray:
    """Invert a rigid transform: given ``T_a_b`` return ``T_b_a``.

    Uses the closed form ``[R^T, -R^T p; 0, 1]`` (exact for rigid transforms,
    cheaper and better conditioned than a general matrix inverse).
    """
    T = _as_transform(T)
    R = T[:3, :3]
    T_inv = np.eye(4)
    T_inv[:3, :3] = R.T
    T_inv[:3, 3] = -R.T @ T[:3, 3]
    return T_inv


def clamp_norm(v: FloatArray, limit: float) -> FloatArray:
    """``v`` scaled down to Euclidean norm ``limit`` if it is longer (a speed saturated, its direction kept)."""
    n = float(np.linalg.norm(v))
    return v * (limit / n) if n > limit else v


def skew(v: NDArray[np.float64] | Sequence[float]) -> NDArray[np.float64]:
    """[v]×, so that skew(a) @ b == a × b (built from floats: numpy's own ops cost more than the product)."""
    x, y, z = np.asarray(v, dtype=float).tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
