"""The api's settings (services/api)."""

from __future__ import annotations

from typing import Literal

import msgspec

from services.common.settings.base import Credential, Section


class ApiConfig(Section):
    """The api service: where it listens, who may use it, where it keeps its audit log and recordings."""

    host: str = "127.0.0.1"
    port: int = 8080
    ws_rate_hz: float = 20.0  # joint state decimation for WebSocket clients
    # "dev": no token needed, every request is admin (logged loudly); "tokens": bearer tokens only;
    # "auto": dev when listening on loopback with no tokens configured, else tokens
    auth: Literal["auto", "tokens", "dev"] = "auto"
    tokens: list[Credential] = msgspec.field(default_factory=list)  # bearer tokens
    audit_log: str = "var/api/audit.jsonl"  # append-only JSON lines: who commanded what, when
    recordings_dir: str = "var/recordings"  # one MCAP file per job
    record: bool = True  # record every job
