"""The held panel's dominant vibration mode, from the compensated torque (matrix pencil method).

The torque a swinging panel puts on the sensor is, after the motion that excited it, a sum of
damped sinusoids plus a slow trend (what compensation leaves, the motion's own inertia). The
matrix pencil method (Hua & Sarkar 1990; ESPRIT's deterministic sibling) fits such a sum in one
shot, without an initial guess: with the samples y_k in a Hankel matrix H, the signal subspace
(the first M right singular vectors V) is shift-invariant, ``V₁ ≈ V₀ Φ``, and the eigenvalues of
Φ are the poles ``z = exp((−ζω ± iω√(1−ζ²)) Δt)``. So

    f = |arg z| / (2π Δt),    ζ = −ln|z| / √(ln²|z| + arg² z)

and the amplitudes follow by linear least squares on the Vandermonde matrix of the poles. The
mode reported is the strongest pole pair in the frequency band; its confidence is the share of
the signal's variance the fit explains, scaled down when fewer than three cycles were seen.
numpy's SVD and eig are all it needs (no scipy).

The signal is first put on a uniform grid of robot time (samples are stamped with the robot
state they arrived after, so in lock-step the wall-clock sensor rate does not matter), reduced to
its principal axis (the swing shows on one or two torque axes, depending on the grasp), detrended
and decimated to ``fs_hz``.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ModeFit:
    frequency_hz: float  # damped natural frequency [Hz]
    damping: float  # ratio [1]
    amplitude: float  # initial amplitude of the mode in the window [N m]
    confidence: float  # 0..1
    cycles: float  # cycles of the mode in the window


def matrix_pencil(y: np.ndarray, order: int) -> np.ndarray:
    """The ``order`` poles of a uniformly sampled signal ``y`` (matrix pencil, pencil parameter N/3)."""
    n = y.size
    L = max(order + 1, n // 3)
    H = np.lib.stride_tricks.sliding_window_view(y, L + 1)  # (n-L) x (L+1) Hankel
    _, _, Vh = np.linalg.svd(H, full_matrices=False)
    V = Vh[:order].T
    V0, V1 = V[:-1], V[1:]
    return np.linalg.eigvals(np.linalg.pinv(V0) @ V1)


def estimate_mode(t: np.ndarray, signal: np.ndarray, *, band_hz: tuple[float, float] = (0.3, 20.0), fs_hz: float = 50.0,
                  order: int = 8) -> ModeFit | None:
    """The strongest damped oscillation in ``signal`` (N samples × k axes) at robot times ``t`` [s], or None."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(signal, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.size < 8 or t[-1] - t[0] <= 0:
        return None
    dt = 1.0 / fs_hz
    grid = np.arange(t[0], t[-1], dt)
    if grid.size < 3 * order:
        return None
    # average down to the grid's rate first (a boxcar of one grid step), then interpolate onto it
    y_grid = np.column_stack([np.interp(grid, t, _boxcar(t, y[:, j], dt)) for j in range(y.shape[1])])
    y_grid -= y_grid.mean(axis=0)
    _, _, Vh = np.linalg.svd(y_grid, full_matrices=False)
    s = y_grid @ Vh[0]
    s = s - np.polyval(np.polyfit(grid - grid[0], s, 1), grid - grid[0])
    if not np.any(s):
        return None
    z = matrix_pencil(s, order)
    Z = np.vander(z, s.size, increasing=True).T  # s_k = Σ b_i z_i^k
    b, *_ = np.linalg.lstsq(Z, s.astype(complex), rcond=None)
    fit = (Z @ b).real
    explained = max(0.0, 1.0 - float(np.var(s - fit)) / float(np.var(s)))
    theta = np.angle(z)
    f = np.abs(theta) / (2 * np.pi * dt)
    candidates = [i for i in range(z.size)
                  if band_hz[0] <= f[i] <= band_hz[1] and theta[i] > 0 and 0 < abs(z[i]) < 1.02]
    if not candidates:
        return None
    best = max(candidates, key=lambda i: abs(b[i]))
    r, th = abs(z[best]), theta[best]
    sigma = -np.log(r)
    zeta = float(sigma / np.hypot(sigma, th))
    duration = grid[-1] - grid[0]
    cycles = float(f[best] * duration)
    # the share of the variance this pole pair alone explains
    pair = 2 * (Z[:, best] * b[best]).real
    share = max(0.0, 1.0 - float(np.var(s - pair)) / float(np.var(s)))
    confidence = float(min(explained, share) * min(1.0, cycles / 3.0))
    return ModeFit(frequency_hz=float(f[best]), damping=zeta, amplitude=float(2 * abs(b[best])), confidence=confidence,
                   cycles=cycles)


def _boxcar(t: np.ndarray, y: np.ndarray, width: float) -> np.ndarray:
    """Moving average of ``y`` over ``width`` [s] of ``t`` (ends shortened), against aliasing before decimation."""
    c = np.concatenate([[0.0], np.cumsum(y)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


class ModeTracker:
    """A sliding window of compensated torque on the robot's clock, analysed every ``period_s``."""

    def __init__(self, window_s: float = 4.0, period_s: float = 1.0, min_amplitude: float = 0.2,
                 min_confidence: float = 0.5, band_hz: tuple[float, float] = (0.3, 20.0)) -> None:
        self.window_s, self.period_s = window_s, period_s
        self.min_amplitude, self.min_confidence = min_amplitude, min_confidence
        self.band_hz = band_hz
        self._t: collections.deque[float] = collections.deque()  # robot time of each chunk of samples
        self._y: collections.deque[np.ndarray | list[list[float]]] = collections.deque()  # the chunks (n × k)
        self._next_at: float | None = None
        self.last: ModeFit | None = None
        self.fits = 0

    def restart(self) -> None:
        """Forget the window: the next fit is from samples after this (the robot moved, a sample was bad)."""
        self._t.clear()
        self._y.clear()
        self._next_at = None

    def add(self, stamp: float, torque: np.ndarray) -> ModeFit | None:
        """Add one sample at robot time ``stamp`` [s]; a fit worth publishing when one is due, else None."""
        return self.add_batch(stamp, np.asarray(torque, dtype=float).reshape(1, -1))

    def add_batch(self, stamp: float, torques: np.ndarray | list[list[float]]) -> ModeFit | None:
        """Add samples (n × k, an array or rows of floats) all at robot time ``stamp`` [s] (one batch: they came
        after the same robot state); a fit worth publishing when one is due, else None."""
        if self._t and stamp < self._t[-1]:  # the robot's clock went back (simulator restarted): start over
            self.restart()
        self._t.append(stamp)
        self._y.append(torques)  # as given: made one array when a fit is due
        while self._t and self._t[0] < stamp - self.window_s:
            self._t.popleft()
            self._y.popleft()
        if self._next_at is None:
            self._next_at = stamp + self.window_s
        if stamp < self._next_at:
            return None
        self._next_at = stamp + self.period_s
        y = np.vstack([np.asarray(c, dtype=float) for c in self._y])
        t = np.repeat(np.fromiter(self._t, float, len(self._t)), [len(c) for c in self._y])
        _, first = np.unique(t, return_index=True)  # several samples per robot tick: keep their mean
        counts = np.diff(np.append(first, t.size))
        means = np.add.reduceat(y, first, axis=0) / counts[:, None]
        fit = estimate_mode(t[first], means, band_hz=self.band_hz)
        self.fits += 1
        if fit is None or fit.amplitude < self.min_amplitude or fit.confidence < self.min_confidence:
            return None
        self.last = fit
        return fit
