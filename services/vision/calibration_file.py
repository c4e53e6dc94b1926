"""A camera's calibration as vision uses it: ``config/calibration/<camera>.json``.

The file holds the intrinsics (fx, fy, cx, cy [px]), the OpenCV distortion (k1 k2 p1 p2 [k3 ...]), the image
size [px], the mounting (``T_mount_camera``, 4x4 rows, the optical frame in the world or in the tool frame),
and the reprojection errors of the calibrations that produced it. ``python -m services.vision.calibrate
nominal`` writes the files from the cell description; the other calibrate commands update them.

A missing file is not fatal: vision then uses the cell description's nominal camera and says so (a warning
at start and in its health detail) — the nominal values *are* the calibration seen on the reference cell, and
a cell without files must still start. A file that exists but is wrong stops the service, naming the key.
"""

from __future__ import annotations

import json
import logging
import re
from pathlib import Path
from typing import Literal

import msgspec
import numpy as np

from services.common.cell import CameraSpec
from services.common.files import write_atomic
from services.vision.errors import CalibrationFileError

log = logging.getLogger("vision.calibration")
_RIGID_TOL = 1e-6


class CameraCalibration(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    camera: str
    width: int  # [px]
    height: int  # [px]
    fx: float  # [px]
    fy: float
    cx: float
    cy: float
    distortion: list[float]  # OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]
    mount: Literal["world", "tool"]
    T_mount_camera: list[list[float]]  # 4x4 rows: the optical frame (z forward) in the world or the tool frame [m]
    reprojection_error_px: dict[str, float] = {}  # RMS of each step that produced it: intrinsics, extrinsics, hand_eye
    views: dict[str, int] = {}  # images each step used
    source: str = ""  # where the values came from, for people

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"width and height must be > 0 px, got {self.width} x {self.height}")
        for name in ("fx", "fy"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"key `{name}` must be > 0 px, got {getattr(self, name)}")
        if len(self.distortion) not in (4, 5, 8, 12, 14):
            raise ValueError(f"key `distortion` must have 4, 5, 8, 12 or 14 values, has {len(self.distortion)}")
        values = [self.fx, self.fy, self.cx, self.cy, *self.distortion]
        if not np.all(np.isfinite(values)):
            raise ValueError("keys `fx`, `fy`, `cx`, `cy`, `distortion` must be finite")
        T = np.asarray(self.T_mount_camera, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"key `T_mount_camera` must be 4 rows of 4 values, got shape {T.shape}")
        R = T[:3, :3]
        if not (
            np.all(np.isfinite(T))
            and np.allclose(T[3], [0, 0, 0, 1])
            and np.allclose(R.T @ R, np.eye(3), atol=_RIGID_TOL)
            and np.linalg.det(R) > 0
        ):
            raise ValueError("key `T_mount_camera` is not a rigid transform (rotation orthonormal, last row 0 0 0 1)")

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        return np.asarray(self.distortion, dtype=float)

    @property
    def T(self) -> np.ndarray:
        """T_mount_camera as a 4x4 array."""
        return np.asarray(self.T_mount_camera, dtype=float)

    @classmethod
    def nominal(cls, spec: CameraSpec) -> CameraCalibration:
        """The cell description's camera, as a calibration."""
        return cls(
            camera=spec.name,
            width=spec.width,
            height=spec.height,
            fx=spec.fx,
            fy=spec.fy,
            cx=spec.cx,
            cy=spec.cy,
            distortion=list(spec.distortion),
            mount=spec.mount,
            T_mount_camera=(np.round(spec.T_mount_camera.matrix(), 12) + 0.0).tolist(),
            source="nominal: the cell description (config/cell.toml)",
        )

    def replace(self, **changes: object) -> CameraCalibration:
        return msgspec.structs.replace(self, **changes)


def path_of(directory: Path, camera: str) -> Path:
    return directory / f"{camera}.json"


def load(path: Path, spec: CameraSpec | None = None) -> CameraCalibration:
    """Read and validate one file; with ``spec``, check it is that camera's (name and mount)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CalibrationFileError(f"calibration file {path}: {exc.strerror}") from None
    try:
        calib = msgspec.json.decode(raw, type=CameraCalibration)
    except (msgspec.ValidationError, msgspec.DecodeError) as exc:
        text = str(exc).replace("`$.", "key `").replace("`$`", "the top level")
        raise CalibrationFileError(f"calibration file {path}: {text}") from None
    if spec is not None:
        if calib.camera != spec.name:
            raise CalibrationFileError(f"calibration file {path}: key `camera` is {calib.camera!r}, expected "
                                       f"{spec.name!r}")
        if calib.mount != spec.mount:
            raise CalibrationFileError(
                f"calibration file {path}: key `mount` is {calib.mount!r}, the cell description says {spec.mount!r}"
            )
    return calib


def load_or_nominal(directory: Path, spec: CameraSpec) -> tuple[CameraCalibration, bool]:
    """The camera's calibration file, or (logged) the cell description's nominal camera; True when nominal."""
    path = path_of(directory, spec.name)
    if not path.exists():
        log.warning("no calibration file %s: using the nominal %s camera of the cell description", path, spec.name)
        return CameraCalibration.nominal(spec), True
    return load(path, spec), False


def save(calib: CameraCalibration, directory: Path) -> Path:
    """Write ``<directory>/<camera>.json`` atomically (a reader sees the old or the new file, never half of one)."""
    directory.mkdir(parents=True, exist_ok=True)
    path = path_of(directory, calib.camera)
    write_atomic(path, pretty_json(msgspec.to_builtins(calib)))
    return path


def pretty_json(doc: object) -> bytes:
    """Indented JSON with each list of numbers (a vector, a matrix row) on one line."""
    text = json.dumps(doc, indent=2)
    text = re.sub(r"\[\s*([-+0-9.eE,\s]*?)\s*\]", lambda m: "[" + ", ".join(m.group(1).replace(",", " ").split()) + "]",
                  text)
    return (text + "\n").encode()
