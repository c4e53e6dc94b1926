"""Properties of services.api: REST, problem details, WebSocket fan-out, against a real in-process bus.

A Zenoh router session is opened once for the module; each test gets its own cell id, so
liveliness tokens and messages of one test never reach another.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import itertools
import json
import queue
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import httpx
import msgspec
import pytest
import zenoh
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketTestSession

from schemas import (
    CommandReply,
    JobRequest,
    JointState,
    ProcessCommand,
    ProcessCommandKind,
    ProcessEvent,
    ProcessState,
    keys,
)
from services.api import service as api_service
from services.api.app import create_app
from services.api.link import CellLink
from services.api.settings import EXPECTED_SERVICES, Settings
from services.common.bus import Bus, zenoh_config
from services.common.config import CellConfig, load
from services.common.service import Health
from services.process.service import Process
from services.process.store import Store
from tests.test_process_fakes import FakeCell

PROBLEM_JSON = "application/problem+json"
T = TypeVar("T")
_seqs = itertools.count(1)  # JointState.seq, unique over the module


# ---- helpers --------------------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def wait_until(predicate: Callable[[], T | None], what: str, timeout: float = 2.0) -> T:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if value := predicate():
            return value
        time.sleep(0.01)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def assert_problem(response: httpx.Response, status: int) -> dict[str, Any]:
    """The response is an RFC 9457 problem details document with ``status``."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith(PROBLEM_JSON)
    body: dict[str, Any] = response.json()
    assert {"type", "title", "status", "detail"} <= body.keys()
    assert body["status"] == status
    return body


class WsReader:
    """Reads a test WebSocket on a thread, so the test can wait for messages with a deadline."""

    def __init__(self, ws: WebSocketTestSession) -> None:
        self.ws = ws
        self.messages: queue.Queue[dict[str, Any]] = queue.Queue()
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self) -> None:
        try:
            while True:
                self.messages.put(self.ws.receive_json())
        except Exception:  # noqa: BLE001 - the socket closed
            return

    def next(self, topic: str, timeout: float = 2.0, where: Callable[[Any], bool] = lambda _d: True) -> Any:
        """The data of the next message on ``topic`` satisfying ``where`` (others are skipped)."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                msg = self.messages.get(timeout=left)
            except queue.Empty:
                break
            if msg["topic"] == topic and where(msg["data"]):
                return msg["data"]
        raise AssertionError(f"no {topic!r} message within {timeout} s")

    def drain(self, settle: float = 0.2) -> list[dict[str, Any]]:
        """Every message that arrives until none has for ``settle`` [s]."""
        out = []
        while True:
            try:
                out.append(self.messages.get(timeout=settle))
            except queue.Empty:
                return out


def joint_state(seq: int) -> JointState:
    return JointState(stamp=seq * 0.004, seq=seq, position=[0.01 * seq, 0.2, -0.3, 0.0, 1.57, 0.0], velocity=[0.0] * 6)


def seq_is(seq: int) -> Callable[[Any], bool]:
    """Matches the JSON of the JointState numbered ``seq``."""
    return lambda data: bool(data["seq"] == seq)


class ManualClock:
    """A clock the test moves [s]."""

    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


class RobotTime:
    """A link's clock that reads the stamp of the latest joint state the link stored [s] (0 before any): the link
    stores each one before it reads its clock for the decimation, so that runs on the robot's time, which the
    test's messages set, however fast they are delivered."""

    def __init__(self) -> None:
        self.link: CellLink | None = None

    def __call__(self) -> float:
        joints = self.link.joints if self.link is not None else None
        return joints.stamp if joints is not None else 0.0


PACKML = {"home": "Idle", "localize": "Execute", "held": "Held", "stopped": "Stopped"}


