"""ft's Net F/T RDT client: record parsing, scaling, sequence gaps, status words, malformed datagrams, a silent sensor.

The client is tested against the simulator's RDT server (services/sim_robot/rdt.py) and against a
hand-driven UDP socket standing in for a box that misbehaves.
"""

from __future__ import annotations

import socket
import struct
from collections.abc import Iterator

import numpy as np
import pytest

from services.common import rdt as wire
from services.ft import rdt
from services.ft.backend import FtSample, SensorError
from services.ft.rdt import NetFtBackend
from services.sim_robot.rdt import RdtServer

READ_S = 2.0  # generous deadline of one read; reads return as soon as a record is in


class Source:
    def __init__(self) -> None:
        self.wrench = np.zeros(6)
        self.status = 0

    def __call__(self) -> tuple[np.ndarray, int]:
        return self.wrench.copy(), self.status


class FakeBox:
    """A UDP socket playing the Net F/T: records what it is asked, sends what the test says."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(READ_S)
        self.port = self.sock.getsockname()[1]
        self.client: tuple[str, int] | None = None

    def expect_request(self) -> tuple[int, int, int]:
        data, self.client = self.sock.recvfrom(64)
        return struct.unpack(">HHI", data)

    def send(self, data: bytes) -> None:
        assert self.client is not None
        self.sock.sendto(data, self.client)

    def record(self, rdt_seq: int, ft_seq: int, status: int = 0, counts: tuple[int, ...] = (0,) * 6) -> None:
        self.send(struct.pack(">III6i", rdt_seq, ft_seq, status, *counts))

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def box() -> Iterator[FakeBox]:
    b = FakeBox()
    try:
        yield b
    finally:
        b.close()


def read(client: NetFtBackend) -> FtSample:
    sample = client.read(READ_S)
    assert sample is not None, "no record"
    return sample


def test_parse_record_field_by_field() -> None:
    """A record's three uint32 and six int32 big-endian fields decode, the high bit of status included."""
    data = bytes.fromhex("00000007 000003e8 80000001 000f4240 fff0bdc0 00000000 7fffffff 80000000 ffffffff")
    rec = wire.parse_record(data)
    assert (rec.rdt_sequence, rec.ft_sequence, rec.status) == (7, 1000, 0x80000001)
    assert rec.counts == (1_000_000, -1_000_000, 0, 2**31 - 1, -(2**31), -1)


@pytest.mark.parametrize("length", [0, 8, 35, 37, 72])
def test_parse_rejects_wrong_lengths(length: int) -> None:
    """Anything but 36 bytes is a MalformedRecord."""
    with pytest.raises(wire.MalformedRecord):
        wire.parse_record(bytes(length))


def test_request_bytes() -> None:
    """Start streaming is 0x1234 0x0002 and a big-endian sample count."""
    assert wire.request(wire.Command.START_REALTIME, 0) == bytes.fromhex("1234 0002 00000000")
    assert wire.request(wire.Command.STOP_STREAMING, 5) == bytes.fromhex("1234 0000 00000005")


def test_status_word_decoding() -> None:
    """Named bits decode; the error summary and board bits make a sample untrustworthy, a threshold bit does not."""
    assert wire.decode_status(0) == []
    assert wire.decode_status((1 << 31) | (1 << 4)) == ["power supply too high", "Net F/T error (summary)"]
    assert wire.decode_status(1 << 20) == ["bit 20"]
    assert wire.status_is_error(1 << 31) and wire.status_is_error(1 << 7)
    assert not wire.status_is_error(1 << 16) and not wire.status_is_error(0)


def test_sequence_difference_wraps() -> None:
    """Sequence differences are taken modulo 2^32, signed."""
    assert rdt._seq_diff(0, 0xFFFFFFFF) == 1
    assert rdt._seq_diff(5, 7) == -2


