"""The bus contract: every message round-trips, evolves safely, is documented; keys are well formed."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

import schemas
from schemas import keys
from schemas.export import schemas_json

POSE = schemas.Pose(parent="world", child="tool", p=[1.0, 2.0, 3.0], q=[1.0, 0.0, 0.0, 0.0])
SAMPLES: list[msgspec.Struct] = [
    POSE,
    schemas.JointState(stamp=1.5, seq=7, position=[0.1] * 6, velocity=[0.0] * 6, planned=[0.1] * 6, motors_on=True,
                       rapid_running=True, egm_state=schemas.EgmState.RUNNING, measured_force=[1.0] * 6,
                       received_at=3.0),
    schemas.JointCommand(stamp=1.5, state_seq=7, position=[0.2] * 6, velocity=[0.01] * 6, source="trajectory"),
    schemas.ArmRequest(stamp=1.5, state_seq=7, position=[0.2] * 6),
    schemas.ArmReply(armed=False, reason="jump"),
    schemas.EgmStats(stamp=1.0, packet_rate_hz=250.0, latency_median_ms=0.5, latency_p99_ms=1.0, latency_max_ms=2.0,
                     packets=10, late=1, malformed=2, foreign=3, watchdog_trips=1, refused=0, restarts=0, armed=True),
    schemas.DeviceEvent(stamp=1.0, source="egm_gateway", kind="watchdog", text="stale", fault=True),
    schemas.ControllerState(stamp=1.0, reachable=True, controller_state="motoron", motors_on=True,
                            operation_mode="AUTO"),
    schemas.Wrench(stamp=1.0, frame="ft_sensor", force=[1.0, 2.0, 3.0], torque=[0.1, 0.2, 0.3], compensated=True,
                   seq=4),
    schemas.GuardSet(armed=True, force_limit=[250.0, 250.0, 250.0], torque_limit=[50.0, 50.0, 50.0], step="contact"),
    schemas.GuardReply(accepted=True),
    schemas.ProtectiveStop(stamp=1.0, source="ft", kind="force", reason="fz 260 N > 250 N", axis="fz", value=260.0,
                           limit=250.0),
    schemas.IdentifyRequest(payload="gripper", poses=[[0.0] * 6] * 3, settle_s=0.2),
    schemas.LoadEstimate(payload="gripper", mass=60.0, com=[0, 0, 0.2], force_bias=[1, 2, 3],
                         torque_bias=[0.1, 0.2, 0.3]),
    schemas.IdentifyReply(ok=True, load=schemas.LoadEstimate(payload="g", mass=1.0, com=[0, 0, 0], force_bias=[0, 0, 0],
                                                             torque_bias=[0, 0, 0])),
    schemas.PayloadSelect(payload="gripper+tip", tare=True),
    schemas.VibrationMode(stamp=1.0, frequency_hz=2.23, damping=0.02, amplitude=3.0, confidence=0.9, cycles=6.0),
    schemas.ComplianceSet(enabled=True, axis=[0, 0, 1.0], force_before=150.0, force_after=200.0),
    schemas.ComplianceReply(accepted=True),
    schemas.ComplianceState(stamp=1.0, force=190.0, set_point=200.0, contact=True, speed=0.002, settled=False),
    schemas.CameraFrame(stamp=1.0, camera="overhead", width=2, height=1, encoding="mono8", data=b"\x00\xff", seq=3),
    schemas.CameraTrigger(publish=False),
    schemas.BoardDetection(stamp=1.0, camera="gripper", board="nest_ref", T_camera_board=POSE, markers=16,
                           reprojection_error_px=0.2, covariance=[0.0] * 36),
    schemas.BoardDetections(stamp=1.0, camera="gripper", frame_seq=3, rejected={"tip_3x8": "too few markers: 2"}),
    schemas.PanelPose(stamp=1.0, panel="tip", T_world_panel=POSE, T_world_grasp=POSE, confidence=0.9),
    schemas.LocaliseRequest(target="nest", name="assembly_a", camera="gripper", frames=2, timeout_s=3.0),
    schemas.LocaliseReply(found=True, stamp=1.0, panel=schemas.PanelPose(stamp=1.0, panel="tip", T_world_panel=POSE,
                          T_world_grasp=POSE, confidence=0.9), confidence=0.9, frames=3, boards=["tip_4x4"]),
    schemas.PbvsTeach(moving="tip_4x4", reference="nest_a_ref", camera="gripper", frames=5),
    schemas.PbvsTrack(moving="tip_4x4", reference="nest_a_ref"),
    schemas.PbvsReply(accepted=True, T_ref_moving=POSE, frames=5),
    schemas.PbvsError(stamp=1.0, camera="gripper", moving="tip_4x4", reference="nest_a_ref", valid=True,
                      T_ref_moving=POSE,
                      T_ref_moving_desired=POSE, translation_error=[1e-3, 0, 0], rotation_error=[0, 0, 1e-3],
                      frame_seq=4),
    schemas.MoveJoints(target=[0.0] * 6, speed_scale=0.3, tolerance=1e-3, goal_id="g1"),
    schemas.Halt(goal_id="h1"),
    schemas.Jog(frame="spherical", pivot=[1.0, 0.0, 0.5], speed_scale=0.1, goal_id="j1"),
    schemas.TeleopInput(stamp=1.0, axes=[0.5, 0, 0, 0, 0, -1.0], deadman=True, seq=9, user="op"),
    schemas.Servo(sources=["pbvs"], timeout_s=0.1, goal_id="s1"),
    schemas.ServoTwist(stamp=1.0, source="compliance", linear=[0, 0, -0.01], angular=[0, 0, 0], frame="tool", seq=3),
    schemas.MoveTool(target=POSE, speed_scale=0.2, goal_id="m1"),
    schemas.FollowPath(path_id="p1", speed_scale=0.8, shared=True),
    schemas.SpeedOverride(stamp=1.0, scale=0.5, seq=2, user="op"),
    schemas.SpeedLimit(stamp=1.0, source="vacuum", scale=0.25, reason="cup pair 2 at 38 kPa"),
    schemas.SceneObject(name="panel:tip-1", size=[2.0, 2.0, 0.01], pose=POSE),
    schemas.SceneState(stamp=1.0, obstacles=[schemas.SceneObject(name="box", size=[1.0, 1.0, 1.0], pose=POSE)],
                       attached="tip", T_tool_panel=POSE),
    schemas.SceneUpdate(add=[schemas.SceneObject(name="box", size=[1.0, 1.0, 1.0], pose=POSE)], remove=["old"],
                        attach="tip", T_tool_panel=POSE),
    schemas.SceneReply(accepted=True, obstacles=["box"], attached="tip"),
    schemas.PlanRequest(waypoints=[POSE, POSE], start=[0.0] * 6, speed_scale=0.5, shaping="zv", mode_hz=2.23),
    schemas.WaypointReport(index=1, position_error=0.01, rotation_error=0.02, reached=False, reason="clearance"),
    schemas.PlanReply(feasible=True, path_id="p1", duration=8.0, min_clearance=0.3, clearance_pair="panel/wall_left",
                      waypoints=[schemas.WaypointReport(index=0, position_error=0.0, rotation_error=0.0, reached=True)],
                      joints=[[0.0] * 6], tool_path=[[1.0, 0.0, 1.0]], shaping="zvd", mode_hz=2.23, planning_time=0.2),
    schemas.GoalReply(accepted=False, goal_id="g1", reason="outside limits", duration=0.0),
    schemas.MotionStatus(stamp=2.0, goal_id="g1", state=schemas.GoalState.ACTIVE, mode="trajectory", progress=0.5),
    schemas.IoRequest(signal="Vacuum_enable", op="write", value=1.0),
    schemas.IoReply(ok=True, signal="Vacuum_enable", value=1.0),
    schemas.ProcessCommand(command=schemas.ProcessCommandKind.START, job="skeleton", user="op"),
    schemas.CommandReply(accepted=True, state="home"),
    schemas.ProcessState(stamp=1.0, state="home", packml="Execute", step="home", job="j", step_index=0, step_count=3),
    schemas.ProcessEvent(stamp=1.0, kind="transition", text="idle -> running", state="running", step="home"),
    schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref"),
    schemas.ProcessCommand(command=schemas.ProcessCommandKind.START, job="assembly",
                           panels=[schemas.JobPanel(panel="mid", nest="assembly_b", reference="tip_4x4")]),
    schemas.ProcessState(stamp=1.0, state="grip", packml="Execute", step="grip", job="j", step_index=4, step_count=23,
                         steps=["home", "localize"], panel_index=0, panel_count=2, percent=17.4, mode="auto"),
    schemas.PanelRecord(stamp=1.0, job="j", panel_index=0, panel="tip", nest="assembly_a", reference="nest_a_ref",
                        status="placed", step_times={"grip": 1.2}, peak_force={"contact": 251.0},
                        placement_error=[0.0004, -0.0002, 0.0], rotation_error=[0.0, 0.0, 0.001], grip_kpa=[60.0] * 3,
                        grip_attempts=1, note=""),
    schemas.PanelEvent(stamp=2.0, wall=1.8e9, kind="pause", step="transport", user="op"),
    schemas.SimPlacement(stamp=3.0, error_xy=[1e-4, -2e-4], error_yaw=1e-4, relative_to=0,
                         relative_error_xy=[0.0, 1e-4]),
    schemas.JobCreate(panels=[schemas.JobPanel(panel="tip", nest="assembly_a")], order="WO-17", user="mes"),
    schemas.JobList(limit=5, state="created"),
    schemas.JobGet(id="assembly-1234abcd"),
    schemas.JobCancel(id="assembly-1234abcd", user="op"),
    schemas.JobInfo(id="assembly-1234abcd", kind="assembly", state="active", created=1.8e9, started=1.8e9 + 5,
                    panels=[schemas.JobPanel(panel="tip", nest="assembly_a")], step_count=12,
                    records=[schemas.PanelRecord(stamp=1.0, job="assembly-1234abcd", panel_index=0, panel="tip",
                                                 nest="assembly_a", events=[schemas.PanelEvent(
                                                     stamp=2.0, wall=1.8e9, kind="fault", step="grip", text="x")])]),
    schemas.JobReply(ok=False, error="conflict", reason="job x is active"),
    schemas.ServiceHealth(stamp=1.0, service="motion", ok=True, loop_hz=250.0, counters={"x": 1.0}),
    schemas.SimTruth(stamp=1.0, q=[0.0] * 6, T_world_tool=POSE, panels=[POSE], nests=[POSE], egm_session=True),
    schemas.SimFault(camera="overhead", camera_lost=True,
                     add=[schemas.SceneObject(name="box", size=[0.5] * 3, pose=POSE)],
                     remove=["old"]),
    schemas.SimFaultReply(accepted=True, cameras_lost=["overhead"], obstacles=["box"]),
]


def test_samples_cover_every_message() -> None:
    """The round-trip samples include one instance of every message type."""
    assert {type(m) for m in SAMPLES} == set(schemas.ALL_MESSAGES)


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip(msg: msgspec.Struct) -> None:
    """decode(encode(m)) == m for msgpack, with the decoder of the message's own type."""
    assert schemas.decode(schemas.encode(msg), type(msg)) == msg