class FakeProcess:
    """The process service reduced to four transitions: answers commands, publishes its state."""

    def __init__(self, cfg: CellConfig) -> None:
        self.bus = Bus(cfg, "process")
        self.state = "home"
        self.commands: list[ProcessCommand] = []
        self._pub = self.bus.publisher(keys.process_state(cfg.cell_id), drop=False)
        self._events = self.bus.publisher(keys.process_events(cfg.cell_id), drop=False)
        self.bus.queryable(keys.process_command(cfg.cell_id), ProcessCommand, self._on_command)
        # jobs are the real process's, on a cell of fakes and a store in memory (it runs no job here)
        self.jobs = Process(cfg, FakeCell(cfg), store=Store(":memory:"))
        self.bus.queryable(keys.process_jobs(cfg.cell_id), JobRequest, self.jobs.jobs_request)
        self.bus.declare_alive()

    def _on_command(self, cmd: ProcessCommand) -> CommandReply:
        self.commands.append(cmd)
        allowed = {
            ProcessCommandKind.START: ("home", "localize"),
            ProcessCommandKind.PAUSE: ("localize", "held"),
            ProcessCommandKind.RESUME: ("held", "localize"),
            ProcessCommandKind.ABORT: (self.state, "stopped"),
        }
        before, after = allowed.get(cmd.command, ("", ""))
        if self.state != before:
            return CommandReply(accepted=False, state=self.state,
                                reason=f"cannot {cmd.command.value} in state {self.state}")
        self.state = after
        self.publish_state()
        return CommandReply(accepted=True, state=self.state)

    def publish_state(self) -> ProcessState:
        msg = ProcessState(stamp=time.monotonic(), state=self.state, packml=PACKML[self.state], step="localize",
                           job="two_panels", step_index=1, step_count=11)  # fmt: skip
        self._pub.put(msg)
        return msg

    def publish_event(self, text: str) -> None:
        self._events.put(ProcessEvent(stamp=time.monotonic(), kind="info", text=text, state=self.state))


# ---- fixtures -------------------------------------------------------------------------------
# Opening a peer session takes up to 0.5 s once other peers exist (it waits to connect to the
# peers it is told about), so the sessions live for the module: one cell with the fake process
# and robot running, one where only the API runs.


@dataclasses.dataclass
class Api:
    cfg: CellConfig
    settings: Settings
    link: CellLink
    client: TestClient
    clock: Callable[[], float]  # the link's


@pytest.fixture(scope="module")
def endpoint() -> Iterator[str]:
    """A Zenoh router on a free loopback port, for the whole module."""
    ep = json.dumps([f"tcp/127.0.0.1:{free_port()}"])
    cfg = load(environ={"CELL__BUS__ROUTER_LISTEN": ep, "CELL__BUS__CONNECT": ep, "CELL__CELL_ID": "apitest"})
    router = zenoh.open(zenoh_config(cfg.bus, router=True))
    try:
        yield ep
    finally:
        router.close()


def cell_config(endpoint: str, cell_id: str) -> CellConfig:
    return load(environ={"CELL__BUS__ROUTER_LISTEN": endpoint, "CELL__BUS__CONNECT": endpoint,
                         "CELL__CELL_ID": cell_id})


@contextlib.contextmanager
def api_on(cfg: CellConfig, clock: Callable[[], float] = time.monotonic, **overrides: Any) -> Iterator[Api]:
    """The API's link (on ``clock``) and app on ``cfg``'s cell (development mode, files in a temporary directory),
    with a TestClient."""
    with tempfile.TemporaryDirectory(prefix="apitest") as tmp:
        settings = dataclasses.replace(
            Settings.from_config(cfg, environ={}), command_timeout_s=0.3, query_timeout_s=0.5, snapshot_timeout_s=1.0,
            audit_log=Path(tmp) / "audit.jsonl", recordings_dir=Path(tmp) / "recordings", **overrides,
        )  # fmt: skip
        with Bus(cfg, "api") as bus:
            recorder = api_service.recorder_of(settings)
            link = CellLink(bus, settings, clock=clock, recorder=recorder,
                            cameras=[c.name for c in cfg.description.cameras])
            bus.declare_alive()
            try:
                with TestClient(create_app(link, settings, cfg)) as client:
                    yield Api(cfg, settings, link, client, clock)
            finally:
                if recorder is not None:
                    recorder.close()