def test_reads_the_simulated_sensor_with_its_scales() -> None:
    """Against the simulator's server with 1000 counts/N and 20 counts/N m, the wrench reads back in N and N m."""
    source = Source()
    source.wrench = np.array([1.0, -2.0, 300.0, 0.5, -0.25, 1.0])
    with RdtServer(source, port=0, counts_per_force=1000, counts_per_torque=20) as srv:
        client = NetFtBackend(f"127.0.0.1:{srv.port}", 1000, 20)
        client.start()
        try:
            samples = [read(client) for _ in range(5)]
        finally:
            client.close()
    assert np.allclose(samples[-1].wrench, source.wrench, atol=1e-3)
    assert all(b.ft_sequence > a.ft_sequence for a, b in zip(samples, samples[1:], strict=False))
    assert client.stats["malformed"] == 0 and client.stats["out_of_order"] == 0


def test_malformed_and_reordered_datagrams_are_counted_and_dropped(box: FakeBox) -> None:
    """Short, long and empty datagrams and an old record are dropped and counted; the next good record is delivered."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e6)
    client.start()
    try:
        assert box.expect_request() == (0x1234, 0x0002, 0)
        box.record(1, 100, counts=(1_000_000, 0, 0, 0, 0, 0))
        assert read(client).wrench[0] == pytest.approx(1.0)
        for junk in (b"", b"\x00" * 12, b"\x00" * 35, b"\x00" * 37, b"garbage" * 10):
            box.send(junk)
        box.record(1, 100)  # an old record again (duplicate)
        box.record(2, 101, counts=(0, 2_000_000, 0, 0, 0, 0))
        sample = read(client)
        assert sample.rdt_sequence == 2 and sample.wrench[1] == pytest.approx(2.0)
        assert client.stats["malformed"] == 5 and client.stats["out_of_order"] == 1
        assert client.stats["lost"] == 0 and client.stats["ft_gaps"] == 0
    finally:
        client.close()


def test_gaps_are_counted(box: FakeBox) -> None:
    """A jump in rdt_sequence counts lost records; a jump in ft_sequence counts samples the box did not send."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e6)
    client.start()
    try:
        box.expect_request()
        box.record(1, 10)
        box.record(4, 13)  # two records lost on the way
        box.record(5, 20)  # the box skipped six samples
        for _ in range(3):
            read(client)
        assert client.stats["lost"] == 2
        assert client.stats["ft_gaps"] == 2 + 6
    finally:
        client.close()


def test_status_word_is_passed_and_errors_counted(box: FakeBox) -> None:
    """The record's status word reaches the sample; an error status is counted."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e6)
    client.start()
    try:
        box.expect_request()
        box.record(1, 1, status=0x8000_0010)
        assert read(client).status == 0x8000_0010
        assert client.stats["status_errors"] == 1
    finally:
        client.close()


def test_silent_sensor_times_out_and_the_stream_is_requested_again(box: FakeBox) -> None:
    """A box that says nothing makes read return None at its deadline (no hang), and the start request is repeated;
    a new stream numbering its records from 1 again is not counted as reordering."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e6, restart_after_s=0.05)
    client.start()
    try:
        box.expect_request()
        box.record(1, 1)
        box.record(2, 2)
        read(client)
        read(client)
        assert client.read(0.2) is None
        assert box.expect_request() == (0x1234, 0x0002, 0)  # asked again
        assert client.stats["restarts"] >= 1
        box.record(1, 500)
        sample = read(client)
        assert sample.rdt_sequence == 1 and client.stats["out_of_order"] == 0
    finally:
        client.close()


