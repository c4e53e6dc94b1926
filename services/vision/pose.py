"""Pose math of the vision service: rotation vectors, pose covariance from the reprojection, averaging, messages.

Perturbation convention (used for covariances and errors): a pose ``T_a_b`` perturbed by ξ = (δp, δθ) is
``[exp([δθ]×) R, p + δp]``: δp moves b's origin in a's axes [m], δθ rotates b about its origin, in a's axes
[rad].
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

import schemas
from services.common.frames import matrix_to_pose, pose_to_matrix, skew


def matrix(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """T from OpenCV's rotation vector and translation."""
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3))[0]
    T[:3, 3] = np.asarray(tvec, dtype=float).reshape(3)
    return T


def rvec_tvec(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return cv2.Rodrigues(np.ascontiguousarray(T[:3, :3]))[0].reshape(3), T[:3, 3].copy()


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """log(R) as a rotation vector [rad]."""
    return cv2.Rodrigues(np.ascontiguousarray(R, dtype=float))[0].reshape(3)


def angle(R: np.ndarray) -> float:
    """Rotation angle of R [rad]."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def reprojection(obj: np.ndarray, img: np.ndarray, T: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Residuals img - project(obj) (N, 2) [px] of the pose T_camera_object."""
    rvec, tvec = rvec_tvec(T)
    uv, _ = cv2.projectPoints(obj.reshape(-1, 1, 3), rvec, tvec, K, dist)
    return img.reshape(-1, 2) - uv.reshape(-1, 2)


def rms(residuals: np.ndarray) -> float:
    """RMS of the point distances [px] (OpenCV's reprojection error)."""
    return float(np.sqrt(np.mean(np.sum(residuals.reshape(-1, 2) ** 2, axis=1))))


def projection_jacobian(obj: np.ndarray, T: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """d(pixels)/dξ (2N, 6) of the projections of obj under T_camera_object perturbed by ξ = (δp, δθ).

    From cv2.projectPoints' Jacobian: ∂uv/∂t is ∂uv/∂p for each point p = R X + t, and
    ∂p/∂δp = I, ∂p/∂δθ = -[R X]× (the point rotates about the object's origin).
    """
    rvec, tvec = rvec_tvec(T)
    obj = obj.reshape(-1, 3)
    _, jac = cv2.projectPoints(obj.reshape(-1, 1, 3), rvec, tvec, K, dist)
    J_p = jac[:, 3:6].reshape(-1, 2, 3)
    RX = obj @ T[:3, :3].T
    J_theta = np.einsum("nij,njk->nik", J_p, -np.array([skew(x) for x in RX]))
    return np.concatenate([J_p, J_theta], axis=2).reshape(-1, 6)


def inward(img: np.ndarray) -> np.ndarray:
    """(2N,) unit vectors from each corner towards its marker's centre (corners four by four, one marker each)."""
    quads = img.reshape(-1, 4, 2)
    d = quads.mean(axis=1, keepdims=True) - quads
    return np.asarray((d / np.maximum(np.linalg.norm(d, axis=2, keepdims=True), 1e-12)).reshape(-1))


def pose_covariance(
    obj: np.ndarray, img: np.ndarray, T: np.ndarray, K: np.ndarray, dist: np.ndarray, sigma_floor_px: float = 0.0,
    sigma_shift_px: float = 0.0,
) -> np.ndarray:
    """6x6 covariance of ξ = (δp, δθ) of the fitted pose T_camera_object, corners four by four (one marker each).

    Four parts, in px of corner error carried into ξ by the fit (A = JᵀJ):
    - the *erosion* b, every corner pulled towards its marker's centre alike (cornerSubPix's L-corner bias, ~0.17 px
      on the gripper camera): its share of the fit, g b with g = J⁺ n (n: the inward unit vectors), is mostly range
      and the same frame after frame. b̂ = n⊥ᵀr / n⊥ᵀn⊥ from the residual's share along n outside J's span,
      n⊥; b² is taken as b̂² less its variance, never below 0: b² g gᵀ.
    - what the residual e (without the erosion) shows, markers as clusters: a marker's corner errors are correlated
      (an edge fit errs by the marker's shape, which moves the pose little), so not σ² A⁻¹ but the sandwich
      A⁻¹ (Σₘ Jₘᵀ eₘ eₘᵀ Jₘ) A⁻¹ · M/(M - 1) (Liang-Zeger); with fewer than 3 markers, white:
      σ² A⁻¹, σ² = |e|²/(2N - 7).
    - ``sigma_floor_px``² A⁻¹: the corners' error that the fit absorbs whole and the residual cannot show;
    - ``sigma_shift_px``² (g_u g_uᵀ + g_v g_vᵀ), g_u = J⁺ (1, 0, 1, 0, ...): all the board's corners shifted
      alike along u or v, which the fit takes whole as the board's lateral position (and, far away, its tilt).
    """
    r = reprojection(obj, img, T, K, dist).reshape(-1)
    J = projection_jacobian(obj, T, K, dist)
    J_pinv = np.linalg.pinv(J)
    A_inv = np.linalg.pinv(J.T @ J)
    markers = len(img) // 4 if len(img) % 4 == 0 else 0
    n = inward(img) if markers >= 2 else np.zeros(r.size)
    n_perp = n - J @ (J_pinv @ n)
    nn = float(n_perp @ n_perp)
    b = float(n_perp @ r) / nn if nn > 1e-9 else 0.0
    e = r - b * n_perp
    dof = max(r.size - 6 - (nn > 1e-9), 1)
    if markers >= 3:
        score = np.einsum("mkj,mk->mj", J.reshape(markers, 8, 6), e.reshape(markers, 8))  # Jₘᵀ eₘ
        shown = A_inv @ (score.T @ score) @ A_inv * markers / (markers - 1)
    else:
        shown = float(e @ e) / dof * A_inv
    b2 = max(b * b - float(e @ e) / dof / nn, 0.0) if nn > 1e-9 else 0.0
    g = J_pinv @ n
    g_u, g_v = J_pinv @ np.tile([1.0, 0.0], r.size // 2), J_pinv @ np.tile([0.0, 1.0], r.size // 2)
    shift = sigma_shift_px**2 * (np.outer(g_u, g_u) + np.outer(g_v, g_v))
    return np.asarray(sigma_floor_px**2 * A_inv + shown + b2 * np.outer(g, g) + shift)


def point_covariance(T_a_b: np.ndarray, cov_ab: np.ndarray, p_in_b: np.ndarray) -> np.ndarray:
    """3x3 covariance (in a) of the point p_in_b [m] carried by T_a_b with covariance cov_ab (ξ convention)."""
    A = np.hstack([np.eye(3), -skew(T_a_b[:3, :3] @ p_in_b)])
    return np.asarray(A @ cov_ab @ A.T)


def mean_pose(poses: Sequence[np.ndarray], weights: Sequence[float] | None = None) -> np.ndarray:
    """Weighted mean: translations averaged, rotations by the principal eigenvector of Σ w q qᵀ."""
    if not poses:
        raise ValueError("mean of no poses")
    w = np.ones(len(poses)) if weights is None else np.asarray(weights, dtype=float)
    w = w / w.sum()
    p = sum(wi * T[:3, 3] for wi, T in zip(w, poses, strict=True))
    quats = np.array([matrix_to_pose(T)[1] for T in poses])
    M = (quats * w[:, None]).T @ quats
    q = np.linalg.eigh(M)[1][:, -1]
    return pose_to_matrix(p, q)


def spread(poses: Sequence[np.ndarray], mean: np.ndarray) -> tuple[float, float]:
    """Largest distance [m] and rotation angle [rad] of the poses from their mean."""
    if not poses:
        return 0.0, 0.0
    dp = max(float(np.linalg.norm(T[:3, 3] - mean[:3, 3])) for T in poses)
    dr = max(angle(T[:3, :3] @ mean[:3, :3].T) for T in poses)
    return dp, dr


def pose_msg(parent: str, child: str, T: np.ndarray) -> schemas.Pose:
    p, q = matrix_to_pose(T)
    return schemas.Pose(parent=parent, child=child, p=p.tolist(), q=q.tolist())


def from_msg(pose: schemas.Pose) -> np.ndarray:
    return pose_to_matrix(pose.p, pose.q)
