"""Zenoh key expressions of the cell, built from one versioned prefix.

Every key is ``cell/<cell_id>/v1/<service>/<topic>``; liveliness tokens are
``cell/<cell_id>/v1/alive/<service>``. Nothing else in the code base writes a
key by hand: call these functions. Each returns the key with its types: a :class:`Topic` names the message
published on it, a :class:`Query` its request and reply, and the bus pairs a key with no other struct.
"""

from __future__ import annotations

import re
from typing import Any, Generic, TypeVar

from schemas import messages as m

M = TypeVar("M")
Req = TypeVar("Req")
Rep = TypeVar("Rep")

VERSION = "v1"
_ID = re.compile(r"^[A-Za-z0-9_\-]+$")


class Topic(str, Generic[M]):
    """A key expression and the one message type published on it: the bus refuses a subscriber that would decode
    another type, and a put of another type (services/common/bus.py)."""

    message: Any

    def __new__(cls, expr: str, message: Any) -> Topic[M]:
        self = super().__new__(cls, expr)
        self.message = message
        return self


class Query(str, Generic[Req, Rep]):
    """A query's key expression, its request type and its reply type: the bus refuses a queryable, a query or an
    expected reply of other types."""

    request: Any
    reply: Any

    def __new__(cls, expr: str, request: Any, reply: Any) -> Query[Req, Rep]:
        self = super().__new__(cls, expr)
        self.request, self.reply = request, reply
        return self


class KeyPartError(ValueError):
    """A key part that would break the key scheme (empty, wildcard, slash)."""


def _part(name: str, value: str) -> str:
    if not _ID.match(value):
        raise KeyPartError(f"{name} {value!r} must match {_ID.pattern} (no '/', '*', '$', spaces)")
    return value


def prefix(cell_id: str) -> str:
    """``cell/<cell_id>/v1``."""
    return f"cell/{_part('cell_id', cell_id)}/{VERSION}"


def key(cell_id: str, service: str, topic: str) -> str:
    """``cell/<cell_id>/v1/<service>/<topic>``; ``topic`` may have several '/'-separated parts."""
    parts = [_part("topic part", t) for t in topic.split("/")]
    return f"{prefix(cell_id)}/{_part('service', service)}/{'/'.join(parts)}"


def alive(cell_id: str, service: str) -> str:
    """Liveliness token of one service."""
    return f"{prefix(cell_id)}/alive/{_part('service', service)}"


def alive_all(cell_id: str) -> str:
    """Key expression matching every service's liveliness token."""
    return f"{prefix(cell_id)}/alive/*"


def service_of_alive(token_key: str) -> str:
    """The service name of a liveliness token key."""
    return token_key.rsplit("/", 1)[-1]


# ---- the topics and queries of the cell -------------------------------------------------

def robot_state(cell_id: str) -> Topic[m.JointState]:
    """egm_gateway publishes :class:`schemas.JointState` for every EGM packet (250 Hz): motion's and ft's stream."""
    return Topic(key(cell_id, "egm_gateway", "robot/state"), m.JointState)


def robot_state_decimated(cell_id: str) -> Topic[m.JointState]:
    """egm_gateway publishes every ``egm.decimate``-th :class:`schemas.JointState` (50 Hz): for every other reader."""
    return Topic(key(cell_id, "egm_gateway", "robot/state/decimated"), m.JointState)


def robot_command(cell_id: str) -> Topic[m.JointCommand]:
    """motion publishes :class:`schemas.JointCommand`, one per robot state."""
    return Topic(key(cell_id, "motion", "robot/command"), m.JointCommand)


def io_query(cell_id: str) -> Query[m.IoRequest, m.IoReply]:
    """Query to egm_gateway: :class:`schemas.IoRequest` -> :class:`schemas.IoReply`."""
    return Query(key(cell_id, "egm_gateway", "io"), m.IoRequest, m.IoReply)


