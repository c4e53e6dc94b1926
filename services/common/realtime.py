"""Real-time scheduling of the threads that carry the 4 ms loop (egm_gateway, motion).

Every thread of the calling process (Zenoh's network threads included: they carry the robot state
and the commands) is put under ``SCHED_FIFO`` at the configured priority where the host allows it
(root or ``CAP_SYS_NICE``, and an RT budget: ``kernel.sched_rt_runtime_us``), else at the most
favourable nice value it may take, else left as it is; what was done is logged once and reported.
Threads started later (Zenoh starts some lazily, per link) are picked up by calling :meth:`apply`
again, which the services do with every health report. Optionally the process is pinned to CPUs
(``cpus``): on a real cell computer, cores isolated from the rest (``docs/realtime.md``).
"""

from __future__ import annotations

import logging
import os
import threading

from services.common.settings.base import RealtimeConfig

log = logging.getLogger("realtime")


def _threads() -> list[int]:
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [os.getpid()]


class RealtimeThreads:
    """Applies a :class:`RealtimeConfig` to every thread of this process, now and as threads appear."""

    def __init__(self, settings: RealtimeConfig, service: str) -> None:
        self.settings, self.service = settings, service
        self.done: set[int] = set()
        self.policy = "off"  # what the threads got: "fifo", "nice", "unchanged" or "off"
        self.errors: list[str] = []
        if settings.cpus:
            try:
                os.sched_setaffinity(0, settings.cpus)
            except (OSError, ValueError) as exc:
                self.errors.append(f"CPU affinity {settings.cpus}: {exc}")

    def apply(self) -> str:
        """Schedule the threads not yet seen; returns the policy they are under."""
        s = self.settings
        if s.policy == "off":
            return self.policy
        new = [t for t in _threads() if t not in self.done]
        for tid in new:
            self.done.add(tid)
            if s.policy == "fifo" and self._fifo(tid):
                continue
            self._nice(tid)
        if new and self.errors and self.policy != "fifo":
            log.warning("%s: real-time scheduling not available (%s); running at %s", self.service,
                        "; ".join(dict.fromkeys(self.errors)), self.policy)
            self.errors.clear()
        elif new and self.policy == "fifo" and len(self.done) == len(new):
            log.info("%s: %d threads under SCHED_FIFO priority %d", self.service, len(new), s.fifo_priority)
        return self.policy

    def _fifo(self, tid: int) -> bool:
        refused = _set_fifo(tid, self.settings.fifo_priority)
        if refused:
            self.errors.append(f"SCHED_FIFO: {refused}")
            return False
        self.policy = "fifo"
        return True

    def _nice(self, tid: int) -> None:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, self.settings.nice)
        except OSError as exc:
            self.errors.append(f"nice {self.settings.nice}: {exc.strerror}")
            if self.policy == "off":
                self.policy = "unchanged"
            return
        if self.policy != "fifo":
            self.policy = "nice"


def fifo_this_thread(priority: int) -> bool:
    """Put the calling thread alone under SCHED_FIFO at ``priority`` (a device's stream, say); False if refused."""
    refused = _set_fifo(threading.get_native_id(), priority)
    if refused:
        log.warning("SCHED_FIFO %d for thread %s refused: %s", priority, threading.current_thread().name, refused)
    return not refused


def _set_fifo(tid: int, priority: int) -> str:
    """Put thread ``tid`` under SCHED_FIFO at ``priority``; '' or why the host refused."""
    try:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        return exc.strerror or str(exc)
    return ""
