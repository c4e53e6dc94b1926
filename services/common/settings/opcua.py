"""The OPC UA server's settings (services/opcua)."""

from __future__ import annotations

from typing import Literal

import msgspec

from services.common.settings.base import Credential, Section


class OpcuaConfig(Section):
    """The opcua service: the cell's PackML object (OPC 30050) for the plant's MES and SCADA."""

    host: str = "127.0.0.1"
    port: int = 4840  # OPC UA's registered port
    endpoint_path: str = "/panel-cell"  # opc.tcp://host:port/panel-cell
    # "dev": anonymous sessions and the None policy too (logged loudly); "users": user name and password over
    # Basic256Sha256 only; "auto": dev when listening on loopback with no users configured, else users
    auth: Literal["auto", "users", "dev"] = "auto"
    users: list[Credential] = msgspec.field(default_factory=list)  # passwords
    data_dir: str = "var/opcua"  # the server's certificate (pki/) and its audit log
    publish_hz: float = 10.0  # the PackML variables change at most this often

    def __post_init__(self) -> None:
        if not 0.0 < self.publish_hz <= 10.0:
            raise ValueError(f"opcua.publish_hz must be in (0, 10] Hz, got {self.publish_hz}")
        if not self.endpoint_path.startswith("/"):
            raise ValueError(f"opcua.endpoint_path must start with '/', got {self.endpoint_path!r}")