@pytest.fixture(scope="module")
def bare(endpoint: str) -> Iterator[Api]:
    """A cell where only the API runs; its link's clock is a :class:`ManualClock`."""
    with api_on(cell_config(endpoint, "apitest_bare"), clock=ManualClock()) as api:
        yield api


@pytest.fixture(scope="module")
def cell(endpoint: str) -> Iterator[Api]:
    """A cell with the API; see ``process`` and ``robot`` for the other services."""
    with api_on(cell_config(endpoint, "apitest")) as api:
        yield api


@pytest.fixture(scope="module")
def _process(cell: Api) -> Iterator[FakeProcess]:
    fake = FakeProcess(cell.cfg)
    try:
        wait_until(lambda: "process" in cell.link.alive, "the fake process's liveliness token")
        wait_until(lambda: fake.publish_state() and cell.link.process_state, "a first process state at the link")
        yield fake
    finally:
        fake.bus.close()


@pytest.fixture
def process(_process: FakeProcess) -> FakeProcess:
    """The fake process service of ``cell``, at home with no command received."""
    _process.state, _process.commands = "home", []
    return _process


@pytest.fixture(scope="module")
def robot(cell: Api) -> Iterator[Callable[[JointState], None]]:
    """``put(JointState)`` on ``cell``'s robot state key, as egm_gateway does."""
    with Bus(cell.cfg, "egm_gateway") as bus:
        bus.declare_alive()
        put = bus.publisher(keys.robot_state_decimated(cell.cfg.cell_id), express=True, drop=False).put
        wait_until(lambda: put(joint_state(next(_seqs))) or cell.link.joints, "a first joint state at the link")
        yield put


@pytest.fixture
def client(cell: Api) -> TestClient:
    return cell.client


@pytest.fixture
def link(cell: Api) -> CellLink:
    return cell.link


@pytest.fixture
def settings(cell: Api) -> Settings:
    return cell.settings


# ---- REST -----------------------------------------------------------------------------------


def services_of(client: TestClient) -> dict[str, Any]:
    return {s["service"]: s for s in client.get("/api/v1/health").json()["services"]}


def test_health_lists_alive_services(bare: Api) -> None:
    """Every expected service is listed; alive follows liveliness, health carries the last message and its age (on
    the link's clock), and a health older than health_stale_s is not ok."""
    assert isinstance(bare.clock, ManualClock)
    probe: dict[str, Any] = {"loop_hz": 2.0, "counters": {"transitions": 3.0}}
    with Bus(bare.cfg, "process") as bus:
        health = Health(bus, lambda: probe, period=0.2)
        with health:
            wait_until(lambda: services_of(bare.client)["process"]["health"], "the process's health in GET /health")
        # its thread has stopped; one last message, seen last at the link (one publisher keeps its order)
        probe["counters"] = {"transitions": 4.0}
        health.publish_now()
        last = wait_until(lambda: (s := services_of(bare.client)["process"])["health"]["counters"]["transitions"] == 4.0
                          and s, "the last health at the link")
        assert last["age_s"] == 0.0  # the clock has not moved since it arrived
        bare.clock.t += 0.75
        body = bare.client.get("/api/v1/health").json()
        bare.clock.t += bare.settings.health_stale_s
        stale = services_of(bare.client)["process"]
    by_name = {s["service"]: s for s in body["services"]}
    assert set(EXPECTED_SERVICES) <= by_name.keys()
    assert by_name["process"]["alive"] and by_name["process"]["ok"]
    assert by_name["process"]["health"]["loop_hz"] == 2.0
    assert by_name["process"]["health"]["counters"] == {"transitions": 4.0}
    assert by_name["process"]["age_s"] == 0.75
    assert stale["alive"] and not stale["ok"] and stale["age_s"] == 0.75 + bare.settings.health_stale_s
    assert by_name["api"]["alive"]  # its own token
    assert not by_name["motion"]["alive"] and not by_name["motion"]["ok"] and by_name["motion"]["health"] is None
    assert body["ok"] is False  # motion, vision, ... are not running

    wait_until(lambda: "process" not in bare.link.alive, "the process's token to go")
    gone = services_of(bare.client)["process"]
    assert not gone["alive"] and not gone["ok"] and gone["health"] is not None  # the last health is kept


