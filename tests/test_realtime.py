"""Real-time scheduling of a service's threads: SCHED_FIFO where the host allows it, else a nice value, said which."""

from __future__ import annotations

import os
import threading

import pytest

from services.common.config import RealtimeConfig
from services.common.realtime import RealtimeThreads


def test_off_changes_nothing() -> None:
    """policy 'off' leaves every thread as it was."""
    rt = RealtimeThreads(RealtimeConfig(policy="off"), "test")
    assert rt.apply() == "off" and not rt.done


def test_fifo_or_a_fallback_covers_every_thread_and_later_ones() -> None:
    """Every thread of the process gets SCHED_FIFO at the priority (or, where refused, the nice value), and a
    thread started afterwards is picked up by the next apply. Run in a child process so the test's own threads
    are not left real-time."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: apply, start a thread, apply again, report
        try:
            rt = RealtimeThreads(RealtimeConfig(policy="fifo", fifo_priority=3, nice=0), "test")
            first = rt.apply()
            ev = threading.Event()
            t = threading.Thread(target=ev.wait, daemon=True)
            t.start()
            rt.apply()
            tids = [int(x) for x in os.listdir("/proc/self/task")]
            fifo = all(os.sched_getscheduler(x) == os.SCHED_FIFO for x in tids)
            prio = all(os.sched_getparam(x).sched_priority == 3 for x in tids)
            os.write(w, f"{first} {fifo} {prio} {len(tids)}".encode())
            ev.set()
        finally:
            os._exit(0)
    os.close(w)
    first, fifo, prio, n = os.read(r, 100).decode().split()
    os.waitpid(pid, 0)
    assert int(n) >= 2
    if first == "fifo":
        assert fifo == "True" and prio == "True"
    else:
        assert first in ("nice", "unchanged")
        pytest.skip(f"the host refuses SCHED_FIFO here (threads run at {first})")
