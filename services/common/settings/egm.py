"""The EGM gateway's settings (services/egm_gateway): the sensor side of EGM and how it reaches the controller."""

from __future__ import annotations

from typing import Annotated

import msgspec

from services.common.settings.base import RealtimeConfig, Section


class EgmConfig(Section):
    """The EGM sensor side (egm_gateway) and how it reaches the controller."""

    bind_host: str = "127.0.0.1"  # where the gateway listens for EgmRobot
    port: int = 6510
    controller_host: str = "127.0.0.1"  # only packets from this address are accepted
    # packet k is answered with motion's command computed from state k - pipeline, waited for at most
    # answer_deadline_s: with 1 motion has a whole cycle and the deadline (6 ms) for a command, and the
    # controller gets its answer at once; 0 answers with the command of the packet's own state (2 ms)
    pipeline: Annotated[int, msgspec.Meta(ge=0, le=1)] = 1
    answer_deadline_s: float = 0.002  # wait this long for motion's command to packet k (see pipeline)
    watchdog_cycles: int = 8  # a command older than this many cycles (32 ms) is not used
    # a late answer with nothing newer goes on along the last command at its speed (motion's own next target had it
    # kept its speed) for at most this many cycles in a row, then the stream stands still there; 0: stand at once
    coast_cycles: Annotated[int, msgspec.Meta(ge=0, le=4)] = 2
    # a command may lead the measured position by what the servo's lag and four cycles cover at full speed: the
    # controller's servo follows 10-20 ms behind (ABB), 40 ms on a slow one, and a controller that misses ticks (the
    # simulator on a loaded machine) falls further behind; a jump is the speed check's to refuse
    servo_lag_max_s: Annotated[float, msgspec.Meta(gt=0.0, le=0.2)] = 0.06
    decimate: Annotated[int, msgspec.Meta(ge=1)] = 5  # every 5th state (50 Hz) on robot/state/decimated
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(fifo_priority=80))
    velocity_margin: float = 1.05  # commanded joint speed may exceed the speed limit by this factor
    acceleration_margin: float = 2.0  # commanded joint acceleration may exceed its limit by this factor
    io_timeout_s: float = 1.0  # deadline of each RWS request
    poll_period_s: float = 1.0  # controller state polled over RWS this often
    session_timeout_s: float = 0.5  # no packet for this long: the EGM session is over
    rws_url: str = "http://127.0.0.1:8880"
    rws_user_env: str = "CELL_RWS_USER"  # names of the variables holding the credentials
    rws_password_env: str = "CELL_RWS_PASSWORD"
