"""The admittance law of placement (seed §3.4–3.5, fig. 3): a generalised damper along one tool axis.

    V_C = (F_d − F) / D · a,     |V_C| ≤ v_max,   |dV_C/dt| ≤ a_max
    Ω_C = τ⊥ / D_r               (after contact, with D_r = ``torque_damping`` > 0; |Ω_C| ≤ ω_max)

with ``a`` the unit tool axis the tool pushes along, ``F = −f_tool · a`` the push the tool exerts
on the environment (the compensated reaction force on the sensor points against the push), ``D``
the damping [N/(m/s)], and the set point scheduled on contact: ``F_d = force_before`` (150 N)
until |F| first exceeds ``contact_force``, ``force_after`` (200 N) from then on. Against a
contact of stiffness k the force settles exponentially with time constant D/k (0.08 s on the
cups' 60 kN/m at D = 5 kN s/m), without overshoot when the robot follows V_C closely.

The levelling term turns the tool about the two axes across ``a`` by the measured torque τ⊥ about them (tool
frame, about the tool point): a cup pressing harder than the others turns the gripper away from it, so all six
press alike on a panel lying tilted (a 0.1° tilt is 3 mm across the cups, more than the 2 mm they seal from).

The measured push is low-passed (first order, ``filter_hz``, on robot time) before the law sees it:
the sensor also feels the gripper's inertia, and the robot's cycle-to-cycle jitter makes that a
±200 N high-frequency signal on the simulator; at the law's bandwidth (k/D ≈ 0.5 Hz) an 8 Hz filter
costs almost no phase.

It runs on the robot's clock: one update per robot state, stamped with that state's time. The
twist goes to motion's servo mode as source 'compliance' (tool frame), where it adds to PBVS's.
"""

from __future__ import annotations

import numpy as np

import schemas
from services.common import frames

ANGULAR_SLEW = 0.2  # the levelling rate changes at most this fast [rad/s²] (the gripper and panel: ~46 kg m²)
# the settle band is 5 % of the set point, but never narrower than this (a light touch of 20 N) [N]
SETTLE_FLOOR_N = 2.0


class ComplianceError(ValueError):
    """A ComplianceSet that cannot be run."""


class AdmittanceLaw:
    """The damper, its contact schedule and its settled flag."""

    def __init__(self, req: schemas.ComplianceSet, settle_s: float = 0.5, settle_band: float = 0.05,
                 filter_hz: float = 8.0, max_acceleration: float = 0.5) -> None:
        axis = np.asarray(req.axis, dtype=float)
        norm = float(np.linalg.norm(axis))
        if not np.isfinite(norm) or norm < 1e-9:
            raise ComplianceError(f"axis {req.axis} has no direction")
        self.axis = axis / norm
        self.req = req
        self.settle_s = settle_s
        self.settle_band = settle_band
        self.contact = False
        self.in_band_since: float | None = None
        self.speed = 0.0
        self.seq = 0
        self.filter_hz = filter_hz
        self.max_acceleration = max_acceleration  # the commanded speed changes at most this fast [m/s²]
        self.filtered: float | None = None  # low-passed push [N]
        self.filtered_torque = np.zeros(3)  # low-passed torque across the axis [N m]
        self.omega = np.zeros(3)  # commanded levelling rate, tool frame [rad/s]
        self.last_stamp: float | None = None

    @property
    def set_point(self) -> float:
        return self.req.force_after if self.contact else self.req.force_before

    def _slew(self, wanted: float, dt: float) -> float:
        """The speed ``wanted``, reached at ``max_acceleration``: a step in the commanded speed is a step in the
        gripper's acceleration, and the sensor feels its inertia (95 kg at 15 mm/s in one 4 ms cycle: 350 N, which
        tripped the 450 N guard at the release's switch from 200 N to 20 N)."""
        step = self.max_acceleration * dt
        return float(np.clip(wanted, self.speed - step, self.speed + step))

    def _level(self, torque: np.ndarray | None, dt: float) -> None:
        """The levelling rate from the torque across the axis (None: come to a stand), slewed at ANGULAR_SLEW."""
        wanted = np.zeros(3)
        if torque is not None and self.contact and self.req.torque_damping > 0:
            wanted = frames.clamp_norm(self.filtered_torque / self.req.torque_damping, self.req.max_angular_speed)
        step = ANGULAR_SLEW * dt
        self.omega = self.omega + frames.clamp_norm(wanted - self.omega, step)

    def push(self, force_tool: np.ndarray) -> float:
        """The push along the axis [N] from the compensated force on the sensor, tool frame [N]."""
        return -float(np.dot(force_tool[:3], self.axis))

    def update(self, wrench_tool: np.ndarray | None, stamp: float) -> tuple[schemas.ServoTwist,
                                                                            schemas.ComplianceState]:
        """One step at robot time ``stamp`` [s] from the compensated tool-frame force (3) or wrench (6, for the
        levelling); None (no fresh sample) brings the tool to a stand."""
        self.seq += 1
        dt = max(0.0, stamp - self.last_stamp) if self.last_stamp is not None else 0.0
        force_tool = wrench_tool
        if force_tool is None or not np.all(np.isfinite(force_tool)):
            # no fresh sample this cycle: come to a stand; the settle clock neither runs on nor restarts
            self.speed = self._slew(0.0, dt)
            self._level(None, dt)
            push = self.filtered if self.filtered is not None else float("nan")
            if self.in_band_since is not None:
                self.in_band_since += dt
            self.last_stamp = stamp
        else:
            raw = self.push(force_tool)
            torque = np.asarray(force_tool[3:6], dtype=float) if len(force_tool) >= 6 else np.zeros(3)
            torque = torque - float(np.dot(torque, self.axis)) * self.axis  # across the axis only
            if self.filtered is None or self.last_stamp is None or self.filter_hz <= 0:
                self.filtered, self.filtered_torque = raw, torque
            else:
                gain = 1.0 - np.exp(-2 * np.pi * self.filter_hz * dt)
                self.filtered += gain * (raw - self.filtered)
                self.filtered_torque = self.filtered_torque + gain * (torque - self.filtered_torque)
            self.last_stamp = stamp
            push = self.filtered
            if not self.contact and abs(push) > self.req.contact_force:
                self.contact = True
            error = self.set_point - push
            self.speed = self._slew(float(np.clip(error / self.req.damping, -self.req.max_speed, self.req.max_speed)),
                                    dt)
            self._level(torque, dt)
            if self.contact and abs(error) <= max(self.settle_band * self.set_point, SETTLE_FLOOR_N):
                if self.in_band_since is None:
                    self.in_band_since = stamp
            else:
                self.in_band_since = None
        settled = self.in_band_since is not None and stamp - self.in_band_since >= self.settle_s
        v = (self.speed * self.axis).tolist()
        twist = schemas.ServoTwist(stamp=stamp, source="compliance", linear=v, angular=[float(w) for w in self.omega],
                                   frame="tool", seq=self.seq)
        # plain floats: numpy scalars do not encode
        state = schemas.ComplianceState(stamp=float(stamp), force=float(push) if np.isfinite(push) else 0.0,
                                        set_point=float(self.set_point), contact=self.contact, speed=self.speed,
                                        settled=settled)
        return twist, state
