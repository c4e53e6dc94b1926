"""ft's guard: a limit crossing stops on the very sample that crossed;
silence or a sensor error while armed stops too."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import schemas
from services.common import config
from services.ft.backend import FtBatch, FtSample, MemoryBackend
from services.ft.guard import Guard
from services.ft.load import Load, to_message
from services.ft.service import FtCore, Published, run_samples
from tests import cellkit

CFG = config.load(environ={})
HOME = np.radians([0, 0, 0, 0, 90, 0])


def core_at_home() -> FtCore:
    """A core compensating nothing (zero load), the robot at home: tool z is sensor z (down), same axes."""
    core = FtCore(CFG)
    core.use_estimate(to_message("none", Load.zero()))
    core.on_robot_state(schemas.JointState(stamp=1.0, seq=1, position=HOME.tolist(), velocity=[0.0] * 6))
    return core


def sample(seq: int, fz: float = 0.0, status: int = 0, at: float = 0.0) -> FtSample:
    return FtSample(np.array([0.0, 0.0, fz, 0.0, 0.0, 0.0]), seq, status, at)


def test_the_crossing_sample_itself_raises_the_stop() -> None:
    """A ramp of fz: the samples below 250 N raise nothing, the first one beyond raises a force stop naming fz, its
    value, the limit, the step and that sample's sequence number."""
    core = core_at_home()
    assert core.set_guard(schemas.GuardSet(armed=True, force_limit=[250.0] * 3, step="contact")).accepted
    stops = []
    for seq, fz in enumerate(np.arange(0.0, 300.0, 7.0), start=1):
        out = core.on_sample(sample(seq, fz=-fz, at=time.monotonic()))
        if out.stop is not None:
            stops.append((seq, fz, out.stop))
    assert len(stops) == 1, "one stop, then latched"
    seq, fz, stop = stops[0]
    assert fz == min(f for f in np.arange(0.0, 300.0, 7.0) if f > 250.0)
    assert stop.kind == "force" and stop.axis == "fz" and stop.limit == 250.0 and stop.value == pytest.approx(-fz)
    assert stop.seq == seq and "contact" in stop.reason and stop.source == "ft"


def test_torque_limit_and_rearming() -> None:
    """A torque beyond its limit is a torque stop; setting the guard again clears the latch; disarmed, nothing trips."""
    guard = Guard()
    guard.set(schemas.GuardSet(armed=True, torque_limit=[10.0, 10.0, 10.0]))
    assert guard.check(np.array([0, 0, 0, 0, -12.0, 0]), 0.0, 1).kind == "torque"
    assert guard.check(np.array([0, 0, 0, 0, -12.0, 0]), 0.0, 2) is None  # latched
    guard.set(schemas.GuardSet(armed=True, torque_limit=[10.0, 10.0, 10.0]))
    assert guard.check(np.array([0, 0, 0, 11.0, 0, 0]), 0.0, 3).axis == "tx"
    guard.set(schemas.GuardSet(armed=False))
    assert guard.check(np.array([1e6] * 6), 0.0, 4) is None
    assert guard.check_stale(10.0, 0.0) is None


def test_bad_limits_are_refused() -> None:
    """Zero or negative limits are refused with a reason, and leave the guard as it was."""
    guard = Guard()
    reply = guard.set(schemas.GuardSet(armed=True, force_limit=[0.0, 10.0, 10.0]))
    assert not reply.accepted and "> 0" in reply.reason and not guard.armed


def test_silence_while_armed_is_a_stale_stop() -> None:
    """No sample for longer than stale_s while armed is a stale stop (on the clock given), once."""
    core = core_at_home()
    core.on_sample(sample(1, at=100.0))
    core.set_guard(schemas.GuardSet(armed=True, stale_s=0.02))
    assert core.check_stale(100.015) is None
    stop = core.check_stale(100.025)
    assert stop is not None and stop.kind == "stale" and stop.value == pytest.approx(0.025) and stop.limit == 0.02
    assert core.check_stale(100.5) is None  # latched


