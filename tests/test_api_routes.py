"""Properties of the API's motion, ft, vision, cell, steps and recordings routes, and of its auth.

Motion, ft, the cameras and vision are played by fake bus peers (small Zenoh queryables and
publishers in the test), so these routes are tested without those services' implementations.
"""

from __future__ import annotations

import dataclasses
import io
import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import msgspec
import numpy as np
import pytest
from fastapi.testclient import TestClient
from mcap.writer import Writer

import schemas
from schemas import keys
from services.api.app import create_app
from services.api.recorder import PANELS_TOPIC
from services.api.settings import Settings, User
from services.common.bus import Bus
from services.common.config import ConfigError
from services.common.foxglove_scene import json_schema
from tests.test_api import Api, FakeProcess, api_on, assert_problem, cell_config, endpoint, wait_until  # noqa: F401

V1 = "/api/v1"


class FakeMotion:
    """motion reduced to its queries: takes (or refuses) goals, plans, and collects jog samples."""

    def __init__(self, cfg: Any) -> None:
        self.bus = Bus(cfg, "motion")
        self.goals: list[Any] = []
        self.teleop: list[schemas.TeleopInput] = []
        self.plans: list[schemas.PlanRequest] = []
        self.refuse = ""
        self.bus.queryable(keys.motion_goal(cfg.cell_id), schemas.MotionGoal, self._on_goal)
        self.bus.queryable(keys.motion_plan(cfg.cell_id), schemas.PlanRequest, self._on_plan)
        self.bus.subscribe(keys.motion_teleop(cfg.cell_id), schemas.TeleopInput, self.teleop.append)
        self.speeds: list[schemas.SpeedOverride] = []
        self.bus.subscribe(keys.motion_speed(cfg.cell_id), schemas.SpeedOverride, self.speeds.append)
        self.status = self.bus.publisher(keys.motion_status(cfg.cell_id), drop=False)
        self.bus.declare_alive()

    def _on_goal(self, goal: Any) -> schemas.GoalReply:
        self.goals.append(goal)
        if self.refuse:
            return schemas.GoalReply(accepted=False, goal_id=goal.goal_id, reason=self.refuse)
        return schemas.GoalReply(accepted=True, goal_id=goal.goal_id)

    def _on_plan(self, req: schemas.PlanRequest) -> schemas.PlanReply:
        self.plans.append(req)
        reports = [schemas.WaypointReport(index=i, position_error=0.0, rotation_error=0.0, reached=True)
                   for i in range(len(req.waypoints))]  # fmt: skip
        return schemas.PlanReply(feasible=True, path_id=f"p{len(self.plans)}", duration=3.0, waypoints=reports,
                                 tool_path=[w.p for w in req.waypoints], shaping=req.shaping)  # fmt: skip


class FakeFt:
    """ft reduced to tare and identify, and a wrench publisher."""

    def __init__(self, cfg: Any) -> None:
        self.bus = Bus(cfg, "ft")
        self.requests: list[Any] = []
        self.bus.queryable(keys.ft_payload(cfg.cell_id), schemas.PayloadSelect, self._on_payload)
        self.bus.queryable(keys.ft_identify(cfg.cell_id), schemas.IdentifyRequest, self._on_identify)
        self.wrench = self.bus.publisher(keys.wrench(cfg.cell_id), drop=False)
        self.bus.declare_alive()

    def _on_payload(self, req: schemas.PayloadSelect) -> schemas.IdentifyReply:
        self.requests.append(req)
        if req.payload != "gripper":
            return schemas.IdentifyReply(ok=False, reason=f"no saved load {req.payload!r}")
        return schemas.IdentifyReply(ok=True)

    def _on_identify(self, req: schemas.IdentifyRequest) -> schemas.IdentifyReply:
        self.requests.append(req)
        load = schemas.LoadEstimate(payload=req.payload, mass=60.2, com=[0.0, 0.0, 0.2], force_bias=[1.0, 0.0, 0.0],
                                    torque_bias=[0.0, 0.0, 0.0], poses=6)  # fmt: skip
        return schemas.IdentifyReply(ok=True, load=load)


class FakeCamera:
    """The overhead camera (as the simulator serves it) and vision's detections of each triggered frame."""

    def __init__(self, cfg: Any) -> None:
        self.bus = Bus(cfg, "sim_robot")
        self.cell_id = cfg.cell_id
        self.seq = 0
        self.boards = self.bus.publisher(keys.board_detections(cfg.cell_id, "overhead"), drop=False)
        self.bus.queryable(keys.camera_trigger(cfg.cell_id, "overhead"), schemas.CameraTrigger, self._on_trigger)
        self.bus.declare_alive()

    def detections(self, seq: int) -> schemas.BoardDetections:
        pose = schemas.Pose(parent="overhead", child="tip_a", p=[0.0, 0.0, 3.2], q=[0.0, 1.0, 0.0, 0.0])
        board = schemas.BoardDetection(stamp=1.0, camera="overhead", board="tip_a", T_camera_board=pose, markers=16,
                                       reprojection_error_px=0.3)  # fmt: skip
        return schemas.BoardDetections(stamp=1.0, camera="overhead", frame_seq=seq, boards=[board])

    def _on_trigger(self, req: schemas.CameraTrigger) -> schemas.CameraFrame:
        self.seq += 1
        w, h = 547, 365  # a tenth of the real resolution
        frame = schemas.CameraFrame(stamp=1.0, camera="overhead", width=w, height=h, encoding="mono8",
                                    data=bytes(np.full((h, w), 90, np.uint8)), seq=self.seq)  # fmt: skip
        if req.publish:
            seq = self.seq
            threading.Timer(0.05, lambda: self.boards.put(self.detections(seq))).start()  # vision answers a bit later
        return frame


