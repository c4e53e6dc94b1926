"""The paced loop and the rate meter."""

from __future__ import annotations

import threading
import time

import pytest

from services.common import loop
from services.common.loop import Rate, RateMeter


def test_rate_paces_and_counts_misses() -> None:
    """Cycles are spaced by the period; a cycle that overruns is counted as a miss and does not cause a burst."""
    rate = Rate(0.01)
    stamps = []
    for i in range(20):
        if i == 10:
            time.sleep(0.05)  # one long cycle
        rate.sleep()
        stamps.append(time.perf_counter())
    assert rate.misses == 1
    gaps = [b - a for a, b in zip(stamps[11:], stamps[12:], strict=False)]
    assert min(gaps) > 0.005  # no catch-up burst after the miss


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
