"""The simulated cell as a process, driven only through the public clients of the real devices:
abb-robot-client's EGM and RWS classes, the NetFT package, and camera frames on the bus."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from abb_robot_client.egm import EGM
from abb_robot_client.rws import RWS

import schemas
from schemas import keys
from tests import cellkit

pytestmark = pytest.mark.slow


@pytest.fixture
def sim(tmp_path):
    env = cellkit.cell_env(CELL__SIM__CAMERAS="false")
    cfg = cellkit.load(env)
    truth: list[schemas.SimTruth] = []
    with cellkit.router(cfg), cellkit.bus(cfg) as bus:
        bus.subscribe(keys.sim_truth(cfg.cell_id), schemas.SimTruth, truth.append)
        client = EGM(port=cfg.egm.port)  # the sensor side, where the simulator sends to
        try:
            with cellkit.services(["sim_robot"], env, tmp_path) as procs:
                cellkit.wait_until(lambda: bool(truth), 30, what="simulator truth")
                yield cfg, client, truth, procs
        finally:
            client.close()


def test_abb_egm_client_reads_state_and_commands_motion(sim) -> None:
    """abb-robot-client's EGM client receives the simulated controller's state and moves the robot."""
    cfg, client, truth, _ = sim
    ok, state = client.receive_from_robot(timeout=2.0)
    assert ok and state.motors_on and state.rapid_running
    assert np.allclose(state.joint_angles, cfg.sim.initial_joints_deg, atol=1e-6)
    target = np.asarray(cfg.sim.initial_joints_deg) + [5.0, 0, 0, 0, 0, 0]
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # answer every packet with a 5° offset on joint 1
        ok, state = client.receive_from_robot(timeout=0.5)
        if ok:
            client.send_to_robot(target)
            if abs(state.joint_angles[0] - target[0]) < 0.01:
                break
    assert abs(state.joint_angles[0] - target[0]) < 0.01
    assert truth[-1].egm_session and abs(np.degrees(truth[-1].q[0]) - 5.0) < 0.05


def test_session_ends_without_answers(sim) -> None:
    """With no answers for the comm timeout, the controller reports MCI stopped and the robot holds."""
    cfg, client, truth, _ = sim
    for _ in range(50):
        ok, _state = client.receive_from_robot(timeout=0.5)
        if ok:
            client.send_to_robot(np.asarray(cfg.sim.initial_joints_deg))
    cellkit.wait_until(lambda: truth[-1].egm_session, 5, what="session up")
    time.sleep(cfg.sim.comm_timeout_s + 0.5)
    latest = None
    drain_until = time.monotonic() + 0.5
    while time.monotonic() < drain_until:  # the newest packet: drain what queued up while we did not answer
        ok, state = client.receive_from_robot(timeout=0.1)
        if ok:
            latest = state
    from services.common.egm_proto import egm_pb2

    assert latest is not None and latest.robot_message.mciState.state == egm_pb2.EgmMCIState.MCI_STOPPED
    assert not truth[-1].egm_session


def test_rws_vacuum_and_pressure(sim) -> None:
    """Through abb-robot-client's RWS: the vacuum output is set and read; the pressure inputs read 0 in free air."""
    cfg, _, truth, _ = sim
    rws = RWS(base_url=f"http://{cfg.sim.rws_bind}", username=cfg.sim.rws_user, password=cfg.sim.rws_password)
    rws.set_digital_io("Vacuum_enable", 1)
    assert rws.get_digital_io("Vacuum_enable") == 1
    time.sleep(0.3)
    assert rws.get_analog_io("Vacuum_pressure_1") == pytest.approx(0.0, abs=0.5)  # no panel under the cups
    rws.set_digital_io("Vacuum_enable", 0)
    assert rws.get_digital_io("Vacuum_enable") == 0
    assert rws.get_controller_state() == "motoron"


def test_netft_reads_the_gripper_weight(sim) -> None:
    """The NetFT client streams the sensor: at home the gripper's 60 kg load along the sensor's z (plus bias)."""
    from NetFT import Sensor

    cfg, _, _, _ = sim
    host, port = cfg.sim.rdt_bind.rsplit(":", 1)
    sensor = Sensor(host)
    try:
        sensor.sock.connect((host, int(port)))  # the client's port is fixed at 49152; ours is a test's own
        sensor.sock.settimeout(2.0)
        samples = [np.asarray(sensor.getMeasurement(), dtype=float) / 1e6 for _ in range(200)]
    finally:
        sensor.sock.close()
    mean = np.mean(samples, axis=0)
    weight = cfg.description.tool.mass * 9.81
    assert mean[2] == pytest.approx(weight, abs=cfg.sim.ft_bias_force + 1.0)
    assert np.std(np.asarray(samples)[:, 2]) == pytest.approx(cfg.sim.ft_noise_force, rel=0.3)


