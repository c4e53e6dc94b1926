"""The simulated cell's contact, vacuum, flexible-mode and F/T model."""

from __future__ import annotations

import numpy as np
import pytest

from services.common import config
from services.sim_robot.physics import ContactModel, Panel, VacuumParams

DT = 0.004


@pytest.fixture
def world():
    cfg = config.load(environ={})
    d = cfg.description
    nests = {n.name: n.T_world_nest.matrix() for n in d.nests}
    model = ContactModel(d, nests, VacuumParams())
    spec = d.panels[0]
    T_panel = nests["pickup"].copy()
    T_panel[2, 3] += spec.thickness / 2
    model.add_panel(Panel("p1", spec, T_panel, on="pickup"))
    T_grasp = T_panel @ spec.T_panel_grasp.matrix()  # tool at the top face, z into the panel
    return model, T_grasp, spec


def at_depth(T_grasp: np.ndarray, depth: float) -> np.ndarray:
    """The tool pushed ``depth`` [m] past the top face along its own z."""
    T = T_grasp.copy()
    T[:3, 3] += T[:3, 2] * depth
    return T


def test_contact_force_builds_over_millimetres(world) -> None:
    """Pressing 4 mm into the panel gives six cups × k × 4 mm, not an impulse; none above the panel."""
    model, T_grasp, _ = world
    model.step(at_depth(T_grasp, -0.01), False, DT)
    assert np.allclose(model.contact_force, 0)
    for _ in range(200):
        model.step(at_depth(T_grasp, 0.004), False, DT)
    expected = 6 * 10000.0 * 0.004
    assert model.contact_force[2] == pytest.approx(expected, rel=1e-3)
    ws = model.wrench_in_sensor(at_depth(T_grasp, 0.004))
    # the sensor sees the contact push (along its z, out of the flange: the tool points down, contact pushes up)
    assert np.linalg.norm(ws[:3]) > expected - 60 * 9.81


def test_vacuum_grips_only_with_all_pairs_sealed(world) -> None:
    """All cups sealed + vacuum: every pair reaches vacuum and the panel is held; lifting carries it."""
    model, T_grasp, _ = world
    for _ in range(250):
        model.step(at_depth(T_grasp, 0.004), True, DT)
    assert np.all(model.pressure > 45) and model.held is not None
    lifted = at_depth(T_grasp, -0.2)
    for _ in range(100):
        model.step(lifted, True, DT)
    # gripped 4 mm into the cups: the panel's centre hangs half a thickness minus 4 mm below the tool
    expected = lifted[2, 3] - (0.006 - 0.004)
    assert model.panel_pose(model.held, lifted)[2, 3] == pytest.approx(expected, abs=1e-9)