def test_process_state_is_503_before_any(bare: Api) -> None:
    """GET /process before the process published anything is a 503 problem."""
    assert_problem(bare.client.get("/api/v1/process"), 503)


def test_process_state_is_the_published_one(client: TestClient, process: FakeProcess) -> None:
    """GET /process returns the latest ProcessState the process service published."""
    published = msgspec.to_builtins(process.publish_state()) | {"stale": False, "stale_since": None}
    wait_until(lambda: client.get("/api/v1/process").json() == published, "GET /process to be the published state")
    response = client.get("/api/v1/process")
    assert response.status_code == 200 and response.json() == published


def test_process_state_is_marked_stale_while_the_process_is_gone(endpoint: str) -> None:
    """With the process service gone from the bus, GET /process still answers its last state, marked stale since the
    moment its token went; a page connecting then gets it so marked; the process back makes it current again."""
    with api_on(cell_config(endpoint, "apitest_stale")) as api:
        fake = FakeProcess(api.cfg)
        try:
            wait_until(lambda: fake.publish_state() and api.link.process_state, "a first process state at the link")
            assert api.client.get("/api/v1/process").json()["stale"] is False
            before = time.time()
            fake.bus.close()
            wait_until(lambda: "process" not in api.link.alive, "the process's token to go")
            after = time.time()
            body = api.client.get("/api/v1/process").json()
            assert body["stale"] is True and before <= body["stale_since"] <= after and body["state"] == "home"
            with api.client.websocket_connect("/api/v1/ws") as ws:
                first = WsReader(ws).next("process")
                assert first["stale"] is True and first["stale_since"] == body["stale_since"]
        finally:
            fake.bus.close()
        again = FakeProcess(api.cfg)
        try:
            wait_until(lambda: "process" in api.link.alive, "the process back")
            body = api.client.get("/api/v1/process").json()
            assert body["stale"] is False and body["stale_since"] is None
        finally:
            again.bus.close()


def test_command_round_trips(client: TestClient, process: FakeProcess) -> None:
    """POST /process/commands reaches process as a ProcessCommand and returns its CommandReply."""
    response = client.post(
        "/api/v1/process/commands", json={"command": "start", "job": "two_panels"}, headers={"X-Operator": "ana"}
    )
    assert response.status_code == 200, response.text
    assert response.json() == {"accepted": True, "state": "localize", "reason": ""}
    assert process.commands == [ProcessCommand(command=ProcessCommandKind.START, job="two_panels", user="ana")]


def test_rejected_command_is_409(client: TestClient, process: FakeProcess) -> None:
    """A command the process rejects is a 409 problem carrying the process's reason and state."""
    body = assert_problem(client.post("/api/v1/process/commands", json={"command": "resume"}), 409)
    assert body["detail"] == "cannot resume in state home"
    assert body["state"] == "home"
    assert [c.command for c in process.commands] == [ProcessCommandKind.RESUME]


@pytest.mark.parametrize(
    "body",
    [{"command": "fly"}, {}, {"command": "start", "job": 3}, {"command": "start", "colour": "red"}, "start"],
)
def test_malformed_command_is_422(client: TestClient, process: FakeProcess, body: object) -> None:
    """A malformed command body is a 422 problem listing the errors, and never reaches the process."""
    problem = assert_problem(client.post("/api/v1/process/commands", json=body), 422)
    assert problem["errors"] and all({"loc", "msg", "type"} <= e.keys() for e in problem["errors"])
    assert process.commands == []


def test_non_json_command_is_422(client: TestClient, process: FakeProcess) -> None:
    """A body that is not JSON is a 422 problem."""
    response = client.post("/api/v1/process/commands", content=b"{start", headers={"content-type": "application/json"})
    assert_problem(response, 422)
    assert process.commands == []


