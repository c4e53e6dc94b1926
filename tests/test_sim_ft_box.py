"""The simulated Net F/T box as a process of its own: it streams while the simulator's interpreter is busy."""

from __future__ import annotations

import os
import socket
import struct
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from services.common.config import load
from services.sim_robot.ft_box import FtBoxProcess

RECORD = struct.Struct(">III6i")
CPU = 1_000_000  # counts per N: the box's default scale


@pytest.fixture(scope="module")
def box() -> Iterator[FtBoxProcess]:
    b = FtBoxProcess(load(environ={}), "127.0.0.1", 0)
    try:
        yield b
    finally:
        b.close()


def client(port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)  # room for every record of a stall
    sock.bind(("127.0.0.1", 0))
    sock.connect(("127.0.0.1", port))
    sock.settimeout(1.0)
    return sock


def records(sock: socket.socket, n: int) -> list[tuple[int, ...]]:
    sock.send(struct.pack(">HHI", 0x1234, 0x0002, n))
    return [RECORD.unpack(sock.recv(64)) for _ in range(n)]


def test_the_box_streams_the_wrench_written_plus_bias_and_noise(box: FtBoxProcess) -> None:
    """What the tick loop writes is what the box reports, within the configured bias (5 N) and noise."""
    box.write(np.array([100.0, -40.0, 250.0, 1.0, 2.0, -3.0]))
    time.sleep(0.05)
    with client(box.port) as sock:
        recs = records(sock, 20)
    force = np.array([r[3:6] for r in recs]) / CPU
    assert np.all(np.abs(force - [100.0, -40.0, 250.0]) < 6.0)
    assert np.ptp(force[:, 0]) > 0  # noise: not a constant
    deadline = time.monotonic() + 2.0  # the counters are copied out every 0.1 s
    while box.stats["records_sent"] < 20 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert box.stats["records_sent"] >= 20


def test_the_box_streams_while_the_simulator_holds_the_interpreter(box: FtBoxProcess) -> None:
    """The parent holds the GIL for 0.2 s (a long tick): the box's ft_sequence runs on without a gap, where a thread
    of the simulator would have sent nothing for those 0.2 s (the stale stops of the real-time job)."""
    with client(box.port) as sock:
        sock.send(struct.pack(">HHI", 0x1234, 0x0002, 150))
        interval = sys.getswitchinterval()
        sys.setswitchinterval(5.0)  # no other thread of this process runs until the loop ends
        try:
            end = time.perf_counter() + 0.2
            while time.perf_counter() < end:
                pass
        finally:
            sys.setswitchinterval(interval)
        recs = [RECORD.unpack(sock.recv(64)) for _ in range(150)]
    seq = np.array([r[1] for r in recs])
    assert [r[0] for r in recs] == list(range(1, 151))
    assert np.diff(seq).max() < 25  # 50 ms at 500 Hz; the stall was 100 samples long


def test_a_port_in_use_is_a_clear_error() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        with pytest.raises(OSError, match=f"could not bind 127.0.0.1:{port}"):
            FtBoxProcess(load(environ={}), "127.0.0.1", port)


def test_close_stops_the_child(box: FtBoxProcess) -> None:
    b = FtBoxProcess(load(environ={}), "127.0.0.1", 0)
    assert b.alive
    b.close()
    assert not b.alive


def _fifo_allowed() -> bool:
    import threading

    ok: list[bool] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            ok.append(True)
        except OSError:
            ok.append(False)

    t = threading.Thread(target=probe)  # a throwaway thread: the test's own stay as they are
    t.start()
    t.join()
    return ok[0]


def _policy(pid: int, tid: int) -> tuple[int, int]:
    fields = Path(f"/proc/{pid}/task/{tid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[38]), int(fields[37])  # policy, rt_priority


@pytest.mark.skipif(not _fifo_allowed(), reason="this host refuses SCHED_FIFO (run as root, or raise RLIMIT_RTPRIO)")
def test_under_fifo_the_box_never_waits_for_an_ordinary_thread() -> None:
    """The box's main thread takes the GIL every 0.1 s to copy its counters; left to the ordinary scheduler on a
    loaded machine it held the stream waiting for the GIL (gaps of 78-121 ms under four busy processes at nice -10,
    11-18 ms with it under FIFO too). Both Python threads of the box run under SCHED_FIFO at the given priority."""
    b = FtBoxProcess(load(environ={}), "127.0.0.1", 0, fifo_priority=7)
    try:
        pid = b._proc.pid
        assert pid is not None
        fifo = {tid for tid in map(int, os.listdir(f"/proc/{pid}/task")) if _policy(pid, tid) == (os.SCHED_FIFO, 7)}
        assert pid in fifo and len(fifo) >= 2, fifo  # the main thread (tid == pid) and the stream's
    finally:
        b.close()
