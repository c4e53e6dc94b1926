"""Zenoh key expressions of the cell, built from one versioned prefix.

Every key is ``cell/<cell_id>/v1/<service>/<topic>``; liveliness tokens are
``cell/<cell_id>/v1/alive/<service>``. Nothing else in the code base writes a
key by hand: call these functions.
"""

from __future__ import annotations

import re

VERSION = "v1"
_ID = re.compile(r"^[A-Za-z0-9_\-]+$")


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

def robot_state(cell_id: str) -> str:
    """egm_gateway publishes :class:`schemas.JointState` for every EGM packet (250 Hz): motion's and ft's stream."""
    return key(cell_id, "egm_gateway", "robot/state")


def robot_state_decimated(cell_id: str) -> str:
    """egm_gateway publishes every ``egm.decimate``-th :class:`schemas.JointState` (50 Hz): for every other reader."""
    return key(cell_id, "egm_gateway", "robot/state/decimated")


def robot_command(cell_id: str) -> str:
    """motion publishes :class:`schemas.JointCommand`, one per robot state."""
    return key(cell_id, "motion", "robot/command")


def io_query(cell_id: str) -> str:
    """Query to egm_gateway: :class:`schemas.IoRequest` -> :class:`schemas.IoReply`."""
    return key(cell_id, "egm_gateway", "io")


def egm_arm(cell_id: str) -> str:
    """Query to egm_gateway: :class:`schemas.ArmRequest` -> :class:`schemas.ArmReply`."""
    return key(cell_id, "egm_gateway", "arm")


def egm_stats(cell_id: str) -> str:
    """egm_gateway publishes :class:`schemas.EgmStats` at 1 Hz."""
    return key(cell_id, "egm_gateway", "stats")


def controller_state(cell_id: str) -> str:
    """egm_gateway publishes :class:`schemas.ControllerState` polled over RWS."""
    return key(cell_id, "egm_gateway", "controller")


def device_events(cell_id: str, service: str) -> str:
    """A device-facing service's :class:`schemas.DeviceEvent` stream."""
    return key(cell_id, service, "device_events")


def device_events_all(cell_id: str) -> str:
    return f"{prefix(cell_id)}/*/device_events"


def motion_goal(cell_id: str) -> str:
    """Query to motion: :class:`schemas.MotionGoal` -> :class:`schemas.GoalReply`."""
    return key(cell_id, "motion", "goal")


def motion_status(cell_id: str) -> str:
    return key(cell_id, "motion", "status")


def wrench(cell_id: str) -> str:
    return key(cell_id, "ft", "wrench")


def camera_image(cell_id: str, camera: str) -> str:
    return key(cell_id, "camera", f"{_part('camera', camera)}/image")


def camera_preview(cell_id: str, camera: str) -> str:
    """A small JPEG :class:`schemas.CameraFrame` of what vision processed, a few per second (for people)."""
    return key(cell_id, "camera", f"{_part('camera', camera)}/preview")


def camera_trigger(cell_id: str, camera: str) -> str:
    """Query to a camera: :class:`schemas.CameraTrigger` -> :class:`schemas.CameraFrame`."""
    return key(cell_id, "camera", f"{_part('camera', camera)}/trigger")


def board_detections(cell_id: str, camera: str) -> str:
    return key(cell_id, "vision", f"{_part('camera', camera)}/boards")


def panel_pose(cell_id: str) -> str:
    return key(cell_id, "vision", "panel_pose")


def process_state(cell_id: str) -> str:
    return key(cell_id, "process", "state")


def process_events(cell_id: str) -> str:
    return key(cell_id, "process", "events")


def process_panels(cell_id: str) -> str:
    """process publishes a :class:`schemas.PanelRecord` after each step of a panel."""
    return key(cell_id, "process", "panels")


def process_jobs(cell_id: str) -> str:
    """Query to process: :data:`schemas.JobRequest` -> :class:`schemas.JobReply` (create, list, get, cancel)."""
    return key(cell_id, "process", "jobs")


def process_command(cell_id: str) -> str:
    """Query to process: :class:`schemas.ProcessCommand` -> :class:`schemas.CommandReply`."""
    return key(cell_id, "process", "command")


def health(cell_id: str, service: str) -> str:
    return key(cell_id, service, "health")


def health_all(cell_id: str) -> str:
    return f"{prefix(cell_id)}/*/health"


def sim_truth(cell_id: str) -> str:
    return key(cell_id, "sim", "truth")


def sim_fault(cell_id: str) -> str:
    """Query to the simulator (tests only): :class:`schemas.SimFault` -> :class:`schemas.SimFaultReply`."""
    return key(cell_id, "sim", "fault")