def test_partial_contact_reads_as_partial_vacuum(world) -> None:
    """Tilted so that one end's cups do not touch: that pair stays without vacuum and nothing is gripped."""
    model, T_grasp, _ = world
    tilt = np.eye(4)
    a = np.radians(1.0)
    tilt[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T = at_depth(T_grasp, 0.004) @ tilt
    for _ in range(250):
        model.step(T, True, DT)
    assert model.held is None
    assert (model.pressure > 45).sum() in (1, 2) and (model.pressure < 5).sum() >= 1


def test_release_puts_the_panel_on_the_nest(world) -> None:
    """Vacuum off over a nest: the panel rests on the nest's top where it was let go."""
    model, T_grasp, spec = world
    for _ in range(250):
        model.step(at_depth(T_grasp, 0.004), True, DT)
    for _ in range(250):
        model.step(at_depth(T_grasp, 0.004), False, DT)
    panel = model.panels[0]
    assert not panel.held and panel.on == "pickup"
    assert panel.T_world_panel[2, 3] == pytest.approx(0.5 + spec.thickness / 2, abs=1e-6)


def test_flexible_mode_frequency_seen_by_the_sensor(world) -> None:
    """After a jerky lift the sensor's torque, with the sensor's noise, oscillates at the panel's mode frequency
    (±5 %), decaying."""
    model, T_grasp, spec = world
    for _ in range(250):
        model.step(at_depth(T_grasp, 0.004), True, DT)
    assert model.held is not None
    torque = []
    noise = np.random.default_rng(5)
    T = at_depth(T_grasp, -0.05)
    for k in range(2500):  # 10 s: a 50 ms jerk up, then still
        if k < 12:
            T = T.copy()
            T[2, 3] += 0.004
        model.step(T, True, DT)
        torque.append(model.wrench_in_sensor(T)[3:] + noise.normal(0.0, 0.02, 3))  # the sensor's noise
    torque_after = np.asarray(torque)[50:]
    tau = torque_after[:, np.argmax(torque_after.std(axis=0))]  # the axis the swing shows on
    spectrum = np.abs(np.fft.rfft(tau - tau.mean(), n=1 << 16))
    freqs = np.fft.rfftfreq(1 << 16, DT)
    f_peak = freqs[np.argmax(spectrum)]
    assert f_peak == pytest.approx(spec.mode_hz, rel=0.05)
    first, last = np.abs(tau[:250]).max(), np.abs(tau[-250:]).max()
    assert last < first  # damped


def test_release_on_a_nest_has_no_force_spike(world) -> None:
    """A held panel pressed onto a nest at about 200 N, then released with the tool where it is: the cups' whole
    compression (the grip's, no longer balanced by the vacuum, and the press) now pushes on the panel, k·δ — and no
    more: their damping sees no jump in the compression (before the fix, one tick of 2 kN)."""
    model, T_grasp, spec = world
    for _ in range(250):
        model.step(at_depth(T_grasp, 0.004), True, DT)
    assert model.held is not None
    nest = model.T_world_nest["assembly_a"]
    T_top = nest.copy()
    T_top[2, 3] += spec.thickness / 2
    T_place = T_top @ spec.T_panel_grasp.matrix()
    depth = 0.004 + 200.0 / (6 * 10000.0)  # the grip's compression plus 200 N more on the cups
    for k in range(300):  # carried over and pressed down
        model.step(at_depth(T_place, depth * min(1.0, k / 200)), True, DT)
    before = float(np.linalg.norm(model.contact_force))
    assert 150.0 < before < 260.0
    peak = 0.0
    for _ in range(100):
        model.step(at_depth(T_place, depth), False, DT)
        peak = max(peak, float(np.linalg.norm(model.contact_force)))
    assert model.held is None
    assert peak <= 1.02 * 6 * 10000.0 * depth


def _gripped_and_lifted(model, T_grasp):
    for _ in range(250):
        model.step(at_depth(T_grasp, 0.004), True, DT)
    lifted = at_depth(T_grasp, -0.3)
    for _ in range(50):
        model.step(lifted, True, DT)
    assert model.held is not None
    return lifted


def test_a_leak_lowers_one_pairs_vacuum_steadily_and_mending_it_restores_the_level(world) -> None:
    model, T_grasp, _ = world
    lifted = _gripped_and_lifted(model, T_grasp)
    model.set_leak([0.0, 10.0, 0.0], [])
    for _ in range(500):  # 2 s at 10 kPa/s
        model.step(lifted, True, DT)
    assert model.pressure[1] == pytest.approx(40.0, abs=2.0)
    assert model.pressure[0] == pytest.approx(60.0, abs=0.1) and model.pressure[2] == pytest.approx(60.0, abs=0.1)
    assert model.faults() == [0.0, 10.0, 0.0]
    model.set_leak([0.0, 0.0, 0.0], [])
    for _ in range(250):
        model.step(lifted, True, DT)
    assert model.pressure[1] == pytest.approx(60.0, abs=0.5) and model.held is not None


def test_a_lost_pair_falls_at_once_and_two_pairs_still_hold_the_panel(world) -> None:
    model, T_grasp, _ = world
    lifted = _gripped_and_lifted(model, T_grasp)
    model.set_leak([], [2])
    for _ in range(125):  # 0.5 s: over three time constants
        model.step(lifted, True, DT)
    assert model.pressure[2] < 3.0 and model.faults() == [0.0, 0.0, -1.0]
    assert model.held is not None  # the pairs' mean is 40 kPa, above the 20 kPa that holds it


def test_a_panel_whose_cups_all_leak_falls_where_no_nest_is(world) -> None:
    model, T_grasp, _ = world
    lifted = _gripped_and_lifted(model, T_grasp)
    model.set_leak([10.0, 10.0, 10.0], [])
    fell_at = None
    for i in range(1500):
        model.step(lifted, True, DT)
        if model.held is None:
            fell_at = i * DT
            break
    assert fell_at == pytest.approx(4.0, abs=0.3)  # 60 kPa down to a mean of 20 at 10 kPa/s
    assert model.panels[0].on == "floor" and "p1 dropped" in model.events


def test_vacuum_faults_are_checked(world) -> None:
    model, _, _ = world
    with pytest.raises(ValueError, match="3 finite leaks"):
        model.set_leak([1.0, 2.0], [])
    with pytest.raises(ValueError, match="no cup pair 3"):
        model.set_leak([], [3])