def test_egm_packets_from_a_foreign_sender_do_not_stop_the_simulator(sim) -> None:
    """Garbage datagrams sent to the simulator's EGM socket are counted as malformed; it keeps ticking."""
    cfg, client, truth, _ = sim
    ok, _ = client.receive_from_robot(timeout=2.0)
    assert ok and client.egm_addr is not None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _ in range(100):
            s.sendto(b"\x00\x01garbage", client.egm_addr)
    n = len(truth)
    time.sleep(1.0)
    assert len(truth) > n + 50


def _child_named(parent: int, comm: str) -> int:
    """The pid of ``parent``'s child process whose ``/proc/<pid>/comm`` is ``comm``."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = open(f"/proc/{entry}/stat").read()
                name = open(f"/proc/{entry}/comm").read().strip()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == parent and name == comm:
                return int(entry)
    raise AssertionError(f"no child {comm!r} of {parent}")


def test_camera_frames_are_published(tmp_path) -> None:
    """Streaming cameras publish mono8 frames of their configured size, stamped with robot time; every camera
    answers a trigger query with a frame (the overhead camera streams nothing by default: trigger only). With its
    camera process killed, sim_robot's health is not ok and names it."""
    env = cellkit.cell_env()
    cfg = cellkit.load(env)
    streaming = {c.name for c in cfg.description.cameras if c.rate_hz > 0}
    frames: dict[str, schemas.CameraFrame] = {}
    got = threading.Event()

    def on_frame(f: schemas.CameraFrame) -> None:
        frames[f.camera] = f
        if streaming <= set(frames):
            got.set()

    with cellkit.router(cfg), cellkit.bus(cfg) as bus:
        for cam in cfg.description.cameras:
            bus.subscribe(keys.camera_image(cfg.cell_id, cam.name), schemas.CameraFrame, on_frame)
        health: list[schemas.ServiceHealth] = []
        bus.subscribe(keys.health(cfg.cell_id, "sim_robot"), schemas.ServiceHealth, health.append)
        with cellkit.services(["sim_robot"], env, tmp_path) as procs:
            assert got.wait(30), f"frames from {sorted(frames)} only"
            time.sleep(1.0)
            assert set(frames) == streaming, "a trigger-only camera streamed"
            # ready only once the cameras are warm: a trigger then costs a render, never the caches' build
            cellkit.wait_until(lambda: health and health[-1].counters["cameras_ready"] == 1.0, 30,
                               what=f"sim_robot's cameras warm: {health[-1:]}")
            assert all(("building their caches" in h.detail) == (h.counters["cameras_ready"] == 0.0) for h in health)
            for cam in cfg.description.cameras:
                shot = bus.query(keys.camera_trigger(cfg.cell_id, cam.name), schemas.CameraTrigger(publish=False),
                                 schemas.CameraFrame, 20)
                frames[cam.name] = shot
            os.kill(_child_named(procs["sim_robot"].pid, "sim-cameras"), signal.SIGKILL)
            cellkit.wait_until(lambda: health and "the cameras process died" in health[-1].detail, 30,
                               what=f"sim_robot's health to name the dead cameras: {health[-1:]}")
            last = health[-1]
            assert not last.ok and last.counters["cameras_alive"] == 0.0
            assert procs["sim_robot"].poll() is None  # the simulator itself runs on: the fault is reported, not hidden
    for cam in cfg.description.cameras:
        f = frames[cam.name]
        assert (f.camera, f.width, f.height, f.encoding) == (cam.name, cam.width, cam.height, "mono8")
        assert len(f.data) == cam.width * cam.height and f.stamp >= 0


def test_command_line_options(tmp_path) -> None:
    """The simulator's options are checked (a bad mode is a usage error) and set the configuration."""
    bad = subprocess.run([sys.executable, "-m", "services.sim_robot", "--mode", "fast"], cwd=cellkit.ROOT,
                         capture_output=True, timeout=30)
    assert bad.returncode == 2 and b"invalid choice" in bad.stderr
    env = cellkit.cell_env(CELL__SIM__CAMERAS="false")
    cfg = cellkit.load(env)
    rws_port = cellkit.free_port()
    env["PYTHONPATH"] = str(cellkit.ROOT)
    with cellkit.router(cfg):
        proc = subprocess.Popen([sys.executable, "-m", "services.sim_robot", "--mode", "lockstep", "--seed", "3",
                                 "--rws-bind", f"127.0.0.1:{rws_port}"], cwd=cellkit.ROOT, env={**os.environ, **env},
                                stdout=open(tmp_path / "sim.log", "wb"), stderr=subprocess.STDOUT)
        try:
            cellkit.wait_until(lambda: f"RWS on http://127.0.0.1:{rws_port}" in (tmp_path / "sim.log").read_text(), 30,
                               what="the simulator listening on the RWS address given")
            assert "(lockstep)" in (tmp_path / "sim.log").read_text()
        finally:
            proc.terminate()
            proc.wait(10)
