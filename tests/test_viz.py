"""The cell in Foxglove: the viz service as Foxglove's own client sees it, and the recordings in Foxglove's schemas.

The service runs as its own process (``python -m services.viz``) on a private bus; the test publishes what the cell's
services would (robot state, motion's scene and plans, vision's previews). The client is Foxglove's
``@foxglove/ws-protocol`` from the npm registry with protobufjs decoding each channel by the schema the server
advertised (``tests/node/foxglove_client.js``); the recordings are read with the ``mcap`` reader and decoded by
Google's protobuf runtime from the schema stored in the file.
"""

from __future__ import annotations

import base64
import json
import os
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pinocchio as pin
import pytest

import schemas
from schemas import keys
from services.common import foxglove_scene as fx
from services.common.localcell import free_port
from services.common.scene3d import CellScene
from tests import cellkit

pytestmark = pytest.mark.slow
Q = [0.5, 0.2, -0.3, 0.1, 0.4, -0.2]
WS_PROTOCOL = ["@foxglove/ws-protocol@0.8.0", "ws@8.23.4", "protobufjs@8.8.1"]


class Cell:
    def __init__(self, cfg: Any, url: str, child: Any, log: Path) -> None:
        self.cfg, self.url, self.child, self.log = cfg, url, child, log


@pytest.fixture(scope="module")
def modules() -> Path:
    return cellkit.npm_packages("foxglove-ws-client-0.8.0", WS_PROTOCOL)


@pytest.fixture(scope="module")
def cell(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cell]:
    port = free_port()
    env = cellkit.cell_env("viz", CELL__VIZ__PORT=str(port))
    cfg = cellkit.load(env)
    logs = tmp_path_factory.mktemp("viz")
    with cellkit.router(cfg), cellkit.services(["viz"], env, logs) as procs:
        with cellkit.bus(cfg, "viztest") as bus:
            cellkit.wait_until(lambda: "viz" in bus.alive_services(), 60, 0.2, "the viz service's token")
        yield Cell(cfg, f"ws://127.0.0.1:{port}", procs["viz"], logs / "viz.log")


class Feed:
    """Publishes ``msg`` on ``key`` every ``period`` [s] from a thread, as the cell's services would."""

    def __init__(self, bus: Any, key: str, make: Any, period: float) -> None:
        self.pub, self.make, self.period = bus.publisher(key), make, period
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        i = 0
        while not self.stop.wait(self.period):
            i += 1
            self.pub.put(self.make(i))

    def __enter__(self) -> Feed:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(2.0)


def watch(modules: Path, cell: Cell, topics: list[str], count: int = 1, timeout_ms: int = 20_000) -> dict[str, Any]:
    """Run Foxglove's client on ``topics`` until each brought ``count`` messages: messages by topic, server info."""
    script = Path(__file__).resolve().parent / "node" / "foxglove_client.js"
    r = subprocess.run(["node", str(script), cell.url, ",".join(topics), str(count), str(timeout_ms)],
                       capture_output=True,
                       text=True, timeout=timeout_ms / 1000 + 30, env=dict(os.environ, NODE_PATH=str(modules)),
                       cwd=modules.parent)
    lines = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    assert r.returncode == 0, f"{r.stderr[-2000:]}\n{r.stdout[-2000:]}\n{cell.log.read_text()[-2000:]}"
    out: dict[str, Any] = {"messages": {}, "channels": lines[-1]["channels"]}
    for line in lines:
        if "serverInfo" in line:
            out["serverInfo"] = line["serverInfo"]
        elif "topic" in line:
            out["messages"].setdefault(line["topic"], []).append(line)
    return out


def _matrix(t: dict[str, Any]) -> np.ndarray:
    p, r = t.get("translation", {}), t.get("rotation", {})
    quat = pin.Quaternion(r.get("w", 0.0), r.get("x", 0.0), r.get("y", 0.0), r.get("z", 0.0))
    T = np.eye(4)
    T[:3, :3] = quat.toRotationMatrix()
    T[:3, 3] = [p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0)]
    return T


