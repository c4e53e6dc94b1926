"""The process store killed at any instant, inside a commit too: nothing torn, nothing acknowledged lost.

A child process commits transitions in a loop as the process does (the transition, the new current state and the
panel record in one ``Store.commit``), printing each step index once ``commit`` has returned; the test SIGKILLs it
at random instants, 40 times, each time starting it again on the same database from what the store says. After
every kill: SQLite's integrity check passes, the current state is the last transition's (one transaction), the
panel record written with it says the same step, and every commit the child saw return is there. (A SIGKILL leaves
the kernel's page cache; a power cut does not: ``synchronous=FULL`` is what makes the WAL reach the disk before
``commit`` returns, which no test here can cut the power to check.)
"""

from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from services.common.localcell import ROOT
from services.process.store import Store

pytestmark = pytest.mark.slow
CHILD = """
import sys
from services.process.store import Change, Snapshot, Store, panel_statement
store = Store(sys.argv[1])
snap = store.snapshot()
i = snap.step_index if snap is not None else 0
while True:
    i += 1
    record = {"stamp": float(i), "status": "running", "note": "x" * (i % 97), "step": i}
    after = Snapshot(state="run", job="j1", step_index=i, mode="auto")
    store.commit(Change(source="run", trigger="step_done", after=after, extra=[panel_statement("j1", 0, record)]))
    print(i, flush=True)
"""


def test_a_store_killed_at_random_instants_is_never_torn(tmp_path: Path) -> None:
    db = tmp_path / "p.db"
    Store(db).close()
    rng = random.Random(7)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    acked_total = 0
    for _ in range(40):
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(db)], stdout=subprocess.PIPE, text=True, env=env)
        assert child.stdout is not None
        first = child.stdout.readline()  # it commits: kill it from now on, at a random instant
        assert first.strip().isdigit(), first
        time.sleep(rng.uniform(0.0, 0.05))
        child.send_signal(signal.SIGKILL)
        out, _ = child.communicate(timeout=10)
        acked = int(([first.strip()] + out.split())[-1])
        conn = sqlite3.connect(str(db))
        try:
            assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
            current = conn.execute("SELECT state, step_index FROM current WHERE id = 1").fetchone()
            last = conn.execute("SELECT target, step_index FROM transitions ORDER BY seq DESC LIMIT 1").fetchone()
            record = conn.execute("SELECT record FROM panels WHERE job = 'j1' AND panel_index = 0").fetchone()
        finally:
            conn.close()
        assert current == last, (current, last)  # the current state and its transition: both or neither
        assert json.loads(record[0])["step"] == current[1]  # the record went in the same transaction
        assert acked <= current[1] <= acked + 1, (acked, current)  # every acknowledged commit is there
        acked_total += acked
    store = Store(db)
    try:
        steps = [t["step_index"] for t in store.transitions("j1")]
    finally:
        store.close()
    assert steps == list(range(1, len(steps) + 1))  # no transition lost or doubled across 40 kills
    assert acked_total > 40
