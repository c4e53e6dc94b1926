"""The wrench guard: per-axis limits on the compensated tool-frame wrench, and a staleness watchdog.

A guard is armed by the process for a step (:class:`schemas.GuardSet`). Each sample is checked
as it is processed (a batch at once, :meth:`Guard.check_batch`), so a crossing raises its
:class:`schemas.ProtectiveStop` on the very sample that crossed (the 'within one sample' of the
issue). No sample for ``stale_s`` while armed, or a sample whose status word says the sensor is
in error, is a stop too. A guard that tripped stays latched (one stop, not one per sample) until
it is set again.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

import schemas

AXES = ("fx", "fy", "fz", "tx", "ty", "tz")


class Guard:
    """Checks wrenches against the armed limits; returns the stop to publish, if any."""

    def __init__(self) -> None:
        self.armed = False
        self.limits = np.full(6, np.inf)
        self.stale_s = 0.02
        self.step = ""
        self.tripped: schemas.ProtectiveStop | None = None
        self.trips = 0

    def set(self, req: schemas.GuardSet) -> schemas.GuardReply:
        limits = np.asarray(list(req.force_limit) + list(req.torque_limit), dtype=float)
        if req.armed and not (np.all(np.isfinite(limits)) and np.all(limits > 0)):
            return schemas.GuardReply(accepted=False, reason=f"limits must be finite and > 0, got {limits.tolist()}")
        self.armed = req.armed
        self.limits = limits if req.armed else np.full(6, np.inf)
        self.stale_s = req.stale_s
        self.step = req.step
        self.tripped = None
        return schemas.GuardReply(accepted=True)

    def _trip(self, stop: schemas.ProtectiveStop) -> schemas.ProtectiveStop | None:
        if self.tripped is not None:
            return None
        self.tripped = stop
        self.trips += 1
        return stop

    def _where(self) -> str:
        return f" (step {self.step})" if self.step else ""

    def check(self, wrench_tool: np.ndarray, stamp: float, seq: int,
              status_error: bool = False) -> schemas.ProtectiveStop | None:
        """The stop this sample raises (compensated wrench in the tool frame [N, N m]), or None."""
        if not self.armed or self.tripped is not None:
            return None
        if status_error:
            return self._trip(schemas.ProtectiveStop(stamp=stamp, source="ft", kind="sensor", seq=seq,
                                                     reason=f"F/T sensor reports an error{self._where()}"))
        if not np.all(np.isfinite(wrench_tool)):
            return self._trip(schemas.ProtectiveStop(stamp=stamp, source="ft", kind="sensor", seq=seq,
                                                     reason=f"F/T wrench is not finite{self._where()}"))
        over = np.abs(wrench_tool) - self.limits
        i = int(np.argmax(over / self.limits))
        if over[i] <= 0:
            return None
        kind: Literal["force", "torque"] = "force" if i < 3 else "torque"
        unit = "N" if i < 3 else "N m"
        value = float(wrench_tool[i])
        return self._trip(schemas.ProtectiveStop(
            stamp=stamp, source="ft", kind=kind, axis=AXES[i], value=value, limit=float(self.limits[i]), seq=seq,
            reason=f"{AXES[i]} {value:.1f} {unit} beyond ±{self.limits[i]:.1f} {unit}{self._where()}"))

    def check_batch(self, wrenches_tool: np.ndarray, stamp: float, seqs: Sequence[int],
                    status_error: np.ndarray) -> tuple[schemas.ProtectiveStop | None, int]:
        """The stop a batch raises (n × 6 compensated tool-frame wrenches, their sequence numbers and untrusted
        flags) and the index of the sample that raised it, or (None, -1): the first sample that is untrusted, not
        finite or beyond a limit, as :meth:`check` on each sample in turn would find it."""
        if not self.armed or self.tripped is not None:
            return None, -1
        w = np.asarray(wrenches_tool, dtype=float)
        with np.errstate(invalid="ignore"):
            offending = status_error | ~np.isfinite(w).all(axis=1) | (np.abs(w) > self.limits).any(axis=1)
        hits = np.flatnonzero(offending)
        if hits.size == 0:
            return None, -1
        i = int(hits[0])
        return self.check(w[i], stamp, int(seqs[i]), status_error=bool(status_error[i])), i

    def check_stale(self, age_s: float, stamp: float) -> schemas.ProtectiveStop | None:
        """The stop for ``age_s`` [s] without a sample, or None."""
        if not self.armed or self.tripped is not None or age_s <= self.stale_s:
            return None
        return self._trip(schemas.ProtectiveStop(
            stamp=stamp, source="ft", kind="stale", value=float(age_s), limit=self.stale_s,
            reason=f"no F/T sample for {age_s * 1e3:.0f} ms (limit {self.stale_s * 1e3:.0f} ms){self._where()}"))