def _in_world(frames: dict[str, dict[str, Any]], name: str) -> np.ndarray:
    T = np.eye(4)
    while name != "world":
        t = frames[name]
        T = _matrix(t) @ T
        name = t["parentFrameId"]
    return T


def _viz_counters(bus: Any, cfg: Any) -> dict[str, float]:
    seen: list[schemas.ServiceHealth] = []
    bus.subscribe(keys.health(cfg.cell_id, "viz"), schemas.ServiceHealth, seen.append)
    cellkit.wait_until(lambda: seen, 5, 0.05, "a viz health message")
    return seen[-1].counters


def test_foxglove_client_gets_the_robot_in_its_joint_configuration(cell: Cell, modules: Path) -> None:
    """No stream is read while no client watches; Foxglove's client then gets the links' transforms, which compose
    to the kinematics' tool pose at the published joints, and the robot's shapes riding on those frames (the gripper
    on ``tool``), and the stream is given up when it leaves; the server offers its clients nothing to publish, call
    or set."""
    view = CellScene(cell.cfg.cell())
    js = lambda i: schemas.JointState(stamp=i * 0.02, seq=i, position=Q, velocity=[0.0] * 6)  # noqa: E731
    with cellkit.bus(cell.cfg, "viztest") as bus, Feed(bus, keys.robot_state_decimated(cell.cfg.cell_id), js, 0.02):
        time.sleep(1.5)
        idle = _viz_counters(bus, cell.cfg)  # streams on the bus, nobody watching: none read
        assert idle["logged"] == 0 and idle["streams_declared"] == 0, idle
        got = watch(modules, cell, [fx.TF_TOPIC, fx.ROBOT_TOPIC, fx.JOINTS_TOPIC], count=2)
        cellkit.wait_until(lambda: _viz_counters(bus, cell.cfg)["streams_declared"] == 0, 10, 0.5,
                           "the joint stream given up once the client left")
    assert not set(got["serverInfo"]["capabilities"]) \
        & {"clientPublish", "services", "parameters", "parametersSubscribe"}
    frames = {t["childFrameId"]: t for t in got["messages"][fx.TF_TOPIC][-1]["message"]["transforms"]}
    assert set(view.link_names) | {"camera:overhead", "camera:gripper"} <= set(frames)
    T_world_tool = cell.cfg.cell().kinematics.fk(np.array(Q), "tool")
    assert np.allclose(_in_world(frames, "tool"), T_world_tool, atol=1e-6)
    joints = got["messages"][fx.JOINTS_TOPIC][-1]["message"]["joints"]
    assert [j["name"] for j in joints] == view.joint_names and np.allclose([j["position"] for j in joints], Q)
    entities = {e["id"]: e for m in got["messages"][fx.ROBOT_TOPIC] for e in m["message"].get("entities", [])}
    assert entities["gripper"]["frameId"] == "tool" and entities["gripper"]["frameLocked"]
    assert {e["frameId"] for e in entities.values()} >= {"base_link", "link_1", "link_6", "tool"}


