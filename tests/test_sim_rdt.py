"""The simulated Net F/T's RDT server, read by the NetFT package's client and by a raw socket."""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from services.sim_robot.rdt import RdtServer

CPU = 1_000_000  # counts per N and per N m: the server's defaults, which the NetFT client leaves to its caller
RECV_TIMEOUT_S = 1.0  # a record that does not come within this is missing
QUIET_S = 0.1  # at 1 kHz, 100 records would have come in this time
INT32_MAX, INT32_MIN = 2**31 - 1, -(2**31)


class Source:
    """The wrench [N, N m] and status the simulated sensor reports; slow_s delays each sample [s]; sampled_at holds
    the perf_counter of each call [s]."""

    def __init__(self) -> None:
        self.wrench = np.zeros(6)
        self.status = 0
        self.slow_s = 0.0
        self.sampled_at: list[float] = []

    def __call__(self) -> tuple[np.ndarray, int]:
        self.sampled_at.append(time.perf_counter())
        if self.slow_s:
            time.sleep(self.slow_s)
        return self.wrench.copy(), self.status


@pytest.fixture
def source() -> Source:
    return Source()


@pytest.fixture
def server(source: Source) -> Iterator[RdtServer]:
    srv = RdtServer(source, port=0)
    srv.start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture
def sensor(server: RdtServer) -> Iterator:
    """A NetFT client aimed at the server (its port is fixed at 49152, so its socket is re-aimed)."""
    import NetFT as netft  # a dev dependency: missing is a failure, not a skip

    s = netft.Sensor("127.0.0.1")
    s.sock.connect(("127.0.0.1", server.port))
    s.sock.settimeout(RECV_TIMEOUT_S)  # its recv has no timeout of its own
    try:
        yield s
    finally:
        s.sock.close()


def raw_client(server: RdtServer) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.connect(("127.0.0.1", server.port))
    sock.settimeout(RECV_TIMEOUT_S)
    return sock


@pytest.fixture
def raw(server: RdtServer) -> Iterator[socket.socket]:
    sock = raw_client(server)
    try:
        yield sock
    finally:
        sock.close()


def request(command: int, count: int = 0, header: int = 0x1234) -> bytes:
    return struct.pack(">HHI", header, command, count)


def decode(data: bytes) -> tuple[int, int, int, list[int]]:
    """(rdt_sequence, ft_sequence, status, counts) of one record, field by field from the bytes."""
    assert len(data) == 36

    def field(i: int, signed: bool) -> int:
        return int.from_bytes(data[4 * i : 4 * i + 4], "big", signed=signed)

    return field(0, False), field(1, False), field(2, False), [field(i, True) for i in range(3, 9)]


def receive(sock: socket.socket, n: int) -> list[tuple[int, int, int, list[int]]]:
    return [decode(sock.recv(1024)) for _ in range(n)]


def is_quiet(sock: socket.socket, quiet_s: float = QUIET_S) -> bool:
    """True if nothing arrives for quiet_s [s]."""
    sock.settimeout(quiet_s)
    try:
        sock.recv(1024)
    except TimeoutError:
        return True
    finally:
        sock.settimeout(RECV_TIMEOUT_S)
    return False


def drain(sock: socket.socket, timeout_s: float = RECV_TIMEOUT_S) -> None:
    """Read what is in flight until 20 ms pass quietly; a stream that goes on past timeout_s [s] fails."""
    deadline = time.perf_counter() + timeout_s
    while not is_quiet(sock, 0.02):
        assert time.perf_counter() < deadline, "the stream did not stop"


def wait_for(predicate: Callable[[], bool], timeout_s: float = RECV_TIMEOUT_S) -> bool:
    deadline = time.perf_counter() + timeout_s
    while not predicate():
        if time.perf_counter() > deadline:
            return False
        time.sleep(0.002)
    return True


def test_wrench_reads_back_through_netft(source: Source, sensor) -> None:
    """A wrench [N, N m] read by NetFT's getMeasurement and scaled by 1e6 counts/unit is the one sampled, within one
    count."""
    source.wrench = np.array([12.3456789, -0.0000004, 301.5, 0.1234567, -2.5, 7.0000006])
    counts = sensor.getMeasurement()
    assert all(isinstance(c, int) for c in counts)  # NetFT does no scaling: raw counts
    assert np.abs(np.asarray(counts) / CPU - source.wrench).max() <= 1 / CPU
    assert counts[1] == 0 and counts[3] == 123457  # rounded to nearest, not truncated


