"""The vacuum watch: while a panel is carried, every cup pair's vacuum, all the time (not only at grip and release).

A 35 kg panel on a leaking gripper is the cell's worst accident. From the step after the grip (lift) to the
place, whatever the machine's state (running, held, faulted, in teleop, stopped), the process reads each cup
pair's pressure input through the controller's I/O every ``1 / vacuum_watch_hz`` s. :class:`VacuumRule` judges a
reading: a pair below ``vacuum_slow_kpa`` caps the robot's speed at once (:class:`schemas.SpeedLimit` to motion,
source 'vacuum'), a pair below ``vacuum_trip_kpa`` stops it (:class:`schemas.ProtectiveStop`, kind 'vacuum', the
pair named) and the process faults on that stop as on any other. Readings that do not come (the gateway or the
controller's RWS gone) cap the robot too, and stop it after ``vacuum_unreadable_s``: no reading is no proof.

In teleop the operator is lowering the panel by hand: a pair below the trip threshold keeps the robot capped
instead of stopping it, so the panel can be set down. A trip is published once; it is judged afresh after the
machine has stopped and run again (a resume on a panel that still leaks stops again).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import schemas
from schemas import keys
from services.common.bus import BusError
from services.common.settings.process import ProcessConfig
from services.process.machine import STEP_STATES, TELEOP

log = logging.getLogger("process.vacuum")

CARRIED = ("lift", "transport", "pre_place", "place")  # steps that run with a panel on the cups
HYSTERESIS_KPA = 2.0  # a cap is lifted when every pair is this far above the slow threshold again


@dataclass(frozen=True)
class Verdict:
    level: Literal["ok", "slow", "trip"]
    reason: str = ""
    pair: int = -1  # the pair that decided it; -1 when none (or the readings are missing)
    kpa: float = 0.0


class VacuumRule:
    """The thresholds of :class:`ProcessConfig` applied to one reading; holds only the cap's hysteresis state and
    since when readings are missing."""

    def __init__(self, pc: ProcessConfig, inputs: list[str]) -> None:
        self.pc, self.inputs = pc, inputs
        self.slowed = False
        self.missing_since: float | None = None

    def judge(self, kpa: list[float] | None, now: float, why_missing: str = "") -> Verdict:
        pc = self.pc
        if kpa is None:
            if self.missing_since is None:
                self.missing_since = now
            self.slowed = True
            gone = now - self.missing_since
            if gone >= pc.vacuum_unreadable_s:
                return Verdict("trip", f"the cups' vacuum has been unreadable for {gone:.1f} s while carrying a "
                                       f"panel: {why_missing}")
            return Verdict("slow", f"the cups' vacuum is unreadable: {why_missing}")
        self.missing_since = None
        low = min(range(len(kpa)), key=lambda j: kpa[j])
        name = f"cup pair {low + 1} ({self.inputs[low]})"
        if kpa[low] < pc.vacuum_trip_kpa:
            self.slowed = True
            return Verdict("trip", f"vacuum lost on {name}: {kpa[low]:.1f} kPa, below {pc.vacuum_trip_kpa:.0f} kPa, "
                                   f"while carrying a panel", low, kpa[low])
        lift = pc.vacuum_slow_kpa + (HYSTERESIS_KPA if self.slowed else 0.0)
        if kpa[low] < lift:
            self.slowed = True
            return Verdict("slow", f"vacuum falling on {name}: {kpa[low]:.1f} kPa, below {pc.vacuum_slow_kpa:.0f} kPa",
                           low, kpa[low])
        self.slowed = False
        return Verdict("ok")


Carried = tuple[str, str]  # (the step, the process state) while a panel is carried


class VacuumWatch:
    """The watch's thread: read, judge, cap or stop. ``carried()`` says whether a panel is on the cups now."""

    def __init__(self, bus, cell_id: str, pc: ProcessConfig, inputs: list[str], carried: Callable[[], Carried | None],
                 clock: Callable[[], float] = time.monotonic,
                 on_reading: Callable[[list[float]], None] | None = None) -> None:
        self.bus, self.cid, self.pc, self.inputs = bus, cell_id, pc, inputs
        self.on_reading = on_reading  # every reading taken while carried (the panel's record keeps the lowest)
        self.carried, self.clock = carried, clock
        self.rule = VacuumRule(pc, inputs)
        self.limit_pub = bus.publisher(keys.motion_limit(cell_id, "vacuum"), express=True, drop=False)
        self.stop_pub = bus.publisher(keys.protective_stop(cell_id, "vacuum"), express=True, drop=False)
        self.cap = 1.0
        self.cap_sent_at = -1e9
        self.tripped = False
        self.stopped_since_trip = False
        self.trips = 0
        self.last: Verdict = Verdict("ok")

    def read(self) -> tuple[list[float] | None, str]:
        """Each pair's vacuum [kPa], or None and why not."""
        out = []
        for signal in self.inputs:
            try:
                reply = self.bus.query(keys.io_query(self.cid), schemas.IoRequest(signal=signal), schemas.IoReply,
                                       min(self.pc.service_timeout_s, self.pc.vacuum_unreadable_s / 2))
            except BusError as exc:
                return None, str(exc)
            if not reply.ok:
                return None, reply.reason
            out.append(reply.value)
        return out, ""

    def tick(self) -> Verdict:
        """One look: what the watch decided (also published: the cap, and a stop once)."""
        now = self.clock()
        carried = self.carried()
        if carried is None:
            self.rule = VacuumRule(self.pc, self.inputs)
            self.tripped = self.stopped_since_trip = False
            self._set_cap(1.0, "no panel carried", now)
            self.last = Verdict("ok")
            return self.last
        step, state = carried
        if state not in STEP_STATES:  # held, faulted, teleop, stopped: a trip may be judged afresh when it runs again
            self.stopped_since_trip = self.stopped_since_trip or self.tripped
        elif self.tripped and self.stopped_since_trip:
            self.tripped = self.stopped_since_trip = False
        kpa, why = self.read()
        if kpa is not None and self.on_reading is not None:
            self.on_reading(kpa)
        v = self.rule.judge(kpa, now, why)
        if v.level == "trip" and state == TELEOP:
            v = Verdict("slow", f"{v.reason} (teleop: capped, not stopped, so the operator can set it down)", v.pair,
                        v.kpa)
        self._set_cap(1.0 if v.level == "ok" else self.pc.vacuum_slow_scale, v.reason, now)
        if v.level == "trip" and not self.tripped:
            self.tripped, self.stopped_since_trip, self.trips = True, False, self.trips + 1
            log.error("vacuum watch: %s (step %s): stopping the robot", v.reason, step)
            self.stop_pub.put(schemas.ProtectiveStop(stamp=now, source="vacuum", kind="vacuum",
                                                     reason=f"{v.reason} in {step}",
                                                     value=v.kpa, limit=self.pc.vacuum_trip_kpa))
        if v.level != self.last.level:
            (log.warning if v.level != "ok" else log.info)("vacuum watch: %s", v.reason or "every cup pair holds again")
        self.last = v
        return v

    def _set_cap(self, scale: float, reason: str, now: float) -> None:
        # on a change, and again every second while capped: a restarted motion learns the cap
        if scale != self.cap or (scale < 1.0 and now - self.cap_sent_at >= 1.0):
            self.limit_pub.put(schemas.SpeedLimit(stamp=now, source="vacuum", scale=scale, reason=reason))
            self.cap, self.cap_sent_at = scale, now

    def run(self, stop: threading.Event) -> None:
        # lift any cap a process before this one left, then watch
        self.limit_pub.put(schemas.SpeedLimit(stamp=self.clock(), source="vacuum", scale=1.0, reason="process started"))
        period = 1.0 / self.pc.vacuum_watch_hz
        while not stop.wait(period):
            try:
                self.tick()
            except Exception:  # the watch must outlive one bad look; the next one judges again
                log.exception("vacuum watch: one look failed")
