"""Time parameterisation (ruckig, jerk limited) and input shaping (ZV, ZVD) of joint motions.

- :func:`joint_move`: a synchronised, time-optimal, jerk-limited move from any state (position,
  velocity, acceleration) to rest at a target, by ruckig.
- :class:`PathTiming`: a geometric joint path q(s) (s: arc length in joint space [rad]) timed by
  a jerk-limited rest-to-rest profile of the scalar s (ruckig again), whose limits are the
  tightest the path's geometry allows for every joint; then, optionally, the profile s(t) is
  convolved with a ZV or ZVD shaper at the panel's mode. The shaped s is a convex combination of
  s values, so the robot stays on the path and every joint stays within its velocity,
  acceleration and jerk limits, while the tool's acceleration has no content at the mode.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory


class TimingError(ValueError):
    """A motion that cannot be timed (bad limits, a degenerate path)."""


# ---- shapers ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Shaper:
    """Impulses (amplitudes summing to 1, at times [s]) convolved with a reference."""

    amplitudes: np.ndarray
    times: np.ndarray
    name: str
    mode_hz: float

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def shaper(kind: str, mode_hz: float, damping: float) -> Shaper:
    """The ZV or ZVD shaper of a mode (Singer & Seering); 'none' is the identity."""
    if kind == "none" or mode_hz <= 0:
        return Shaper(np.ones(1), np.zeros(1), "none", 0.0)
    if not 0 <= damping < 1:
        raise TimingError(f"damping ratio {damping} must be in [0, 1)")
    K = np.exp(-damping * np.pi / np.sqrt(1 - damping**2))
    half = 0.5 / (mode_hz * np.sqrt(1 - damping**2))  # half the damped period [s]
    if kind == "zv":
        a = np.array([1.0, K])
    elif kind == "zvd":
        a = np.array([1.0, 2 * K, K * K])
    else:
        raise TimingError(f"unknown shaper {kind!r}: use 'zv', 'zvd' or 'none'")
    return Shaper(a / a.sum(), half * np.arange(a.size), kind, mode_hz)


# ---- ruckig ----------------------------------------------------------------------------------

def _ruckig(p0, v0, a0, p1, v_max, a_max, j_max) -> Trajectory:
    n = len(p0)
    inp = InputParameter(n)
    inp.current_position, inp.current_velocity, inp.current_acceleration = list(p0), list(v0), list(a0)
    inp.target_position, inp.target_velocity, inp.target_acceleration = list(p1), [0.0] * n, [0.0] * n
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(v_max), list(a_max), list(j_max)
    traj = Trajectory(n)
    result = Ruckig(n).calculate(inp, traj)
    if result not in (Result.Working, Result.Finished):
        raise TimingError(f"ruckig could not time the move: {result}")
    return traj


@dataclass
class JointMove:
    """A ruckig joint trajectory, sampled by time [s]."""

    traj: Trajectory
    target: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.traj.duration)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, v, a = self.traj.at_time(min(max(t, 0.0), self.duration))
        return np.array(p), np.array(v), np.array(a)


def joint_move(q0, v0, a0, target, v_max, a_max, j_max) -> JointMove:
    """Time-optimal jerk-limited move of all joints together, from (q0, v0, a0) to rest at target."""
    for name, lim in (("velocity", v_max), ("acceleration", a_max), ("jerk", j_max)):
        if not np.all(np.asarray(lim) > 0):
            raise TimingError(f"{name} limits must be positive, got {np.asarray(lim).tolist()}")
    return JointMove(_ruckig(q0, v0, a0, target, v_max, a_max, j_max), np.asarray(target, dtype=float))


# ---- paths -----------------------------------------------------------------------------------

class _Piece:
    """One stretch of a path between two stops: a C1 cubic Hermite q(s) and a rest-to-rest s(t)."""

    def __init__(self, q_path: np.ndarray, s_raw: np.ndarray, v_max, a_max, j_max, spacing: float) -> None:
        s_raw = s_raw - s_raw[0]
        self.length = float(s_raw[-1])
        # resample at an even spacing in s: the rollout's uneven steps would make the tangents noisy
        n = max(2, int(np.ceil(self.length / spacing)) + 1)
        self.s_knots = np.linspace(0.0, self.length, n)
        self.q = np.array([np.interp(self.s_knots, s_raw, q_path[:, j]) for j in range(q_path.shape[1])]).T
        h = np.diff(self.s_knots)
        # Catmull-Rom tangents, one-sided at the ends: velocity is continuous inside the piece
        m = np.empty_like(self.q)
        if n > 2:
            m[1:-1] = (self.q[2:] - self.q[:-2]) / (self.s_knots[2:] - self.s_knots[:-2])[:, None]
        m[0] = (self.q[1] - self.q[0]) / h[0]
        m[-1] = (self.q[-1] - self.q[-2]) / h[-1]
        self.m = m
        # each segment's cubic in its own u = (s - s_i) / h_i, (n - 1, 4, joints): q(u) = Σ c_k u^k
        p0, p1, m0, m1 = self.q[:-1], self.q[1:], m[:-1] * h[:, None], m[1:] * h[:, None]
        self._coef = np.stack([p0, m0, 3 * (p1 - p0) - 2 * m0 - m1, 2 * (p0 - p1) + m0 + m1], axis=1)
        self._knots = self.s_knots.tolist()  # bisect on a list: numpy's searchsorted costs more for one value
        # the tightest scalar limits: |q'(s)| ṡ ≤ v, |q'| s̈ + |q''| ṡ² ≤ a (a third kept for q'')
        dq_ds = np.maximum(np.max(np.abs(m), axis=0), 1e-9)
        d2q_ds2 = np.max(np.abs(np.diff(m, axis=0) / h[:, None]), axis=0)
        curving = np.min(np.sqrt(np.asarray(a_max) / 3 / np.maximum(d2q_ds2, 1e-9)))
        self.s_v = float(min(np.min(np.asarray(v_max) / dq_ds), curving))
        self.s_a = float(np.min(np.asarray(a_max) / dq_ds)) * (2 / 3)
        self.s_j = float(np.min(np.asarray(j_max) / dq_ds)) * (2 / 3)
        self.profile = _ruckig([0.0], [0.0], [0.0], [self.length], [self.s_v], [self.s_a], [self.s_j])
        self.duration = float(self.profile.duration)

    def __getstate__(self) -> dict[str, object]:
        # ruckig's trajectory does not pickle: a piece crosses from the planning process without it and is
        # re-timed on arrival (one 1-DOF ruckig profile, microseconds)
        return {k: v for k, v in self.__dict__.items() if k != "profile"}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self.profile = _ruckig([0.0], [0.0], [0.0], [self.length], [self.s_v], [self.s_a], [self.s_j])

    def s_at(self, t: float) -> tuple[float, float, float]:
        p, v, a = self.profile.at_time(min(max(t, 0.0), self.duration))
        inside = 0.0 <= t <= self.duration
        return p[0], (v[0] if inside else 0.0), (a[0] if inside else 0.0)

    def q_at(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq/ds, d²q/ds² at arc length s."""
        knots = self._knots
        i = min(max(bisect.bisect_right(knots, s) - 1, 0), len(knots) - 2)
        s0, h = knots[i], knots[i + 1] - knots[i]
        u = min(max((s - s0) / h, 0.0), 1.0)
        # one product for the three: the cubic's value, and its first and second derivative in s
        basis = np.array([[1.0, u, u * u, u * u * u],
                          [0.0, 1.0 / h, 2.0 * u / h, 3.0 * u * u / h],
                          [0.0, 0.0, 2.0 / (h * h), 6.0 * u / (h * h)]])
        q, d1, d2 = basis @ self._coef[i]
        return q, d1, d2


