"""The API's one Settings: what it takes from the cell configuration plus its own fixed choices."""

from __future__ import annotations

import ipaddress
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from services.common import logs
from services.common.audit import ROLES, Role, User
from services.common.cell import CONFIG_DIR
from services.common.config import CellConfig, ConfigError

API_V1 = "/api/v1"
EXPECTED_SERVICES = ("egm_gateway", "motion", "vision", "ft", "process", "api", "opcua", "viz", "sim_robot")
MAX_WS_RATE_HZ = 50.0
REPO = CONFIG_DIR.parent
__all__ = ["ROLES", "Role", "User", "Settings", "API_V1", "EXPECTED_SERVICES"]


@dataclass(frozen=True, kw_only=True)
class Settings:
    """Everything the app and the link need, built once from the :class:`CellConfig`."""

    cell_id: str
    host: str = "127.0.0.1"
    port: int = 8080
    ws_rate_hz: float = 20.0  # joint state and wrench to WebSocket clients [Hz], at most MAX_WS_RATE_HZ
    ws_queue: int = 64  # messages buffered per WebSocket client before dropping the oldest
    events_kept: int = 200  # process events remembered for GET /process/events
    command_timeout_s: float = 2.0  # deadline of a process command query [s]
    query_timeout_s: float = 2.0  # deadline of a query to motion, ft or vision [s]
    plan_timeout_s: float = 30.0  # deadline of a path planning query [s]
    snapshot_timeout_s: float = 5.0  # deadline of a camera trigger query [s]
    health_stale_s: float = 3.0  # a health message older than this makes its service not ok [s]
    expected_services: tuple[str, ...] = field(default=EXPECTED_SERVICES)
    dev_mode: bool = False  # no token needed: every request is the admin "dev" (never outside a development machine)
    tokens: Mapping[str, User] = field(default_factory=dict)  # bearer token -> its user
    audit_log: Path = REPO / "var/api/audit.jsonl"
    recordings_dir: Path = REPO / "var/recordings"
    record: bool = True
    record_joints_hz: float = 50.0  # joint state decimation in recordings [Hz]
    record_wrench_hz: float = 100.0  # wrench decimation in recordings [Hz]
    record_images_hz: float = 1.0  # camera previews (vision's small JPEGs) per camera in recordings [Hz]
    record_queue: int = 4096  # messages waiting for the recording writer before new ones are dropped
    waypoints_max: int = 64  # waypoints kept for the planner

    def __post_init__(self) -> None:
        if not 0.0 < self.ws_rate_hz <= MAX_WS_RATE_HZ:
            raise ValueError(f"api.ws_rate_hz must be in (0, {MAX_WS_RATE_HZ}] Hz, got {self.ws_rate_hz}")
        if self.ws_queue < 1 or self.events_kept < 1:
            raise ValueError("ws_queue and events_kept must be >= 1")

    @classmethod
    def from_config(cls, config: CellConfig, environ: Mapping[str, str] | None = None) -> Settings:
        """Settings of ``config``; tokens are read from the environment variables the config names.

        Fails with a :class:`ConfigError` naming the key when a token's variable is unset or empty,
        two users share a token, or ``api.auth`` is "tokens" (or "auto" off loopback) with no token.
        """
        environ = os.environ if environ is None else environ
        api = config.api
        tokens: dict[str, User] = {}
        for i, spec in enumerate(api.tokens):
            secret = environ.get(spec.env, "")
            if not secret:
                raise ConfigError(f"key `api.tokens[{i}].env`: environment variable {spec.env} (token of {spec.user}) "
                                  "is not set")
            if secret in tokens:
                raise ConfigError(f"key `api.tokens[{i}]`: {spec.user} has the same token as {tokens[secret].name}")
            tokens[secret] = User(spec.user, spec.role)
        logs.secret(*tokens)  # never in a log line, whichever logger writes it
        if api.auth == "dev":
            dev = True
        elif api.auth == "tokens":
            dev = False
        else:
            dev = not tokens and _loopback(api.host)
        if not dev and not tokens:
            raise ConfigError(
                "key `api.tokens`: no API token configured, and api.auth is "
                + ("'tokens'" if api.auth == "tokens" else f"'auto' with api.host {api.host} not on loopback")
                + "; configure tokens (api.tokens: user, role, env) or set api.auth = 'dev' on a development machine"
            )
        return cls(
            cell_id=config.cell_id,
            host=api.host,
            port=api.port,
            ws_rate_hz=api.ws_rate_hz,
            dev_mode=dev,
            tokens=tokens,
            audit_log=_path(api.audit_log),
            recordings_dir=_path(api.recordings_dir),
            record=api.record,
        )

    @property
    def ws_period_s(self) -> float:
        """Shortest interval between two joint states sent to a WebSocket client [s]."""
        return 1.0 / self.ws_rate_hz


def _path(value: str) -> Path:
    p = Path(value)
    return p if p.is_absolute() else REPO / p


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