def test_sensor_error_status_while_armed_is_a_stop() -> None:
    """A sample whose status word says error raises a sensor stop, whatever its wrench."""
    core = core_at_home()
    core.set_guard(schemas.GuardSet(armed=True))
    out = core.on_sample(sample(1, status=1 << 31, at=time.monotonic()))
    assert out.stop is not None and out.stop.kind == "sensor"


def test_sample_loop_stops_on_a_silent_sensor() -> None:
    """The sample loop, reading a backend that goes quiet while the guard is armed, publishes a stale stop by
    itself (its read deadline is the guard's staleness), after publishing the wrenches of the samples it had."""
    core = core_at_home()
    backend = MemoryBackend()
    published: list[Published] = []
    stop_event = threading.Event()
    loop = threading.Thread(target=run_samples, args=(core, backend, published.append, stop_event), daemon=True)
    loop.start()
    try:
        backend.push([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
        cellkit.wait_until(lambda: any(p.tool is not None for p in published), 5.0, 0.01, "the first wrench")
        core.set_guard(schemas.GuardSet(armed=True, stale_s=0.02))
        cellkit.wait_until(lambda: any(p.stop is not None for p in published), 5.0, 0.01, "a stale stop")
    finally:
        stop_event.set()
        loop.join(2.0)
    stops = [p.stop for p in published if p.stop is not None]
    assert len(stops) == 1 and stops[0].kind == "stale"
    tool = next(p.tool for p in published if p.tool is not None)
    assert tool.frame == "tool" and tool.force[2] == pytest.approx(-10.0, abs=1e-9)


def batch(fz: list[float], status: list[int] | None = None, first_seq: int = 1) -> FtBatch:
    n = len(fz)
    w = np.zeros((n, 6))
    w[:, 2] = fz
    seqs = list(range(first_seq, first_seq + n))
    return FtBatch(w, seqs, status or [0] * n, time.monotonic(), seqs)


def test_a_crossing_in_the_middle_of_a_batch_names_that_sample() -> None:
    """In one batch, the first sample beyond the limit raises the stop (its seq, its value), and that sample is the
    tool wrench that goes out with the stop; the batch's larger one later on is the peak, and raises no second stop."""
    core = core_at_home()
    assert core.set_guard(schemas.GuardSet(armed=True, force_limit=[250.0] * 3, step="contact")).accepted
    out = core.on_batch(batch([-10.0, -100.0, -260.0, -300.0, -20.0], first_seq=41))
    assert out.stop is not None and out.stop.seq == 43 and out.stop.value == pytest.approx(-260.0)
    assert out.stop.kind == "force" and out.stop.axis == "fz" and "contact" in out.stop.reason
    assert out.tool is not None and out.tool.seq == 43 and out.tool.force[2] == pytest.approx(-260.0)
    assert out.peak is not None and out.peak.seq == 44 and out.peak_force == pytest.approx(300.0)
    assert out.sensor is not None and out.sensor.seq == 43 and out.raw is not None and out.raw.seq == 43
    assert core.on_batch(batch([-400.0], first_seq=46)).stop is None  # latched
    assert core.counters["stops"] == 1 and core.counters["samples"] == 6 and core.counters["batches"] == 2


def test_an_untrusted_sample_in_the_middle_of_a_batch() -> None:
    """Armed, a sample whose status word says error is a sensor stop naming it, even when a later one crosses a
    limit; disarmed it stops nothing, and compliance keeps the batch's last (trusted) sample."""
    core = core_at_home()
    out = core.on_batch(batch([-1.0, -2.0, -3.0], status=[0, 1 << 31, 0], first_seq=7))
    assert out.stop is None and core.counters["status_errors"] == 1
    assert core.tool_wrench is not None and core.tool_wrench[2] == pytest.approx(-3.0)
    out = core.on_batch(batch([-1.0, -2.0], status=[0, 1 << 7], first_seq=10))
    assert core.tool_wrench is None  # the last sample is untrusted: no force for compliance
    core.set_guard(schemas.GuardSet(armed=True, force_limit=[250.0] * 3))
    out = core.on_batch(batch([-1.0, -2.0, -300.0], status=[0, 1 << 31, 0], first_seq=20))
    assert out.stop is not None and out.stop.kind == "sensor" and out.stop.seq == 21


def test_a_batch_within_the_limits_stops_nothing_and_publishes_its_peak() -> None:
    """Below the limits nothing trips; the tool wrench of the batch is its largest |force|, raw and sensor its last."""
    core = core_at_home()
    core.set_guard(schemas.GuardSet(armed=True, force_limit=[250.0] * 3))
    out = core.on_batch(batch([-10.0, -240.0, -5.0], first_seq=1))
    assert out.stop is None and out.peak is None
    assert out.tool is not None and out.tool.seq == 2 and out.peak_force == pytest.approx(240.0)
    assert out.raw is not None and out.raw.seq == 3 and out.sensor is not None and out.sensor.seq == 3


def test_guard_check_batch_matches_check_sample_by_sample() -> None:
    """check_batch finds the stop check() finds going through the samples one by one, for random batches."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 6))
        w = rng.normal(0.0, 120.0, (n, 6))
        bad = rng.random(n) < 0.1
        if rng.random() < 0.1:
            w[rng.integers(n), rng.integers(6)] = np.nan
        req = schemas.GuardSet(armed=True, force_limit=[250.0, 250.0, 300.0], torque_limit=[200.0, 200.0, 150.0])
        one, many = Guard(), Guard()
        one.set(req)
        many.set(req)
        seqs = list(range(100, 100 + n))
        expected = next((s for i in range(n) if (s := one.check(w[i], 1.0, seqs[i], bool(bad[i]))) is not None), None)
        stop, i = many.check_batch(w, 1.0, seqs, bad)
        assert stop == expected and (i == -1) == (stop is None)
        if stop is not None:
            assert seqs[i] == stop.seq


def test_sample_loop_takes_a_burst_in_one_batch() -> None:
    """Samples queued while the loop was busy are processed as one batch: fewer batches than samples."""
    core = core_at_home()
    backend = MemoryBackend()
    for k in range(30):
        backend.push([0.0, 0.0, -float(k), 0.0, 0.0, 0.0])
    published: list[Published] = []
    stop_event = threading.Event()
    loop = threading.Thread(target=run_samples, args=(core, backend, published.append, stop_event), daemon=True)
    loop.start()
    try:
        cellkit.wait_until(lambda: core.counters["samples"] == 30, 5.0, 0.01, "30 samples")
    finally:
        stop_event.set()
        loop.join(2.0)
    assert core.counters["batches"] == backend.batches < 30
    assert published[0].tool is not None and published[0].tool.force[2] == pytest.approx(-29.0)  # the peak


def test_sample_loop_paces_its_batches_but_not_past_the_stale_deadline() -> None:
    """With a batch period, samples pushed one by one are taken in batches at most that often. Armed, the pacing
    never waits past the guard's staleness: samples still coming raise no stop, and when they stop the stale stop
    comes at the staleness (its age), not at the period."""
    period = 0.3
    core = core_at_home()
    backend = MemoryBackend()
    stop_event = threading.Event()
    published: list[Published] = []
    loop = threading.Thread(target=run_samples, args=(core, backend, published.append, stop_event, period), daemon=True)

    def push_for(seconds: float) -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            backend.push([0.0] * 6)
            time.sleep(0.005)

    loop.start()
    try:
        push_for(0.6)
        assert core.counters["batches"] <= 0.6 / period + 1 and core.counters["samples"] > 10 * core.counters["batches"]
        core.set_guard(schemas.GuardSet(armed=True, stale_s=0.05))
        push_for(0.5)
        assert not any(p.stop is not None for p in published)
        cellkit.wait_until(lambda: any(p.stop is not None for p in published), 5.0, 0.002, "a stale stop")
    finally:
        stop_event.set()
        loop.join(2.0)
    stop = next(p.stop for p in published if p.stop is not None)
    assert stop.kind == "stale" and stop.value < 0.15  # not held for the 300 ms batch period
