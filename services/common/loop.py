"""A paced loop with a deadline-miss counter (the wall-clock rate limiter of non-robot loops).

Control code runs on the robot's clock (the stamps of robot state); this paces the loops that
have no robot clock: health publication, simulator ticks in real time, polling.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class Rate:
    """Sleep until the next multiple of ``period`` [s]; a cycle that overran is a deadline miss.

    After a miss the schedule restarts from now, so one stall does not cause a burst of
    catch-up cycles.
    """

    def __init__(self, period: float, stop: threading.Event | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        if period <= 0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self.period = period
        self.stop = stop or threading.Event()
        self.clock = clock  # (a test's own clock, with a ``stop`` whose wait advances it)
        self.misses = 0
        self.cycles = 0
        self._next = clock() + period
        self._t_start = clock()

    def sleep(self) -> bool:
        """Wait for the next tick; False when the stop event is set."""
        now = self.clock()
        delay = self._next - now
        if delay < 0:
            self.misses += 1
            self._next = now + self.period
        else:
            if self.stop.wait(delay):
                return False
            self._next += self.period
        self.cycles += 1
        return not self.stop.is_set()

    @property
    def rate_hz(self) -> float:
        """Mean rate since the loop started [Hz]."""
        elapsed = self.clock() - self._t_start
        return self.cycles / elapsed if elapsed > 0 else 0.0


class RateMeter:
    """Event rate over a sliding window, e.g. EGM packets per second."""

    def __init__(self, window: float = 1.0) -> None:
        self.window = window
        self._count = 0
        self._t0 = time.monotonic()
        self.rate_hz = 0.0

    def tick(self) -> None:
        self._count += 1
        now = time.monotonic()
        if now - self._t0 >= self.window:
            self.rate_hz = self._count / (now - self._t0)
            self._count = 0
            self._t0 = now


class Decimator:
    """Lets a message through at most every ``period`` [s] on average (on the clock it is given).

    Due times advance by the period (not from the last message), so a 250 Hz stream decimated to
    50 Hz gives 50 Hz, not the 41.7 Hz of "every 6th"; after a gap it restarts from now.
    """

    def __init__(self, period: float) -> None:
        self.period = period
        self._due = -float("inf")

    def __call__(self, now: float) -> bool:
        if now < self._due:
            return False
        self._due = max(self._due + self.period, now - 0.5 * self.period)
        return True
