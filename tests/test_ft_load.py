"""ft's load model: the gravity regressor, the least-squares identification,
compensation in any orientation, the files."""

from __future__ import annotations

import json

import numpy as np
import pytest

import schemas
from services.common import config
from services.ft.backend import FtError, FtSample
from services.ft.load import (
    G_WORLD,
    IdentificationError,
    Load,
    LoadStore,
    PayloadNotFound,
    fit_load,
    regressor,
    skew,
    to_message,
)
from services.ft.service import FtCore
from services.sim_robot.physics import ContactModel, VacuumParams

CFG = config.load(environ={})
KIN = CFG.cell().kinematics
RNG_SEED = 11


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class SimSensor:
    """The simulator's physics (gripper, no panel, no contact) and its sensor model: seeded bias, white noise."""

    def __init__(self, seed: int = 3) -> None:
        d = CFG.description
        self.model = ContactModel(d, {n.name: n.T_world_nest.matrix() for n in d.nests}, VacuumParams())
        rng = np.random.default_rng(seed)
        self.bias = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-0.5, 0.5, 3)])
        self.noise = np.random.default_rng(seed + 1)

    def still_at(self, q: np.ndarray, n: int = 500) -> np.ndarray:
        """``n`` sensor samples [N, N m] with the robot still at joints ``q``."""
        T = KIN.fk(q, "tool")
        for _ in range(3):  # the model differentiates the tool position: still after three ticks
            self.model.step(T, False, 0.004)
        truth = self.model.wrench_in_sensor(T)
        sigma = np.array([0.3] * 3 + [0.02] * 3)
        return truth + self.bias + sigma * self.noise.standard_normal((n, 6))


def g_in_sensor(q: np.ndarray) -> np.ndarray:
    return KIN.fk(q, "ft_sensor")[:3, :3].T @ G_WORLD


