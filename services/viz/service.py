"""The cell in Foxglove while it runs: robot, gripper, panels, nests, walls, the planned path, cameras, wrench, state.

A Foxglove WebSocket server (the ``foxglove-sdk``; port 8765 by default) fed from the bus. It accepts nothing from
its clients (no client publishing, no services, no parameters): a view, never a control. A bus stream is
subscribed to only while some client subscribes to a channel it feeds (:class:`Stream`), so an unwatched cell pays
nothing for it. The shapes come from ``services.common.scene3d``, the schemas from
``services.common.foxglove_scene`` (the recordings use the same), the layout is ``docs/foxglove/panel-cell.json``.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import foxglove
import foxglove.channels as fc
import msgspec
from foxglove.websocket import ChannelView, Client, ServerListener

import schemas
from schemas import keys
from services.common import foxglove_scene as fx
from services.common.bus import Bus, Subscription
from services.common.config import CellConfig
from services.common.loop import Decimator
from services.common.scene3d import CellScene
from services.common.service import Health

log = logging.getLogger("viz")
STATIC_REPEAT_S = 5.0  # the cell's fixed shapes and transforms are sent again this often (late or seeking clients)
_json = msgspec.json.Encoder()


class Viz:
    """Bus messages in (the ``on_*`` methods), Foxglove channels out."""

    def __init__(self, config: CellConfig, context: foxglove.Context | None = None) -> None:
        self.config = config
        self.view = CellScene(config.cell())
        ctx = context
        self.tf = fc.FrameTransformsChannel(fx.TF_TOPIC, context=ctx)
        self.robot = fc.SceneUpdateChannel(fx.ROBOT_TOPIC, context=ctx)
        self.cell = fc.SceneUpdateChannel(fx.CELL_TOPIC, context=ctx)
        self.parts = fc.SceneUpdateChannel(fx.PARTS_TOPIC, context=ctx)
        self.path = fc.SceneUpdateChannel(fx.PATH_TOPIC, context=ctx)
        self.force = fc.SceneUpdateChannel(fx.WRENCH_SCENE_TOPIC, context=ctx)
        self.joints = fc.JointStatesChannel(fx.JOINTS_TOPIC, context=ctx)
        self.images = {c.name: fc.CompressedImageChannel(fx.image_topic(c.name), context=ctx)
                       for c in config.description.cameras}
        self.calibrations = {c.name: fc.CameraCalibrationChannel(fx.calibration_topic(c.name), context=ctx)
                             for c in config.description.cameras}
        self.json = {topic: foxglove.Channel(topic, schema=msgspec.json.decode(fx.json_schema(kind)), context=ctx)
                     for topic, kind in fx.JSON_TOPICS.items()}
        settings = config.viz
        self._tf_due, self._wrench_due = Decimator(1.0 / settings.tf_hz), Decimator(1.0 / settings.wrench_hz)
        self._lock = threading.Lock()
        self._scene = schemas.SceneState(stamp=0.0)
        self._located: schemas.PanelPose | None = None
        self._plan: schemas.PlanReply | None = None
        self._static_transforms = self.view.static_transforms()
        self.logged = 0
        self.subscriptions = 0

    # ---- bus in ------------------------------------------------------------------------------

    def on_joints(self, js: schemas.JointState) -> None:
        if not self._tf_due(time.monotonic()):
            return
        now = time.time_ns()
        self.tf.log(fx.transforms([*self.view.transforms(js.position), *self._static_transforms], now), log_time=now)
        self.joints.log(fx.joints(self.view.joint_names, js, now), log_time=now)
        self.logged += 2

    def on_wrench(self, wrench: schemas.Wrench) -> None:
        channel = self.json["/ft/wrench"]
        if not self._wrench_due(time.monotonic()):
            return
        now = time.time_ns()
        channel.log(_json.encode(wrench), log_time=now)
        self.force.log(fx.wrench_arrow(wrench, now), log_time=now)
        self.logged += 2

    def on_scene(self, state: schemas.SceneState) -> None:
        with self._lock:
            changed = state.obstacles != self._scene.obstacles or state.attached != self._scene.attached \
                or state.T_tool_panel != self._scene.T_tool_panel
            self._scene = state
        if changed:
            self.log_parts()

    def on_panel(self, panel: schemas.PanelPose) -> None:
        with self._lock:
            self._located = panel
        self.log_parts()

    def on_plan(self, plan: schemas.PlanReply) -> None:
        with self._lock:
            self._plan = plan
        if self.path.has_sinks():
            now = time.time_ns()
            self.path.log(fx.path(plan, now), log_time=now)
            self.logged += 1

    def on_preview(self, frame: schemas.CameraFrame) -> None:
        image = self.images.get(frame.camera)
        if image is None or not image.has_sinks():
            return
        now = time.time_ns()
        image.log(fx.image(frame, now), log_time=now)
        spec = self.view.cell.camera(frame.camera)
        self.calibrations[frame.camera].log(fx.calibration(spec, frame.width, frame.height, now), log_time=now)
        self.logged += 2

    def json_logger(self, topic: str) -> Callable[[Any], None]:
        channel = self.json[topic]

        def log_json(msg: Any) -> None:
            if channel.has_sinks():
                channel.log(_json.encode(msg), log_time=time.time_ns())
                self.logged += 1

        return log_json

    # ---- what does not change often --------------------------------------------------------

    def log_parts(self) -> None:
        if not self.parts.has_sinks():
            return
        with self._lock:
            state, located = self._scene, self._located
        now = time.time_ns()
        self.parts.log(fx.parts(self.view, state, located, now), log_time=now)
        self.logged += 1

    def log_static(self) -> None:
        """The fixed shapes, the robot's shapes (they ride on its link frames), the parts and the last path."""
        now = time.time_ns()
        if self.robot.has_sinks():
            self.robot.log(fx.scene(self.view.robot_shapes(), now), log_time=now)
            self.logged += 1
        if self.cell.has_sinks():
            self.cell.log(fx.scene(self.view.cell_shapes(), now), log_time=now)
            self.logged += 1
        self.log_parts()
        with self._lock:
            plan = self._plan
        if plan is not None and self.path.has_sinks():
            self.path.log(fx.path(plan, now), log_time=now)
            self.logged += 1