def egm_arm(cell_id: str) -> Query[m.ArmRequest, m.ArmReply]:
    """Query to egm_gateway: :class:`schemas.ArmRequest` -> :class:`schemas.ArmReply`."""
    return Query(key(cell_id, "egm_gateway", "arm"), m.ArmRequest, m.ArmReply)


def egm_stats(cell_id: str) -> Topic[m.EgmStats]:
    """egm_gateway publishes :class:`schemas.EgmStats` at 1 Hz."""
    return Topic(key(cell_id, "egm_gateway", "stats"), m.EgmStats)


def controller_state(cell_id: str) -> Topic[m.ControllerState]:
    """egm_gateway publishes :class:`schemas.ControllerState` polled over RWS."""
    return Topic(key(cell_id, "egm_gateway", "controller"), m.ControllerState)


def device_events(cell_id: str, service: str) -> Topic[m.DeviceEvent]:
    """A device-facing service's :class:`schemas.DeviceEvent` stream."""
    return Topic(key(cell_id, service, "device_events"), m.DeviceEvent)


def device_events_all(cell_id: str) -> Topic[m.DeviceEvent]:
    return Topic(f"{prefix(cell_id)}/*/device_events", m.DeviceEvent)


def motion_goal(cell_id: str) -> Query[m.MotionGoal, m.GoalReply]:
    """Query to motion: :class:`schemas.MotionGoal` -> :class:`schemas.GoalReply`."""
    return Query(key(cell_id, "motion", "goal"), m.MotionGoal, m.GoalReply)


def motion_status(cell_id: str) -> Topic[m.MotionStatus]:
    return Topic(key(cell_id, "motion", "status"), m.MotionStatus)


def wrench(cell_id: str) -> Topic[m.Wrench]:
    return Topic(key(cell_id, "ft", "wrench"), m.Wrench)


def camera_image(cell_id: str, camera: str) -> Topic[m.CameraFrame]:
    return Topic(key(cell_id, "camera", f"{_part('camera', camera)}/image"), m.CameraFrame)


def camera_preview(cell_id: str, camera: str) -> Topic[m.CameraFrame]:
    """A small JPEG :class:`schemas.CameraFrame` of what vision processed, a few per second (for people)."""
    return Topic(key(cell_id, "camera", f"{_part('camera', camera)}/preview"), m.CameraFrame)


def camera_trigger(cell_id: str, camera: str) -> Query[m.CameraTrigger, m.CameraFrame]:
    """Query to a camera: :class:`schemas.CameraTrigger` -> :class:`schemas.CameraFrame`."""
    return Query(key(cell_id, "camera", f"{_part('camera', camera)}/trigger"), m.CameraTrigger, m.CameraFrame)


def board_detections(cell_id: str, camera: str) -> Topic[m.BoardDetections]:
    return Topic(key(cell_id, "vision", f"{_part('camera', camera)}/boards"), m.BoardDetections)


def panel_pose(cell_id: str) -> Topic[m.PanelPose]:
    return Topic(key(cell_id, "vision", "panel_pose"), m.PanelPose)


def process_state(cell_id: str) -> Topic[m.ProcessState]:
    return Topic(key(cell_id, "process", "state"), m.ProcessState)


def process_events(cell_id: str) -> Topic[m.ProcessEvent]:
    return Topic(key(cell_id, "process", "events"), m.ProcessEvent)


def process_panels(cell_id: str) -> Topic[m.PanelRecord]:
    """process publishes a :class:`schemas.PanelRecord` after each step of a panel."""
    return Topic(key(cell_id, "process", "panels"), m.PanelRecord)


def process_jobs(cell_id: str) -> Query[m.JobRequest, m.JobReply]:
    """Query to process: :data:`schemas.JobRequest` -> :class:`schemas.JobReply` (create, list, get, cancel)."""
    return Query(key(cell_id, "process", "jobs"), m.JobRequest, m.JobReply)


