"""The fault campaign's kit itself: the UDP man in the middle and the seeded schedule (fast, no cell)."""

from __future__ import annotations

import random
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from bench import faultkit


@contextmanager
def _echo() -> Iterator[tuple[tuple[str, int], list[bytes]]]:
    """A UDP server answering every datagram with itself; yields its address and what it received."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.1)
    got: list[bytes] = []
    stop = threading.Event()

    def run() -> None:
        while not stop.is_set():
            try:
                data, addr = sock.recvfrom(65536)
            except TimeoutError:
                continue
            got.append(data)
            sock.sendto(data, addr)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    try:
        yield sock.getsockname(), got
    finally:
        stop.set()
        t.join()
        sock.close()


def _client(proxy: faultkit.UdpProxy) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(5.0)
    s.connect(faultkit.host_port(proxy.address))
    return s


def test_proxy_forwards_both_ways_then_drops_delays_and_cuts() -> None:
    """Through the proxy a datagram reaches the server and its answer the client; cut or dropped, it reaches
    neither (and is counted); delayed, it still arrives; restored, the link works again."""
    with _echo() as (server, got):
        proxy = faultkit.UdpProxy(server, seed=1)
        client = _client(proxy)
        try:
            client.send(b"one")
            assert client.recv(100) == b"one"
            proxy.cut()
            client.send(b"two")
            faultkit.Cell.wait(lambda: proxy.counts["cut"] == 1, 5, "the cut datagram counted")
            proxy.impair(drop=1.0)
            client.send(b"three")
            faultkit.Cell.wait(lambda: proxy.counts["dropped"] == 1, 5, "the dropped datagram counted")
            assert got == [b"one"]
            proxy.impair(delay_s=(0.01, 0.02))
            client.send(b"four")
            assert client.recv(100) == b"four"
            assert proxy.counts["delayed"] == 2  # there and back
            proxy.restore()
            client.send(b"five")
            assert client.recv(100) == b"five"
            assert got == [b"one", b"four", b"five"]
        finally:
            client.close()
            proxy.close()


def test_schedule_puts_each_fault_in_one_of_its_steps() -> None:
    """For any seed: every step-bound fault of the campaign gets a step it may go in, no step gets two, the first
    (no-move) home none, no kill a step it avoids, and they come in the plan's order. The campaign's job is the
    two-panel one (tests/e2e/test_faults.py): one panel's 12 steps no longer hold its 16 step-bound faults."""
    plan = [*faultkit.STEPS, *faultkit.STEPS, "home"]
    for avoid in ((), ("release",), ("grip", "release")):
        faults = [f for f in faultkit.campaign(avoid) if not f.at_start]
        for seed in range(50):
            planned = faultkit.schedule(faults, random.Random(seed), plan)
            indices = [i for i, _ in planned]
            assert sorted({f.kind for _, f in planned}) == sorted(f.kind for f in faults)
            assert indices == sorted(set(indices)) and 0 not in indices
            assert all(plan[i] in f.steps for i, f in planned)
            assert not any(plan[i] in avoid for i, f in planned if f.kind.startswith("kill_"))
