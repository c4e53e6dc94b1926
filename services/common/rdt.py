"""ATI Net F/T RDT (Raw Data Transfer), the wire: one definition for the client (services/ft) and the simulated box.

Request, big-endian: ``uint16 header = 0x1234, uint16 command, uint32 sample_count`` (0 = infinite).
Record, big-endian: ``uint32 rdt_sequence, uint32 ft_sequence, uint32 status, int32 Fx Fy Fz Tx Ty Tz``
in counts; value [N] = counts / counts_per_force, [N m] = counts / counts_per_torque (the box's calibration).
(ATI 9620-05-NET FT manual, RDT chapter.)
"""

from __future__ import annotations

import struct
from enum import IntEnum

import numpy as np

HEADER = 0x1234
REQUEST = struct.Struct(">HHI")  # header, command, sample_count
RECORD = struct.Struct(">III6i")  # rdt_sequence, ft_sequence, status, Fx Fy Fz Tx Ty Tz [counts]
RECORD_SIZE = RECORD.size  # 36
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
UINT32_MASK = 0xFFFFFFFF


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


def encode_record(rdt_sequence: int, ft_sequence: int, status: int, counts: np.ndarray) -> bytes:
    """One 36-byte RDT record; counts are rounded to the nearest integer and saturated to int32 (NaN sends 0)."""
    finite = np.nan_to_num(np.asarray(counts, dtype=float), nan=0.0, posinf=INT32_MAX, neginf=INT32_MIN)
    saturated = np.clip(np.rint(finite), INT32_MIN, INT32_MAX).astype(np.int64)
    return RECORD.pack(rdt_sequence & UINT32_MASK, ft_sequence & UINT32_MASK, status & UINT32_MASK, *saturated.tolist())
