"""The viz service's settings (services/viz)."""

from __future__ import annotations

from services.common.settings.base import Section


class VizConfig(Section):
    """The viz service: the Foxglove WebSocket server (read-only: it takes nothing from its clients)."""

    host: str = "127.0.0.1"  # Foxglove's protocol has no authentication: loopback unless the network is the cell's
    port: int = 8765  # Foxglove's usual port
    tf_hz: float = 30.0  # the links' transforms and joint states at most this often
    wrench_hz: float = 30.0  # the wrench (plot and arrow) at most this often

    def __post_init__(self) -> None:
        if not 0.0 < self.tf_hz <= 250.0 or not 0.0 < self.wrench_hz <= 500.0:
            raise ValueError(f"viz rates must be positive and at most the streams' (got tf {self.tf_hz}, "
                             f"wrench {self.wrench_hz} Hz)")
