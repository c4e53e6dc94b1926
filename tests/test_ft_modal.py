"""ft's vibration-mode identification (matrix pencil) on synthetic signals and on the simulator's panel model."""

from __future__ import annotations

import numpy as np
import pytest

import schemas
from services.common import config
from services.ft.modal import ModeTracker, estimate_mode, matrix_pencil
from services.sim_robot.physics import ContactModel, Panel, VacuumParams

DT = 0.004


def test_pencil_finds_the_poles_of_a_noise_free_sum() -> None:
    """Two damped cosines: the pencil's four poles are theirs (conjugate pairs) to 1e-8."""
    k = np.arange(300)
    z1, z2 = 0.99 * np.exp(1j * 0.3), 0.95 * np.exp(1j * 1.1)
    y = (2 * z1**k).real + (0.5 * z2**k).real
    poles = matrix_pencil(y, 4)
    for z in (z1, z1.conjugate(), z2, z2.conjugate()):
        assert np.min(np.abs(poles - z)) < 1e-8


def test_damped_sinusoid_with_trend_and_noise() -> None:
    """A 3.1 Hz, ζ = 0.03 oscillation on a linear drift with white noise: frequency within 1 %, damping within 20 %."""
    rng = np.random.default_rng(4)
    t = np.arange(0, 4, 0.001)
    w = 2 * np.pi * 3.1
    y = 2.0 * np.exp(-0.03 * w * t) * np.cos(w * np.sqrt(1 - 0.03**2) * t + 0.4) + 0.5 * t \
        + 0.05 * rng.standard_normal(t.size)
    fit = estimate_mode(t, y)
    assert fit is not None
    assert fit.frequency_hz == pytest.approx(3.1 * np.sqrt(1 - 0.03**2), rel=0.01)
    assert fit.damping == pytest.approx(0.03, rel=0.2)
    assert fit.amplitude == pytest.approx(2.0, rel=0.1) and fit.confidence > 0.8


def test_noise_alone_is_not_a_mode() -> None:
    """The sensor's noise alone (0.02 N m per axis) gives no reported mode: below the amplitude floor."""
    rng = np.random.default_rng(9)
    tracker = ModeTracker()
    fits = [tracker.add(k * DT, 0.02 * rng.standard_normal(3)) for k in range(2500)]
    assert all(f is None for f in fits) and tracker.fits >= 5


def test_finds_the_simulated_panel_mode_within_5_percent() -> None:
    """The torque the simulator's held panel puts on the sensor after a jerky lift (sensor noise added, several
    samples per robot tick) gives the configured 2.23 Hz within 5 % and ζ 0.02 within 25 %."""
    cfg = config.load(environ={})
    d = cfg.description
    nests = {n.name: n.T_world_nest.matrix() for n in d.nests}
    model = ContactModel(d, nests, VacuumParams())
    spec = d.panels[0]
    T_panel = nests["pickup"].copy()
    T_panel[2, 3] += spec.thickness / 2
    model.add_panel(Panel("p1", spec, T_panel, on="pickup"))
    T = T_panel @ spec.T_panel_grasp.matrix()
    T[:3, 3] += T[:3, 2] * 0.004
    for _ in range(250):
        model.step(T, True, DT)
    assert model.held is not None
    noise = np.random.default_rng(5)
    tracker = ModeTracker()
    fits = []
    for k in range(2500):
        if k < 12:
            T = T.copy()
            T[2, 3] += 0.004
        model.step(T, True, DT)
        for _ in range(4):  # the sensor samples at 1 kHz, the world moves at 250 Hz
            fit = tracker.add(k * DT, model.wrench_in_sensor(T)[3:] + noise.normal(0.0, 0.02, 3))
            if fit is not None:
                fits.append(fit)
    assert fits, "no mode reported"
    for fit in fits:
        assert fit.frequency_hz == pytest.approx(spec.mode_hz, rel=0.05)
        assert fit.damping == pytest.approx(spec.mode_damping, rel=0.25)


def test_the_service_fits_only_a_still_robot_not_pressing() -> None:
    """The core feeds its tracker only while the robot is still and no compliance presses: a swing seen while the
    robot moves (or while the gripper pushes on something) is the motion's or the contact's own dynamics."""
    from services.ft.backend import FtSample
    from services.ft.load import Load, to_message
    from services.ft.service import FtCore

    core = FtCore(config.load(environ={}))
    core.use_estimate(to_message("none", Load.zero()))
    home = np.radians([0, 0, 0, 0, 90, 0]).tolist()
    w = 2 * np.pi * 2.23
    modes = []

    def run(t0: float, seconds: float, speed: float) -> None:
        for k in range(int(seconds / 0.004)):
            t = t0 + k * 0.004
            core.on_robot_state(schemas.JointState(stamp=t, seq=k, position=home, velocity=[speed] + [0.0] * 5))
            torque = 2.0 * np.exp(-0.02 * w * (t - t0)) * np.sin(w * (t - t0))
            out = core.on_sample(FtSample(np.array([0.0, 0.0, 0.0, torque, 0.0, 0.0]), k, 0, float(t)))
            if out.mode is not None:
                modes.append((t, out.mode))

    run(0.0, 6.0, speed=0.2)  # a swing while joint 1 turns
    assert modes == []
    run(6.0, 6.0, speed=0.0)  # the same swing with the robot still
    assert modes and all(m.frequency_hz == pytest.approx(2.23, rel=0.03) for _, m in modes)
    n = len(modes)
    assert core.set_compliance(schemas.ComplianceSet(enabled=True, force_before=150.0, force_after=200.0)).accepted
    run(12.0, 6.0, speed=0.0)  # still, but pressing
    assert len(modes) == n
