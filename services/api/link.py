"""The API's view of the cell: latest bus state, and fan-out to WebSocket clients.

Zenoh callbacks run on Zenoh's threads; they only store the latest value and hand already
encoded JSON to each client's event loop with ``call_soon_threadsafe``, so no client can
slow them down. Each client has a bounded queue that drops its oldest message when full:
a slow client loses old telemetry, never blocks the bus. Joint state (250 Hz) is stored as
the latest only and sent to clients at most every ``Settings.ws_period_s``.
"""

from __future__ import annotations

import asyncio
import collections
import threading
import time
from collections.abc import Callable, Iterable
from typing import Annotated, Any, Literal, TypeVar, get_args

import msgspec

from schemas import (
    BoardDetections,
    CameraFrame,
    CommandReply,
    JointState,
    MotionStatus,
    PanelPose,
    PanelRecord,
    PlanReply,
    Pose,
    ProcessCommand,
    ProcessEvent,
    ProcessState,
    SceneState,
    ServiceHealth,
    SpeedOverride,
    TeleopInput,
    Wrench,
    keys,
)
from services.api.recorder import PANELS_TOPIC, Recorder
from services.api.settings import Settings
from services.common.bus import Bus, BusError, QueryTimeout
from services.common.loop import Decimator
from services.common.scene3d import CellScene

R = TypeVar("R")

Topic = Literal["process", "joints", "events", "health", "wrench", "detections", "motion", "links", "scene"]
TOPICS: frozenset[str] = frozenset(get_args(Topic))
_json = msgspec.json.Encoder()


class ServiceDown(BusError):
    """The service a request needs has no liveliness token, or nothing answers on its key."""


class ServiceStatus(msgspec.Struct, kw_only=True):
    """One service as the API sees it."""

    service: str
    expected: bool  # one of the services the cell needs
    alive: bool  # its liveliness token is present
    ok: bool  # alive, reported ok, and its last health is fresh
    age_s: float | None  # since its last health message arrived [s]; None if never
    health: ServiceHealth | None  # its last health message


class HealthSnapshot(msgspec.Struct, kw_only=True):
    ok: bool  # every expected service is ok
    services: list[ServiceStatus]


class ProcessStateSeen(ProcessState, kw_only=True):
    """The process's latest state as the api holds it, and whether it is still the cell's: with the process service
    gone from the bus it is its last word, not the cell's state now."""

    stale: Annotated[bool, msgspec.Meta(description="the process service is not running: its last state, kept")] = False
    stale_since: Annotated[float | None, msgspec.Meta(
        description="UTC time the process service left the bus [s since the epoch]; null while it runs")] = None


def ws_message(topic: str, data: Any) -> str:
    """The JSON text of one WebSocket message: ``{"topic": ..., "data": ...}``."""
    return _json.encode({"topic": topic, "data": data}).decode()


class WsClient:
    """One WebSocket client: its topics and its bounded drop-oldest queue (used on its loop only)."""

    def __init__(self, loop: asyncio.AbstractEventLoop, maxsize: int) -> None:
        self.loop = loop
        self.queue: asyncio.Queue[str] = asyncio.Queue(maxsize)
        self.topics: frozenset[str] = TOPICS
        self.dropped = 0

    def offer(self, text: str) -> None:
        """Queue one message, dropping the oldest when full (call on ``self.loop``)."""
        if self.queue.full():
            self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(text)

    def offer_threadsafe(self, text: str) -> None:
        try:
            self.loop.call_soon_threadsafe(self.offer, text)
        except RuntimeError:  # its loop is closed: the client is leaving
            pass


