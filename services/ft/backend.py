"""The F/T sensor seam (STYLE §4): what the service needs from a sensor, whatever speaks to it.

A backend delivers :class:`FtBatch`: every sample that has come in since the last read (the
wrenches in the sensor frame, already in N and N m, with the device's own sequence numbers and
status words), and never blocks longer than asked. The sample loop processes a batch at once
(numpy over its samples), so the cost per wake-up, not per sample, is what the cell pays.
``read`` hands out the same samples one at a time (tests, tools).

The Net F/T RDT client (:mod:`services.ft.rdt`) is the production one, and it is also what reads
the simulator, whose RDT server speaks the same protocol; :class:`MemoryBackend` feeds samples from
memory for unit tests and benchmarks of the layers above.
"""

from __future__ import annotations

import collections
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


class FtError(Exception):
    """Base of the F/T service's errors."""


class SensorError(FtError):
    """The sensor cannot be reached or set up (bad address, socket error)."""


@dataclass(frozen=True)
class FtSample:
    """One sensor sample.

    ``wrench`` is ``[Fx, Fy, Fz, Tx, Ty, Tz]`` in the ``ft_sensor`` frame [N, N m];
    ``ft_sequence`` the device's sample counter; ``status`` its 32-bit status word (0 = healthy);
    ``received_at`` the receiver's monotonic clock [s].
    """

    wrench: np.ndarray
    ft_sequence: int
    status: int
    received_at: float
    rdt_sequence: int = 0


@dataclass(slots=True)
class FtBatch:
    """The samples of one read, oldest first (n ≥ 1).

    ``wrench`` is n × 6 in the ``ft_sensor`` frame [N, N m] (numpy: the arithmetic is done over the
    batch); ``ft_sequence``, ``status`` and ``rdt_sequence`` are n plain ints each (a batch is
    usually one to three samples, and numpy's cost per call would exceed the bookkeeping);
    ``received_at`` is the receiver's monotonic clock when the last of them was taken in [s].
    """

    wrench: np.ndarray
    ft_sequence: list[int]
    status: list[int]
    received_at: float
    rdt_sequence: list[int]

    def __len__(self) -> int:
        return len(self.ft_sequence)

    def sample(self, i: int) -> FtSample:
        return FtSample(self.wrench[i].copy(), self.ft_sequence[i], self.status[i], self.received_at,
                        self.rdt_sequence[i])

    @staticmethod
    def of(samples: Sequence[FtSample]) -> FtBatch:
        """The batch of these samples (at least one), received when the last of them was."""
        return FtBatch(np.array([s.wrench for s in samples], dtype=float).reshape(-1, 6),
                       [int(s.ft_sequence) for s in samples], [int(s.status) for s in samples],
                       samples[-1].received_at, [int(s.rdt_sequence) for s in samples])


class FtBackend(ABC):
    """A source of F/T samples."""

    name = "backend"

    @abstractmethod
    def start(self) -> None:
        """Ask the sensor to stream (idempotent: calling it again re-requests the stream)."""

    @abstractmethod
    def read_batch(self, timeout: float) -> FtBatch | None:
        """Wait at most ``timeout`` [s] for a sample, then take every sample already in without waiting again;
        None when none came in time. Never blocks longer."""

    def read(self, timeout: float) -> FtSample | None:
        """The next sample, or None when none came within ``timeout`` [s] (the batches handed out one sample at a
        time; a backend is read either this way or by ``read_batch``, not both)."""
        unread: collections.deque[FtSample] | None = getattr(self, "_unread", None)
        if unread is None:
            unread = collections.deque()
            self._unread = unread
        if not unread:
            batch = self.read_batch(timeout)
            if batch is None:
                return None
            unread.extend(batch.sample(i) for i in range(len(batch)))
        return unread.popleft()

    def counters(self) -> dict[str, float]:
        """Device-side figures for the health message (malformed packets, gaps, restarts, ...)."""
        return {}

    def close(self) -> None:  # noqa: B027 - optional for backends with nothing to release
        """Stop streaming and release the device."""

    def __enter__(self) -> FtBackend:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class MemoryBackend(FtBackend):
    """Samples pushed by a test or benchmark (``push``), delivered in order by ``read`` or ``read_batch``."""

    name = "memory"

    def __init__(self) -> None:
        self._queue: collections.deque[FtSample] = collections.deque()
        self._cond = threading.Condition()
        self._seq = 0
        self.started = 0
        self.batches = 0  # batches handed out by read_batch

    def start(self) -> None:
        self.started += 1

    def push(self, wrench: np.ndarray | list[float], status: int = 0) -> FtSample:
        with self._cond:
            self._seq += 1
            sample = FtSample(np.asarray(wrench, dtype=float), self._seq, status, time.monotonic(), self._seq)
            self._queue.append(sample)
            self._cond.notify_all()
        return sample

    def read(self, timeout: float) -> FtSample | None:
        with self._cond:
            if not self._queue:
                self._cond.wait(max(0.0, timeout))
            return self._queue.popleft() if self._queue else None

    def read_batch(self, timeout: float) -> FtBatch | None:
        with self._cond:
            if not self._queue:
                self._cond.wait(max(0.0, timeout))
            if not self._queue:
                return None
            samples = list(self._queue)
            self._queue.clear()
            self.batches += 1
        return FtBatch.of(samples)

    def pending(self) -> int:
        with self._cond:
            return len(self._queue)