def process_command(cell_id: str) -> Query[m.ProcessCommand, m.CommandReply]:
    """Query to process: :class:`schemas.ProcessCommand` -> :class:`schemas.CommandReply`."""
    return Query(key(cell_id, "process", "command"), m.ProcessCommand, m.CommandReply)


def health(cell_id: str, service: str) -> Topic[m.ServiceHealth]:
    return Topic(key(cell_id, service, "health"), m.ServiceHealth)


def health_all(cell_id: str) -> Topic[m.ServiceHealth]:
    return Topic(f"{prefix(cell_id)}/*/health", m.ServiceHealth)


def sim_truth(cell_id: str) -> Topic[m.SimTruth]:
    return Topic(key(cell_id, "sim", "truth"), m.SimTruth)


def sim_fault(cell_id: str) -> Query[m.SimFault, m.SimFaultReply]:
    """Query to the simulator (tests only): :class:`schemas.SimFault` -> :class:`schemas.SimFaultReply`."""
    return Query(key(cell_id, "sim", "fault"), m.SimFault, m.SimFaultReply)


def vision_localise(cell_id: str) -> Query[m.LocaliseRequest, m.LocaliseReply]:
    """Query to vision: :class:`schemas.LocaliseRequest` -> :class:`schemas.LocaliseReply`."""
    return Query(key(cell_id, "vision", "localise"), m.LocaliseRequest, m.LocaliseReply)


def pbvs_teach(cell_id: str) -> Query[m.PbvsTeach, m.PbvsReply]:
    """Query to vision: :class:`schemas.PbvsTeach` -> :class:`schemas.PbvsReply` (records the desired relative pose)."""
    return Query(key(cell_id, "vision", "pbvs/teach"), m.PbvsTeach, m.PbvsReply)


def pbvs_track(cell_id: str) -> Query[m.PbvsTrack, m.PbvsReply]:
    """Query to vision: :class:`schemas.PbvsTrack` -> :class:`schemas.PbvsReply`
    (which pair to publish the error of)."""
    return Query(key(cell_id, "vision", "pbvs/track"), m.PbvsTrack, m.PbvsReply)


def pbvs_error(cell_id: str) -> Topic[m.PbvsError]:
    """vision publishes :class:`schemas.PbvsError` for every frame of the tracking camera."""
    return Topic(key(cell_id, "vision", "pbvs/error"), m.PbvsError)


# ---- force/torque ---------------------------------------------------------------------

def wrench_raw(cell_id: str) -> Topic[m.Wrench]:
    """ft publishes the sensor's raw :class:`schemas.Wrench` (frame 'ft_sensor') for every RDT sample."""
    return Topic(key(cell_id, "ft", "wrench/raw"), m.Wrench)


def wrench_sensor(cell_id: str) -> Topic[m.Wrench]:
    """ft publishes the compensated :class:`schemas.Wrench` in the 'ft_sensor' frame (``wrench`` is the tool frame)."""
    return Topic(key(cell_id, "ft", "wrench/sensor"), m.Wrench)


def ft_guard(cell_id: str) -> Query[m.GuardSet, m.GuardReply]:
    """Query to ft: :class:`schemas.GuardSet` -> :class:`schemas.GuardReply`."""
    return Query(key(cell_id, "ft", "guard"), m.GuardSet, m.GuardReply)


def protective_stop(cell_id: str, source: str = "ft") -> Topic[m.ProtectiveStop]:
    """A safety source publishes :class:`schemas.ProtectiveStop`; motion halts on any."""
    return Topic(key(cell_id, source, "stop"), m.ProtectiveStop)


def protective_stop_all(cell_id: str) -> Topic[m.ProtectiveStop]:
    return Topic(f"{prefix(cell_id)}/*/stop", m.ProtectiveStop)


def ft_identify(cell_id: str) -> Query[m.IdentifyRequest, m.IdentifyReply]:
    """Query to ft: :class:`schemas.IdentifyRequest` -> :class:`schemas.IdentifyReply`."""
    return Query(key(cell_id, "ft", "identify"), m.IdentifyRequest, m.IdentifyReply)


