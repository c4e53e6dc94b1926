"""The paced loop and the rate meter."""

from __future__ import annotations

import threading
import time

import pytest

from services.common import loop
from services.common.loop import Rate, RateMeter


class Clock:
    """A clock the test moves: waiting on its stop event advances it by the wait."""

    def __init__(self) -> None:
        self.t = 0.0
        stop = self.stop = threading.Event()
        clock = self

        class Stop(threading.Event):
            def wait(self, timeout: float | None = None) -> bool:
                clock.t += timeout or 0.0
                return stop.is_set()

        self.event = Stop()

    def __call__(self) -> float:
        return self.t


def test_rate_paces_and_counts_misses() -> None:
    """Cycles are spaced by the period; a cycle that overruns is counted as a miss and does not cause a burst:
    the schedule starts again from the late wake-up, every cycle after it a period apart (on the test's clock)."""
    clock = Clock()
    rate = Rate(0.01, clock.event, clock=clock)
    stamps = []
    for i in range(20):
        if i == 10:
            clock.t += 0.05  # one long cycle
        rate.sleep()
        stamps.append(clock.t)
    assert rate.misses == 1 and rate.cycles == 20
    assert stamps[:10] == pytest.approx([0.01 * (k + 1) for k in range(10)])
    assert stamps[10] == pytest.approx(0.15)  # the late cycle is not waited for
    assert [b - a for a, b in zip(stamps[10:], stamps[11:], strict=False)] == pytest.approx([0.01] * 9)  # no burst


def test_rate_stops_on_event() -> None:
    """sleep() returns False as soon as the stop event is set."""
    stop = threading.Event()
    rate = Rate(10.0, stop)
    threading.Timer(0.05, stop.set).start()
    t0 = time.monotonic()
    assert rate.sleep() is False
    assert time.monotonic() - t0 < 1.0


def test_rate_refuses_a_bad_period() -> None:
    with pytest.raises(ValueError):
        Rate(0.0)


def test_rate_meter(monkeypatch) -> None:
    """The meter reports events per second over its last full window (on a clock of its own: no load in it)."""
    now = [100.0]
    monkeypatch.setattr(loop.time, "monotonic", lambda: now[0])
    meter = RateMeter(window=0.2)
    for _ in range(40):  # 0.4 s at 100 Hz
        now[0] += 0.01
        meter.tick()
    assert meter.rate_hz == pytest.approx(100.0)
    for _ in range(20):  # then 0.2 s at 50 Hz
        now[0] += 0.02
        meter.tick()
    assert meter.rate_hz == pytest.approx(50.0)
