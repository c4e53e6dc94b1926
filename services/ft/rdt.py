"""The client side of ATI Net F/T RDT (Raw Data Transfer): UDP requests, 36-byte records.

Request, big-endian: ``uint16 header = 0x1234, uint16 command, uint32 sample_count`` (0 = infinite).
Record, big-endian: ``uint32 rdt_sequence, uint32 ft_sequence, uint32 status, int32 Fx Fy Fz Tx Ty Tz``
in counts; value [N] = counts / counts_per_force, [N m] = counts / counts_per_torque (the box's
calibration, read from its web page or netftapi2.xml; configured in ``[ft]``).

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
import struct
import time
from enum import IntEnum

import numpy as np

from services.ft.backend import FtBackend, FtBatch, SensorError

HEADER = 0x1234
REQUEST = struct.Struct(">HHI")  # header, command, sample_count
RECORD = struct.Struct(">III6i")  # rdt_sequence, ft_sequence, status, Fx Fy Fz Tx Ty Tz [counts]
RECORD_SIZE = RECORD.size  # 36
MAX_BATCH = 512  # records taken in one read at most (a backlog is taken over several)
_RECV_BUFFER = 2048  # room for one datagram: a longer one is not a record either


class Command(IntEnum):
    """RDT request commands."""

    STOP_STREAMING = 0x0000
    START_REALTIME = 0x0002
    START_BUFFERED = 0x0003
    RESET_THRESHOLD_LATCH = 0x0041
    SET_SOFTWARE_BIAS = 0x0042


# The status word (Net F/T manual, "system status code"). Bits 0-15 are the sensor board's, bit 15
# its summary; bits 16-31 the box's, bit 31 its error summary. Any set bit in ERROR_MASK makes the
# sample untrustworthy; the other bits (thresholds, monitor conditions) are reported only.
STATUS_BITS: dict[int, str] = {
    0: "watchdog reset",
    1: "DAC/ADC check too high",
    2: "DAC/ADC check too low",
    3: "artificial analog ground out of range",
    4: "power supply too high",
    5: "power supply too low",
    6: "bad active calibration",
    7: "EEPROM failure",
    8: "configuration invalid",
    11: "sensor temperature too high",
    12: "sensor temperature too low",
    14: "CAN bus error",
    15: "sensor board error (summary)",
    16: "threshold monitor condition",
    31: "Net F/T error (summary)",
}
ERROR_MASK = 0x8000FFFF


def request(command: int, sample_count: int = 0) -> bytes:
    """An 8-byte RDT request."""
    return REQUEST.pack(HEADER, int(command), int(sample_count))


def decode_status(status: int) -> list[str]:
    """Names of the bits set in a status word (unknown bits as 'bit n')."""
    return [STATUS_BITS.get(b, f"bit {b}") for b in range(32) if status >> b & 1]


def status_is_error(status: int) -> bool:
    """True if the status word says the sample cannot be trusted."""
    return bool(status & ERROR_MASK)


class RdtRecord:
    """One decoded record (counts, not yet scaled)."""

    __slots__ = ("rdt_sequence", "ft_sequence", "status", "counts")

    def __init__(self, rdt_sequence: int, ft_sequence: int, status: int, counts: tuple[int, ...]) -> None:
        self.rdt_sequence = rdt_sequence
        self.ft_sequence = ft_sequence
        self.status = status
        self.counts = counts


class MalformedRecord(ValueError):
    """A datagram that is not an RDT record."""


def parse_record(data: bytes) -> RdtRecord:
    """Decode a 36-byte record; :class:`MalformedRecord` for anything else."""
    if len(data) != RECORD_SIZE:
        raise MalformedRecord(f"{len(data)} bytes, an RDT record has {RECORD_SIZE}")
    rdt_seq, ft_seq, status, *counts = RECORD.unpack(data)
    return RdtRecord(rdt_seq, ft_seq, status, tuple(counts))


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
        self._counts_to_wrench = np.vstack([np.zeros((3, 6)), np.diag(self.scale)])  # a record's 9 fields @ this: N, N m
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
                        # meanwhile: that sensor was not silent (a starved ft once stopped the robot for it)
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
