"""The force/torque service's settings (services/ft): the Net F/T box, compensation, identification, compliance."""

from __future__ import annotations

import msgspec

from services.common.settings.base import RealtimeConfig, Section


class FtConfig(Section):
    """The F/T service: where the Net F/T box is and how its counts read (its own section, owned by ft)."""

    rdt_address: str = "127.0.0.1:49152"  # the Net F/T box's RDT UDP endpoint (host:port)
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(fifo_priority=50))
    counts_per_force: float = 1_000_000.0  # the box's calibration: counts per N
    counts_per_torque: float = 1_000_000.0  # counts per N m
    sample_timeout_s: float = 0.02  # no sample for this long: the sensor is reported stale
    data_dir: str = "var/ft"  # identified loads (one JSON per payload)
    restart_after_s: float = 0.1  # no RDT record for this long: the stream is requested again
    # ft/wrench (tool) at most this often, the peak kept (guard, compliance: every sample)
    publish_rate_hz: float = 250.0
    diagnostic_rate_hz: float = 25.0  # ft/wrench/raw and ft/wrench/sensor (diagnostics), the latest sample
    batch_period_s: float = 0.004  # samples taken in as one batch at most this often (0: each as it comes) [s]
    payload: str = "gripper"  # load compensated from the start (a saved identification; else the nominal gripper)
    # identification: static joint poses [deg] turning gravity through the sensor frame, and their speed
    identify_poses_deg: list[list[float]] = msgspec.field(default_factory=lambda: [
        [0.0, 0.0, 0.0, 0.0, 90.0, 0.0], [0.0, 0.0, 0.0, 0.0, 45.0, 0.0], [0.0, 0.0, 0.0, 90.0, 45.0, 0.0],
        [0.0, 0.0, 0.0, -90.0, 45.0, 0.0], [0.0, 0.0, 0.0, 0.0, 110.0, 45.0], [0.0, 0.0, 0.0, 60.0, 30.0, -90.0]])
    identify_speed_scale: float = 0.3
    tare_s: float = 0.2  # a tare averages this long [s, robot time]
    history_s: float = 5.0  # raw samples kept for averaging [s]
    mode_window_s: float = 4.0  # vibration mode: analysis window [s, robot time]
    mode_period_s: float = 1.0  # one analysis this often
    mode_min_amplitude: float = 0.2  # [N m] weaker oscillations are not reported
    mode_min_confidence: float = 0.5
    compliance_settle_s: float = 0.3  # within 5 % of the set point this long counts as settled
    compliance_filter_hz: float = 8.0  # low-pass of the measured push the admittance law sees [Hz]
    compliance_max_acceleration: float = 0.5  # the law's commanded speed changes at most this fast [m/s²]