def test_command_without_process_is_503(bare: Api) -> None:
    """With no process service alive a command is a 503 problem."""
    body = assert_problem(bare.client.post("/api/v1/process/commands", json={"command": "start"}), 503)
    assert "process" in body["detail"]


def test_command_unanswered_is_504(bare: Api) -> None:
    """A process that does not answer within the deadline is a 504 problem: not before the deadline, and before
    the process's answer (it answers only once the API has)."""
    release, order = threading.Event(), []

    def answer_late(_cmd: ProcessCommand) -> CommandReply:
        release.wait(30 * bare.settings.command_timeout_s)  # an API waiting for this would answer 200
        order.append("process")
        return CommandReply(accepted=True, state="localize")

    with Bus(bare.cfg, "process") as silent:
        silent.queryable(keys.process_command(bare.cfg.cell_id), ProcessCommand, answer_late)
        silent.declare_alive()
        wait_until(lambda: "process" in bare.link.alive, "the silent process's token")
        t0 = time.monotonic()
        try:
            response = bare.client.post("/api/v1/process/commands", json={"command": "start"})
            order.append("api")
            elapsed = time.monotonic() - t0
        finally:
            release.set()
    wait_until(lambda: "process" not in bare.link.alive, "the silent process's token to go")
    assert_problem(response, 504)
    assert order[0] == "api"
    assert elapsed >= 0.8 * bare.settings.command_timeout_s  # a lower bound: a slow machine only lengthens it


def test_events_keep_the_last_200(client: TestClient, process: FakeProcess) -> None:
    """GET /process/events returns the last 200 events oldest first; ``limit`` keeps the newest."""
    for i in range(250):
        process.publish_event(f"e{i}")
    wait_until(lambda: [e["text"] for e in client.get("/api/v1/process/events?limit=1").json()["data"]] == ["e249"],
               "e249")
    body = client.get("/api/v1/process/events").json()
    assert body["count"] == 200
    assert [e["text"] for e in body["data"]] == [f"e{i}" for i in range(50, 250)]
    recent = client.get("/api/v1/process/events", params={"limit": 3}).json()
    assert [e["text"] for e in recent["data"]] == ["e247", "e248", "e249"]


def test_unknown_route_is_404_problem(client: TestClient) -> None:
    """Errors outside the routes (404) are problem details too."""
    assert_problem(client.get("/api/v1/nothing-here"), 404)


OPERATIONS = {
    "get_health": ("/api/v1/health", "get"),
    "get_process": ("/api/v1/process", "get"),
    "get_process_steps": ("/api/v1/process/steps", "get"),
    "get_process_events": ("/api/v1/process/events", "get"),
    "post_process_command": ("/api/v1/process/commands", "post"),
    "post_job": ("/api/v1/jobs", "post"),
    "get_jobs": ("/api/v1/jobs", "get"),
    "get_job": ("/api/v1/jobs/{job_id}", "get"),
    "get_job_records": ("/api/v1/jobs/{job_id}/records", "get"),
    "post_job_start": ("/api/v1/jobs/{job_id}/start", "post"),
    "post_job_cancel": ("/api/v1/jobs/{job_id}/cancel", "post"),
    "post_teleop": ("/api/v1/motion/teleop", "post"),
    "post_teleop_input": ("/api/v1/motion/teleop/input", "post"),
    "post_speed_override": ("/api/v1/motion/speed", "post"),
    "post_halt": ("/api/v1/motion/halt", "post"),
    "post_home": ("/api/v1/motion/home", "post"),
    "get_motion_status": ("/api/v1/motion/status", "get"),
    "get_waypoints": ("/api/v1/motion/waypoints", "get"),
    "post_waypoint": ("/api/v1/motion/waypoints", "post"),
    "delete_waypoints": ("/api/v1/motion/waypoints", "delete"),
    "delete_waypoint": ("/api/v1/motion/waypoints/{index}", "delete"),
    "post_plan": ("/api/v1/motion/plan", "post"),
    "get_preview": ("/api/v1/motion/preview", "get"),
    "post_follow": ("/api/v1/motion/follow", "post"),
    "get_detections": ("/api/v1/vision/detections", "get"),
    "get_camera_detections": ("/api/v1/vision/detections/{camera}", "get"),
    "get_camera_snapshot": ("/api/v1/vision/cameras/{camera}/snapshot", "get"),
    "get_wrench": ("/api/v1/ft/wrench", "get"),
    "post_tare": ("/api/v1/ft/tare", "post"),
    "post_identify": ("/api/v1/ft/identify", "post"),
    "get_cell": ("/api/v1/cell", "get"),
    "get_scene": ("/api/v1/cell/scene", "get"),
    "get_recordings": ("/api/v1/recordings", "get"),
    "get_recording": ("/api/v1/recordings/{name}", "get"),
    "get_recording_panels": ("/api/v1/recordings/{name}/panels.csv", "get"),
    "get_me": ("/api/v1/auth/me", "get"),
    "post_ws_ticket": ("/api/v1/auth/ws-ticket", "post"),
    "get_audit": ("/api/v1/audit", "get"),
}


