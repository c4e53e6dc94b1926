"""ft's admittance law against a simple plant: a lagging position-controlled robot pressing a spring-damper contact."""

from __future__ import annotations

import numpy as np
import pytest

import schemas
from services.ft.compliance import AdmittanceLaw, ComplianceError

DT = 0.004  # robot cycle [s]
K_CONTACT = 6 * 10_000.0  # the six cups in series with the nest [N/m]
C_CONTACT = 6 * 2 * 0.7 * np.sqrt(10_000.0 * 5.0)  # their damping [N s/m]
SERVO_HZ = 12.0  # the simulated servo's bandwidth


def press(law: AdmittanceLaw, gap_m: float = 0.02, seconds: float = 4.0, noise_n: float = 0.3, delay_ticks: int = 2):
    """Run the law against the plant; the robot follows the integrated V_C through a first-order servo and a
    transport delay. Returns the push [N] and state at each tick."""
    rng = np.random.default_rng(0)
    x_ref = x = v = 0.0  # tool position along the push axis [m], contact at gap_m
    queue = [0.0] * delay_ticks
    pushes, states = [], []
    for k in range(int(seconds / DT)):
        pen = x - gap_m
        f = K_CONTACT * pen + C_CONTACT * v if pen > 0 else 0.0
        f = max(0.0, f)
        measured = f + noise_n * rng.standard_normal()
        twist, state = law.update(np.array([0.0, 0.0, -measured]), k * DT)  # reaction on the sensor: against tool z
        assert twist.frame == "tool" and twist.source == "compliance"
        queue.append(twist.linear[2])
        x_ref += queue.pop(0) * DT
        x_new = x + (x_ref - x) * (1 - np.exp(-2 * np.pi * SERVO_HZ * DT))
        v, x = (x_new - x) / DT, x_new
        pushes.append(f)
        states.append(state)
    return np.array(pushes), states


def test_settles_at_200_n_without_exceeding_250() -> None:
    """Approaching at the 150 N set point's speed, contact switches the set point to 200 N; the force settles within
    5 % of 200 N, never exceeds 250 N, and the state says settled."""
    law = AdmittanceLaw(schemas.ComplianceSet(enabled=True), settle_s=0.3)
    pushes, states = press(law, seconds=8.0)  # the default damper approaches at 150 N / 20 kN s/m = 7.5 mm/s
    assert states[0].set_point == 150.0 and not states[0].contact
    assert states[-1].contact and states[-1].set_point == 200.0
    assert pushes.max() < 250.0
    assert abs(pushes[-250:].mean() - 200.0) < 0.05 * 200.0
    assert np.all(np.abs(pushes[-250:] - 200.0) < 0.05 * 200.0)
    assert states[-1].settled and states[-1].force == pytest.approx(200.0, abs=10.0)


def test_approach_speed_is_capped() -> None:
    """Far from contact the commanded speed is the cap (max_speed), along the axis."""
    law = AdmittanceLaw(schemas.ComplianceSet(enabled=True, max_speed=0.005, axis=[0.0, 0.0, 2.0]))
    for k in range(10):
        twist, state = law.update(np.zeros(3), k * 0.004)
    assert state.speed == pytest.approx(0.005) and twist.linear == pytest.approx([0.0, 0.0, 0.005])


def test_the_commanded_speed_changes_at_most_at_the_acceleration_limit() -> None:
    """From rest, at a change of set point and when samples stop, the speed moves by at most a_max·dt a cycle: a
    step would be a step in the gripper's acceleration, which the sensor feels as its inertia."""
    law = AdmittanceLaw(schemas.ComplianceSet(enabled=True, damping=10000.0, max_speed=0.015), max_acceleration=0.5)
    speeds = [law.update(np.zeros(3), k * 0.004)[1].speed for k in range(20)]  # free air: towards 15 mm/s
    # pushed hard: back
    speeds += [law.update(np.array([0.0, 0.0, -400.0]), 0.08 + k * 0.004)[1].speed for k in range(40)]
    speeds += [law.update(None, 0.24 + k * 0.004)[1].speed for k in range(40)]  # no samples: to a stand
    assert np.max(np.abs(np.diff([0.0, *speeds]))) <= 0.5 * 0.004 + 1e-12
    assert speeds[19] == pytest.approx(0.015) and speeds[59] == pytest.approx(-0.015) and speeds[-1] == 0.0


def test_too_much_force_backs_off() -> None:
    """A push above the set point commands a speed away from the contact."""
    law = AdmittanceLaw(schemas.ComplianceSet(enabled=True))
    for k in range(3):
        _, state = law.update(np.array([0.0, 0.0, -400.0]), k * 0.004)
    assert state.contact and state.speed < 0


def test_no_fresh_force_commands_zero() -> None:
    """Without a fresh sample (None) or with a non-finite one, the law commands zero speed; such cycles do not count
    towards the settle time."""
    law = AdmittanceLaw(schemas.ComplianceSet(enabled=True), settle_s=0.1)
    for force in (None, np.array([np.nan, 0.0, 0.0])):
        twist, state = law.update(force, 0.0)
        assert twist.linear == [0.0, 0.0, 0.0] and state.speed == 0.0 and not state.settled
    law.update(np.array([0.0, 0.0, -200.0]), 1.0)  # contact, at the 200 N set point
    _, state = law.update(None, 1.2)
    assert not state.settled and state.speed == 0.0
    _, state = law.update(np.array([0.0, 0.0, -200.0]), 1.25)
    assert not state.settled
    _, state = law.update(np.array([0.0, 0.0, -200.0]), 1.36)
    assert state.settled


def test_axis_without_direction_is_refused() -> None:
    with pytest.raises(ComplianceError):
        AdmittanceLaw(schemas.ComplianceSet(enabled=True, axis=[0.0, 0.0, 0.0]))


def test_levelling_turns_away_from_the_cups_that_press_harder() -> None:
    """With torque_damping, after contact the law turns the tool about x and y by the torque across its axis (a
    harder push at +x reads as +τy and turns about +y, lifting the +x end); never before contact, never about the
    axis itself, at most max_angular_speed, and reached at the angular slew limit."""
    req = schemas.ComplianceSet(enabled=True, damping=10000.0, torque_damping=1000.0, max_angular_speed=0.02)
    law = AdmittanceLaw(req, filter_hz=0.0)
    twist, _ = law.update(np.array([0.0, 0.0, 0.0, 5.0, 5.0, 5.0]), 0.0)  # free air: no contact yet
    assert twist.angular == [0.0, 0.0, 0.0]
    omegas = []
    for k in range(1, 200):
        # +x and −y press harder
        twist, state = law.update(np.array([0.0, 0.0, -200.0, -40.0, 120.0, 50.0]), k * 0.004)
        omegas.append(twist.angular)
    w = np.asarray(omegas)
    assert state.contact and w[-1] == pytest.approx([-0.02 / np.sqrt(10.0), 0.06 / np.sqrt(10.0), 0.0])  # at the cap
    assert np.all(w[:, 2] == 0.0)
    assert np.max(np.linalg.norm(np.diff(w, axis=0), axis=1)) <= 0.2 * 0.004 + 1e-12
    plain = AdmittanceLaw(schemas.ComplianceSet(enabled=True), filter_hz=0.0)  # torque_damping 0: no levelling
    for k in range(50):
        twist, _ = plain.update(np.array([0.0, 0.0, -200.0, -4.0, 12.0, 0.0]), k * 0.004)
    assert twist.angular == [0.0, 0.0, 0.0]
