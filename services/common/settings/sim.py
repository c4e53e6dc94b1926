"""The simulated cell's settings (services/sim_robot)."""

from __future__ import annotations

from typing import Literal

import msgspec

from services.common.settings.base import RealtimeConfig, Section


class CalibrationError(Section):
    """How far each true camera is from the model vision is told (1 σ, seeded)."""

    focal_rel: float = 0.001  # relative error of fx, fy
    principal_px: float = 1.0  # error of cx, cy [px]
    position_m: float = 0.0005  # extrinsic position error [m]
    rotation_deg: float = 0.02  # extrinsic rotation error [deg]


class SimConfig(Section):
    """The simulated cell."""

    mode: Literal["realtime", "lockstep"] = "realtime"
    seed: int = 0
    # The three wires' far ends: empty (the default) takes the cell's own end, so each wire is described once, where
    # the cell meets it (egm.bind_host and egm.port, egm.rws_url, ft.rdt_address); set them where the two ends'
    # hosts differ (containers).
    egm_remote: str = ""  # where the simulated controller sends EgmRobot
    egm_bind: str = "127.0.0.1:0"  # its own UDP socket (0: any free port)
    rws_bind: str = ""  # RWS (HTTP, digest auth) for I/O and controller state
    rws_user: str = "Default User"  # the simulated controller's own account (not a secret)
    rws_password: str = "robotics"
    rdt_bind: str = ""  # ATI Net F/T RDT (UDP)
    # nice, not FIFO: its physics beside the loop's real-time threads put 2 cores past the kernel's RT budget
    # (sched_rt_runtime_us), which then throttled every FIFO thread for tens of ms (control steps of 40-55 ms)
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(policy="nice", fifo_priority=60))
    # the Net F/T box's RDT output rate: twice the robot's, and half the CPU of 1 kHz on 2 cores
    rdt_rate_hz: float = 500.0
    ft_noise_force: float = 0.3  # [N] 1 σ per sample
    ft_noise_torque: float = 0.02  # [N m] 1 σ per sample
    ft_bias_force: float = 5.0  # [N] largest bias per axis (seeded)
    ft_bias_torque: float = 0.5  # [N m]
    lockstep_timeout_s: float = 0.5  # lock-step: longest wait for an answer
    comm_timeout_s: float = 2.0  # no answer for this long ends the EGM session
    servo_bandwidth_hz: float = 12.0  # per-joint position-loop bandwidth of the servo model
    truth_rate_hz: float = 100.0
    initial_joints_deg: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 90.0, 0.0])
    feed: list[str] = msgspec.field(default_factory=lambda: ["tip", "mid"])  # panel types fed, in order
    feed_offset_m: float = 0.05  # a fed panel lies within ± this of the nest's centre
    feed_yaw_deg: float = 5.0
    nest_error_m: float = 0.002  # true nests are off their nominal pose by up to this (seeded)
    nest_error_deg: float = 0.1
    cameras: bool = True  # render and publish camera frames
    calibration_error: CalibrationError = msgspec.field(default_factory=CalibrationError)
    gui: bool = False
