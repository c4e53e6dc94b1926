"""tests/conftest.py: a run whose tests leave a non-daemon thread behind fails with the thread named, and ends."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _run(tmp_path: Path, body: str) -> subprocess.CompletedProcess[str]:
    shutil.copy(HERE / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_it.py").write_text(body)
    # the timeout only keeps a broken guard from hanging this suite too
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)


def test_a_leaked_thread_fails_the_run_and_is_named(tmp_path: Path) -> None:
    r = _run(tmp_path, "import threading, time\n\n"
                       "def test_leaks():\n"
                       "    threading.Thread(target=time.sleep, args=(3600,), name='never-joined').start()\n")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1 passed" in r.stdout and "never-joined" in r.stderr and "still alive after the last test" in r.stderr


def test_a_clean_run_passes(tmp_path: Path) -> None:
    r = _run(tmp_path, "import threading\n\n"
                       "def test_joins():\n"
                       "    t = threading.Thread(target=lambda: None)\n    t.start()\n    t.join()\n")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "still alive" not in r.stderr