def test_operation_ids_are_stable(client: TestClient) -> None:
    """The OpenAPI document names each operation by its stable id, under /api/v1; every operation documents
    its errors as problem details, has a summary, and needs a bearer token (security scheme)."""
    doc = client.get("/api/v1/openapi.json").json()
    ops = {op["operationId"]: (path, method) for path, item in doc["paths"].items() for method, op in item.items()}
    assert ops == OPERATIONS
    for item in doc["paths"].values():
        for op in item.values():
            assert op.get("description") or op.get("summary"), op["operationId"]
            assert PROBLEM_JSON in op["responses"]["401"]["content"], op["operationId"]
            assert op["security"] == [{"HTTPBearer": []}], op["operationId"]
    responses = doc["paths"]["/api/v1/process/commands"]["post"]["responses"]
    assert PROBLEM_JSON in responses["409"]["content"]


def test_openapi_has_examples(client: TestClient) -> None:
    """Request bodies and the main response schemas carry examples."""
    doc = client.get("/api/v1/openapi.json").json()
    schemas_ = doc["components"]["schemas"]
    names = ("ProcessCommandRequest", "JobCreateIn",
             "TeleopRequest", "TeleopInputRequest", "WaypointPose", "WaypointHere", "ProcessStateSeen",
             "Wrench", "PlanReply", "Problem", "BoardDetections")
    for name in names:
        assert schemas_[name].get("examples"), name


def test_operator_page(client: TestClient) -> None:
    """GET / serves the operator page: HTML using the API's routes,
    every process command as a button, no external assets."""
    response = client.get("/")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/html")
    page = response.text
    for route in ("/ws", "/process/commands", "/process/events", "/process/steps", "/motion/teleop", "/motion/home",
                  "/vision/cameras/", "/ft/tare", "/recordings", "/motion/waypoints", "getGamepads", "<canvas",
                  "/jobs", "placement-plot"):
        assert route in page, route
    for command in ProcessCommandKind:
        assert f'data-command="{command.value}"' in page
    assert "src=" not in page and "<link" not in page and "http://" not in page and "https://" not in page


# ---- WebSocket ------------------------------------------------------------------------------


def test_ws_delivers_process_and_joints(
    client: TestClient, process: FakeProcess, robot: Callable[[JointState], None], settings: Settings
) -> None:
    """The WebSocket sends published process states and joint states as {"topic", "data"} JSON."""
    with client.websocket_connect("/api/v1/ws") as ws:
        reader = WsReader(ws)
        reader.next("health")  # the snapshot sent on connecting, after which live messages follow
        published = msgspec.to_builtins(process.publish_state())
        assert reader.next("process", where=lambda d: d == published) == published
        for state in (joint_state(next(_seqs)) for _ in range(3)):
            time.sleep(1.2 * settings.ws_period_s)  # longer than the decimation period: each one is sent
            robot(state)
            assert reader.next("joints", where=seq_is(state.seq)) == msgspec.to_builtins(state)


