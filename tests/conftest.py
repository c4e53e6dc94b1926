"""The suite fails, and ends, when a test leaves a thread behind that would keep the interpreter from exiting.

A non-daemon thread alive after the last test (an OPC UA client never disconnected, say) would otherwise hang the
run at exit with every test passed, until CI's own deadline kills it with nothing said of why.
"""

from __future__ import annotations

import os
import sys
import threading
import traceback

import pytest

GRACE_S = 5.0  # a thread ending on its own (a client closing its socket) is given this long
_leaked: list[threading.Thread] = []


def _left_behind() -> list[threading.Thread]:
    return [t for t in threading.enumerate()
            if t is not threading.main_thread() and not t.daemon and t.is_alive()]


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    left = _left_behind()
    for t in left:
        t.join(GRACE_S / max(len(left), 1))
    _leaked[:] = _left_behind()
    if not _leaked:
        return
    frames = sys._current_frames()
    out = [f"\n{len(_leaked)} non-daemon thread(s) still alive after the last test; the run fails instead of hanging:"]
    for t in _leaked:
        out.append(f"--- {t.name} ({type(t).__module__}.{type(t).__qualname__})")
        frame = frames.get(t.ident or -1)
        if frame is not None:
            out.append("".join(traceback.format_stack(frame)[-8:]))
    sys.stderr.write("\n".join(out) + "\n")
    session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_unconfigure(config: pytest.Config) -> None:
    if _leaked:  # the report is out; exiting here skips the join on the leaked threads that would never return
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(pytest.ExitCode.TESTS_FAILED))