# ---- fixtures -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cell(endpoint: str) -> Iterator[Api]:  # noqa: F811
    with api_on(cell_config(endpoint, "apiroutes"), record=True) as api:
        yield api


@pytest.fixture(scope="module")
def peers(cell: Api) -> Iterator[dict[str, Any]]:
    fakes = {"motion": FakeMotion(cell.cfg), "ft": FakeFt(cell.cfg), "camera": FakeCamera(cell.cfg),
             "process": FakeProcess(cell.cfg)}  # fmt: skip
    try:
        wait_until(lambda: {"motion", "ft", "sim_robot", "process"} <= cell.link.alive, "the fakes' liveliness tokens")
        yield fakes
    finally:
        for fake in fakes.values():
            fake.bus.close()


@pytest.fixture
def motion(peers: dict[str, Any]) -> FakeMotion:
    fake: FakeMotion = peers["motion"]
    fake.goals.clear(), fake.teleop.clear(), fake.plans.clear(), fake.speeds.clear()
    fake.refuse = ""
    return fake


@pytest.fixture
def ft(peers: dict[str, Any]) -> FakeFt:
    fake: FakeFt = peers["ft"]
    fake.requests.clear()
    return fake


@pytest.fixture
def process(peers: dict[str, Any], cell: Api) -> FakeProcess:
    fake: FakeProcess = peers["process"]
    fake.state, fake.commands = "home", []
    wait_until(lambda: fake.publish_state() and cell.link.process_state and cell.link.process_state.state == "home",
               "home state")
    return fake


@pytest.fixture
def client(cell: Api) -> TestClient:
    return cell.client


@pytest.fixture(scope="module")
def bare(endpoint: str) -> Iterator[Api]:  # noqa: F811
    with api_on(cell_config(endpoint, "apiroutes_bare")) as api:
        yield api


def audit_actions(api: Api) -> list[str]:
    return [e["action"] for e in api.client.get(f"{V1}/audit", params={"limit": 1000}).json()["data"]]


# ---- motion -----------------------------------------------------------------------------------


def test_teleop_starts_a_jog_and_forwards_samples(
    cell: Api, client: TestClient, motion: FakeMotion, process: FakeProcess
) -> None:
    """POST /motion/teleop sends a Jog goal;
    samples (REST and WebSocket) reach motion/teleop as TeleopInput with the user."""
    r = client.post(f"{V1}/motion/teleop", json={"frame": "cylindrical", "pivot": [0.0, 0.0, 1.0], "speed_scale": 0.1},
                    headers={"X-Operator": "ana"})  # fmt: skip
    assert r.status_code == 200, r.text
    assert r.json()["accepted"] is True
    (goal,) = motion.goals
    assert isinstance(goal, schemas.Jog) and goal.frame == "cylindrical" and goal.pivot == [0.0, 0.0, 1.0]
    assert goal.goal_id == r.json()["goal_id"]

    r = client.post(f"{V1}/motion/teleop/input", json={"axes": [0.5, 0, 0, 0, 0, 0], "deadman": True, "seq": 1},
                    headers={"X-Operator": "ana"})  # fmt: skip
    assert r.status_code == 204, r.text
    with client.websocket_connect(f"{V1}/ws?operator=ana") as ws:
        for seq in (2, 3):
            ws.send_json({"teleop": {"axes": [0.0, 0.0, -0.2, 0.0, 0.0, 0.0], "deadman": True, "seq": seq}})
        wait_until(lambda: len(motion.teleop) >= 3, "three samples at motion")
    # the socket closed with the deadman held: the API released it
    wait_until(lambda: len(motion.teleop) >= 4, "the release after the socket closed")
    assert [s.seq for s in motion.teleop] == [1, 2, 3, 4]
    assert [s.deadman for s in motion.teleop] == [True, True, True, False]
    assert {s.user for s in motion.teleop} == {"ana"}
    assert motion.teleop[-1].axes == [0.0] * 6
    actions = audit_actions(cell)
    assert "motion.teleop" in actions and "motion.teleop.press" in actions and actions[-1] == "motion.teleop.release"


def test_teleop_refused_is_409_and_bad_input_422(client: TestClient, motion: FakeMotion, process: FakeProcess) -> None:
    """A Jog motion refuses is a 409 problem with its reason; a sample out of [-1, 1] or with 5 axes is 422."""
    motion.refuse = "the gateway holds: re-arming"
    body = assert_problem(client.post(f"{V1}/motion/teleop", json={"frame": "tool"}), 409)
    assert body["detail"] == "the gateway holds: re-arming"
    for bad in ({"axes": [2, 0, 0, 0, 0, 0], "deadman": True}, {"axes": [0] * 5, "deadman": True}, {"axes": [0] * 6}):
        assert_problem(client.post(f"{V1}/motion/teleop/input", json=bad), 422)
    assert_problem(client.post(f"{V1}/motion/teleop", json={"frame": "polar"}), 422)


def test_teleop_while_running_is_409(client: TestClient, motion: FakeMotion, process: FakeProcess, cell: Api) -> None:
    """Teleop and home are refused (409) while the process executes a job, without reaching motion."""
    assert client.post(f"{V1}/process/commands", json={"command": "start"}).status_code == 200
    wait_until(lambda: cell.link.process_state and cell.link.process_state.packml == "Execute", "Execute")
    assert assert_problem(client.post(f"{V1}/motion/teleop", json={}), 409)["state"] == "localize"
    assert_problem(client.post(f"{V1}/motion/home"), 409)
    assert motion.goals == []
    client.post(f"{V1}/process/commands", json={"command": "abort"})