def test_the_parts_the_path_and_a_camera_preview(cell: Cell, modules: Path) -> None:
    """What motion holds (the held panel in the tool frame, a placed panel in the world), the last planned path as a
    line through its tool positions, and vision's preview as a JPEG in the camera's frame with its calibration."""
    cid = cell.cfg.cell_id
    grasp = schemas.Pose(parent="tool", child="panel", p=[0.0, 0.0, 0.006], q=[0.0, 1.0, 0.0, 0.0])
    placed = schemas.SceneObject(name="panel:tip-1", size=[2.0, 2.0, 0.012],
                                 pose=schemas.Pose(parent="world", child="panel:tip-1", p=[-1.1, 1.75, 0.506],
                                                   q=[1, 0, 0, 0]))
    path = [[1.0, 0.0, 1.2], [1.2, 0.5, 1.3], [0.0, 1.5, 1.4]]
    image = np.full((120, 160), 90, np.uint8)
    cv2.circle(image, (80, 60), 30, 250, -1)
    jpeg = cv2.imencode(".jpg", image)[1].tobytes()
    preview = lambda i: schemas.CameraFrame(stamp=float(i), camera="gripper", width=160, height=120,  # noqa: E731
                                            encoding="jpeg", data=jpeg, seq=i)
    with cellkit.bus(cell.cfg, "viztest") as bus:
        bus.publisher(keys.motion_scene_state(cid)).put(
            schemas.SceneState(stamp=1.0, obstacles=[placed], attached="tip", T_tool_panel=grasp))
        bus.publisher(keys.motion_planned(cid)).put(schemas.PlanReply(feasible=True, path_id="p7", tool_path=path))
        time.sleep(0.5)  # kept by viz until a client subscribes
        with Feed(bus, keys.camera_preview(cid, "gripper"), preview, 0.2):
            got = watch(modules, cell, [fx.PARTS_TOPIC, fx.PATH_TOPIC, fx.image_topic("gripper"),
                                        fx.calibration_topic("gripper")])
    parts = {e["id"]: e for e in got["messages"][fx.PARTS_TOPIC][-1]["message"]["entities"]}
    assert parts["held"]["frameId"] == "tool" and parts["held"]["frameLocked"]
    assert parts["held"]["cubes"][0]["size"] == pytest.approx({"x": 2.0, "y": 2.0, "z": 0.012})
    assert parts["obstacle:panel:tip-1"]["frameId"] == "world"
    (line,) = got["messages"][fx.PATH_TOPIC][-1]["message"]["entities"][0]["lines"]
    assert np.allclose([[p.get(k, 0.0) for k in "xyz"] for p in line["points"]], path)
    img = got["messages"][fx.image_topic("gripper")][-1]["message"]
    assert img["format"] == "jpeg" and img["frameId"] == "camera:gripper"
    decoded = cv2.imdecode(np.frombuffer(base64.b64decode(img["data"]), np.uint8), cv2.IMREAD_GRAYSCALE)
    assert decoded.shape == (120, 160) and decoded[60, 80] > 200
    calib = got["messages"][fx.calibration_topic("gripper")][-1]["message"]
    spec = cell.cfg.cell().camera("gripper")
    assert calib["width"] == 160 and calib["K"][0] == pytest.approx(spec.fx * 160 / spec.width)


