"""Configuration: defaults, then the cell file, then the environment; validated at start.

- Defaults are the struct defaults below.
- The cell file is TOML: ``config/cell.toml``, or the file named by ``CELL_FILE``.
- Environment overrides are ``CELL__<SECTION>__<KEY>=value`` (case-insensitive, ``__`` between
  levels); a value is read as JSON when it parses (numbers, booleans, lists), else as a string.
  Example: ``CELL__EGM__PORT=6511``, ``CELL__BUS__CONNECT='["tcp/10.0.0.2:7447"]'``.

Any unknown key, wrong type or out-of-range value fails with a :class:`ConfigError` naming
the key and where it came from.
"""

from __future__ import annotations

import json
import os
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal
from urllib.parse import urlsplit

import msgspec

from services.common.cell import CONFIG_DIR, Cell, CellDescription
from services.common.settings.api import ApiConfig
from services.common.settings.base import Credential, RealtimeConfig, Section
from services.common.settings.egm import EgmConfig
from services.common.settings.ft import FtConfig
from services.common.settings.motion import MotionConfig
from services.common.settings.opcua import OpcuaConfig
from services.common.settings.process import ProcessConfig
from services.common.settings.sim import CalibrationError, SimConfig
from services.common.settings.vision import VisionConfig
from services.common.settings.viz import VizConfig

# each service's section is a module of its own (services/common/settings/); the shared ones and the loader are here
__all__ = ["ApiConfig", "BusConfig", "CalibrationError", "CellConfig", "ConfigError", "Credential", "EgmConfig",
           "FtConfig", "LogConfig", "MotionConfig", "OpcuaConfig", "ProcessConfig", "RealtimeConfig", "Section",
           "SimConfig", "VisionConfig", "VizConfig", "load"]

ENV_PREFIX = "CELL__"
DEFAULT_CELL_FILE = CONFIG_DIR / "cell.toml"


class ConfigError(ValueError):
    """The configuration is invalid; the message names the key and its source."""


class BusConfig(Section):
    """The Zenoh session every service opens."""

    # The sessions that join as peers (direct links between them, listening on ``listen``): the services of the
    # 4 ms loop, and the two ends of the camera frames (vision, the simulator's camera process: the router does not
    # carry 5-20 MB frames reliably). Every other session (the process, the api, the simulator's tick loop, the
    # launcher, tools, benches) is a client of the router, whose joining and leaving is the router's business: a
    # peer leaving makes every peer re-route, long enough to trip the gateway's watchdog (docs/design.md, "Bus").
    peers: list[str] = msgspec.field(default_factory=lambda: ["egm_gateway", "motion", "ft", "vision", "sim_cameras"])
    listen: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:0"])
    connect: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    router_listen: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    multicast_scouting: bool = False
    connect_retry_ms: int = 50  # first retry period towards a missing peer/router [ms]
    connect_retry_max_ms: int = 250
    # Zenoh's TLS with mutual authentication and its access control by certificate (services/common/bus_security.py):
    # the directory of ``cell certs``; every endpoint is then tls/. Empty: plaintext (the local cell, on loopback).
    tls_dir: str = ""

    def for_child(self) -> BusConfig:
        """The bus of a session a service's child process opens (the simulator's cameras): ``listen`` on the same
        hosts, any free port. A fixed port is the container's one (compose's ``tcp/0.0.0.0:7448``): a second session
        in the same container taking it fails with 'Address already in use', and its process dies."""
        return msgspec.structs.replace(self, listen=[_ANY_PORT.sub(":0", e) for e in self.listen])


_ANY_PORT = re.compile(r":\d+(?=[?#]|$)")  # an endpoint's port: tcp/host:7448, tcp/[::]:7448#iface=eth0


class LogConfig(Section):
    level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = "INFO"
    json: bool = False


class CellConfig(Section):
    """The whole configuration of one cell."""

    cell_id: str = "cell1"
    bus: BusConfig = msgspec.field(default_factory=BusConfig)
    log: LogConfig = msgspec.field(default_factory=LogConfig)
    egm: EgmConfig = msgspec.field(default_factory=EgmConfig)
    sim: SimConfig = msgspec.field(default_factory=SimConfig)
    motion: MotionConfig = msgspec.field(default_factory=MotionConfig)
    process: ProcessConfig = msgspec.field(default_factory=ProcessConfig)
    api: ApiConfig = msgspec.field(default_factory=ApiConfig)
    opcua: OpcuaConfig = msgspec.field(default_factory=OpcuaConfig)
    viz: VizConfig = msgspec.field(default_factory=VizConfig)
    vision: VisionConfig = msgspec.field(default_factory=VisionConfig)
    ft: FtConfig = msgspec.field(default_factory=FtConfig)
    description: CellDescription = msgspec.field(default_factory=CellDescription)

    def __post_init__(self) -> None:
        sim = self.sim
        if not sim.egm_remote:
            host = self.egm.bind_host if self.egm.bind_host not in ("", "0.0.0.0", "::") else "127.0.0.1"
            sim.egm_remote = f"{host}:{self.egm.port}"
        if not sim.rws_bind:
            url = urlsplit(self.egm.rws_url)
            if url.hostname is None:
                raise ValueError(f"egm.rws_url {self.egm.rws_url!r} names no host")
            sim.rws_bind = f"{url.hostname}:{url.port or 80}"
        if not sim.rdt_bind:
            sim.rdt_bind = self.ft.rdt_address

    def cell(self) -> Cell:
        return Cell(self.description)


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _env_layer(environ: Mapping[str, str]) -> dict[str, Any]:
    layer: dict[str, Any] = {}
    for name, raw in environ.items():
        if not name.upper().startswith(ENV_PREFIX):
            continue
        path = [p.lower() for p in name[len(ENV_PREFIX):].split("__")]
        if not all(path):
            raise ConfigError(f"environment variable {name}: empty key part")
        try:
            value: Any = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        node = layer
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"environment variable {name}: {part} is both a value and a section")
        node[path[-1]] = value
    return layer


def load(path: str | Path | None = None, environ: Mapping[str, str] | None = None) -> CellConfig:
    """Load and validate the configuration (defaults → cell file → environment)."""
    environ = os.environ if environ is None else environ
    if path is None:
        path = environ.get("CELL_FILE") or DEFAULT_CELL_FILE
    path = Path(path)
    try:
        file_layer = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"cell file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"cell file {path}: {exc}") from None
    try:
        msgspec.convert(file_layer, CellConfig)
    except msgspec.ValidationError as exc:
        raise ConfigError(f"cell file {path}: {_explain(exc)}") from None
    env_layer = _env_layer(environ)
    try:
        return msgspec.convert(_merge(file_layer, env_layer), CellConfig)
    except (msgspec.ValidationError, ValueError) as exc:
        names = ", ".join(sorted(k for k in environ if k.upper().startswith(ENV_PREFIX)))
        raise ConfigError(f"environment ({names}): {_explain(exc)}") from None


def _explain(exc: Exception) -> str:
    """msgspec says '... - at `$.egm.port`'; say it as the dotted key."""
    text = str(exc)
    return text.replace("`$.", "key `").replace("`$`", "the top level")