def test_home_and_halt(client: TestClient, motion: FakeMotion, process: FakeProcess) -> None:
    """POST /motion/home sends MoveJoints to the cell's home pose; /motion/halt sends Halt."""
    assert client.post(f"{V1}/motion/home").status_code == 200
    assert client.post(f"{V1}/motion/halt").status_code == 200
    home, halt = motion.goals
    assert isinstance(home, schemas.MoveJoints) and np.allclose(home.target, np.radians([0, 0, 0, 0, 90, 0]))
    assert isinstance(halt, schemas.Halt)


def test_speed_override_and_motion_status(cell: Api, client: TestClient, motion: FakeMotion) -> None:
    """Speed samples (REST and WebSocket) reach motion/speed with the user; GET /motion/status is motion's latest."""
    assert client.post(f"{V1}/motion/speed", json={"scale": 0.4, "seq": 1},
                       headers={"X-Operator": "ana"}).status_code == 204
    with client.websocket_connect(f"{V1}/ws?operator=ana") as ws:
        ws.send_json({"speed": {"scale": 0.0, "seq": 2}})
        wait_until(lambda: len(motion.speeds) == 2, "two speed samples at motion")
    assert [(s.scale, s.seq, s.user) for s in motion.speeds] == [(0.4, 1, "ana"), (0.0, 2, "ana")]
    assert_problem(client.post(f"{V1}/motion/speed", json={"scale": 1.5}), 422)
    status = schemas.MotionStatus(stamp=4.0, goal_id="g1", state=schemas.GoalState.ACTIVE, mode="jog",
                                  min_clearance=0.3)
    wait_until(lambda: motion.status.put(status) or cell.link.motion_status == status, "the status at the link")
    assert client.get(f"{V1}/motion/status").json() == msgspec.to_builtins(status)


def test_waypoints_plan_preview_follow(client: TestClient, motion: FakeMotion, cell: Api, process: FakeProcess) -> None:
    """Waypoints are added (normalised), inserted, removed; plan sends them to motion/plan; preview is its reply;
    follow runs it."""
    assert client.delete(f"{V1}/motion/waypoints").json() == {"data": [], "count": 0}
    assert_problem(client.get(f"{V1}/motion/preview"), 404)
    assert_problem(client.post(f"{V1}/motion/plan", json={}), 409)  # no waypoints
    assert_problem(client.post(f"{V1}/motion/follow", json={}), 409)  # no plan
    r = client.post(f"{V1}/motion/waypoints", json={"pose": {"p": [1.0, 0.0, 1.0], "q": [0.0, 0.99, 0.0, 0.0]}})
    assert r.status_code == 201, r.text
    assert r.json()["data"][0]["q"] == [0.0, 1.0, 0.0, 0.0]  # normalised
    client.post(f"{V1}/motion/waypoints", json={"pose": {"p": [1.5, 0.5, 1.0], "q": [0.0, 1.0, 0.0, 0.0]}})
    body = client.post(
        f"{V1}/motion/waypoints", json={"pose": {"p": [1.2, 0.2, 1.2], "q": [0.0, 1.0, 0.0, 0.0]}, "index": 1}
    ).json()
    assert [w["p"] for w in body["data"]] == [[1.0, 0.0, 1.0], [1.2, 0.2, 1.2], [1.5, 0.5, 1.0]]
    assert client.delete(f"{V1}/motion/waypoints/0").json()["count"] == 2
    assert_problem(client.delete(f"{V1}/motion/waypoints/7"), 404)
    assert_problem(client.post(f"{V1}/motion/waypoints", json={"pose": {"p": [1, 0, 1], "q": [0, 0, 0, 0]}}), 422)
    assert_problem(client.post(f"{V1}/motion/waypoints", json={}), 422)

    r = client.post(f"{V1}/motion/plan", json={"speed_scale": 0.5, "shaping": "zv"})
    assert r.status_code == 200, r.text
    (req,) = motion.plans
    assert [w.p for w in req.waypoints] == [[1.2, 0.2, 1.2],
                                            [1.5, 0.5, 1.0]] and req.shaping == "zv" and req.speed_scale == 0.5
    assert client.get(f"{V1}/motion/preview").json() == r.json()
    r = client.post(f"{V1}/motion/follow", json={"speed_scale": 0.3})
    assert r.status_code == 200, r.text
    (goal,) = motion.goals
    assert isinstance(goal, schemas.FollowPath) and goal.path_id == "p1" and goal.speed_scale == 0.3


def test_waypoint_here_is_the_tool_pose(cell: Api, client: TestClient) -> None:
    """{"here": true} adds the tool's pose computed from the latest joint state (409 before any)."""
    client.delete(f"{V1}/motion/waypoints")
    with Bus(cell.cfg, "egm_gateway") as bus:
        put = bus.publisher(keys.robot_state_decimated(cell.cfg.cell_id), drop=False).put
        q = [0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0]
        wait_until(
            lambda: put(schemas.JointState(stamp=1.0, seq=1, position=q, velocity=[0.0] * 6)) or cell.link.joints,
            "joints"
        )
    body = client.post(f"{V1}/motion/waypoints", json={"here": True}).json()
    T = cell.cfg.cell().kinematics.fk(q, "tool")
    assert np.allclose(body["data"][-1]["p"], T[:3, 3], atol=1e-9)


