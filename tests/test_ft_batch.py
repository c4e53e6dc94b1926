"""ft's per-batch processing: the robot state's forward kinematics only when a batch needs it, the tool wrench's
decimation keeping the peak, the mode window fed in batches, averaging over batches, a backend read sample by sample."""

from __future__ import annotations

import time

import numpy as np
import pytest

import schemas
from services.common import config
from services.ft.backend import FtBatch, FtSample, MemoryBackend
from services.ft.load import Load, to_message
from services.ft.modal import ModeTracker
from services.ft.service import Decimator, FtCore

CFG = config.load(environ={})
HOME = np.radians([0, 0, 0, 0, 90, 0])


def state(k: int, q: np.ndarray = HOME, speed: float = 0.0) -> schemas.JointState:
    return schemas.JointState(stamp=k * 0.004, seq=k, position=q.tolist(), velocity=[speed] + [0.0] * 5)


def batch(rows: np.ndarray, first_seq: int = 1) -> FtBatch:
    seqs = list(range(first_seq, first_seq + len(rows)))
    return FtBatch(np.asarray(rows, dtype=float), seqs, [0] * len(rows), time.monotonic(), seqs)


def counting_fk(core: FtCore) -> list[np.ndarray]:
    calls: list[np.ndarray] = []
    fk = core.kin.fk

    def wrapped(q, frame="tool"):  # noqa: ANN001, ANN202 - a test double
        calls.append(np.array(q))
        return fk(q, frame)

    core.kin.fk = wrapped  # type: ignore[method-assign]
    return calls


def test_robot_states_are_stored_and_oriented_only_when_a_batch_needs_it() -> None:
    """Robot states without compliance cost no forward kinematics; the next batch computes it once for the latest
    state, the same joints again not at all, new joints once more; the orientation is the latest state's."""
    core = FtCore(CFG)
    core.use_estimate(to_message("none", Load.zero()))
    calls = counting_fk(core)
    q2 = HOME + np.radians([0, 0, 0, 0, 0, 30])
    for k in range(100):
        assert core.on_robot_state(state(k, HOME + np.radians([0, 0, 0, k * 0.1, 0, 0]))) is None
    assert calls == []
    core.on_robot_state(state(100, q2))
    core.on_batch(batch(np.zeros((2, 6))))
    assert len(calls) == 1 and np.allclose(calls[0], q2)
    for k in range(101, 110):
        core.on_robot_state(state(k, q2))  # a still robot: the same joints
        core.on_batch(batch(np.zeros((1, 6))))
    assert len(calls) == 1
    core.on_robot_state(state(110, HOME))
    core.on_batch(batch(np.zeros((1, 6))))
    assert len(calls) == 2
    R = core.kin.fk(HOME, "ft_sensor")[:3, :3]
    assert np.allclose(core.g_sensor, R.T @ np.array([0.0, 0.0, -9.81]))
    assert core.q is not None and np.allclose(core.q, HOME) and core.dq.shape == (6,)


def test_a_batch_is_compensated_as_its_samples_one_by_one() -> None:
    """A batch's compensated wrenches (sensor and tool frame, every sample) are those of the samples processed one
    at a time, with a load and a pose that make every term count."""
    rng = np.random.default_rng(2)
    q = np.radians([10, -20, 30, 40, 50, 60])
    load = Load(60.0, np.array([0.01, -0.02, 0.2]), np.array([1.0, -2.0, 3.0]), np.array([0.1, 0.2, -0.3]))
    rows = rng.normal(0.0, 50.0, (5, 6))
    one, many = FtCore(CFG), FtCore(CFG)
    for core in (one, many):
        core.use_estimate(to_message("test", load))
        core.on_robot_state(state(1, q))
    singles = [one.on_sample(FtSample(r, i, 0, 0.0)) for i, r in enumerate(rows)]
    expected_tool = np.array([s.tool.force + s.tool.torque for s in singles if s.tool is not None])
    seen: list[np.ndarray] = []
    many.mode.add_batch = lambda stamp, torques: seen.append(np.asarray(torques))  # type: ignore[method-assign]
    out = many.on_batch(batch(rows, first_seq=0))
    assert np.allclose(np.vstack(seen), [s.sensor.torque for s in singles if s.sensor is not None])
    assert out.tool is not None and out.tool.seq == int(np.argmax(np.linalg.norm(expected_tool[:, :3], axis=1)))
    assert np.allclose(out.tool.force + out.tool.torque, expected_tool[out.tool.seq])
    assert out.sensor is not None and np.allclose(out.sensor.force + out.sensor.torque,
                                                  singles[-1].sensor.force + singles[-1].sensor.torque)
    assert many.tool_wrench is not None and np.allclose(many.tool_wrench, expected_tool[-1])