def test_motion_goal_union_is_tagged() -> None:
    """MoveJoints and Halt share the goal channel and decode to their own type by tag."""
    for goal in (schemas.MoveJoints(target=[0.0] * 6), schemas.Halt()):
        assert type(schemas.decode(schemas.encode(goal), schemas.MotionGoal)) is type(goal)


def test_job_request_union_is_tagged() -> None:
    """The four job requests share process/jobs and decode to their own type by tag."""
    for req in (schemas.JobCreate(panels=[schemas.JobPanel(panel="tip", nest="assembly_a")]), schemas.JobList(),
                schemas.JobGet(id="a"), schemas.JobCancel(id="a")):
        assert type(schemas.decode(schemas.encode(req), schemas.JobRequest)) is type(req)


def test_unknown_fields_are_ignored() -> None:
    """A newer writer's appended field does not break an older reader."""

    class NewerHealth(schemas.ServiceHealth):
        added_later: int = 5

    newer = NewerHealth(stamp=1.0, service="ft", ok=True)
    old = schemas.decode(schemas.encode(newer), schemas.ServiceHealth)
    assert old.service == "ft" and not hasattr(old, "added_later")


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\xff\xfe",
        schemas.encode({"stamp": 1.0}),
        schemas.encode(schemas.ProcessCommand(command=schemas.ProcessCommandKind.START)),
    ],
)
def test_bad_payload_raises_decode_error(payload: bytes) -> None:
    """Garbage, missing fields and the wrong message all raise DecodeError, nothing else."""
    with pytest.raises(schemas.DecodeError):
        schemas.decode(payload, schemas.JointState)