def test_motion_down_is_503_and_slow_is_504(bare: Api, endpoint: str) -> None:  # noqa: F811
    """Without motion, goals and plans are 503 problems; a motion that does not answer in time is 504."""
    assert assert_problem(bare.client.post(f"{V1}/motion/teleop", json={}),
                          503)["type"] == "urn:cell:problem:service-down"
    assert_problem(bare.client.post(f"{V1}/motion/teleop/input", json={"axes": [0] * 6, "deadman": False}), 503)
    assert_problem(bare.client.post(f"{V1}/motion/speed", json={"scale": 0.5}), 503)
    assert_problem(bare.client.get(f"{V1}/motion/status"), 503)
    release = threading.Event()
    with Bus(bare.cfg, "motion") as silent:
        silent.queryable(keys.motion_goal(bare.cfg.cell_id), schemas.MotionGoal, lambda _g: release.wait(3.0))
        silent.declare_alive()
        wait_until(lambda: "motion" in bare.link.alive, "the silent motion's token")
        try:
            assert assert_problem(bare.client.post(f"{V1}/motion/halt"), 504)["type"] == "urn:cell:problem:no-answer"
        finally:
            release.set()
    with Bus(bare.cfg, "motion") as deaf:  # alive, but serves no plan queryable: nothing answers
        deaf.declare_alive()
        wait_until(lambda: "motion" in bare.link.alive, "the deaf motion's token")
        bare.client.post(f"{V1}/motion/waypoints", json={"pose": {"p": [1, 0, 1], "q": [0, 1, 0, 0]}})
        assert "nothing answers" in assert_problem(bare.client.post(f"{V1}/motion/plan", json={}), 503)["detail"]
    wait_until(lambda: "motion" not in bare.link.alive, "motion's token to go")


# ---- ft ---------------------------------------------------------------------------------------


def test_wrench_tare_identify(client: TestClient, ft: FakeFt, cell: Api) -> None:
    """GET /ft/wrench is the latest Wrench; tare sends PayloadSelect(tare=True); identify sends IdentifyRequest;
    refusals are 409."""
    w = schemas.Wrench(stamp=2.0, frame="tool", force=[1.0, 2.0, 150.0], torque=[0.0, 0.1, 0.0], compensated=True,
                       seq=9)
    wait_until(lambda: ft.wrench.put(w) or (cell.link.wrench == w), "the wrench at the link")
    assert client.get(f"{V1}/ft/wrench").json() == msgspec.to_builtins(w)
    assert client.post(f"{V1}/ft/tare", json={}).json()["ok"] is True
    assert ft.requests[-1] == schemas.PayloadSelect(payload="gripper", tare=True)
    assert assert_problem(client.post(f"{V1}/ft/tare", json={"payload": "tip"}), 409)["detail"] == "no saved load 'tip'"
    r = client.post(f"{V1}/ft/identify", json={"payload": "gripper", "poses": [[0, 0, 0, 0, 1.5, 0]], "timeout_s": 10})
    assert r.status_code == 200, r.text
    assert r.json()["load"]["mass"] == 60.2
    assert isinstance(ft.requests[-1], schemas.IdentifyRequest) and ft.requests[-1].poses == [[0, 0, 0, 0, 1.5, 0]]
    assert_problem(client.post(f"{V1}/ft/identify", json={"poses": [[0, 0, 0]]}), 422)


def test_tare_and_identify_while_running_are_409(client: TestClient, ft: FakeFt, process: FakeProcess,
                                                 cell: Api) -> None:
    """Identification moves the robot and a tare re-zeroes the force the job presses by: both are refused (409)
    while the process executes a job, without reaching ft; after an abort they are taken again."""
    assert client.post(f"{V1}/process/commands", json={"command": "start"}).status_code == 200
    wait_until(lambda: cell.link.process_state and cell.link.process_state.packml == "Execute", "Execute")
    before = len(ft.requests)
    assert assert_problem(client.post(f"{V1}/ft/identify", json={}), 409)["type"] == "urn:cell:problem:process-running"
    assert assert_problem(client.post(f"{V1}/ft/tare", json={}), 409)["state"] == "localize"
    assert len(ft.requests) == before
    client.post(f"{V1}/process/commands", json={"command": "abort"})
    wait_until(lambda: cell.link.process_state and cell.link.process_state.packml != "Execute", "not executing")
    assert client.post(f"{V1}/ft/tare", json={}).json()["ok"] is True


def test_ft_down_is_503(bare: Api) -> None:
    """Without ft: no wrench yet and tare/identify are 503 problems."""
    assert_problem(bare.client.get(f"{V1}/ft/wrench"), 503)
    assert_problem(bare.client.post(f"{V1}/ft/tare", json={}), 503)
    assert_problem(bare.client.post(f"{V1}/ft/identify", json={}), 503)


# ---- vision -----------------------------------------------------------------------------------


def test_snapshot_is_a_jpeg_with_the_boards_drawn(client: TestClient, peers: dict[str, Any]) -> None:
    """The snapshot triggers the camera, waits for vision's detections of that frame,
    and draws them (colour on grey)."""
    r = client.get(f"{V1}/vision/cameras/overhead/snapshot", params={"max_width": 400})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "image/jpeg" and r.headers["x-detections"] == "matched"
    image = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
    assert image.shape[1] == 400
    saturation = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)[..., 1]
    assert (saturation > 100).sum() > 50  # the drawn outline and axes
    latest = client.get(f"{V1}/vision/detections").json()
    assert latest["data"]["overhead"]["boards"][0]["board"] == "tip_a"
    assert client.get(f"{V1}/vision/detections/overhead").json()["frame_seq"] == peers["camera"].seq
    assert_problem(client.get(f"{V1}/vision/detections/nope"), 404)
    assert_problem(client.get(f"{V1}/vision/cameras/nope/snapshot"), 404)


def test_snapshot_without_camera_is_503(bare: Api) -> None:
    assert_problem(bare.client.get(f"{V1}/vision/cameras/overhead/snapshot"), 503)
    assert_problem(bare.client.get(f"{V1}/vision/detections/gripper"), 404)


# ---- cell, steps ------------------------------------------------------------------------------


def test_cell_description(client: TestClient, cell: Api) -> None:
    """GET /cell is the configured cell description."""
    assert client.get(f"{V1}/cell").json() == msgspec.to_builtins(cell.cfg.description)