def random_joints(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(np.maximum(KIN.q_lower, -np.pi), np.minimum(KIN.q_upper, np.pi))


def test_skew_is_the_cross_product() -> None:
    """skew(a) @ b == a × b."""
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((2, 3))
    assert np.allclose(skew(a) @ b, np.cross(a, b))


def test_regressor_reproduces_the_load_model() -> None:
    """Y(g) θ equals Load.wrench(g) for θ = (m, m c, f_b, τ_b), for random loads and gravity directions."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        load = Load(rng.uniform(1, 100), rng.standard_normal(3), rng.standard_normal(3), rng.standard_normal(3))
        g = random_rotation(rng).T @ G_WORLD
        theta = np.concatenate([[load.mass], load.mass * load.com, load.force_bias, load.torque_bias])
        assert np.allclose(regressor(g) @ theta, load.wrench(g))


def test_fit_is_exact_without_noise() -> None:
    """Noise-free wrenches at 6 random orientations give back the load exactly, with zero residuals."""
    rng = np.random.default_rng(2)
    load = Load(42.0, np.array([0.01, -0.02, 0.25]), np.array([3.0, -1.0, 2.0]), np.array([0.1, 0.2, -0.3]))
    gs = np.array([random_rotation(rng).T @ G_WORLD for _ in range(6)])
    fit = fit_load(gs, np.array([load.wrench(g) for g in gs]))
    assert fit.load.mass == pytest.approx(42.0, rel=1e-10)
    assert np.allclose(fit.load.com, load.com) and np.allclose(fit.load.force_bias, load.force_bias)
    assert np.allclose(fit.load.torque_bias, load.torque_bias)
    assert fit.residual_force_rms < 1e-9 and fit.residual_torque_rms < 1e-9 and fit.poses == 6


def test_poses_about_one_axis_are_refused() -> None:
    """Poses that only spin the sensor about gravity cannot separate the load from the bias: refused with a reason."""
    g = np.array([[0.0, 0.0, -9.81]] * 4)
    with pytest.raises(IdentificationError, match="independent directions"):
        fit_load(g, np.zeros((4, 6)))
    with pytest.raises(IdentificationError):
        fit_load(np.zeros((2, 3)), np.zeros((3, 6)))


def test_identification_recovers_the_simulated_gripper_within_one_percent() -> None:
    """The configured identification poses, averaged 0.5 s each through the simulator's sensor model (bias,
    noise), recover the gripper's mass and centre of mass within 1 % and the sensor's bias."""
    sensor = SimSensor()
    poses = [np.radians(p) for p in CFG.ft.identify_poses_deg]
    assert all(KIN.within_limits(q) for q in poses)
    gs = np.array([g_in_sensor(q) for q in poses])
    ws = np.array([sensor.still_at(q).mean(axis=0) for q in poses])
    fit = fit_load(gs, ws)
    tool = CFG.description.tool
    assert fit.load.mass == pytest.approx(tool.mass, rel=0.01)
    com_true = np.asarray(tool.com_in_ft)
    assert np.linalg.norm(fit.load.com - com_true) <= 0.01 * np.linalg.norm(com_true)
    assert np.allclose(fit.load.force_bias, sensor.bias[:3], atol=0.1)
    assert np.allclose(fit.load.torque_bias, sensor.bias[3:], atol=0.01)
    assert fit.residual_force_rms < 0.1 and fit.residual_torque_rms < 0.01


def test_compensated_wrench_is_near_zero_in_any_orientation() -> None:
    """With the identified load, FtCore's compensated wrench (sensor and tool frame) of the simulated gripper, no
    contact, at 50 random joint configurations is within 3.5 σ of the sensor noise (single samples)."""
    sensor = SimSensor()
    poses = [np.radians(p) for p in CFG.ft.identify_poses_deg]
    fit = fit_load(np.array([g_in_sensor(q) for q in poses]),
                   np.array([sensor.still_at(q).mean(axis=0) for q in poses]))
    core = FtCore(CFG)
    core.use_estimate(to_message("gripper", fit))
    rng = np.random.default_rng(RNG_SEED)
    worst_sensor, worst_tool_f = np.zeros(6), 0.0
    for k in range(50):
        q = random_joints(rng)
        core.on_robot_state(schemas.JointState(stamp=k * 0.004, seq=k, position=q.tolist(), velocity=[0.0] * 6))
        raw = sensor.still_at(q, n=1)[0]
        out = core.on_sample(FtSample(raw, k, 0, 0.0))
        assert out.sensor is not None and out.tool is not None and out.sensor.compensated
        comp = np.array(out.sensor.force + out.sensor.torque)
        worst_sensor = np.maximum(worst_sensor, np.abs(comp))
        worst_tool_f = max(worst_tool_f, float(np.linalg.norm(out.tool.force)))
    assert np.all(worst_sensor[:3] < 3.5 * 0.3 + 0.1) and np.all(worst_sensor[3:] < 3.5 * 0.02 + 0.01)
    assert worst_tool_f < 2.0


def test_tool_frame_wrench_moves_the_torque_to_the_tool_origin() -> None:
    """A pure force at the sensor origin reads, in the tool frame, as that force with torque p_sensor_in_tool × f."""
    core = FtCore(CFG)
    core.use_estimate(to_message("none", Load.zero()))
    core.on_robot_state(schemas.JointState(stamp=0.0, seq=0, position=np.radians([0, 0, 0, 0, 90, 0]).tolist(),
                                           velocity=[0.0] * 6))
    f = np.array([10.0, 0.0, 0.0])
    out = core.on_sample(FtSample(np.concatenate([f, np.zeros(3)]), 1, 0, 0.0))
    T = core.T_tool_sensor
    f_tool = T[:3, :3] @ f
    assert out.tool is not None
    assert np.allclose(out.tool.force, f_tool)
    assert np.allclose(out.tool.torque, np.cross(T[:3, 3], f_tool))


def test_store_round_trip_is_atomic(tmp_path) -> None:
    """A saved load reads back equal; the directory holds only <payload>.json (no temporary file left)."""
    store = LoadStore(tmp_path / "ft")
    est = schemas.LoadEstimate(payload="gripper+tip", mass=95.0, com=[0.0, 0.01, 0.3], force_bias=[1, 2, 3],
                               torque_bias=[0.1, 0.2, 0.3], residual_force_rms=0.05, poses=6)
    store.save(est)
    store.save(est)  # overwriting is a rename too
    assert store.load("gripper+tip") == est
    assert [p.name for p in (tmp_path / "ft").iterdir()] == ["gripper+tip.json"]
    assert json.loads((tmp_path / "ft" / "gripper+tip.json").read_text())["mass"] == 95.0
    assert store.names() == ["gripper+tip"]


def test_store_names_the_missing_and_refuses_bad_names(tmp_path) -> None:
    """A payload never saved raises PayloadNotFound listing the saved ones; a name with a path is refused; a damaged
    file is an FtError naming it."""
    store = LoadStore(tmp_path)
    store.save(schemas.LoadEstimate(payload="gripper", mass=1.0, com=[0, 0, 0], force_bias=[0, 0, 0],
                                    torque_bias=[0, 0, 0]))
    with pytest.raises(PayloadNotFound, match="gripper"):
        store.load("gripper+mid")
    with pytest.raises(FtError, match="plain name"):
        store.load("../etc/passwd")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(FtError, match="broken.json"):
        store.load("broken")


def test_a_restarted_ft_carries_on_with_the_payload_in_use(tmp_path) -> None:
    """A payload selected on the bus (tare included) is saved as the one in use; a new FtCore on the same data
    directory (ft restarted mid-job, a panel on the cups) compensates it, not the configured payload. Unit uses
    of use_estimate leave nothing behind."""
    from services.ft.service import select_payload

    cfg = config.load(environ={"CELL__FT__DATA_DIR": str(tmp_path)})
    held = to_message("gripper+tip", Load(95.0, np.array([0.0, 0.0, 0.25]), np.array([1.0, 2.0, 3.0]), np.zeros(3)))
    LoadStore(tmp_path).save(held)
    core = FtCore(cfg)
    assert core.payload.startswith("nominal")  # nothing saved for the configured 'gripper'
    core.use_estimate(to_message("scratch", Load.zero()))
    assert not (tmp_path / LoadStore.IN_USE).exists()
    assert select_payload(core, schemas.PayloadSelect(payload="gripper+tip")).ok
    again = FtCore(cfg)
    assert again.payload == "gripper+tip" and again.load.mass == 95.0 and list(again.load.force_bias) == [1.0, 2.0, 3.0]
    (tmp_path / LoadStore.IN_USE).write_text("{not json")
    assert FtCore(cfg).payload.startswith("nominal")  # a damaged file is logged, and the configured payload used


def test_a_load_is_looked_up_without_being_selected(tmp_path) -> None:
    """PayloadSelect with ``select`` false (the process asking before a job) answers whether the load is saved, and
    with it, but ft goes on compensating what it used before and writes nothing."""
    from services.ft.service import select_payload

    cfg = config.load(environ={"CELL__FT__DATA_DIR": str(tmp_path)})
    LoadStore(tmp_path).save(to_message("gripper+tip",
                                        Load(95.0, np.array([0.0, 0.0, 0.25]), np.zeros(3), np.zeros(3))))
    core = FtCore(cfg)
    seen = select_payload(core, schemas.PayloadSelect(payload="gripper+tip", select=False))
    assert seen.ok and seen.load is not None and seen.load.mass == 95.0
    assert core.payload.startswith("nominal") and not (tmp_path / LoadStore.IN_USE).exists()
    missing = select_payload(core, schemas.PayloadSelect(payload="gripper", select=False))
    assert not missing.ok and "no identified load 'gripper'" in missing.reason and "gripper+tip" in missing.reason