def test_vectors_have_their_length() -> None:
    """A joint vector of the wrong length is refused when decoded."""
    bad = {"stamp": 0.0, "state_seq": 1, "position": [0.0] * 5}
    with pytest.raises(schemas.DecodeError):
        schemas.decode(schemas.encode(bad), schemas.JointCommand)


def test_every_field_is_documented() -> None:
    """Every field of every message has a description in its JSON schema (units and frames)."""
    missing = []
    for cls in schemas.ALL_MESSAGES:
        props = msgspec.json.schema(cls)["$defs"][cls.__name__]["properties"]
        for name, prop in props.items():
            if name != "type" and "description" not in prop:
                missing.append(f"{cls.__name__}.{name}")
    assert not missing, missing


def test_exported_schemas_are_current() -> None:
    """docs/schemas holds exactly what `make schemas` would write now."""
    folder = Path(__file__).resolve().parents[1] / "docs" / "schemas"
    expected = schemas_json()
    assert sorted(p.name for p in folder.glob("*.json")) == sorted(expected)
    for name, text in expected.items():
        assert (folder / name).read_text() == text, f"{name} is stale: run `make schemas`"


def test_keys_are_versioned() -> None:
    """Keys are cell/<id>/v1/<service>/<topic>; liveliness tokens cell/<id>/v1/alive/<service>."""
    assert keys.robot_state("c1") == "cell/c1/v1/egm_gateway/robot/state"
    assert keys.camera_image("c1", "overhead") == "cell/c1/v1/camera/overhead/image"
    assert keys.alive("c1", "motion") == "cell/c1/v1/alive/motion"
    assert keys.service_of_alive(keys.alive("c1", "motion")) == "motion"
    assert keys.alive_all("c1") == "cell/c1/v1/alive/*"


@pytest.mark.parametrize("bad", ["", "a/b", "*", "**", "x y", "$x"])
def test_key_parts_cannot_break_the_scheme(bad: str) -> None:
    """A cell id or name with a slash, wildcard or blank is refused, not spliced into a key."""
    with pytest.raises(keys.KeyPartError):
        keys.alive(bad, "motion")
    with pytest.raises(keys.KeyPartError):
        keys.camera_image("c1", bad)