def test_steps_are_learned_from_the_states(client: TestClient, process: FakeProcess, cell: Api) -> None:
    """GET /process/steps lists step_count steps, the current one by name and status."""
    body = client.get(f"{V1}/process/steps").json()
    assert body["job"] == "two_panels" and len(body["steps"]) == 11
    assert body["steps"][1] == {"index": 1, "name": "localize", "status": "current"}
    assert body["steps"][0]["status"] == "done" and body["steps"][2] == {"index": 2, "name": "", "status": "pending"}


# ---- recordings -------------------------------------------------------------------------------


def test_a_job_is_recorded_to_mcap(
    cell: Api, client: TestClient, process: FakeProcess, ft: FakeFt, peers: dict[str, Any]
) -> None:
    """A job (state leaves Idle until Stopped) is one MCAP file with JSON schemas;
    it reads back with the mcap library."""
    from mcap.reader import make_reader

    before = {r["name"] for r in client.get(f"{V1}/recordings").json()["data"]}
    assert client.post(f"{V1}/process/commands", json={"command": "start"}).status_code == 200
    wait_until(lambda: cell.link.recorder.active, "the recording to open")
    w = schemas.Wrench(stamp=3.0, frame="tool", force=[0.0, 0.0, 10.0], torque=[0.0] * 3)
    wait_until(lambda: ft.wrench.put(w) or cell.link.wrench == w, "a wrench during the job")
    with Bus(cell.cfg, "egm_gateway") as bus:
        put = bus.publisher(keys.robot_state_decimated(cell.cfg.cell_id), drop=False).put
        js = schemas.JointState(stamp=3.0, seq=77, position=[0.1] * 6, velocity=[0.0] * 6)
        wait_until(lambda: put(js) or cell.link.joints == js, "joints during the job")
    peers["camera"].boards.put(peers["camera"].detections(99))
    wait_until(lambda: (d := cell.link.detections().get("overhead")) is not None and d[0].frame_seq == 99,
               "detections during the job")
    process.publish_event("half way")
    wait_until(lambda: [e.text for e in cell.link.events(1)] == ["half way"], "the event")
    record = schemas.PanelRecord(stamp=3.5, job="j1", panel_index=0, panel="tip", nest="assembly_a", status="placed",
                                 step_times={"place": 4.25}, peak_force={"place": 231.0}, placement_error=[1e-4, -2e-4])
    process.bus.publisher(keys.process_panels(cell.cfg.cell_id), drop=False).put(record)
    wait_until(lambda: cell.link.recorder.written >= 1 and cell.link.recorder.flush(), "the panel record written")
    active = cell.link.recorder.active
    listed = {r["name"]: r for r in client.get(f"{V1}/recordings").json()["data"]}
    assert listed[active]["active"] is True
    assert_problem(client.get(f"{V1}/recordings/{active}"), 409)
    assert client.post(f"{V1}/process/commands", json={"command": "abort"}).status_code == 200
    wait_until(lambda: cell.link.recorder.active is None and cell.link.recorder.flush(), "the recording to close")

    (name,) = {r["name"] for r in client.get(f"{V1}/recordings").json()["data"]} - before
    assert name == active
    r = client.get(f"{V1}/recordings/{name}")
    assert r.status_code == 200
    reader = make_reader(io.BytesIO(r.content))
    topics: dict[str, list[dict[str, Any]]] = {}
    for schema, channel, message in reader.iter_messages():
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        assert "$ref" not in schema.data.decode()
        topics.setdefault(channel.topic, []).append(json.loads(message.data))
    assert {"/process/state", "/process/events", "/robot/state", "/ft/wrench",
            "/vision/overhead/boards"} <= topics.keys()
    assert [s["state"] for s in topics["/process/state"]][-1] == "stopped"
    assert any(e["text"] == "half way" for e in topics["/process/events"])
    assert all(e["kind"] in {"transition", "fault", "command", "info"} and e["text"] for e in topics["/process/events"])
    assert topics["/robot/state"][-1]["seq"] == 77 and topics["/vision/overhead/boards"][-1]["frame_seq"] == 99
    schemas_ = {s.name: json.loads(s.data) for s in reader.get_summary().schemas.values()}
    assert schemas_["Wrench"]["properties"]["force"]["description"] == "force [N]"
    assert client.get(f"{V1}/recordings").json()["data"][0]["job"] == "two_panels"
    (recorded,) = topics["/process/panels"]
    assert recorded["panel"] == "tip" and recorded["peak_force"] == {"place": 231.0}
    csv = client.get(f"{V1}/recordings/{name}/panels.csv")
    assert csv.status_code == 200, csv.text
    header, row = csv.text.splitlines()
    assert "panel" in header.split(",") and "tip" in row.split(",") and "231.0" in row
    assert_problem(client.get(f"{V1}/recordings/nothing.mcap"), 404)
    assert_problem(client.get(f"{V1}/recordings/..%2Fsecret.mcap"), 404)


def test_panels_csv(cell: Api, client: TestClient) -> None:
    """A recording with per-panel records on /process/panels exports them as CSV, one row each, nested fields dotted."""
    cell.settings.recordings_dir.mkdir(parents=True, exist_ok=True)
    with (cell.settings.recordings_dir / "panels_test.mcap").open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("PanelRecord", "jsonschema", b"{}")
        cid = w.register_channel(PANELS_TOPIC, "json", sid)
        for i, panel in enumerate(("tip", "mid")):
            rec = {"panel": panel, "cycle_s": 110.0 + i, "error_mm": [0.2, -0.3]}
            w.add_message(cid, log_time=i, data=json.dumps(rec).encode(), publish_time=i)
        w.finish()
    r = client.get(f"{V1}/recordings/panels_test.mcap/panels.csv")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/csv")
    assert r.text.splitlines() == ["panel,cycle_s,error_mm", "tip,110.0,0.2 -0.3", "mid,111.0,0.2 -0.3"]