class CellLink:
    """Owns the API's subscriptions on a :class:`Bus` and its WebSocket clients."""

    def __init__(
        self,
        bus: Bus,
        settings: Settings,
        clock: Callable[[], float] = time.monotonic,
        recorder: Recorder | None = None,
        cameras: Iterable[str] = (),
        view: CellScene | None = None,
    ) -> None:
        self.bus = bus
        self.view = view  # the cell's 3D description: the links' poses for the page's 3D view
        self.settings = settings
        self.recorder = recorder
        self._clock = clock
        self._lock = threading.Lock()
        self._state: ProcessState | None = None
        self._joints: JointState | None = None
        self._wrench: Wrench | None = None
        self._motion: MotionStatus | None = None
        self._scene: SceneState | None = None
        self._located: PanelPose | None = None
        self._detections: dict[str, tuple[BoardDetections, float]] = {}  # camera -> (latest, received at)
        self._joints_ws = Decimator(settings.ws_period_s)
        self._wrench_ws = Decimator(settings.ws_period_s)
        self._steps: dict[int, str] = {}  # index -> name of the current job's steps seen so far
        self._steps_job = ""
        self.waypoints: list[Pose] = []  # the operator's waypoints (guarded by waypoints_lock)
        self.waypoints_lock = threading.Lock()
        self.preview: PlanReply | None = None  # the last plan, for preview and follow
        self._events: collections.deque[ProcessEvent] = collections.deque(maxlen=settings.events_kept)
        self._health: dict[str, tuple[ServiceHealth, float]] = {}  # service -> (message, received at)
        self._alive: set[str] = set()
        self._process_left: float | None = None  # UTC time the process service's token went [s]; None while present
        self._clients: tuple[WsClient, ...] = ()  # replaced, never mutated: read without the lock
        self._dropped_gone = 0  # drops of clients that have left

        cell = settings.cell_id
        bus.subscribe(keys.process_state(cell), ProcessState, self._on_state)
        bus.subscribe(keys.process_events(cell), ProcessEvent, self._on_event)
        bus.subscribe(keys.robot_state_decimated(cell), JointState, self._on_joints)
        bus.subscribe(keys.health_all(cell), ServiceHealth, self._on_health)
        bus.subscribe(keys.wrench(cell), Wrench, self._on_wrench)
        bus.subscribe(keys.motion_status(cell), MotionStatus, self._on_motion)
        bus.subscribe(keys.process_panels(cell), PanelRecord, self._on_panel)
        bus.subscribe(keys.motion_scene_state(cell), SceneState, self._on_scene)
        bus.subscribe(keys.panel_pose(cell), PanelPose, self._on_located)
        bus.subscribe(keys.motion_planned(cell), PlanReply, self._on_planned)
        for camera in cameras:
            bus.subscribe(keys.board_detections(cell, camera), BoardDetections, self._on_detections)
            if recorder is not None:
                bus.subscribe(keys.camera_preview(cell, camera), CameraFrame, self._on_preview)
        self._teleop = bus.publisher(keys.motion_teleop(cell), express=True)
        self._speed = bus.publisher(keys.motion_speed(cell), express=True)
        bus.watch_alive(self._on_alive)

    # ---- what the routes read ----------------------------------------------------------------

    @property
    def process_state(self) -> ProcessState | None:
        return self._state

    def process_seen(self) -> ProcessStateSeen | None:
        """The latest state, marked stale (since when) while the process service is gone."""
        state, since = self._state, self._process_left
        if state is None:
            return None
        return ProcessStateSeen(**msgspec.structs.asdict(state), stale=since is not None, stale_since=since)

    @property
    def joints(self) -> JointState | None:
        return self._joints

    @property
    def wrench(self) -> Wrench | None:
        return self._wrench

    @property
    def motion_status(self) -> MotionStatus | None:
        return self._motion

    def detections(self) -> dict[str, tuple[BoardDetections, float]]:
        """camera -> (its latest detections, their age [s])."""
        now = self._clock()
        with self._lock:
            return {cam: (msg, now - at) for cam, (msg, at) in self._detections.items()}

    def steps(self) -> tuple[str, dict[int, str]]:
        """The current job and the names of its steps seen so far (the process does not publish its list)."""
        with self._lock:
            return self._steps_job, dict(self._steps)

    def events(self, limit: int | None = None) -> list[ProcessEvent]:
        """The last ``limit`` process events, oldest first."""
        with self._lock:
            out = list(self._events)
        if limit is not None:
            out = out[-limit:] if limit > 0 else []
        return out

    @property
    def alive(self) -> frozenset[str]:
        with self._lock:
            return frozenset(self._alive)

    def health(self) -> HealthSnapshot:
        """Every expected service (and any other seen) with liveliness and last health."""
        now = self._clock()
        expected = self.settings.expected_services
        with self._lock:
            alive = set(self._alive)
            health = dict(self._health)
        names = list(expected) + sorted((alive | health.keys()) - set(expected))
        services = []
        for name in names:
            msg, received = health.get(name, (None, None))
            age = None if received is None else now - received
            up = name in alive
            ok = up and msg is not None and msg.ok and age is not None and age <= self.settings.health_stale_s
            status = ServiceStatus(service=name, expected=name in expected, alive=up, ok=ok, age_s=age, health=msg)
            services.append(status)
        return HealthSnapshot(ok=all(s.ok for s in services if s.expected), services=services)

    def command(self, command: ProcessCommand) -> CommandReply:
        """Send a command to process and wait for its reply (blocking: call from a thread pool).

        Raises :class:`ServiceDown`, or the bus's ``QueryTimeout`` / ``QueryFailed``.
        """
        if "process" not in self.alive:
            raise ServiceDown("the process service is not running (no liveliness token)")
        key, timeout = keys.process_command(self.settings.cell_id), self.settings.command_timeout_s
        return self.query("process", key, command, CommandReply, timeout)

    def query(self, service: str | None, key: str, request: Any, reply_type: type[R], timeout: float) -> R:
        """Query ``key`` (served by ``service``, if known) with a deadline (blocking: call from a thread pool).

        Raises :class:`ServiceDown` when ``service`` has no liveliness token or nothing answers on
        ``key`` at all (the query ends at once), :class:`QueryTimeout` when the answer is late.
        """
        if service is not None and service not in self.alive:
            raise ServiceDown(f"the {service} service is not running (no liveliness token)")
        t0 = time.monotonic()
        try:
            return self.bus.query(key, request, reply_type, timeout=timeout)
        except QueryTimeout:
            if time.monotonic() - t0 < 0.5 * timeout:  # no queryable matched: zenoh ends the query at once
                raise ServiceDown(f"nothing answers on {key} ({service or 'its service'} does not serve it)") from None
            raise

    def teleop(self, sample: TeleopInput) -> None:
        """Forward one jog sample to motion (express, dropped rather than queued when congested)."""
        self._teleop.put(sample)

    def speed(self, sample: SpeedOverride) -> None:
        self._speed.put(sample)

    # ---- WebSocket clients ------------------------------------------------------------------

    def connect(self, loop: asyncio.AbstractEventLoop | None = None) -> WsClient:
        """Register a client on ``loop`` (default: the running loop), queued the current state."""
        client = WsClient(loop or asyncio.get_running_loop(), self.settings.ws_queue)
        with self._lock:
            self._clients = (*self._clients, client)
        self._send_snapshot(client, TOPICS)
        return client

    def disconnect(self, client: WsClient) -> None:
        with self._lock:
            self._clients = tuple(c for c in self._clients if c is not client)
            self._dropped_gone += client.dropped

    def subscribe(self, client: WsClient, topics: Iterable[str]) -> None:
        """Send only ``topics`` to ``client`` from now on; acknowledged, then their current state."""
        wanted = frozenset(topics)
        unknown = wanted - TOPICS
        if unknown:
            raise ValueError(f"unknown topics {sorted(unknown)}; known: {sorted(TOPICS)}")
        client.topics = wanted
        client.offer_threadsafe(ws_message("subscribed", {"topics": sorted(wanted)}))
        self._send_snapshot(client, wanted)

    @property
    def client_count(self) -> int:
        return len(self._clients)

    @property
    def dropped(self) -> int:
        """Messages dropped for slow clients, since start [count]."""
        return self._dropped_gone + sum(c.dropped for c in self._clients)

    def probe(self) -> dict[str, object]:
        """The API's own health fields (for :class:`services.common.service.Health`)."""
        counters = {"ws_clients": float(self.client_count), "ws_dropped": float(self.dropped)}
        if self.recorder is not None:
            counters |= {"recorder_dropped": float(self.recorder.dropped),
                         "recorder_written": float(self.recorder.written)}
        return {"counters": counters}

    def links(self) -> dict[str, Any] | None:
        """The links' (and cameras') frames at the last joint state: ``{"stamp", "frames": [Transform, ...]}``."""
        js = self._joints
        if self.view is None or js is None:
            return None
        return {"stamp": js.stamp, "frames": [*self.view.transforms(js.position), *self.view.static_transforms()]}

    def scene(self) -> dict[str, Any]:
        """What motion's collision model holds and the panel vision located last (the page draws both)."""
        return {"scene": self._scene, "located": self._located}

    def _send_snapshot(self, client: WsClient, topics: frozenset[str]) -> None:
        latest: dict[str, Any] = {"process": self.process_seen(), "joints": self._joints, "wrench": self._wrench,
                                  "motion": self._motion,
                                  "links": self.links() if "links" in topics else None, "scene": self.scene()}
        if "health" in topics:
            latest["health"] = self.health()
        for topic, data in latest.items():
            if topic in topics and data is not None:
                client.offer_threadsafe(ws_message(topic, data))

    def _fan_out(self, topic: str, data: Any) -> None:
        """Queue ``data`` (or, if callable, what it returns) to every client of ``topic``."""
        targets = [c for c in self._clients if topic in c.topics]
        if not targets:
            return
        text = ws_message(topic, data() if callable(data) else data)
        for client in targets:
            client.offer_threadsafe(text)

    # ---- bus callbacks (Zenoh threads) --------------------------------------------------------

    def _on_state(self, msg: ProcessState) -> None:
        self._state = msg
        with self._lock:
            if msg.job != self._steps_job:
                self._steps_job, self._steps = msg.job, {}
            if msg.step and msg.step_index < msg.step_count:
                self._steps[msg.step_index] = msg.step
        if self.recorder is not None:
            self.recorder.on_state(msg)
        self._fan_out("process", msg)

    def _on_event(self, msg: ProcessEvent) -> None:
        with self._lock:
            self._events.append(msg)
        if self.recorder is not None:
            self.recorder.offer("/process/events", msg)
        self._fan_out("events", msg)

    def _on_joints(self, msg: JointState) -> None:
        self._joints = msg
        if self.recorder is not None:
            self.recorder.offer("/robot/state", msg)
        if self._joints_ws(self._clock()):
            self._fan_out("joints", msg)
            self._fan_out("links", self.links)

    def _on_wrench(self, msg: Wrench) -> None:
        self._wrench = msg
        if self.recorder is not None:
            self.recorder.offer("/ft/wrench", msg)
        if self._wrench_ws(self._clock()):
            self._fan_out("wrench", msg)

    def _on_panel(self, msg: PanelRecord) -> None:
        if self.recorder is not None:
            self.recorder.offer(PANELS_TOPIC, msg)  # never decimated: one per step of a panel

    def _on_scene(self, msg: SceneState) -> None:
        changed = self._scene is None or (msg.obstacles, msg.attached, msg.T_tool_panel) != (
            self._scene.obstacles, self._scene.attached, self._scene.T_tool_panel)
        self._scene = msg
        if changed:  # motion repeats its scene every few seconds; the recording and the page want changes
            if self.recorder is not None:
                self.recorder.offer("/motion/scene", msg)
            self._fan_out("scene", self.scene)

    def _on_located(self, msg: PanelPose) -> None:
        self._located = msg
        if self.recorder is not None:
            self.recorder.offer("/vision/panel_pose", msg)
        self._fan_out("scene", self.scene)

    def _on_planned(self, msg: PlanReply) -> None:
        if self.recorder is not None:
            self.recorder.offer("/motion/plan", msg)

    def _on_preview(self, msg: CameraFrame) -> None:
        if self.recorder is not None:
            self.recorder.offer(f"/camera/{msg.camera}/preview", msg)

    def _on_motion(self, msg: MotionStatus) -> None:
        self._motion = msg
        if self.recorder is not None:
            self.recorder.offer("/motion/status", msg)
        self._fan_out("motion", msg)

    def _on_detections(self, msg: BoardDetections) -> None:
        with self._lock:
            self._detections[msg.camera] = (msg, self._clock())
        if self.recorder is not None:
            self.recorder.offer(f"/vision/{msg.camera}/boards", msg)
        self._fan_out("detections", msg)

    def _on_health(self, msg: ServiceHealth) -> None:
        with self._lock:
            self._health[msg.service] = (msg, self._clock())
        self._fan_out("health", self.health)

    def _on_alive(self, service: str, alive: bool) -> None:
        with self._lock:
            (self._alive.add if alive else self._alive.discard)(service)
        if service == "process":
            self._process_left = None if alive else time.time()
            if not alive and self._state is not None:
                self._fan_out("process", self.process_seen)  # the page shows the last state as such
        self._fan_out("health", self.health)
