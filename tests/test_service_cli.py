"""services/common/service.cli: what a service process leaves behind when it crashes in native code."""

from __future__ import annotations

import signal
import subprocess
import sys

from services.common.localcell import ROOT

CRASHING = """
import os, signal
from services.common.service import cli

def main(cfg, stop):
    os.kill(os.getpid(), signal.SIGSEGV)  # as a native library's fault would

cli("crashing", main, singleton=False)
"""


def test_a_segfault_leaves_the_python_stacks_in_the_log() -> None:
    """A service that dies of SIGSEGV writes faulthandler's report (every thread's stack, the faulting call named)
    before it goes, so its log says where; the exit is still the signal's."""
    r = subprocess.run([sys.executable, "-c", CRASHING], capture_output=True, text=True, timeout=60, cwd=ROOT,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin",
                            "CELL__BUS__CONNECT": '["tcp/127.0.0.1:9"]'})
    assert r.returncode == -signal.SIGSEGV, r.stderr[-2000:]
    assert "Fatal Python error: Segmentation fault" in r.stderr and "in main" in r.stderr, r.stderr[-2000:]