def test_recorder_drops_and_counts_when_full(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With the writer stalled, offers beyond the queue are dropped and counted (and return: the loop ends);
    the file boundaries are never dropped, and everything queued is written once the writer goes on."""
    from services.api import recorder as rec

    gate = threading.Event()
    real_add = rec._File.add
    monkeypatch.setattr(rec._File, "add", lambda self, item: gate.wait(5.0) and real_add(self, item))
    r = rec.Recorder(tmp_path, queue_size=8)
    try:
        r.on_state(schemas.ProcessState(stamp=0.0, state="home", packml="Execute", job="j1"))
        for i in range(1000):
            r.offer("/ft/wrench", schemas.Wrench(stamp=float(i), frame="tool", force=[0.0] * 3, torque=[0.0] * 3))
        assert r.dropped in (1000 - 7, 1000 - 8)  # 8 wait (the state among them, unless the writer holds it already)
        r.on_state(schemas.ProcessState(stamp=0.0, state="stopped", packml="Stopped", job="j1"))  # the close is queued
    finally:
        gate.set()
        r.close()
    (path,) = tmp_path.glob("j1_*.mcap")
    topics = [t for t, _s, _m in rec.messages(path)]
    assert len(topics) + r.dropped == 1000 + 2  # every offer either written or counted


def test_a_record_just_after_the_end_state_is_in_the_recording(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The last panel record is published just before Complete on another key and may arrive just after it: the
    recording stays open for the post-roll and takes it; a message after the post-roll is not in it."""
    from services.api import recorder as rec

    monkeypatch.setattr(rec, "POSTROLL_S", 0.3)
    r = rec.Recorder(tmp_path)
    try:
        r.on_state(schemas.ProcessState(stamp=0.0, state="home", packml="Execute", job="j2"))
        r.on_state(schemas.ProcessState(stamp=1.0, state="complete", packml="Complete", job="j2"))
        assert r.active is not None  # still open
        r.offer(rec.PANELS_TOPIC,
                schemas.PanelRecord(stamp=1.0, job="j2", panel_index=1, panel="mid", nest="assembly_b",
                                                      status="placed"))
        wait_until(lambda: r.active is None, "the recording to close after the post-roll")
        r.offer(rec.PANELS_TOPIC,
                schemas.PanelRecord(stamp=2.0, job="j2", panel_index=9, panel="mid", nest="assembly_b"))
        assert r.flush()
    finally:
        r.close()
    (path,) = tmp_path.glob("j2_*.mcap")
    panels = [m["panel_index"] for t, _s, m in rec.messages(path) if t == rec.PANELS_TOPIC]
    assert panels == [1]


def test_a_recording_is_active_until_its_file_is_finished(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A job's end closes its recording to new messages, but the writer may still be writing it: it is listed as
    active (downloads refused) until the writer has finished the file, so nobody reads a file without its footer."""
    from services.api import recorder as rec

    gate = threading.Event()
    real_finish = rec._File.finish
    monkeypatch.setattr(rec._File, "finish", lambda self: (gate.wait(5.0), real_finish(self))[1])
    r = rec.Recorder(tmp_path)
    try:
        r.on_state(schemas.ProcessState(stamp=0.0, state="home", packml="Execute", job="j3"))
        name = r.active
        r.on_state(schemas.ProcessState(stamp=1.0, state="idle", packml="Idle", job=""))  # the close is queued
        time.sleep(0.2)
        assert name is not None and r.active == name  # the writer is still finishing it
        gate.set()
        wait_until(lambda: r.active is None, "the recording to be finished")
        assert [t for t, _s, _m in rec.messages(tmp_path / name)] == ["/process/state"]  # whole, footer and all
    finally:
        gate.set()
        r.close()


def test_json_schema_is_self_contained() -> None:
    """The recorder's schemas have no references left (Foxglove reads them as they are)."""
    doc = json.loads(json_schema(schemas.BoardDetections))
    assert (
        "$ref" not in json.dumps(doc)
        and doc["properties"]["boards"]["items"]["properties"]["T_camera_board"]["properties"]["p"]
    )


# ---- auth ---------------------------------------------------------------------------------------

TOKENS = {"CELL_API_TOKEN_VIEW": "v-secret", "CELL_API_TOKEN_OP": "o-secret", "CELL_API_TOKEN_ADMIN": "a-secret"}


@pytest.fixture(scope="module")
def secured(cell: Api) -> Iterator[TestClient]:
    """The same cell's API with tokens configured (no development mode)."""
    env = {"CELL__API__TOKENS": json.dumps([{"user": "vic", "role": "viewer", "env": "CELL_API_TOKEN_VIEW"},
                                            {"user": "ana", "role": "operator", "env": "CELL_API_TOKEN_OP"},
                                            {"user": "root", "role": "admin",
                                             "env": "CELL_API_TOKEN_ADMIN"}])}  # fmt: skip
    from services.common.config import load

    cfg = load(environ={**env, "CELL__CELL_ID": cell.cfg.cell_id})
    settings = dataclasses.replace(Settings.from_config(cfg, environ=TOKENS), audit_log=cell.settings.audit_log,
                                   recordings_dir=cell.settings.recordings_dir)  # fmt: skip
    assert not settings.dev_mode and settings.tokens["o-secret"] == User("ana", "operator")
    with TestClient(create_app(cell.link, settings, cfg)) as client:
        yield client


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def test_no_token_is_401(secured: TestClient) -> None:
    """Without a token (or with an unknown one) every route is a 401 problem asking for a Bearer token."""
    for method, path in (("get", "/health"), ("get", "/process"), ("post", "/process/commands"), ("get", "/cell")):
        r = secured.request(method, f"{V1}{path}", json={"command": "start"})
        assert_problem(r, 401)
        assert r.headers["www-authenticate"].startswith("Bearer")
    assert_problem(secured.get(f"{V1}/health", headers=bearer("guess")), 401)
    # no dev mode: the header is no login
    assert_problem(secured.get(f"{V1}/health", headers={"X-Operator": "root"}), 401)


def test_wrong_role_is_403(secured: TestClient, motion: FakeMotion, process: FakeProcess) -> None:
    """A viewer may read but not command (403, naming the role needed); only admin reads the audit log."""
    assert secured.get(f"{V1}/health", headers=bearer("v-secret")).status_code == 200
    body = assert_problem(secured.post(f"{V1}/process/commands", json={"command": "start"}, headers=bearer("v-secret")),
                          403)
    assert body["needed"] == "operator" and body["role"] == "viewer"
    assert_problem(secured.post(f"{V1}/motion/teleop", json={}, headers=bearer("v-secret")), 403)
    assert_problem(secured.post(f"{V1}/motion/home", headers=bearer("v-secret")), 403)
    assert_problem(secured.get(f"{V1}/audit", headers=bearer("o-secret")), 403)
    assert motion.goals == [] and process.commands == []


def test_good_token_commands_and_is_audited(secured: TestClient, motion: FakeMotion, process: FakeProcess) -> None:
    """An operator's command reaches the process with its user; the audit log (admin) says who commanded what, when."""
    assert secured.get(f"{V1}/auth/me", headers=bearer("o-secret")).json() == {
        "user": "ana",
        "role": "operator",
        "dev_mode": False,
    }
    r = secured.post(f"{V1}/process/commands", json={"command": "resume"}, headers=bearer("o-secret"))
    assert_problem(r, 409)
    assert secured.post(f"{V1}/motion/halt", headers=bearer("a-secret")).status_code == 200
    entries = secured.get(f"{V1}/audit", headers=bearer("a-secret")).json()["data"]
    resume, halt = entries[-2:]
    assert resume["user"] == "ana" and resume["action"] == "process.resume" and resume["outcome"].startswith("rejected")
    assert halt["user"] == "root" and halt["role"] == "admin" and halt["outcome"].startswith("accepted")
    assert resume["time"] <= halt["time"]
    assert process.commands[-1].user == "ana"


def test_ws_needs_a_token(secured: TestClient, motion: Any) -> None:
    """The WebSocket without a token answers one 401 error and closes; with a viewer token it streams but refuses
    teleop and the speed override with 403, and nothing of them reaches motion; an operator's teleop does."""
    with secured.websocket_connect(f"{V1}/ws") as ws:
        assert ws.receive_json()["data"]["status"] == 401
    with secured.websocket_connect(f"{V1}/ws?token=v-secret") as ws:
        ws.send_json({"teleop": {"axes": [0.3, 0, 0, 0, 0, 0], "deadman": True, "seq": 1}})
        ws.send_json({"speed": {"scale": 1.0, "seq": 1}})
        refused = []
        while len(refused) < 2:
            if (msg := ws.receive_json())["topic"] == "error":
                refused.append(msg["data"]["status"])
        assert refused == [403, 403]
    with secured.websocket_connect(f"{V1}/ws?token=o-secret") as ws:  # the control: the same path delivers
        ws.send_json({"teleop": {"axes": [0.3, 0, 0, 0, 0, 0], "deadman": True, "seq": 2}})
        wait_until(lambda: len(motion.teleop) >= 1, "the operator's teleop at motion")
    assert [t.seq for t in motion.teleop if t.deadman] == [2] and motion.speeds == []


def test_token_configuration_fails_fast() -> None:
    """A token whose variable is unset, or tokens mode (or a public host) without tokens, stops the API at start."""
    from services.common.config import load

    one = json.dumps([{"user": "ana", "role": "operator", "env": "CELL_API_TOKEN_X"}])
    with pytest.raises(ConfigError, match="CELL_API_TOKEN_X"):
        Settings.from_config(load(environ={"CELL__API__TOKENS": one}), environ={})
    with pytest.raises(ConfigError, match="api.tokens"):
        Settings.from_config(load(environ={"CELL__API__AUTH": "tokens"}), environ={})
    with pytest.raises(ConfigError, match="not on loopback"):
        Settings.from_config(load(environ={"CELL__API__HOST": "0.0.0.0"}), environ={})
    assert Settings.from_config(load(environ={}), environ={}).dev_mode  # loopback, no tokens: development mode
    assert Settings.from_config(load(environ={"CELL__API__HOST": "0.0.0.0", "CELL__API__AUTH": "dev"}),
                                environ={}).dev_mode


# ---- bounds on what a client sends ------------------------------------------------------------------


def test_an_oversize_body_is_413_before_parsing(bare: Api) -> None:
    """A 5 MB command body (declared, and sent in chunks without a length) is a 413 problem; the route never parses
    it (no 422), and a body within the bound still reaches validation."""
    from services.api.limits import BODY_MAX_BYTES

    big = b'{"command": "start", "job": "' + b"x" * (5 * 1024 * 1024) + b'"}'
    r = bare.client.post(f"{V1}/process/commands", content=big, headers={"content-type": "application/json"})
    assert "at most" in assert_problem(r, 413)["detail"]

    def chunks() -> Iterator[bytes]:
        for i in range(0, len(big), 64 * 1024):
            yield big[i : i + 64 * 1024]

    r = bare.client.post(f"{V1}/process/commands", content=chunks(), headers={"content-type": "application/json"})
    assert_problem(r, 413)
    small = b'{"command": "nonsense"}'
    assert len(small) < BODY_MAX_BYTES
    assert_problem(bare.client.post(f"{V1}/process/commands", content=small,
                                    headers={"content-type": "application/json"}), 422)


def test_an_oversize_or_flooding_websocket_message_closes_the_socket(bare: Api) -> None:
    """A client message over WS_MAX_BYTES, or more than WS_BURST at once, is answered with an error and the socket
    is closed (1009 too big, 1008 too fast); ordinary subscriptions are not."""
    from starlette.websockets import WebSocketDisconnect

    from services.api.limits import WS_BURST, WS_MAX_BYTES

    with bare.client.websocket_connect(f"{V1}/ws") as ws:
        ws.send_text(json.dumps({"subscribe": ["process"], "pad": "x" * WS_MAX_BYTES}))
        msgs = []
        with pytest.raises(WebSocketDisconnect) as closed:
            while True:
                msgs.append(json.loads(ws.receive_text()))
        assert closed.value.code == 1009
        assert any(m.get("topic") == "error" and m["data"]["status"] == 413 for m in msgs), msgs
    with bare.client.websocket_connect(f"{V1}/ws") as ws:
        with pytest.raises(WebSocketDisconnect) as closed:
            for _ in range(WS_BURST * 3):
                ws.send_text(json.dumps({"subscribe": ["process"]}))
            while True:
                ws.receive_text()
        assert closed.value.code == 1008


def test_the_schema_is_where_the_readme_says_with_tokens_configured(secured: TestClient) -> None:
    """With tokens configured (a real cell), the OpenAPI schema and its page are at the paths the README names."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert "`/api/v1/openapi.json`" in readme and "`/api/v1/docs`" in readme
    schema = secured.get(f"{V1}/openapi.json")
    assert schema.status_code == 200 and schema.json()["info"]["title"] == "Panel-assembly cell API"
    assert "/api/v1/process/commands" in schema.json()["paths"]
    assert secured.get(f"{V1}/docs").status_code == 200


def test_a_websocket_ticket_opens_one_socket_as_its_user(secured: TestClient) -> None:
    """A viewer's ticket from POST /auth/ws-ticket opens the socket as that viewer once; used again, unknown or
    without a token to ask for it, it is a 401."""
    assert_problem(secured.post(f"{V1}/auth/ws-ticket"), 401)
    r = secured.post(f"{V1}/auth/ws-ticket", headers=bearer("v-secret"))
    assert r.status_code == 200 and r.json()["expires_in_s"] > 0
    ticket = r.json()["ticket"]
    assert "v-secret" not in ticket
    with secured.websocket_connect(f"{V1}/ws?ticket={ticket}") as ws:
        ws.send_json({"teleop": {"axes": [0] * 6, "deadman": True}})
        while (msg := ws.receive_json())["topic"] != "error":
            pass
        assert msg["data"]["status"] == 403 and "vic is viewer" in msg["data"]["detail"]  # the ticket's user
    for used in (ticket, "not-a-ticket"):
        with secured.websocket_connect(f"{V1}/ws?ticket={used}") as ws:
            assert ws.receive_json()["data"]["status"] == 401


def test_a_ticket_expires() -> None:
    from services.api.auth import Tickets
    from services.api.problems import Problem

    now = [0.0]
    tickets = Tickets(ttl_s=30.0, clock=lambda: now[0])
    t = tickets.issue(User("vic", "viewer"))
    now[0] = 30.5
    with pytest.raises(Problem, match="expired"):
        tickets.take(t)


def test_a_recordings_panels_are_read_from_their_channel_once_per_file_version(tmp_path: Path,
                                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """``GET /jobs/{id}`` names each record's recording: the panels are read from the panels channel alone (the
    wrenches around them are never decoded), once per version of the file; a file that changed is read again."""
    from services.api import recorder as rec
    from services.api import records

    def record(job: str, panels: list[int], wrenches: int) -> Path:
        r = rec.Recorder(tmp_path)
        try:
            r.on_state(schemas.ProcessState(stamp=0.0, state="home", packml="Execute", job=job))
            for i in range(wrenches):
                r.offer("/ft/wrench", schemas.Wrench(stamp=float(i), frame="tool", force=[0.0] * 3,
                                                     torque=[0.0] * 3))
                if i % 50 == 0 and panels:
                    r.offer(rec.PANELS_TOPIC, schemas.PanelRecord(stamp=float(i), job=job, panel_index=panels.pop(0),
                                                                  panel="tip", nest="assembly_a", status="placed"))
            r.on_state(schemas.ProcessState(stamp=9.0, state="stopped", packml="Stopped", job=job))
            assert r.flush()
        finally:
            r.close()
        (path,) = tmp_path.glob(f"{job}_*.mcap")
        return path

    path = record("j4", [0, 1], 400)
    decoded: list[str] = []
    real_loads = rec.json.loads
    monkeypatch.setattr(rec.json, "loads", lambda data: (decoded.append(data), real_loads(data))[1])
    assert [t for t, _s, _m in rec.messages(path, [rec.PANELS_TOPIC])] == [rec.PANELS_TOPIC] * 2
    assert len(decoded) == 2  # the 400 wrenches were skipped undecoded
    decoded.clear()
    assert records.panels_recorded(path) == {0, 1} and len(decoded) == 2
    assert records.panels_recorded(path) == {0, 1} and len(decoded) == 2  # the same file: not read again
    monkeypatch.setattr(rec.json, "loads", real_loads)
    path.rename(tmp_path / "first.mcap")
    record("j4", [3], 60).rename(path)  # the same name, another file
    assert records.panels_recorded(path) == {3}
    assert records.panels_recorded(tmp_path / "j4_missing.mcap") == frozenset()