class PathTiming:
    """q(t) along a geometric joint path, jerk limited and (optionally) shaped.

    The path is cut at ``stops`` (sample indices where its direction may turn, e.g. the operator's
    waypoints); each piece runs rest to rest and is shaped on its own, so every corner is passed
    at rest and the shaped reference never cuts it.

    ``s_path`` is the path parameter at each configuration (default: joint-space arc length),
    resampled every ``spacing`` of it. Give the tool's own arc length and a piece that is a straight
    tool line has a tool motion linear in s: the shaper then removes its excitation of the mode
    exactly (with joint arc length, the tool's speed along the line would vary at constant ṡ).
    """

    def __init__(self, q_path: np.ndarray, v_max, a_max, j_max, shaping: Shaper | None = None,
                 stops: list[int] | None = None, s_path: np.ndarray | None = None, spacing: float = 0.05) -> None:
        q_path = np.asarray(q_path, dtype=float)
        if q_path.ndim != 2 or q_path.shape[0] < 2 or not np.all(np.isfinite(q_path)):
            raise TimingError("a path needs at least two finite configurations")
        if s_path is None:  # joint-space arc length
            s_path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q_path, axis=0), axis=1))])
        s_path = np.asarray(s_path, dtype=float)
        if s_path.shape != (q_path.shape[0],) or np.any(np.diff(s_path) < 0):
            raise TimingError("the path parameter must give one non-decreasing value per configuration")
        self.q_path = q_path
        self.shaper = shaping or shaper("none", 0.0, 0.0)
        self.stops = list(stops or [])
        cuts = sorted({0, q_path.shape[0] - 1, *[i for i in (stops or []) if 0 < i < q_path.shape[0] - 1]})
        self.pieces: list[_Piece] = []
        self.starts: list[float] = []
        t = 0.0
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            chunk, s_chunk = q_path[a:b + 1], s_path[a:b + 1]
            if s_chunk[-1] - s_chunk[0] < 1e-9:
                continue  # no motion between these stops
            piece = _Piece(chunk, s_chunk, v_max, a_max, j_max, spacing)
            self.pieces.append(piece)
            self.starts.append(t)
            t += piece.duration + self.shaper.duration
        self._duration = t
        self.length = float(sum(p.length for p in self.pieces))

    @property
    def duration(self) -> float:
        return self._duration

    @property
    def target(self) -> np.ndarray:
        return self.q_path[-1]

    def _piece(self, t: float) -> tuple[_Piece | None, float]:
        for piece, t0 in zip(reversed(self.pieces), reversed(self.starts), strict=True):
            if t >= t0:
                return piece, t - t0
        return (self.pieces[0], 0.0) if self.pieces else (None, 0.0)

    def _s(self, t: float) -> tuple[float, float, float]:
        """The shaped path parameter of the piece active at t: position [rad], speed, acceleration."""
        piece, tp = self._piece(t)
        if piece is None:
            return 0.0, 0.0, 0.0
        s = v = a = 0.0
        for amp, ti in zip(self.shaper.amplitudes, self.shaper.times, strict=True):
            p_, v_, a_ = piece.s_at(tp - ti)
            s, v, a = s + amp * p_, v + amp * v_, a + amp * a_
        return s, v, a

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q [rad], q̇ [rad/s], q̈ [rad/s²] at time t."""
        piece, _ = self._piece(t)
        if piece is None:
            return self.q_path[-1].copy(), np.zeros(self.q_path.shape[1]), np.zeros(self.q_path.shape[1])
        s, v, a = self._s(t)
        q, d1, d2 = piece.q_at(s)
        return q, d1 * v, d1 * a + d2 * v * v
