"""The load beyond the sensor (gripper, gripper + panel): its gravity wrench, its identification, its file.

Model, in the ``ft_sensor`` frame, for gravity ``g_s = R_world_sensorᵀ g`` (g = (0, 0, −9.81) m/s²):

    f = m g_s + f_b                                 (force: the load's weight plus the force bias)
    τ = c × (m g_s) + τ_b = −[g_s]× (m c) + τ_b     (torque about the sensor origin)

Both are linear in θ = (m, m c, f_b, τ_b), so N static poses give the least-squares problem
``Y θ = w`` with the gravity regressor (one 6×10 block per pose)

    Y_i = [ g_s   0        I  0 ]
          [ 0    −[g_s]×   0  I ]

solved by ``numpy.linalg.lstsq``; ``c = (m c) / m``. Force and torque rows share no unknown, so
their units need no weighting. The poses must turn gravity through three independent directions
of the sensor frame, else the fit is refused (rank < 10).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np

import schemas
from services.common.files import write_atomic
from services.common.frames import skew
from services.ft.backend import FtError

G_WORLD = np.array([0.0, 0.0, -9.81])  # [m/s^2]


class IdentificationError(FtError):
    """The poses or the measurements cannot identify the load."""


class PayloadNotFound(FtError):
    """No saved identification under that name."""

    def __init__(self, payload: str, known: list[str]) -> None:
        self.payload, self.known = payload, known
        super().__init__(f"no identified load {payload!r}; saved: {', '.join(known) or 'none'}")


@dataclass(frozen=True)
class Load:
    """Mass [kg], centre of mass in ft_sensor [m], force bias [N], torque bias [N m]."""

    mass: float
    com: np.ndarray
    force_bias: np.ndarray
    torque_bias: np.ndarray

    @staticmethod
    def zero() -> Load:
        return Load(0.0, np.zeros(3), np.zeros(3), np.zeros(3))

    def wrench(self, g_sensor: np.ndarray) -> np.ndarray:
        """What the sensor reads with no contact [N, N m], for gravity ``g_sensor`` [m/s²] in ft_sensor."""
        f = self.mass * np.asarray(g_sensor, dtype=float)
        return np.concatenate([f + self.force_bias, np.cross(self.com, f) + self.torque_bias])

    def with_bias(self, force_bias: np.ndarray, torque_bias: np.ndarray) -> Load:
        return Load(self.mass, self.com, np.asarray(force_bias, float), np.asarray(torque_bias, float))


def regressor(g_sensor: np.ndarray) -> np.ndarray:
    """The 6×10 gravity regressor of one pose, for θ = (m, m c, f_b, τ_b)."""
    g = np.asarray(g_sensor, dtype=float)
    Y = np.zeros((6, 10))
    Y[:3, 0] = g
    Y[3:, 1:4] = -skew(g)
    Y[:3, 4:7] = np.eye(3)
    Y[3:, 7:10] = np.eye(3)
    return Y


@dataclass(frozen=True)
class LoadFit:
    load: Load
    residual_force_rms: float  # [N]
    residual_torque_rms: float  # [N m]
    poses: int


def fit_load(g_sensor: np.ndarray, wrenches: np.ndarray) -> LoadFit:
    """Least-squares load from N poses: gravity in the sensor frame (N×3) [m/s²] and mean wrenches (N×6)."""
    g = np.asarray(g_sensor, dtype=float).reshape(-1, 3)
    w = np.asarray(wrenches, dtype=float).reshape(-1, 6)
    if g.shape[0] != w.shape[0]:
        raise IdentificationError(f"{g.shape[0]} gravity vectors for {w.shape[0]} wrenches")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(w))):
        raise IdentificationError("non-finite measurement")
    Y = np.vstack([regressor(gi) for gi in g])
    rank = np.linalg.matrix_rank(Y, tol=1e-6 * np.linalg.norm(Y))
    if rank < 10:
        raise IdentificationError(
            f"the {g.shape[0]} poses identify only {rank} of the 10 parameters: they must turn gravity through "
            "three independent directions of the sensor frame (at least 3 poses, not about one axis)")
    theta, *_ = np.linalg.lstsq(Y, w.reshape(-1), rcond=None)
    mass = float(theta[0])
    if mass <= 1e-6:
        raise IdentificationError(f"identified mass {mass:.4g} kg is not positive: wrong sign convention or no load")
    load = Load(mass, theta[1:4] / mass, theta[4:7], theta[7:10])
    r = (w.reshape(-1) - Y @ theta).reshape(-1, 6)
    return LoadFit(load, float(np.sqrt(np.mean(r[:, :3] ** 2))), float(np.sqrt(np.mean(r[:, 3:] ** 2))), g.shape[0])


# ---- messages and files ------------------------------------------------------------------------

def to_message(payload: str, fit: LoadFit | Load, stamp: float = 0.0) -> schemas.LoadEstimate:
    load = fit.load if isinstance(fit, LoadFit) else fit
    msg = schemas.LoadEstimate(payload=payload, mass=load.mass, com=load.com.tolist(),
                               force_bias=load.force_bias.tolist(),
                               torque_bias=load.torque_bias.tolist(), stamp=stamp)
    if isinstance(fit, LoadFit):
        msg.residual_force_rms, msg.residual_torque_rms, msg.poses = (fit.residual_force_rms, fit.residual_torque_rms,
                                                                      fit.poses)
    return msg


def from_message(msg: schemas.LoadEstimate) -> Load:
    return Load(msg.mass, np.asarray(msg.com, float), np.asarray(msg.force_bias, float),
                np.asarray(msg.torque_bias, float))


class LoadStore:
    """Identified loads, one JSON file per payload (``<data_dir>/<payload>.json``), written atomically."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)

    def _path(self, payload: str) -> Path:
        if not payload or "/" in payload or "\\" in payload or payload.startswith("."):
            raise FtError(f"payload name {payload!r} must be a plain name (no '/', not starting with '.')")
        return self.directory / f"{payload}.json"

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.directory.glob("*.json")) if self.directory.is_dir() else []

    def save(self, msg: schemas.LoadEstimate) -> Path:
        """Write ``msg`` to its file: a temporary file in the same directory, fsync'd, then renamed over it."""
        path = self._path(msg.payload)
        self._write(path, msgspec.to_builtins(msg))
        return path

    IN_USE = "in-use.state"  # the load being compensated (tare included), for a restarted ft to carry on with

    def save_in_use(self, msg: schemas.LoadEstimate) -> None:
        """Remember ``msg`` as the load in use (atomically; not a payload file, so ``names`` does not list it)."""
        self._write(self.directory / self.IN_USE, msgspec.to_builtins(msg))

    def load_in_use(self) -> schemas.LoadEstimate | None:
        """The load in use when ft last ran, if it was saved (None when not, or damaged: logged by the caller)."""
        try:
            return msgspec.json.decode((self.directory / self.IN_USE).read_bytes(), type=schemas.LoadEstimate)
        except FileNotFoundError:
            return None
        except Exception as exc:  # noqa: BLE001 - a damaged file is named, not a crash
            raise FtError(f"{self.directory / self.IN_USE}: not a load estimate: {exc}") from None

    def _write(self, path: Path, data_obj: object) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        write_atomic(path, (json.dumps(data_obj, indent=2) + "\n").encode())

    def load(self, payload: str) -> schemas.LoadEstimate:
        path = self._path(payload)
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise PayloadNotFound(payload, self.names()) from None
        try:
            return msgspec.json.decode(text.encode(), type=schemas.LoadEstimate)
        except Exception as exc:  # noqa: BLE001 - a damaged file is named, not a crash
            raise FtError(f"{path}: not a load estimate: {exc}") from None

