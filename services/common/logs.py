"""Structured logs: one line per record, ``time level service logger message key=value...``."""

from __future__ import annotations

import faulthandler
import json
import logging
import re
import sys
import threading
import time

# Secrets never reach a log, whichever logger writes them (ours, uvicorn's handshake lines, a library's): the
# formatter masks credentials in URLs and headers by their form, and every value registered with :func:`secret`.
_FORMS = [
    (re.compile(r"([?&](?:token|ticket|access_token|password|passwd|secret)=)[^&\s\"'#]+", re.IGNORECASE), r"\1***"),
    (re.compile(r"\b(Bearer|Basic|Digest)\s+[A-Za-z0-9._~+/=-]+", re.IGNORECASE), r"\1 ***"),
    (re.compile(r"(://[^/\s:@]+:)[^/\s@]+@"), r"\1***@"),  # user:password@host
]
_SECRETS: set[str] = set()
_SECRETS_LOCK = threading.Lock()
_SECRET_MIN = 4  # shorter values are not masked (they would mask ordinary words)


def secret(*values: str | None) -> None:
    """Register values (tokens, passwords) that must never appear in a log line of this process."""
    with _SECRETS_LOCK:
        _SECRETS.update(v for v in values if v and len(v) >= _SECRET_MIN)


def redact(text: str) -> str:
    """``text`` with every credential form and registered secret masked as ``***``."""
    for pattern, repl in _FORMS:
        text = pattern.sub(repl, text)
    for value in sorted(_SECRETS, key=len, reverse=True):  # the longest first: one secret may contain another
        if value in text:
            text = text.replace(value, "***")
    return text


class _Text(logging.Formatter):
    def __init__(self, service: str) -> None:
        super().__init__()
        self.service = service

    def format(self, record: logging.LogRecord) -> str:
        ts = time.strftime("%H:%M:%S", time.localtime(record.created)) + f".{int(record.msecs):03d}"
        who = self.service if record.name in (self.service, "root") else f"{self.service} {record.name}"
        line = f"{ts} {record.levelname:<7} {who}: {record.getMessage()}"
        extra = getattr(record, "fields", None)
        if extra:
            line += " " + " ".join(f"{k}={v}" for k, v in extra.items())
        if record.exc_info:
            line += "\n" + self.formatException(record.exc_info)
        return redact(line)


class _Json(_Text):
    def format(self, record: logging.LogRecord) -> str:
        doc = {
            "t": record.created,
            "level": record.levelname,
            "service": self.service,
            "logger": record.name,
            "msg": record.getMessage(),
            **(getattr(record, "fields", None) or {}),
        }
        if record.exc_info:
            doc["exc"] = self.formatException(record.exc_info)
        return redact(json.dumps(doc, default=str))


def setup(service: str, level: str = "INFO", as_json: bool = False) -> None:
    """Send every log record of the process to stderr in the cell's format; a crash in native code (a segfault)
    leaves every thread's Python stack there too, not only an exit code."""
    faulthandler.enable()
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Json(service) if as_json else _Text(service))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level)
    for noisy in ("zenoh", "uvicorn.access"):
        logging.getLogger(noisy).setLevel(max(logging.WARNING, root.level))


def fields(**kv: object) -> dict[str, dict[str, object]]:
    """``log.info("moved", extra=fields(goal=g, t=1.2))`` appends ``goal=... t=...``."""
    return {"fields": kv}
