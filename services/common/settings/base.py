"""What every section of the configuration is built on (strict: an unknown key fails; keyword-only), and the
parts several services' settings share."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import msgspec

from services.common.cell import CONFIG_DIR


class Section(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    def path(self, name: str) -> Path:
        """A file or directory setting as a path (relative ones are relative to the repository)."""
        p = Path(getattr(self, name))
        return p if p.is_absolute() else CONFIG_DIR.parent / p


class Credential(Section):
    """One user of the api or the OPC UA server; the secret (token, password) is read from the environment variable
    ``env``, never from a file."""

    user: str
    role: Literal["viewer", "operator", "admin"]
    env: str  # name of the environment variable holding the secret


class RealtimeConfig(Section):
    """How a service that carries the 4 ms loop schedules its threads (``services/common/realtime.py``)."""

    policy: Literal["fifo", "nice", "off"] = "fifo"  # fifo falls back to nice where the host refuses it
    fifo_priority: Annotated[int, msgspec.Meta(ge=1, le=98)] = 80
    nice: Annotated[int, msgspec.Meta(ge=-20, le=19)] = -10
    cpus: list[int] = []  # pin the process to these CPUs (isolated cores on a real cell); empty: any
