"""The PBVS error of a board pair and the taught relative poses (a JSON file, written atomically).

T_ref_moving = T_camera_ref⁻¹ · T_camera_moving, measured in one frame of the gripper camera. Against the taught
T_ref_moving*: translation error e_p = p - p* and rotation error e_θ = log(R R*ᵀ), both in the reference board's
frame; e_p = e_θ = 0 at the taught pose.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np

from services.common.files import write_atomic
from services.common.frames import inverse
from services.vision import pose
from services.vision.calibration_file import pretty_json
from services.vision.detector import Detections
from services.vision.errors import VisionError


def relative(detections: Detections, moving: str, reference: str) -> np.ndarray | str:
    """T_ref_moving from one frame, or why not (naming the missing board and its rejection)."""
    for name in (moving, reference):
        if name not in detections.poses:
            why = detections.rejected.get(name) or detections.rejected.get("frame") or "not seen"
            return f"board {name!r}: {why}"
    return inverse(detections.poses[reference].T_camera_board) @ detections.poses[moving].T_camera_board


def error(T_ref_moving: np.ndarray, T_ref_moving_desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(e_p [m], e_θ [rad]) in the reference board's frame."""
    e_p = T_ref_moving[:3, 3] - T_ref_moving_desired[:3, 3]
    e_theta = pose.rotation_vector(T_ref_moving[:3, :3] @ T_ref_moving_desired[:3, :3].T)
    return e_p, e_theta


class TaughtPose(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    moving: str
    reference: str
    camera: str
    T_ref_moving: list[list[float]]  # 4x4 rows [m]
    frames: int
    spread_m: float
    spread_rad: float
    taught_at: str  # ISO 8601, UTC


class TaughtFile(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    version: int = 1
    pairs: dict[str, TaughtPose] = {}  # "<moving>|<reference>" -> pose


@dataclass
class TaughtStore:
    """The taught poses, kept in ``<data_dir>/taught.json``; every change rewrites the file atomically."""

    path: Path

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._file = TaughtFile()
        if self.path.exists():
            try:
                self._file = msgspec.json.decode(self.path.read_bytes(), type=TaughtFile)
            except (msgspec.ValidationError, msgspec.DecodeError) as exc:
                raise VisionError(f"taught poses {self.path}: {str(exc).replace('`$.', 'key `')}") from None

    @staticmethod
    def pair(moving: str, reference: str) -> str:
        return f"{moving}|{reference}"

    def get(self, moving: str, reference: str) -> TaughtPose | None:
        with self._lock:
            return self._file.pairs.get(self.pair(moving, reference))

    def teach(
        self, moving: str, reference: str, camera: str, T: np.ndarray, frames: int, spread: tuple[float, float]
    ) -> TaughtPose:
        taught = TaughtPose(
            moving=moving,
            reference=reference,
            camera=camera,
            T_ref_moving=np.asarray(T).tolist(),
            frames=frames,
            spread_m=spread[0],
            spread_rad=spread[1],
            taught_at=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        )
        with self._lock:
            pairs = dict(self._file.pairs)
            pairs[self.pair(moving, reference)] = taught
            new = TaughtFile(pairs=pairs)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(self.path, pretty_json(msgspec.to_builtins(new)))
            self._file = new
        return taught
