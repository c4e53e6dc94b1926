"""A stop along the line a joint stream was moving on, within the acceleration limits: one closed form.

Every joint slows by the same share of its start speed per cycle, so all stop together on the line they were
moving along, at a constant deceleration, that of the joint that needs longest at ``BRAKE_SHARE`` of its
acceleration limit. Brake step k (k = 1 the first cycle that brakes) is

    v_k = v0 (1 − k dt / T)⁺,   q_k = q0 + dt Σ_{i≤k} v_i,   T = max_j |v0_j| / (BRAKE_SHARE a_j)

The gateway brakes this way when a moving stream trips (a refused command) or its commands stop past the coast,
instead of a target at the measured position or a stand-still, either of which asks the drives for the whole speed
in one cycle (docs/realtime.md).
"""

from __future__ import annotations

import math

import numpy as np

# of the drives' acceleration limits: motion's own command share (services/motion/controller.py), so a brake never
# needs more room than motion's joint barrier keeps before the end of a joint's range
BRAKE_SHARE = 0.9


def brake_at(q0: np.ndarray, v0: np.ndarray, a_max: np.ndarray, dt: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(target, speed) of brake step ``k`` from position ``q0`` [rad] at speed ``v0`` [rad/s]; k ≤ 0 is the start."""
    q0, v0 = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    if k <= 0 or not v0.any():
        return q0.copy(), v0.copy() if k <= 0 else np.zeros_like(v0)
    t_stop = float(np.max(np.abs(v0) / (BRAKE_SHARE * np.asarray(a_max, dtype=float))))
    moving = max(0, min(k, math.ceil(t_stop / dt - 1e-9) - 1))  # steps with a speed left (the last one is 0)
    r = dt / t_stop
    q = q0 + v0 * dt * (moving - r * moving * (moving + 1) / 2)
    v = v0 * (1.0 - k * r) if k <= moving else np.zeros_like(v0)
    return q, v


def brake_steps(v0: np.ndarray, a_max: np.ndarray, dt: float) -> int:
    """How many steps the brake from ``v0`` takes to stand still (its last step has speed 0)."""
    v0 = np.asarray(v0, dtype=float)
    if not v0.any():
        return 0
    t_stop = float(np.max(np.abs(v0) / (BRAKE_SHARE * np.asarray(a_max, dtype=float))))
    return max(1, math.ceil(t_stop / dt - 1e-9))