def test_ws_sends_latest_state_on_connect(
    client: TestClient, process: FakeProcess, robot: Callable[[JointState], None], link: CellLink
) -> None:
    """A client connecting later first gets the latest process state and joint state, before any other."""
    published = process.publish_state()
    state = joint_state(next(_seqs))
    robot(state)
    wait_until(lambda: link.process_state == published and link.joints == state, "the link to have them")
    with client.websocket_connect("/api/v1/ws") as ws:
        reader = WsReader(ws)
        assert reader.next("process") == msgspec.to_builtins(published) | {"stale": False, "stale_since": None}
        assert reader.next("joints") == msgspec.to_builtins(state)


def test_ws_subscription_filters_topics(
    client: TestClient, process: FakeProcess, robot: Callable[[JointState], None], settings: Settings
) -> None:
    """After {"subscribe": ["joints"]} (acknowledged) the client gets joints and nothing else."""
    with client.websocket_connect("/api/v1/ws") as ws:
        reader = WsReader(ws)
        ws.send_json({"subscribe": ["joints"]})
        reader.next("subscribed", where=lambda d: d == {"topics": ["joints"]})
        process.publish_state()
        process.publish_event("hello")
        seq = next(_seqs)
        time.sleep(1.2 * settings.ws_period_s)  # so the decimation lets this one through
        robot(joint_state(seq))
        reader.next("joints", where=seq_is(seq))
        assert {m["topic"] for m in reader.drain()} <= {"joints"}


def test_ws_bad_message_is_an_error_problem(client: TestClient) -> None:
    """A malformed or unknown subscription is answered with an "error" problem, and the socket stays up."""
    with client.websocket_connect("/api/v1/ws") as ws:
        reader = WsReader(ws)
        ws.send_json({"subscribe": ["weather"]})
        assert reader.next("error")["status"] == 422
        ws.send_text("not json")
        assert reader.next("error")["status"] == 422
        ws.send_json({"subscribe": ["events"]})
        assert reader.next("subscribed") == {"topics": ["events"]}


def test_ws_joint_state_is_decimated(endpoint: str) -> None:
    """Joint state published at 250 Hz for 1 s reaches a WebSocket client at ws_rate_hz (50 Hz here), not more:
    1 s of the robot's time, which is the link's clock here (:class:`RobotTime`), so it holds however fast the
    messages are delivered."""
    clock = RobotTime()
    with (
        api_on(cell_config(endpoint, "apitest_decimated"), clock=clock, ws_rate_hz=50.0) as api,
        Bus(api.cfg, "egm_gateway") as robot_bus,
    ):
        clock.link, link, rate_hz = api.link, api.link, api.settings.ws_rate_hz
        put = robot_bus.publisher(keys.robot_state_decimated(api.cfg.cell_id), express=True, drop=False).put
        wait_until(lambda: put(joint_state(next(_seqs))) or link.joints, "a first joint state at the link")
        period, n = 0.004, 250  # joint_state(seq) is stamped seq * period: 250 Hz of robot time
        seqs = [next(_seqs) for _ in range(n)]
        with api.client.websocket_connect("/api/v1/ws") as ws:
            reader = WsReader(ws)
            ws.send_json({"subscribe": ["joints"]})
            reader.next("subscribed")
            for seq in seqs:
                put(joint_state(seq))
            # the latest is kept for REST
            wait_until(lambda: link.joints is not None and link.joints.seq == seqs[-1],
                       "the latest joint state at the link")
            received = [m["data"]["seq"] for m in reader.drain()
                        if m["topic"] == "joints" and m["data"]["seq"] >= seqs[0]]
    assert n * period * rate_hz - 1 <= len(received) <= n * period * rate_hz + 2, received
    assert received == sorted(received)