def test_torque_uses_its_own_scale(source: Source) -> None:
    """Forces are scaled by counts_per_force and torques by counts_per_torque."""
    source.wrench = np.array([1.0, 2.0, 3.0, 0.5, 0.25, -1.0])
    with RdtServer(source, port=0, counts_per_force=1000, counts_per_torque=20) as srv:
        sock = raw_client(srv)
        sock.send(request(0x0002, 1))
        assert receive(sock, 1)[0][3] == [1000, 2000, 3000, 10, 5, -20]
        sock.close()


def test_sequences(server: RdtServer, raw: socket.socket) -> None:
    """rdt_sequence counts a stream's records from 1; ft_sequence increases, and advances while nothing is sent."""
    t_request = time.perf_counter()
    raw.send(request(0x0002, 20))
    records = receive(raw, 20)
    t_received = time.perf_counter()
    assert [r[0] for r in records] == list(range(1, 21))
    ft = [r[1] for r in records]
    assert all(b > a for a, b in zip(ft, ft[1:], strict=False))
    time.sleep(0.05)
    t_again = time.perf_counter()
    raw.send(request(0x0002, 1))
    rdt_seq, ft_later, _, _ = receive(raw, 1)[0]
    t_end = time.perf_counter()
    assert rdt_seq == 1
    # ft_sequence is the sample index at rate_hz: record 20 was made between t_request and t_received, the later
    # one between t_again and t_end; bounds that a slow machine only widens
    gap = ft_later - ft[-1]
    assert server.rate_hz * (t_again - t_received) - 1 < gap < server.rate_hz * (t_end - t_request) + 1


def test_stop_stops_the_stream(server: RdtServer, sensor) -> None:
    """After NetFT's stopStreaming (command 0), no further record arrives, and the stream can start again."""
    sensor.startStreaming(handler=False)
    for _ in range(5):
        sensor.receive()
    sensor.stopStreaming()
    drain(sensor.sock)
    sent = server.stats["records_sent"]
    assert is_quiet(sensor.sock)
    assert server.stats["records_sent"] == sent
    assert len(sensor.getMeasurement()) == 6


def test_bounded_sample_count_sends_exactly_that_many(server: RdtServer, sensor) -> None:
    """A start with sample_count = 25 sends 25 records, then nothing."""
    sensor.getMeasurements(25)
    for _ in range(25):
        sensor.receive()
    assert is_quiet(sensor.sock)
    assert server.stats["records_sent"] == 25


def test_buffered_start_streams_like_realtime(raw: socket.socket) -> None:
    """Command 0x0003 (buffered) sends sample_count records, one 36-byte record per datagram."""
    raw.send(request(0x0003, 4))
    assert [r[0] for r in receive(raw, 4)] == [1, 2, 3, 4]
    assert is_quiet(raw)


def test_records_are_paced_at_rate_hz(source: Source) -> None:
    """At rate_hz = 500, 26 records span at least 25 periods, and ft_sequence spans the elapsed samples.

    Bounds from the order of events, which a slow machine only widens: each record's ft_sequence is read after the
    request (or the previous record's sample) and before its own sample (Source.sampled_at); sample k is due at
    k / rate_hz from the server's start.
    """
    rate = 500.0
    with RdtServer(source, port=0, rate_hz=rate) as srv:
        sock = raw_client(srv)
        t_request = time.perf_counter()
        sock.send(request(0x0002, 26))
        ft = [r[1] for r in receive(sock, 26)]
        t_received = time.perf_counter()
        sock.close()
    sampled = source.sampled_at
    assert len(sampled) == 26
    assert all(b > a for a, b in zip(ft, ft[1:], strict=False))  # one record per sample: 25 periods or more
    assert t_received - t_request > 24 / rate  # they took as long (the first's period may have begun before)
    assert rate * (sampled[-2] - sampled[0]) - 1 < ft[-1] - ft[0] < rate * (sampled[-1] - t_request) + 1


def test_status_word_gets_through(source: Source, raw: socket.socket) -> None:
    """The status word of sample() is the record's status, all 32 bits (high bit included)."""
    source.status = 0x8001_0203
    raw.send(request(0x0002, 1))
    assert receive(raw, 1)[0][2] == 0x8001_0203


def test_malformed_requests_are_counted_and_ignored(server: RdtServer, sensor, raw: socket.socket) -> None:
    """Short, long, wrong-header and unknown-command requests are counted, start nothing,
    and the server keeps serving."""
    bad = [
        b"\x12\x34\x00",
        request(0x0002, 1) + b"\x00",
        request(0x0002, 1, header=0x4321),
        request(0x0001, 1),
        request(0x0004, 1),  # multi-unit streaming: not served
        request(0xFFFF, 1),
    ]
    for data in bad:
        raw.send(data)
    assert wait_for(lambda: server.stats["malformed"] == len(bad))
    assert is_quiet(raw)
    assert server.stats["records_sent"] == 0
    assert len(sensor.getMeasurement()) == 6
    assert server.stats["requests"] == len(bad) + 1 and server.stats["malformed"] == len(bad)


