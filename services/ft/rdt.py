"""The client side of ATI Net F/T RDT (Raw Data Transfer): UDP requests, 36-byte records.

The wire is ``services/common/rdt.py`` (the simulated box speaks the same definition); the box's calibration
(counts per N and N m, read from its web page or netftapi2.xml) is configured in ``[ft]``.

:class:`NetFtBackend` is the one backend for a real box and for the simulator (same protocol):

- every read has a deadline (``select``) for the first datagram; then every datagram already
  queued is taken without waiting, straight into one buffer, and decoded at once
  (``struct.iter_unpack``, the counts scaled by one numpy product): one batch per read. A datagram
  that is not a 36-byte record is counted (``malformed``) and dropped; a record older than the last
  one (UDP reordering) is counted (``out_of_order``) and dropped, as if the records came one at a time;
- gaps in ``rdt_sequence`` are records lost on the network (``lost``), gaps in ``ft_sequence``
  are sensor samples the box did not send (``ft_gaps``); a new stream (after a re-request) starts
  its ``rdt_sequence`` again and is not a gap;
- when no record came for ``restart_after_s`` the stream is re-requested (``restarts``): a box
  that rebooted, a lost start request, or a simulator that was restarted all recover by themselves.

Why not the ``netft`` package (ATI-protocol client on PyPI, a dev dependency used by the
simulator's tests): its ``receive`` blocks without a deadline, its port is fixed at 49152, it
drops the status word and the sequence numbers, it raises on a short datagram, and it gives raw
counts. Those are exactly the parts a safety guard needs, and the protocol is 40 lines.
"""

from __future__ import annotations

import errno
import select
import socket
import time

import numpy as np

from services.common.rdt import ERROR_MASK, RECORD, RECORD_SIZE, Command, request
from services.ft.backend import FtBackend, FtBatch, SensorError

MAX_BATCH = 512  # records taken in one read at most (a backlog is taken over several)
_RECV_BUFFER = 2048  # room for one datagram: a longer one is not a record either


def _seq_diff(new: int, old: int) -> int:
    """new - old on the 32-bit wrapping counters, as a signed difference."""
    d = (new - old) & 0xFFFFFFFF
    return d - (1 << 32) if d >= 1 << 31 else d


