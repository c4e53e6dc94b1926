"""The audit log: one JSON line per command, appended, never rewritten (who, what, when, outcome).

Shared by the services that take commands from people and plant systems (the api, opcua): one format, one
reader for ``GET /api/v1/audit``."""

from __future__ import annotations

import contextlib
import datetime
import json
import logging
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

log = logging.getLogger("audit")
ROLES = ("viewer", "operator", "admin")  # each role may do what the ones before it may
Role = Literal["viewer", "operator", "admin"]


@dataclass(frozen=True)
class User:
    """Who commands: a bearer token's or an OPC UA session's user, with its role."""

    name: str
    role: Role


class Entry:
    """One command being audited; set ``outcome`` before the ``with`` block ends."""

    def __init__(self) -> None:
        self.outcome = "done"


class AuditLog:
    """Appends ``{"time", "user", "role", "action", "request", "outcome"}`` lines to ``path``."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()
        self.written = 0

    def write(self, user: User, action: str, request: dict[str, Any], outcome: str) -> None:
        line = {
            "time": datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds"),
            "user": user.name,
            "role": user.role,
            "action": action,
            "request": request,
            "outcome": outcome,
        }
        text = json.dumps(line, separators=(",", ":"), default=str) + "\n"
        with self._lock:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                with self.path.open("a", encoding="utf-8") as f:  # opened per line: a rotated file is picked up
                    f.write(text)
                self.written += 1
            except OSError as exc:
                log.error("could not append to the audit log %s: %s (entry: %s)", self.path, exc, text.strip())

    @contextlib.contextmanager
    def entry(self, user: User, action: str, request: dict[str, Any]) -> Iterator[Entry]:
        """Audit the block: its ``outcome``, or the error that ended it."""
        entry = Entry()
        try:
            yield entry
        except Exception as exc:
            self.write(user, action, request, f"error: {type(exc).__name__}: {exc}")
            raise
        self.write(user, action, request, entry.outcome)

    def tail(self, limit: int) -> list[dict[str, Any]]:
        """The last ``limit`` entries, oldest first."""
        with self._lock:
            try:
                lines = self.path.read_text(encoding="utf-8").splitlines()
            except FileNotFoundError:
                return []
        out = []
        for line in lines[-limit:]:
            with contextlib.suppress(json.JSONDecodeError):
                out.append(json.loads(line))
        return out
