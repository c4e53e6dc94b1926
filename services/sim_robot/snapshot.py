"""The truth one tick of the simulator leaves for its readers, and the seeded perturbation of nominal poses.

Kept apart from the simulator's service so the camera process can unpickle snapshots without
importing pybullet or the device servers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def perturb(T: np.ndarray, rng: np.random.Generator, pos_m: float, rot_deg: float) -> np.ndarray:
    """T moved by a random translation (|.| ≤ pos_m per axis) and a small rotation about a random axis."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = math.radians(rng.uniform(-rot_deg, rot_deg))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    dT = np.eye(4)
    dT[:3, :3] = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
    dT[:3, 3] = rng.uniform(-pos_m, pos_m, size=3)
    return T @ dT


@dataclass(frozen=True)
class Snapshot:
    """The truth at one tick, for the threads that only read it (cameras, truth publisher)."""

    stamp: float
    q: np.ndarray
    T_world_tool: np.ndarray
    panels: tuple[tuple[str, str, np.ndarray], ...]  # (id, type, T_world_panel)
    held: str
    vibration_m: float
    contact_force: np.ndarray
    vacuum_kpa: np.ndarray
    clearance_m: float
    clearance_pair: str
    egm_session: bool
    dropped: tuple[str, ...] = ()  # panels let fall where no nest was