def test_a_recording_carries_the_scene_in_foxgloves_schemas(tmp_path: Path) -> None:
    """A job's recording holds, beside the bus's JSON, the links' transforms, the scene entities and the camera
    preview in Foxglove's protobuf schemas, each decodable from the schema stored in the file alone (not JSON)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader

    from services.api.recorder import Recorder
    from services.common import config

    cfg = config.load(environ={})
    view = CellScene(cfg.cell())
    r = Recorder(tmp_path, foxglove=fx.Recording(view))
    try:
        r.on_state(schemas.ProcessState(stamp=0.0, state="home", packml="Execute", job="fx"))
        r.offer("/robot/state", schemas.JointState(stamp=1.0, seq=1, position=Q, velocity=[0.0] * 6))
        r.offer("/motion/scene", schemas.SceneState(stamp=1.0, attached="tip", T_tool_panel=schemas.Pose(
            parent="tool", child="panel", p=[0.0, 0.0, 0.006], q=[0.0, 1.0, 0.0, 0.0])))
        jpeg = cv2.imencode(".jpg", np.zeros((48, 64), np.uint8))[1].tobytes()
        r.offer("/camera/gripper/preview", schemas.CameraFrame(stamp=1.0, camera="gripper", width=64, height=48,
                                                               encoding="jpeg", data=jpeg))
        r.on_state(schemas.ProcessState(stamp=2.0, state="stopped", packml="Stopped", job="fx"))
        assert r.flush()
    finally:
        r.close()
    (path,) = tmp_path.glob("fx_*.mcap")
    decoded: dict[str, list[Any]] = {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding != "protobuf":
                continue
            files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
            pool = descriptor_pool.DescriptorPool()
            for file in files.file:
                pool.Add(file)
            kind = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            decoded.setdefault(channel.topic, []).append(kind.FromString(message.data))
    assert {fx.TF_TOPIC, fx.ROBOT_TOPIC, fx.CELL_TOPIC, fx.PARTS_TOPIC, fx.image_topic("gripper")} <= decoded.keys()
    (tf,) = decoded[fx.TF_TOPIC]
    frames = {t.child_frame_id: t for t in tf.transforms}
    link_1 = frames["link_1"].rotation
    assert (link_1.z, link_1.w) == pytest.approx((np.sin(Q[0] / 2), np.cos(Q[0] / 2)))
    held = [e for m in decoded[fx.PARTS_TOPIC] for e in m.entities if e.id == "held"]
    assert held and held[-1].frame_id == "tool"
    (img,) = decoded[fx.image_topic("gripper")]
    assert img.format == "jpeg" and img.data == jpeg
    from services.api.recorder import messages

    assert "/camera/gripper/preview" not in {t for t, _s, _m in messages(path)}  # the image is stored once


def test_the_shipped_layout_is_the_generated_one_and_names_only_real_topics() -> None:
    """docs/foxglove/panel-cell.json is what services.viz.layout writes, and every topic it shows is one viz
    advertises (message paths like ``/ft/wrench.force[0]`` name their topic before the first dot)."""
    import foxglove

    from services.common import config
    from services.viz.layout import layout_json
    from services.viz.service import Viz

    shipped = (Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "panel-cell.json").read_text()
    assert shipped == layout_json(), "regenerate: python -m services.viz.layout > docs/foxglove/panel-cell.json"

    def strings(node: Any) -> Iterator[str]:
        if isinstance(node, dict):
            for k, v in node.items():
                yield k
                yield from strings(v)
        elif isinstance(node, list):
            for v in node:
                yield from strings(v)
        elif isinstance(node, str):
            yield node

    named = {s.split(".", 1)[0] for s in strings(json.loads(shipped)) if s.startswith("/")}
    viz = Viz(config.load(environ={}), foxglove.Context())
    channels = [viz.tf, viz.robot, viz.cell, viz.parts, viz.path, viz.force, viz.joints, *viz.images.values(),
                *viz.calibrations.values(), *viz.json.values()]
    advertised = {c.topic() if callable(c.topic) else c.topic for c in channels}
    assert named and named <= advertised, named - advertised


def test_link_poses_are_right_from_two_threads_at_once() -> None:
    """The api poses links on a bus thread and in its recorder with one CellScene: concurrent calls each get the
    poses of their own joints (the kinematics' tool pose), never a mix."""
    from services.common import config

    cfg = config.load(environ={})
    view, kin = CellScene(cfg.cell()), cfg.cell().kinematics
    rng = np.random.default_rng(1)
    configs = [rng.uniform(-1.0, 1.0, 6) for _ in range(2)]
    expected = [kin.fk(q, "tool") for q in configs]
    wrong: list[int] = []

    def pose(i: int) -> None:
        for _ in range(400):
            frames = {t.child: {"translation": dict(zip("xyz", t.p, strict=True)),
                                "rotation": dict(zip("wxyz", t.q, strict=True)), "parentFrameId": t.parent}
                      for t in view.transforms(configs[i])}
            if not np.allclose(_in_world(frames, "tool"), expected[i], atol=1e-9):
                wrong.append(i)

    threads = [threading.Thread(target=pose, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not wrong