def test_slow_ws_client_does_not_block_the_bus(cell: Api, process: FakeProcess) -> None:
    """A client that never reads keeps only its newest ws_queue messages; the publisher and the link keep up."""
    link, queue_size = cell.link, cell.settings.ws_queue
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    try:
        slow = link.connect(loop)
        n = 10 * queue_size
        for i in range(n):
            process.publish_event(f"s{i}")  # congestion control BLOCK: this would stall if the link did
        wait_until(lambda: link.events(1)[0].text == f"s{n - 1}", "the last event at the link")
        at_link = [e.text for e in link.events()]

        async def queued() -> list[dict[str, Any]]:
            await asyncio.sleep(0.05)  # let the offers already scheduled run
            return [json.loads(slow.queue.get_nowait()) for _ in range(slow.queue.qsize())]

        held = asyncio.run_coroutine_threadsafe(queued(), loop).result(timeout=2.0)
        link.disconnect(slow)
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=2.0)
        loop.close()
    assert at_link == [f"s{i}" for i in range(n - cell.settings.events_kept, n)]  # the link lost none of them
    assert len(held) == queue_size
    texts = [m["data"]["text"] for m in held if m["topic"] == "events"]
    assert len(texts) >= queue_size - 5  # a few health updates may be among them
    assert texts == [f"s{i}" for i in range(n - len(texts), n)]  # the newest, in order
    assert slow.dropped >= n - queue_size


# ---- the service ----------------------------------------------------------------------------


@contextlib.contextmanager
def served_api(endpoint: str, cell_id: str) -> Iterator[int]:
    """``services.api.service.main`` running on a thread; yields its port; checks it returns on stop."""
    cfg = cell_config(endpoint, cell_id)
    port = free_port()
    config = msgspec.structs.replace(cfg, api=msgspec.structs.replace(cfg.api, port=port))
    stop = threading.Event()
    errors: list[BaseException] = []

    def run() -> None:
        try:
            api_service.main(config, stop)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        yield port
    finally:
        stop.set()
        thread.join(timeout=5.0)
    assert not thread.is_alive(), "main did not return after stop was set"
    assert errors == []


def test_main_serves_and_stops(endpoint: str) -> None:
    """services.api.service.main serves HTTP on config.api, publishes its health, and returns when stop is set."""

    def api_health(port: int) -> dict[str, Any] | None:
        try:
            body = httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=0.5).json()
        except httpx.HTTPError:
            return None
        api: dict[str, Any] = next(s for s in body["services"] if s["service"] == "api")
        return api if api["ok"] else None

    with served_api(endpoint, "apitest_main") as port:
        api = wait_until(lambda: api_health(port), "the served API to report itself ok", timeout=5.0)
        counters = api["health"]["counters"]
        assert counters == {"ws_clients": 0.0, "ws_dropped": 0.0, "recorder_dropped": 0.0, "recorder_written": 0.0}


def test_main_serves_the_websocket(endpoint: str) -> None:
    """Through uvicorn (which needs the websockets package) the WebSocket answers a subscription."""
    from websockets.sync import client  # uvicorn's WebSocket implementation: required, never skipped
    with served_api(endpoint, "apitest_main_ws") as port:
        url = f"ws://127.0.0.1:{port}/api/v1/ws"
        ws = wait_until(lambda: _try(lambda: client.connect(url, open_timeout=1.0)), "the WebSocket to open", 5.0)
        with ws:
            ws.send(json.dumps({"subscribe": ["health"]}))
            while (msg := json.loads(ws.recv(timeout=2.0)))["topic"] != "subscribed":
                pass
            assert msg["data"] == {"topics": ["health"]}


def _try(open_: Callable[[], T]) -> T | None:
    try:
        return open_()
    except OSError:  # not listening yet
        return None


def test_decimator_keeps_the_rate() -> None:
    """A 250 Hz stream decimated to 50 Hz (or 20 Hz) passes 50 (20) per second, on a jittered clock too."""
    from services.api.link import Decimator

    rng = __import__("random").Random(1)
    for rate in (50.0, 20.0):
        passed = Decimator(1.0 / rate)
        n = sum(passed(k * 0.004 + rng.uniform(-0.0005, 0.0005)) for k in range(2500))  # 10 s
        assert abs(n - 10 * rate) <= 2, (rate, n)