def vision_localise(cell_id: str) -> str:
    """Query to vision: :class:`schemas.LocaliseRequest` -> :class:`schemas.LocaliseReply`."""
    return key(cell_id, "vision", "localise")


def pbvs_teach(cell_id: str) -> str:
    """Query to vision: :class:`schemas.PbvsTeach` -> :class:`schemas.PbvsReply` (records the desired relative pose)."""
    return key(cell_id, "vision", "pbvs/teach")


def pbvs_track(cell_id: str) -> str:
    """Query to vision: :class:`schemas.PbvsTrack` -> :class:`schemas.PbvsReply` (which pair to publish the error of)."""
    return key(cell_id, "vision", "pbvs/track")


def pbvs_error(cell_id: str) -> str:
    """vision publishes :class:`schemas.PbvsError` for every frame of the tracking camera."""
    return key(cell_id, "vision", "pbvs/error")


# ---- force/torque ---------------------------------------------------------------------

def wrench_raw(cell_id: str) -> str:
    """ft publishes the sensor's raw :class:`schemas.Wrench` (frame 'ft_sensor') for every RDT sample."""
    return key(cell_id, "ft", "wrench/raw")


def wrench_sensor(cell_id: str) -> str:
    """ft publishes the compensated :class:`schemas.Wrench` in the 'ft_sensor' frame (``wrench`` is the tool frame)."""
    return key(cell_id, "ft", "wrench/sensor")


def ft_guard(cell_id: str) -> str:
    """Query to ft: :class:`schemas.GuardSet` -> :class:`schemas.GuardReply`."""
    return key(cell_id, "ft", "guard")


def protective_stop(cell_id: str, source: str = "ft") -> str:
    """A safety source publishes :class:`schemas.ProtectiveStop`; motion halts on any."""
    return key(cell_id, source, "stop")


def protective_stop_all(cell_id: str) -> str:
    return f"{prefix(cell_id)}/*/stop"


def ft_identify(cell_id: str) -> str:
    """Query to ft: :class:`schemas.IdentifyRequest` -> :class:`schemas.IdentifyReply`."""
    return key(cell_id, "ft", "identify")


def ft_payload(cell_id: str) -> str:
    """Query to ft: :class:`schemas.PayloadSelect` -> :class:`schemas.IdentifyReply`."""
    return key(cell_id, "ft", "payload")


def ft_mode(cell_id: str) -> str:
    """ft publishes :class:`schemas.VibrationMode` when it has identified one."""
    return key(cell_id, "ft", "mode")


def ft_compliance(cell_id: str) -> str:
    """Query to ft: :class:`schemas.ComplianceSet` -> :class:`schemas.ComplianceReply`."""
    return key(cell_id, "ft", "compliance")


def ft_compliance_state(cell_id: str) -> str:
    """ft publishes :class:`schemas.ComplianceState` while compliance runs."""
    return key(cell_id, "ft", "compliance/state")


# ---- motion inboxes and queries ------------------------------------------------------

def motion_servo(cell_id: str, source: str) -> str:
    """A servo source publishes :class:`schemas.ServoTwist` here; motion's servo mode sums the sources."""
    return key(cell_id, "motion", f"servo/{_part('source', source)}")


def motion_servo_all(cell_id: str) -> str:
    return f"{prefix(cell_id)}/motion/servo/*"


def motion_teleop(cell_id: str) -> str:
    """The operator's :class:`schemas.TeleopInput` (deadman: none for 100 ms stops the robot)."""
    return key(cell_id, "motion", "teleop")


def motion_limit(cell_id: str, source: str) -> str:
    """A safety source's :class:`schemas.SpeedLimit` on every motion of the robot (e.g. ``source`` 'vacuum')."""
    return key(cell_id, "motion", f"limit/{source}")


def motion_limit_all(cell_id: str) -> str:
    return f"{prefix(cell_id)}/motion/limit/*"


def motion_speed(cell_id: str) -> str:
    """Shared control: the operator's :class:`schemas.SpeedOverride` along the planned path."""
    return key(cell_id, "motion", "speed")


def motion_plan(cell_id: str) -> str:
    """Query to motion: :class:`schemas.PlanRequest` -> :class:`schemas.PlanReply`."""
    return key(cell_id, "motion", "plan")


def motion_scene(cell_id: str) -> str:
    """Query to motion: :class:`schemas.SceneUpdate` -> :class:`schemas.SceneReply`."""
    return key(cell_id, "motion", "scene")


def motion_scene_state(cell_id: str) -> str:
    """Motion's :class:`schemas.SceneState`, after every scene change it accepts."""
    return key(cell_id, "motion", "scene/state")


def motion_planned(cell_id: str) -> str:
    """Every :class:`schemas.PlanReply` motion makes, whoever asked (the 3D views show the path)."""
    return key(cell_id, "motion", "plan/made")
