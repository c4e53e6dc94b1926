"""Tasks: what the robot should do, as terms of the QP's objective (seed eq. 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.motion.control.context import Context
from services.motion.control.problem import I_AP, I_AR, NQ, NX, Equality, Objective


@dataclass
class TwistTask:
    """‖J q̇ − [α_p v_d; α_r ω_d]‖² + ε_r (α_r − 1)² + ε_p (α_p − 1)²  (eq. 1).

    ``v_d`` [m/s] and ``ω_d`` [rad/s] are the tool's wanted velocity in world axes (at the tool
    origin). α_p and α_r scale them down where a constraint does not let them through; the ε
    weights say how much a slower motion costs against a motion off its direction.
    """

    v_d: np.ndarray
    w_d: np.ndarray
    eps_p: float = 0.05
    eps_r: float = 0.05

    def objective(self, ctx: Context) -> Objective:
        M = np.zeros((6, NX))
        M[:, :NQ] = ctx.J_tool
        M[:3, I_AP] = -np.asarray(self.v_d, dtype=float)
        M[3:, I_AR] = -np.asarray(self.w_d, dtype=float)
        H = 2.0 * M.T @ M
        H[I_AR, I_AR] += 2.0 * self.eps_r
        H[I_AP, I_AP] += 2.0 * self.eps_p
        c = np.zeros(NX)
        c[I_AR], c[I_AP] = -2.0 * self.eps_r, -2.0 * self.eps_p
        return Objective(H, c)


@dataclass
class JointVelocityTask:
    """‖q̇ − q̇_o − α dq_d‖² + ε (α − α_d)²: follow a joint velocity scaled by α = α_r = α_p, plus an offset.

    ``offset`` q̇_o [rad/s] is not scaled (a trajectory's correction towards its reference: slowing
    the trajectory must not slow the return to it); ``alpha_target`` α_d is the scaling wanted
    when nothing binds (1, or the operator's speed override). The tie α_p = α_r is the equality
    :meth:`equality` (one scaling for a joint motion).
    """

    dq_d: np.ndarray
    eps: float = 0.05
    offset: np.ndarray | None = None
    alpha_target: float = 1.0

    def objective(self, ctx: Context) -> Objective:
        M = np.zeros((NQ, NX))
        M[:, :NQ] = np.eye(NQ)
        M[:, I_AR] = -np.asarray(self.dq_d, dtype=float)
        H = 2.0 * M.T @ M
        H[I_AR, I_AR] += 2.0 * self.eps
        H[I_AP, I_AP] += 2.0 * self.eps  # keeps H positive definite; α_p follows α_r
        c = np.zeros(NX) if self.offset is None else -2.0 * M.T @ np.asarray(self.offset, dtype=float)
        c[I_AR] -= 2.0 * self.eps * self.alpha_target
        c[I_AP] -= 2.0 * self.eps * self.alpha_target
        return Objective(H, c)

    @staticmethod
    def equality() -> Equality:
        A = np.zeros((1, NX))
        A[0, I_AR], A[0, I_AP] = 1.0, -1.0
        return Equality(A, np.zeros(1))


@dataclass
class DampingTask:
    """λ ‖q̇‖²: damped least squares, so no configuration asks for an unbounded joint speed."""

    weight: float = 1e-3

    def objective(self, ctx: Context) -> Objective:
        H = np.zeros((NX, NX))
        H[:NQ, :NQ] = 2.0 * self.weight * np.eye(NQ)
        return Objective(H, np.zeros(NX))