def parse_address(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise SensorError(f"F/T address {text!r} must be host:port, e.g. 192.168.1.1:49152")
    return host, int(port)


class NetFtBackend(FtBackend):
    """ATI Net F/T over RDT/UDP (also the simulator's sensor)."""

    name = "netft"

    def __init__(self, address: str, counts_per_force: float, counts_per_torque: float,
                 restart_after_s: float = 0.1) -> None:
        if not (counts_per_force > 0 and counts_per_torque > 0):
            raise SensorError(f"counts per unit must be > 0, got {counts_per_force}, {counts_per_torque}")
        self.address = parse_address(address)
        self.scale = np.array([1.0 / counts_per_force] * 3 + [1.0 / counts_per_torque] * 3)
        # a record's 9 fields @ this: N, N m
        self._counts_to_wrench = np.vstack([np.zeros((3, 6)), np.diag(self.scale)])
        self.restart_after_s = restart_after_s
        self._sock: socket.socket | None = None
        self._last_rdt: int | None = None
        self._last_ft: int | None = None
        self._last_record_at = -np.inf  # monotonic [s]
        self._requested_at = -np.inf
        self.stats: dict[str, int] = {"records": 0, "malformed": 0, "out_of_order": 0, "lost": 0, "ft_gaps": 0,
                                      "restarts": 0, "status_errors": 0, "socket_errors": 0}
        self.last_status = 0
        self._buffer = bytearray(MAX_BATCH * RECORD_SIZE + _RECV_BUFFER)  # the records of one read, back to back
        self._view = memoryview(self._buffer)

    # ---- lifecycle --------------------------------------------------------------------------

    def start(self) -> None:
        if self._sock is None:
            try:
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                sock.setblocking(False)
                sock.connect(self.address)  # only the box's datagrams are received
            except OSError as exc:
                raise SensorError(f"cannot open the RDT socket to {self.address}: {exc}") from exc
            self._sock = sock
        else:
            self.stats["restarts"] += 1
        self._send(request(Command.START_REALTIME, 0))
        self._last_rdt = None  # a new stream numbers its records from 1
        self._requested_at = time.monotonic()

    def close(self) -> None:
        if self._sock is not None:
            self._send(request(Command.STOP_STREAMING, 0))
            self._sock.close()
            self._sock = None

    def _send(self, data: bytes) -> None:
        assert self._sock is not None
        try:
            self._sock.send(data)
        except OSError:
            self.stats["socket_errors"] += 1  # no route yet, or ICMP refused: the restart retries

    # ---- reading ------------------------------------------------------------------------------

    def read_batch(self, timeout: float) -> FtBatch | None:
        if self._sock is None:
            raise SensorError("read_batch() before start()")
        now = time.monotonic()
        deadline = now + max(0.0, timeout)
        if now - max(self._last_record_at, self._requested_at) <= self.restart_after_s:
            batch = self._drain()  # what is in already needs no wait (the loop paced itself: the cycle's samples)
            if batch is not None:
                return batch
        while True:
            now = time.monotonic()
            if now - max(self._last_record_at, self._requested_at) > self.restart_after_s:
                self.start()  # the stream stalled: ask again
            remaining = deadline - now
            wait = min(remaining, self.restart_after_s)
            if wait > 0:
                readable, _, _ = select.select([self._sock], [], [], wait)
                if not readable:
                    if time.monotonic() >= deadline:
                        # a reader descheduled past its deadline finds the select timed out with a record come in
                        # meanwhile: that sensor was not silent, so what came in is drained, not a timeout
                        return self._drain()
                    continue
            batch = self._drain()
            if batch is not None:
                return batch
            if time.monotonic() >= deadline:
                return None

    def _drain(self) -> FtBatch | None:
        """Every datagram queued in the socket (without waiting), as one batch of the records kept; None if none."""
        assert self._sock is not None
        recv_into, view = self._sock.recv_into, self._view
        n = malformed = 0
        while n < MAX_BATCH:
            offset = n * RECORD_SIZE
            try:
                size = recv_into(view[offset:offset + _RECV_BUFFER], _RECV_BUFFER)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                if exc.errno != errno.ECONNREFUSED:  # refused: nobody listens yet (an ICMP from the start request)
                    self.stats["socket_errors"] += 1
                break
            if size == RECORD_SIZE:
                n += 1  # kept where it landed; anything else is overwritten by the next datagram
            else:
                malformed += 1
        self.stats["malformed"] += malformed
        if n == 0:
            return None
        # the header checks record by record on plain ints, exactly as if the records came one at a time (a batch
        # is one to three records: cheaper than numpy); the counts, numpy over the records kept
        last_rdt, last_ft = self._last_rdt, self._last_ft
        kept: list[tuple[int, ...]] = []
        out_of_order = lost = ft_gaps = status_errors = 0
        for rec in RECORD.iter_unpack(view[:n * RECORD_SIZE]):
            rdt_seq, ft_seq = rec[0], rec[1]
            if last_rdt is not None:
                d = _seq_diff(rdt_seq, last_rdt)
                if d <= 0:
                    out_of_order += 1
                    continue
                lost += d - 1
            if last_ft is not None:
                d_ft = _seq_diff(ft_seq, last_ft)
                if d_ft > 1:
                    ft_gaps += d_ft - 1
            last_rdt, last_ft = rdt_seq, ft_seq
            if rec[2] & ERROR_MASK:
                status_errors += 1
            kept.append(rec)
        stats = self.stats
        stats["out_of_order"] += out_of_order
        if not kept:
            return None
        stats["lost"] += lost
        stats["ft_gaps"] += ft_gaps
        stats["status_errors"] += status_errors
        stats["records"] += len(kept)
        self._last_rdt, self._last_ft = last_rdt, last_ft
        now = time.monotonic()
        self._last_record_at = now
        status = [rec[2] for rec in kept]
        self.last_status = status[-1]
        wrench = np.array(kept, dtype=float) @ self._counts_to_wrench
        return FtBatch(wrench, [rec[1] for rec in kept], status, now, [rec[0] for rec in kept])

    def counters(self) -> dict[str, float]:
        return {f"rdt_{k}": float(v) for k, v in self.stats.items()} | {"rdt_status": float(self.last_status)}