def test_latch_reset_is_accepted_and_sends_nothing(server: RdtServer, raw: socket.socket) -> None:
    """Command 0x0041 (reset threshold latch) is a valid request that sends no record."""
    raw.send(request(0x0041))
    assert wait_for(lambda: server.stats["requests"] == 1)
    assert server.stats["malformed"] == 0
    assert is_quiet(raw)


def test_software_bias_subtracts_the_wrench_at_the_request(source: Source, raw: socket.socket) -> None:
    """After command 0x0042 (set software bias) the records report the wrench minus the one sampled at the request."""
    source.wrench = np.array([10.0, -5.0, 2.0, 0.5, 0.0, -1.0])
    raw.send(request(0x0042))
    time.sleep(0.05)
    source.wrench = np.array([11.0, -5.0, 0.0, 0.5, 0.25, -1.0])
    raw.send(request(0x0002, 1))
    assert receive(raw, 1)[0][3] == [1 * CPU, 0, -2 * CPU, 0, CPU // 4, 0]


def test_huge_values_saturate(source: Source, sensor) -> None:
    """Values beyond the int32 range of counts saturate at its limits (inf too); NaN sends 0; others are untouched."""
    source.wrench = np.array([5000.0, -5000.0, np.inf, -np.inf, np.nan, 1.5])
    assert sensor.getMeasurement() == [INT32_MAX, INT32_MIN, INT32_MAX, INT32_MIN, 0, 1_500_000]


def test_raw_socket_decodes_the_wire_format(source: Source, raw: socket.socket) -> None:
    """Hand-built request bytes start a stream of 36-byte big-endian records: counts in two's complement."""
    source.wrench = np.array([1.0, -1.0, 0.000001, -0.000002, 100.0, -2147.483648])
    source.status = 0x12345678
    raw.send(bytes.fromhex("1234 0002 00000002"))
    data = raw.recv(1024)
    assert len(data) == 36
    assert data[:4] == bytes.fromhex("00000001")
    assert data[8:12] == bytes.fromhex("12345678")
    assert data[12:20] == bytes.fromhex("000f4240 fff0bdc0")  # +1e6, -1e6
    assert data[20:28] == bytes.fromhex("00000001 fffffffe")
    assert data[28:36] == bytes.fromhex("05f5e100 80000000")  # 1e8, int32 min
    assert decode(raw.recv(1024))[0] == 2
    assert is_quiet(raw)


def test_a_new_client_takes_the_stream_over(server: RdtServer, raw: socket.socket) -> None:
    """A start from a second address moves the infinite stream there; the first client hears nothing more."""
    raw.send(request(0x0002))
    receive(raw, 3)
    other = raw_client(server)
    try:
        other.send(request(0x0002))
        receive(other, 3)
        drain(raw)
        assert is_quiet(raw)
        assert len(receive(other, 3)) == 3
    finally:
        other.close()


def test_late_samples_are_counted_as_missed(source: Source, server: RdtServer, raw: socket.socket) -> None:
    """A sample() slower than the period skips samples: counted in missed, a gap in ft_sequence, none in
    rdt_sequence."""
    source.slow_s = 0.003  # 3 periods at 1 kHz
    raw.send(request(0x0002, 10))
    records = receive(raw, 10)
    assert [r[0] for r in records] == list(range(1, 11))
    gaps = sum(b[1] - a[1] - 1 for a, b in zip(records, records[1:], strict=False))
    assert gaps >= 9 * 2
    assert wait_for(lambda: server.stats["records_sent"] == 10)
    assert server.stats["missed"] == gaps


def test_stop_while_streaming_closes_the_port(source: Source) -> None:
    """stop() while streaming ends the server's thread (it raises TimeoutError if the thread is still running at
    its deadline), and the server answers nothing afterwards. (How soon: bench/sim_rdt.py.)"""
    srv = RdtServer(source, port=0)
    srv.start()
    sock = raw_client(srv)
    try:
        sock.send(request(0x0002))
        receive(sock, 2)
        srv.stop(timeout_s=10.0)
        drain(sock)
        try:
            sock.send(request(0x0002, 1))
        except ConnectionRefusedError:
            pass
        with pytest.raises((TimeoutError, ConnectionRefusedError)):
            sock.recv(1024)
    finally:
        sock.close()
        srv.stop()


def test_bad_parameters_are_refused(source: Source) -> None:
    """A non-positive rate or counts-per-unit is refused when the server is made."""
    with pytest.raises(ValueError, match="rate_hz"):
        RdtServer(source, port=0, rate_hz=0.0)
    with pytest.raises(ValueError, match="counts per unit"):
        RdtServer(source, port=0, counts_per_torque=0)
