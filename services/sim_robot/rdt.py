"""The sensor side of ATI Net F/T RDT (Raw Data Transfer) over UDP, as the simulated cell speaks it.

A client sends an 8-byte request to the sensor's port (49152 on the box); a start request is
answered with 36-byte records sent to the requester's address at the sensor's output rate.

The wire (request, record, commands) is ``services/common/rdt.py``, the definition the client (services/ft) uses.

Where the simulator is simpler than the box:

- buffered streaming (0x0003) is served like real-time (0x0002): one record per datagram;
- one client streams at a time: a start from another address takes the stream over;
- no thresholds are simulated, so resetting the threshold latch (0x0041) is accepted and does nothing;
- multi-unit streaming (0x0004) is not served: it is counted as malformed like any unknown command.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable

import numpy as np

from services.common.rdt import HEADER, REQUEST, Command, encode_record
from services.common.realtime import fifo_this_thread

_POLL_S = 0.05  # longest wait between checks of the stop event [s]
_MAX_REQUESTS_PER_WAKE = 64  # a request flood cannot starve the stream
_STARTS = (Command.START_REALTIME, Command.START_BUFFERED)
_KNOWN = frozenset(int(c) for c in Command)


def wrench_to_counts(wrench: np.ndarray, counts_per_force: float, counts_per_torque: float) -> np.ndarray:
    """Counts of ``[Fx, Fy, Fz, Tx, Ty, Tz]`` [N, N m], as floats: neither rounded nor saturated yet."""
    return np.asarray(wrench, dtype=float) * np.array([counts_per_force] * 3 + [counts_per_torque] * 3)


class RdtServer:
    """A simulated Net F/T: answers RDT requests on UDP with records of ``sample()`` paced at ``rate_hz``.

    ``sample()`` returns the wrench in the sensor frame ``[Fx, Fy, Fz, Tx, Ty, Tz]`` [N, N m] and the
    32-bit status word (0 = healthy); it is called from the server's thread, once per record sent and
    once per software-bias request.

    ft_sequence is the index of the sensor sample, advancing at ``rate_hz`` from ``start()`` whether
    or not anything is sent; rdt_sequence numbers the records of one stream from 1. A record sent
    late carries the newest sample; the samples skipped meanwhile are counted in ``stats["missed"]``
    and show as a gap in ft_sequence (rdt_sequence has none).

    ``stats``: ``requests`` (datagrams received), ``malformed`` (of those, ignored: wrong length,
    wrong header, unknown command), ``records_sent``, ``missed`` (samples skipped while streaming),
    ``max_gap_us`` (the longest time between two records of a stream, wall clock).
    """

    def __init__(
        self,
        sample: Callable[[], tuple[np.ndarray, int]],
        host: str = "127.0.0.1",
        port: int = 49152,
        rate_hz: float = 1000.0,
        counts_per_force: float = 1_000_000,
        counts_per_torque: float = 1_000_000,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0 Hz, got {rate_hz}")
        if not (counts_per_force > 0 and counts_per_torque > 0):
            raise ValueError(f"counts per unit must be > 0, got {counts_per_force} and {counts_per_torque}")
        self.sample = sample
        self.rate_hz = float(rate_hz)
        self.counts_per_force = counts_per_force
        self.counts_per_torque = counts_per_torque
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.setblocking(False)
        self.port: int = self._sock.getsockname()[1]
        self._stats = {"requests": 0, "malformed": 0, "records_sent": 0, "missed": 0, "max_gap_us": 0}
        self._last_sent = 0.0  # perf_counter of the stream's last record (0 = none yet)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = 0.0  # perf_counter of sample 0 [s]
        self._bias_counts = np.zeros(6)
        # The stream: its client, records left (None = infinite), last rdt_sequence, next sample due (None = now).
        self._client: tuple[str, int] | None = None
        self._remaining: int | None = None
        self._rdt_sequence = 0
        self._next_tick: int | None = None
        self.fifo_priority = 0  # >0: the streaming thread runs under SCHED_FIFO at this priority

    @property
    def stats(self) -> dict[str, int]:
        return dict(self._stats)

    def start(self) -> None:
        if self._thread is not None:
            raise RuntimeError("RdtServer already started")
        self._t0 = time.perf_counter()
        self._thread = threading.Thread(target=self._run, name=f"rdt:{self.port}", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop the thread (within ``timeout_s`` [s], else TimeoutError) and close the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                raise TimeoutError(f"RDT server thread on port {self.port} did not stop within {timeout_s} s")
        self._sock.close()

    def __enter__(self) -> RdtServer:
        self.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop()

    def _tick_now(self) -> int:
        return int((time.perf_counter() - self._t0) * self.rate_hz)

    def _run(self) -> None:
        if self.fifo_priority:
            fifo_this_thread(self.fifo_priority)  # a Net F/T box streams on hardware of its own
        while not self._stop.is_set():
            readable, _, _ = select.select([self._sock], [], [], self._wait_s())
            if readable:
                self._drain_requests()
            if self._client is not None:
                self._send_if_due(self._client)

    def _wait_s(self) -> float:
        """Time to the next record due, or to the next check of the stop event [s]."""
        if self._client is None:
            return _POLL_S
        if self._next_tick is None:
            return 0.0
        due = self._t0 + self._next_tick / self.rate_hz
        return min(_POLL_S, max(0.0, due - time.perf_counter()))

    def _drain_requests(self) -> None:
        for _ in range(_MAX_REQUESTS_PER_WAKE):
            try:
                data, addr = self._sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # an ICMP error from an earlier send: nothing to read
            self._stats["requests"] += 1
            if not self._handle(data, addr):
                self._stats["malformed"] += 1

    def _handle(self, data: bytes, addr: tuple[str, int]) -> bool:
        """Apply one request; False if it is malformed (and ignored)."""
        if len(data) != REQUEST.size:
            return False
        header, command, sample_count = REQUEST.unpack(data)
        if header != HEADER or command not in _KNOWN:
            return False
        if command in _STARTS:
            self._client, self._remaining = addr, (sample_count or None)
            self._rdt_sequence, self._next_tick, self._last_sent = 0, None, 0.0
        elif command == Command.STOP_STREAMING:
            self._client = None
        elif command == Command.SET_SOFTWARE_BIAS:
            wrench, _ = self.sample()
            self._bias_counts = wrench_to_counts(wrench, self.counts_per_force, self.counts_per_torque)
        return True

    def _send_if_due(self, client: tuple[str, int]) -> None:
        tick = self._tick_now()
        if self._next_tick is not None:
            if tick < self._next_tick:
                return
            self._stats["missed"] += tick - self._next_tick
        self._next_tick = tick + 1
        wrench, status = self.sample()
        counts = wrench_to_counts(wrench, self.counts_per_force, self.counts_per_torque) - self._bias_counts
        self._rdt_sequence += 1
        try:
            self._sock.sendto(encode_record(self._rdt_sequence, tick, status, counts), client)
            self._stats["records_sent"] += 1
            now = time.perf_counter()
            if self._last_sent:
                self._stats["max_gap_us"] = max(self._stats["max_gap_us"], int((now - self._last_sent) * 1e6))
            self._last_sent = now
        except OSError:
            pass  # like the box: a vanished client is not the sensor's error
        if self._remaining is not None:
            self._remaining -= 1
            if self._remaining == 0:
                self._client = None