def ft_payload(cell_id: str) -> Query[m.PayloadSelect, m.IdentifyReply]:
    """Query to ft: :class:`schemas.PayloadSelect` -> :class:`schemas.IdentifyReply`."""
    return Query(key(cell_id, "ft", "payload"), m.PayloadSelect, m.IdentifyReply)


def ft_mode(cell_id: str) -> Topic[m.VibrationMode]:
    """ft publishes :class:`schemas.VibrationMode` when it has identified one."""
    return Topic(key(cell_id, "ft", "mode"), m.VibrationMode)


def ft_compliance(cell_id: str) -> Query[m.ComplianceSet, m.ComplianceReply]:
    """Query to ft: :class:`schemas.ComplianceSet` -> :class:`schemas.ComplianceReply`."""
    return Query(key(cell_id, "ft", "compliance"), m.ComplianceSet, m.ComplianceReply)


def ft_compliance_state(cell_id: str) -> Topic[m.ComplianceState]:
    """ft publishes :class:`schemas.ComplianceState` while compliance runs."""
    return Topic(key(cell_id, "ft", "compliance/state"), m.ComplianceState)


# ---- motion inboxes and queries ------------------------------------------------------

def motion_servo(cell_id: str, source: str) -> Topic[m.ServoTwist]:
    """A servo source publishes :class:`schemas.ServoTwist` here; motion's servo mode sums the sources."""
    return Topic(key(cell_id, "motion", f"servo/{_part('source', source)}"), m.ServoTwist)


def motion_servo_all(cell_id: str) -> Topic[m.ServoTwist]:
    return Topic(f"{prefix(cell_id)}/motion/servo/*", m.ServoTwist)


def motion_teleop(cell_id: str) -> Topic[m.TeleopInput]:
    """The operator's :class:`schemas.TeleopInput` (deadman: none for 100 ms stops the robot)."""
    return Topic(key(cell_id, "motion", "teleop"), m.TeleopInput)


def motion_limit(cell_id: str, source: str) -> Topic[m.SpeedLimit]:
    """A safety source's :class:`schemas.SpeedLimit` on every motion of the robot (e.g. ``source`` 'vacuum')."""
    return Topic(key(cell_id, "motion", f"limit/{source}"), m.SpeedLimit)


def motion_limit_all(cell_id: str) -> Topic[m.SpeedLimit]:
    return Topic(f"{prefix(cell_id)}/motion/limit/*", m.SpeedLimit)


def motion_speed(cell_id: str) -> Topic[m.SpeedOverride]:
    """Shared control: the operator's :class:`schemas.SpeedOverride` along the planned path."""
    return Topic(key(cell_id, "motion", "speed"), m.SpeedOverride)


def motion_plan(cell_id: str) -> Query[m.PlanRequest, m.PlanReply]:
    """Query to motion: :class:`schemas.PlanRequest` -> :class:`schemas.PlanReply`."""
    return Query(key(cell_id, "motion", "plan"), m.PlanRequest, m.PlanReply)


def motion_scene(cell_id: str) -> Query[m.SceneUpdate, m.SceneReply]:
    """Query to motion: :class:`schemas.SceneUpdate` -> :class:`schemas.SceneReply`."""
    return Query(key(cell_id, "motion", "scene"), m.SceneUpdate, m.SceneReply)


def motion_scene_state(cell_id: str) -> Topic[m.SceneState]:
    """Motion's :class:`schemas.SceneState`, after every scene change it accepts."""
    return Topic(key(cell_id, "motion", "scene/state"), m.SceneState)


def motion_planned(cell_id: str) -> Topic[m.PlanReply]:
    """Every :class:`schemas.PlanReply` motion makes, whoever asked (the 3D views show the path)."""
    return Topic(key(cell_id, "motion", "plan/made"), m.PlanReply)
