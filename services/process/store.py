"""The process's memory: SQLite in WAL mode, one transaction per change, committed before acting.

Tables: ``current`` (one row: the machine's state, job, step, mode, reason), ``transitions``
(every one, append-only), ``jobs`` (each job's spec as JSON, its state and times; created by
``process/jobs`` or by a start), ``step_starts`` (each step's start
pose, for rewind), ``panels`` (the per-panel records). ``synchronous=FULL``: a commit is on disk
when it returns, so a process killed at any instant comes back with every change it acted on.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

SCHEMA = """
CREATE TABLE IF NOT EXISTS current (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    state TEXT NOT NULL, job TEXT NOT NULL, step_index INTEGER NOT NULL, mode TEXT NOT NULL,
    reason TEXT NOT NULL, updated REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS transitions (
    seq INTEGER PRIMARY KEY AUTOINCREMENT, stamp REAL NOT NULL, job TEXT NOT NULL, source TEXT NOT NULL,
    trigger TEXT NOT NULL, target TEXT NOT NULL, step_index INTEGER NOT NULL, reason TEXT NOT NULL, user TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY, name TEXT NOT NULL, spec TEXT NOT NULL, created REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS step_starts (
    job TEXT NOT NULL, step_index INTEGER NOT NULL, q TEXT NOT NULL, stamp REAL NOT NULL,
    PRIMARY KEY (job, step_index)
);
CREATE TABLE IF NOT EXISTS panels (
    job TEXT NOT NULL, panel_index INTEGER NOT NULL, record TEXT NOT NULL, PRIMARY KEY (job, panel_index)
);
"""
# columns the jobs table gained after its first release: added to an older database when it is opened
JOB_COLUMNS = (("state", "TEXT NOT NULL DEFAULT ''"), ("order_ref", "TEXT NOT NULL DEFAULT ''"),
               ("created_by", "TEXT NOT NULL DEFAULT ''"), ("started", "REAL"), ("ended", "REAL"))
JOB_STATES = ("created", "active", "complete", "aborted", "cancelled")
ENDED = ("complete", "aborted", "cancelled")


@dataclass
class Snapshot:
    """The machine's state as stored: enough to come back where it was."""

    state: str = "idle"
    job: str = ""
    step_index: int = 0
    mode: str = ""  # 'auto', 'step', 'teleop' or ''
    reason: str = ""


@dataclass
class Change:
    """One transition and what goes with it, written in one transaction."""

    source: str
    trigger: str
    after: Snapshot
    user: str = ""
    new_job: tuple[str, str, dict[str, Any]] | None = None  # (id, name, spec): the job this change starts
    job_state: str = ""  # the state the job of ``after`` is in from this change ('' : unchanged)
    forget_starts_after: int | None = None  # rewind: start poses of later steps no longer hold
    extra: list[tuple[str, tuple[Any, ...]]] = field(default_factory=list)


class Store:
    """The process's SQLite database (thread-safe; one connection, serialised)."""

    def __init__(self, path: Path | str) -> None:
        path = Path(path)
        if str(path) != ":memory:":
            path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.lock = threading.Lock()
        self.db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None, timeout=10.0)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=FULL")
        self.db.executescript(SCHEMA)
        self._migrate()

    def _migrate(self) -> None:
        have = {row[1] for row in self.db.execute("PRAGMA table_info(jobs)")}
        missing = [(name, decl) for name, decl in JOB_COLUMNS if name not in have]
        if not missing:
            return
        self.db.execute("BEGIN IMMEDIATE")
        for name, decl in missing:
            self.db.execute(f"ALTER TABLE jobs ADD COLUMN {name} {decl}")
        # an older job's state is what its last transition left: complete, stopped (or reset after it), or running
        self.db.execute("UPDATE jobs SET state = CASE (SELECT target FROM transitions t WHERE t.job = jobs.id "
                        "ORDER BY seq DESC LIMIT 1) WHEN 'complete' THEN 'complete' WHEN 'stopped' THEN 'aborted' "
                        "WHEN 'idle' THEN 'aborted' ELSE 'active' END, started = created WHERE state = ''")
        self.db.execute("UPDATE jobs SET state = 'aborted' WHERE state = 'active' AND id != "
                        "COALESCE((SELECT job FROM current WHERE id = 1), '')")
        self.db.execute("COMMIT")

    def close(self) -> None:
        with self.lock:
            self.db.close()

    def _tx(self, statements: list[tuple[str, tuple[Any, ...]]]) -> None:
        with self.lock:
            self.db.execute("BEGIN IMMEDIATE")
            try:
                for sql, args in statements:
                    self.db.execute(sql, args)
            except BaseException:
                self.db.execute("ROLLBACK")
                raise
            self.db.execute("COMMIT")

    # ---- writes ------------------------------------------------------------------------------

    def commit(self, change: Change) -> None:
        """Write a transition, the new current state and what goes with it, atomically."""
        a, now = change.after, time.time()
        stmts: list[tuple[str, tuple[Any, ...]]] = []
        if change.new_job is not None:
            job_id, name, spec = change.new_job
            # a job created before (process/jobs) starts as it was; one given with the start is created now
            stmts.append(("INSERT INTO jobs (id, name, spec, created, state, started) VALUES (?, ?, ?, ?, 'active', ?) "
                          "ON CONFLICT(id) DO UPDATE SET state = 'active', started = excluded.started",
                          (job_id, name, json.dumps(spec), now, now)))
            stmts.append(("UPDATE jobs SET state = 'aborted', ended = ? WHERE state = 'active' AND id != ?",
                          (now, job_id)))
        if change.job_state:
            assert change.job_state in JOB_STATES, change.job_state
            stmts.append(("UPDATE jobs SET state = ?, ended = ? WHERE id = ?",
                          (change.job_state, now if change.job_state in ENDED else None, a.job)))
        if change.forget_starts_after is not None:
            stmts.append(("DELETE FROM step_starts WHERE job = ? AND step_index > ?",
                          (a.job, change.forget_starts_after)))
        stmts.append(("INSERT INTO current (id, state, job, step_index, mode, reason, updated) VALUES (1, ?, ?, ?, ?, "
                      "?, ?) ON CONFLICT(id) DO UPDATE SET state=excluded.state, job=excluded.job, "
                      "step_index=excluded.step_index, "
                      "mode=excluded.mode, reason=excluded.reason, updated=excluded.updated",
                      (a.state, a.job, a.step_index, a.mode, a.reason, now)))
        stmts.append(("INSERT INTO transitions (stamp, job, source, trigger, target, step_index, reason, user) "
                      "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                      (now, a.job, change.source, change.trigger, a.state, a.step_index, a.reason, change.user)))
        stmts.extend(change.extra)
        self._tx(stmts)

    def record_start(self, job: str, step_index: int, q: list[float]) -> None:
        """The start pose of a step, the first time it starts (a resumed step keeps its first one)."""
        self._tx([("INSERT OR IGNORE INTO step_starts (job, step_index, q, stamp) VALUES (?, ?, ?, ?)",
                   (job, step_index, json.dumps(q), time.time()))])

    def save_panel(self, job: str, panel_index: int, record: dict[str, Any]) -> None:
        self._tx([panel_statement(job, panel_index, record)])

    def create_job(self, job_id: str, name: str, spec: dict[str, Any], records: list[dict[str, Any]], order: str = "",
                   user: str = "") -> None:
        """A job that has not started, with its panels' empty records."""
        self._tx([("INSERT INTO jobs (id, name, spec, created, state, order_ref, created_by) "
                   "VALUES (?, ?, ?, ?, 'created', ?, ?)", (job_id, name, json.dumps(spec), time.time(), order, user)),
                  *(panel_statement(job_id, i, r) for i, r in enumerate(records))])

    def cancel_job(self, job_id: str) -> bool:
        """Cancel a job that has not started; False if it is not in 'created'."""
        with self.lock:
            cur = self.db.execute("UPDATE jobs SET state = 'cancelled', ended = ? WHERE id = ? AND state = 'created'",
                                  (time.time(), job_id))
            return cur.rowcount == 1

    # ---- reads ----------------------------------------------------------------------------------

    def _one(self, sql: str, args: tuple[Any, ...]) -> tuple[Any, ...] | None:
        with self.lock:
            row: tuple[Any, ...] | None = self.db.execute(sql, args).fetchone()
            return row

    def snapshot(self) -> Snapshot | None:
        row = self._one("SELECT state, job, step_index, mode, reason FROM current WHERE id = 1", ())
        return None if row is None else Snapshot(*row)

    def job(self, job_id: str) -> tuple[str, dict[str, Any]] | None:
        row = self._one("SELECT name, spec FROM jobs WHERE id = ?", (job_id,))
        return None if row is None else (row[0], json.loads(row[1]))

    def job_row(self, job_id: str) -> JobRow | None:
        with self.lock:
            row = self.db.execute(JOB_SELECT + " WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else JobRow.of(row)

    def jobs(self, limit: int = 100, state: str = "") -> list[JobRow]:
        """The jobs, newest first (``state``: only those in it)."""
        where, args = (" WHERE state = ?", (state,)) if state else ("", ())
        with self.lock:
            rows = self.db.execute(JOB_SELECT + where + " ORDER BY created DESC, rowid DESC LIMIT ?",
                                   (*args, limit)).fetchall()
        return [JobRow.of(r) for r in rows]

    def panels(self, job: str) -> dict[int, dict[str, Any]]:
        with self.lock:
            rows = self.db.execute("SELECT panel_index, record FROM panels WHERE job = ?", (job,)).fetchall()
        return {int(i): dict(json.loads(r)) for i, r in rows}

    def start_pose(self, job: str, step_index: int) -> list[float] | None:
        row = self._one("SELECT q FROM step_starts WHERE job = ? AND step_index = ?", (job, step_index))
        return None if row is None else list(json.loads(row[0]))

    def panel(self, job: str, panel_index: int) -> dict[str, Any] | None:
        row = self._one("SELECT record FROM panels WHERE job = ? AND panel_index = ?", (job, panel_index))
        return None if row is None else dict(json.loads(row[0]))

    def transitions(self, job: str | None = None) -> list[dict[str, Any]]:
        sql = "SELECT seq, stamp, job, source, trigger, target, step_index, reason, user FROM transitions"
        with self.lock:
            rows = (self.db.execute(sql + " WHERE job = ? ORDER BY seq", (job,)) if job is not None
                    else self.db.execute(sql + " ORDER BY seq")).fetchall()
        names = ("seq", "stamp", "job", "source", "trigger", "target", "step_index", "reason", "user")
        return [dict(zip(names, r, strict=True)) for r in rows]


JOB_SELECT = "SELECT id, name, spec, created, state, order_ref, created_by, started, ended FROM jobs"


@dataclass(frozen=True)
class JobRow:
    id: str
    name: str
    spec: dict[str, Any]
    created: float
    state: str
    order: str
    created_by: str
    started: float | None
    ended: float | None

    @classmethod
    def of(cls, row: tuple[Any, ...]) -> JobRow:
        return cls(row[0], row[1], json.loads(row[2]), *row[3:])


def panel_statement(job: str, panel_index: int, record: dict[str, Any]) -> tuple[str, tuple[Any, ...]]:
    return ("INSERT INTO panels (job, panel_index, record) VALUES (?, ?, ?) "
            "ON CONFLICT(job, panel_index) DO UPDATE SET record=excluded.record",
            (job, panel_index, json.dumps(record)))


def as_dict(s: Snapshot) -> dict[str, Any]:
    return asdict(s)