class Stream:
    """A bus stream viz reads only while a client subscribes to a channel it feeds: declared on the first such
    subscription, undeclared after the last one ends, so an unwatched cell pays nothing for it."""

    def __init__(self, declare: Callable[[], Subscription], feeds: set[str]) -> None:
        self.declare, self.feeds = declare, feeds
        self.subscription: Subscription | None = None


class Listener(ServerListener):
    """Declares the streams clients watch, and sends the fixed scene as soon as a client subscribes to it."""

    def __init__(self, viz: Viz, streams: list[Stream] | None = None) -> None:
        self.viz = viz
        self.streams = streams or []
        self._static = {fx.ROBOT_TOPIC, fx.CELL_TOPIC, fx.PARTS_TOPIC, fx.PATH_TOPIC}
        self._watching: dict[str, int] = {}  # topic -> subscriptions of clients
        self._lock = threading.Lock()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.viz.subscriptions += 1
        with self._lock:
            self._watching[channel.topic] = self._watching.get(channel.topic, 0) + 1
            for stream in self.streams:
                if stream.subscription is None and channel.topic in stream.feeds:
                    stream.subscription = stream.declare()
        if channel.topic in self._static:
            # on the SDK's thread, after the subscription took: the next log reaches this client
            threading.Timer(0.05, self.viz.log_static).start()

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        self.viz.subscriptions -= 1
        with self._lock:
            self._watching[channel.topic] = max(0, self._watching.get(channel.topic, 0) - 1)
            for stream in self.streams:
                if stream.subscription is not None and not any(self._watching.get(t) for t in stream.feeds):
                    stream.subscription.undeclare()
                    stream.subscription = None

    @property
    def streams_declared(self) -> int:
        return sum(s.subscription is not None for s in self.streams)


def main(config: CellConfig, stop: threading.Event) -> None:
    settings = config.viz
    cid = config.cell_id
    context = foxglove.Context()
    viz = Viz(config, context)
    with Bus(config, "viz") as bus:
        # the parts' state is always kept (a client subscribing later gets it at once); the streams on demand
        bus.subscribe(keys.motion_scene_state(cid), schemas.SceneState, viz.on_scene)
        bus.subscribe(keys.motion_planned(cid), schemas.PlanReply, viz.on_plan)
        bus.subscribe(keys.panel_pose(cid), schemas.PanelPose, viz.on_panel)
        streams = [
            Stream(lambda: bus.subscribe(keys.robot_state_decimated(cid), schemas.JointState, viz.on_joints),
                   {fx.TF_TOPIC, fx.JOINTS_TOPIC}),
            Stream(lambda: bus.subscribe(keys.wrench(cid), schemas.Wrench, viz.on_wrench),
                   {"/ft/wrench", fx.WRENCH_SCENE_TOPIC}),
            Stream(lambda: bus.subscribe(keys.process_state(cid), schemas.ProcessState,
                                         viz.json_logger("/process/state")),
                   {"/process/state"}),
            Stream(lambda: bus.subscribe(keys.motion_status(cid), schemas.MotionStatus,
                                         viz.json_logger("/motion/status")),
                   {"/motion/status"}),
        ]
        for camera in config.description.cameras:
            streams.append(Stream(functools.partial(bus.subscribe, keys.camera_preview(cid, camera.name),
                                                    schemas.CameraFrame, viz.on_preview),
                                  {fx.image_topic(camera.name), fx.calibration_topic(camera.name)}))
        listener = Listener(viz, streams)
        server = foxglove.start_server(name=f"panel-cell {cid}", host=settings.host, port=settings.port,
                                       context=context, server_listener=listener)
        log.info("viz: Foxglove WebSocket server on ws://%s:%d", settings.host, server.port)

        def probe() -> dict[str, object]:
            return {"counters": {"subscriptions": float(viz.subscriptions), "logged": float(viz.logged),
                                 "streams_declared": float(listener.streams_declared), "port": float(server.port)}}

        try:
            with Health(bus, probe):
                while not stop.wait(STATIC_REPEAT_S):
                    viz.log_static()
        finally:
            server.stop()