def test_collect_averages_the_samples_of_all_batches() -> None:
    """Averaging for a tare counts samples, not batches: a window of batches of different sizes averages per sample
    and waits for enough samples."""
    core = FtCore(CFG)
    core.on_robot_state(state(250))  # robot time 1.0 s
    sizes = [1, 3, 2, 4]
    value = 0.0
    for n in sizes:
        rows = np.zeros((n, 6))
        rows[:, 0] = np.arange(value, value + n)
        value += n
        core.on_batch(batch(rows))
    w, g, n = core.collect(1.0, 0.0, time.monotonic() + 1.0, min_samples=10)
    assert n == 10 and w[0] == pytest.approx(np.mean(np.arange(10)))
    assert core.g_sensor is not None and np.allclose(g, core.g_sensor)


def test_history_keeps_whole_batches_up_to_its_samples() -> None:
    """The raw history is bounded in samples (whole batches go, the newest always stays)."""
    core = FtCore(CFG)
    core.history_max = 100
    for _ in range(70):
        core.on_batch(batch(np.zeros((3, 6))))
    assert 100 <= core.history_samples < 103 and core.history_samples == sum(len(e.raw) for e in core.history)


def test_decimator_keeps_the_peak_or_the_latest() -> None:
    """At most one message per period; of those offered in between, the largest value (peak) or the latest."""
    wrench = [schemas.Wrench(stamp=0.0, frame="tool", force=[0.0, 0.0, f], torque=[0.0] * 3, seq=i)
              for i, f in enumerate([1.0, 5.0, 3.0, 2.0, 0.5])]
    peak, latest = Decimator(100.0, peak=True), Decimator(100.0)
    times = [0.0, 0.002, 0.004, 0.006, 0.0095]
    sent_peak = [peak.offer(w, abs(w.force[2]), t) for w, t in zip(wrench, times, strict=True)]
    sent_latest = [latest.offer(w, 0.0, t) for w, t in zip(wrench, times, strict=True)]
    assert [w.seq if w else None for w in sent_peak] == [0, None, None, None, 1]  # 5 N held back, not dropped
    assert [w.seq if w else None for w in sent_latest] == [0, None, None, None, 4]
    assert Decimator(0.0).offer(wrench[0], 1.0, 0.0) is None  # rate 0: none


def test_the_mode_fed_in_batches_is_the_mode_fed_sample_by_sample() -> None:
    """Two samples per robot tick, added one at a time or as a batch per tick: the same window, the same fits."""
    w = 2 * np.pi * 2.2
    noise = np.random.default_rng(1)
    one, many = ModeTracker(), ModeTracker()
    fits_one, fits_many = [], []
    for k in range(1500):
        t = k * 0.004
        torques = np.array([[np.exp(-0.05 * t) * np.sin(w * (t + dt)), 0.1 * np.cos(w * t),
                             0.0] for dt in (0.0, 0.002)])
        torques += noise.normal(0.0, 0.01, torques.shape)
        for row in torques:
            if (fit := one.add(t, row)) is not None:
                fits_one.append(fit)
        if (fit := many.add_batch(t, torques.tolist())) is not None:
            fits_many.append(fit)
    assert fits_one and fits_one == fits_many


def test_a_backend_read_sample_by_sample_delivers_each_once() -> None:
    """``read`` hands out a batch's samples one at a time, in order; ``read_batch`` takes everything queued."""
    backend = MemoryBackend()
    for k in range(5):
        backend.push([float(k)] + [0.0] * 5)
    got = backend.read_batch(0.1)
    assert got is not None and len(got) == 5 and got.ft_sequence == [1, 2, 3, 4, 5] and backend.read_batch(0.01) is None
    b = FtBatch.of([FtSample(np.full(6, float(k)), k, 0, 1.0, k) for k in range(3)])
    assert [b.sample(i).ft_sequence for i in range(3)] == [0, 1, 2] and b.wrench.shape == (3, 6)