def test_nobody_listening_is_not_an_error_that_hangs() -> None:
    """With no sensor at the address, read returns None at its deadline and keeps requesting."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    client = NetFtBackend(f"127.0.0.1:{port}", 1e6, 1e6, restart_after_s=0.02)
    client.start()
    try:
        assert client.read(0.1) is None
        assert client.stats["restarts"] >= 1
    finally:
        client.close()


def test_bad_configuration_is_refused() -> None:
    """An address without a port, or non-positive counts per unit, is refused when the client is made."""
    with pytest.raises(SensorError, match="host:port"):
        NetFtBackend("192.168.1.1", 1e6, 1e6)
    with pytest.raises(SensorError, match="counts per unit"):
        NetFtBackend("127.0.0.1:49152", 0, 1e6)


def test_a_burst_of_queued_records_is_one_batch(box: FakeBox) -> None:
    """Records already queued in the socket when the client reads are taken in one read, in order, scaled."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e3)
    client.start()
    try:
        box.expect_request()
        for k in range(1, 41):
            box.record(k, 100 + k, counts=(k * 1_000_000, 0, 0, 0, 0, k * 1000))
        batch = client.read_batch(READ_S)
        assert batch is not None and len(batch) == 40
        assert batch.rdt_sequence == list(range(1, 41)) and batch.ft_sequence == list(range(101, 141))
        assert batch.wrench.shape == (40, 6)
        assert np.allclose(batch.wrench[:, 0], np.arange(1, 41)) and np.allclose(batch.wrench[:, 5], np.arange(1, 41))
        assert client.stats["records"] == 40 and client.read_batch(0.05) is None
    finally:
        client.close()


def test_malformed_and_reordered_records_inside_a_batch_are_counted_and_dropped(box: FakeBox) -> None:
    """In one batch, datagrams that are not records and a record older than the one before it are dropped and
    counted, and the gaps are counted as if the records had come one at a time."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e6)
    client.start()
    try:
        box.expect_request()
        box.record(1, 10, counts=(1_000_000, 0, 0, 0, 0, 0))
        box.send(b"\x00" * 35)
        box.record(3, 12, counts=(3_000_000, 0, 0, 0, 0, 0))  # record 2 overtaken
        box.record(2, 11, counts=(2_000_000, 0, 0, 0, 0, 0))  # ... arrives late: out of order
        box.send(b"\x00" * 37)
        box.record(3, 12)  # a duplicate
        box.record(4, 20, status=0x8000_0000, counts=(4_000_000, 0, 0, 0, 0, 0))  # the box skipped 7 samples
        batch = client.read_batch(READ_S)
        assert batch is not None
        assert batch.rdt_sequence == [1, 3, 4] and batch.ft_sequence == [10, 12, 20] and batch.status[-1] == 0x8000_0000
        assert batch.wrench[:, 0].tolist() == pytest.approx([1.0, 3.0, 4.0])
        assert client.stats["malformed"] == 2 and client.stats["out_of_order"] == 2
        assert client.stats["lost"] == 1 and client.stats["ft_gaps"] == 1 + 7
        assert client.stats["records"] == 3 and client.stats["status_errors"] == 1
        assert client.counters()["rdt_status"] == float(0x8000_0000)
    finally:
        client.close()


def test_a_batch_of_only_dropped_datagrams_is_no_batch(box: FakeBox) -> None:
    """When everything queued is dropped, the read goes on waiting until its deadline and returns None."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e6)
    client.start()
    try:
        box.expect_request()
        box.record(5, 5)
        assert client.read_batch(READ_S) is not None
        box.send(b"short")
        box.record(5, 5)
        assert client.read_batch(0.05) is None
        assert client.stats["malformed"] == 1 and client.stats["out_of_order"] == 1
    finally:
        client.close()


def test_a_record_come_in_after_the_wait_timed_out_is_no_silence(box: FakeBox, monkeypatch) -> None:
    """The reader is descheduled past its deadline: select reports the timeout, but a record came in meanwhile.
    The read returns it (the sensor was not silent), not None (which the guard takes for a silent sensor)."""
    client = NetFtBackend(f"127.0.0.1:{box.port}", 1e6, 1e3)
    client.start()
    try:
        box.expect_request()
        box.record(1, 1)
        assert client.read_batch(READ_S) is not None
        real_select = rdt.select.select

        def late_select(r, w, x, timeout):
            real_select(r, w, x, timeout)  # the whole wait passes with nothing
            box.record(2, 2)  # in just after it, before the reader runs again
            real_select(r, w, x, READ_S)  # (delivered to the socket)
            return [], [], []

        monkeypatch.setattr(rdt.select, "select", late_select)
        batch = client.read_batch(0.01)
        assert batch is not None and batch.rdt_sequence == [2]
    finally:
        client.close()
