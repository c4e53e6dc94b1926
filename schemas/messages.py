"""Every message that crosses the bus, as msgspec structs.

Rules (ARCHITECTURE §3): SI units (m, rad, s, N, N m); quaternions (w, x, y, z); a pose
of frame b in frame a is ``T_a_b`` given as position ``p`` [m] and quaternion ``q``; every
message carries ``stamp``, the robot's time [s] where the robot's clock is known, else the
sender's monotonic clock. Fields are only ever appended, with defaults; unknown fields are
ignored on decoding, so an older reader accepts a newer message.

Each field's description (units and frames) is carried into the exported JSON schemas
(``docs/schemas/``) through ``msgspec.Meta``.
"""

from __future__ import annotations

import enum
from typing import Annotated, Literal

import msgspec
from msgspec import Meta, Struct


def _d(text: str) -> Meta:
    return Meta(description=text)


Vec6 = Annotated[list[float], Meta(min_length=6, max_length=6)]
Vec3 = Annotated[list[float], Meta(min_length=3, max_length=3)]
Quat = Annotated[list[float], Meta(min_length=4, max_length=4, description="unit quaternion (w, x, y, z)")]

Stamp = Annotated[float, _d("robot time [s] (controller clock from EGM; "
                            "sender's monotonic clock where no robot time applies)")]


class Message(Struct, kw_only=True, omit_defaults=False):
    """Base of every bus message (keyword-only construction)."""


# ---- poses ----------------------------------------------------------------------------------


class Pose(Message):
    """Pose of ``child`` in ``parent``: T_parent_child."""

    parent: Annotated[str, _d("frame the pose is expressed in, e.g. 'world'")]
    child: Annotated[str, _d("frame whose pose this is, e.g. 'tool'")]
    p: Annotated[Vec3, _d("position of child's origin in parent [m]")]
    q: Annotated[Quat, _d("orientation of child in parent, unit quaternion (w, x, y, z)")]


# ---- robot (egm_gateway <-> motion) ----------------------------------------------------------


class EgmState(enum.StrEnum):
    """State of the EGM session as the gateway sees it."""

    UNDEFINED = "undefined"
    STOPPED = "stopped"
    RUNNING = "running"
    ERROR = "error"


class JointState(Message):
    """Robot joint state, one per EGM packet (250 Hz), published by egm_gateway."""

    stamp: Stamp
    seq: Annotated[int, _d("EGM header sequence number of the packet this state came from")]
    position: Annotated[Vec6, _d("measured joint positions [rad], joints 1..6")]
    velocity: Annotated[Vec6, _d("joint velocities [rad/s], differenced from consecutive packets")]
    planned: Annotated[list[float], _d("controller's planned joint positions [rad]; empty if not sent")] = []
    motors_on: Annotated[bool, _d("controller reports motors on")] = False
    rapid_running: Annotated[bool, _d("RAPID program executing")] = False
    egm_state: Annotated[EgmState, _d("EGM (MCI) state reported by the controller")] = EgmState.UNDEFINED
    measured_force: Annotated[list[float], _d("controller's measured force [N, N m] if sent; else empty")] = []
    received_at: Annotated[float, _d("gateway's monotonic clock when the packet arrived [s]")] = 0.0
    armed: Annotated[bool, _d("the gateway forwards motion's commands; False while it holds")] = False
    hold_reason: Annotated[str, _d("why the gateway holds the measured position; empty when armed")] = ""
    repeated: Annotated[bool, _d("the packet before this one was answered late with the target sent before it again: "
                                 "the command stream stood still at sent_position "
                                 "(motion restarts from there, at rest)")] = False
    sent_position: Annotated[list[float],
                             _d("the joint target sent in answer to the packet before, when repeated [rad]")] = []
    still_since: Annotated[float, _d("robot time of the packet from which the stream stood still at sent_position, "
                                     "when repeated [s]")] = 0.0


class JointCommand(Message):
    """Joint position target for the next EGM answer, published by motion."""

    stamp: Stamp
    state_seq: Annotated[int, _d("seq of the JointState this command was computed from")]
    position: Annotated[Vec6, _d("joint position target [rad]")]
    velocity: Annotated[list[float], _d("joint speed reference [rad/s]; empty for none")] = []
    source: Annotated[str, _d("which motion mode produced it, e.g. 'trajectory', 'hold'")] = ""
    restart_of: Annotated[
        float, _d("the stand-still (JointState.still_since) this command's stream restarted from at rest; 0: none (the "
                  "stream from the arm). While the stream stands still the gateway takes only a stream "
                  "restarted from it")
    ] = 0.0
    chain: Annotated[
        int, _d("which of motion's streams it belongs to: the seq of the state its restart began at, 0 from the arm. "
                "The gateway takes only the stream it took last (or, standing still, a restart of it)")
    ] = 0


class ArmRequest(Message):
    """Motion asks the gateway to forward its commands again, starting from ``position``."""

    stamp: Stamp
    state_seq: Annotated[int, _d("seq of the JointState the position was computed from")]
    position: Annotated[Vec6, _d("the first command [rad]: must be within one cycle's motion of the measured position")]


class ArmReply(Message):
    """Answer to an arm request."""

    armed: Annotated[bool, _d("commands are forwarded from now on")]
    reason: Annotated[str, _d("why not, when not armed")] = ""


class EgmStats(Message):
    """The gateway's figures over the last second (rates) and since start (counts), at 1 Hz."""

    stamp: Stamp
    packet_rate_hz: Annotated[float, _d("EgmRobot packets per second")]
    latency_median_ms: Annotated[float, _d("EGM packet received -> answer sent, median over the last 10 s [ms]")]
    latency_p99_ms: Annotated[float, _d("the same, 99th percentile [ms]")]
    latency_max_ms: Annotated[float, _d("the same, largest [ms]")]
    packets: Annotated[int, _d("EgmRobot packets accepted")]
    late: Annotated[int, _d("answers sent without the command of their own packet (deadline missed)")]
    malformed: Annotated[int, _d("datagrams that were not a usable EgmRobot")]
    foreign: Annotated[int, _d("datagrams from an address other than the controller's (dropped)")]
    watchdog_trips: Annotated[int, _d("times the command stream went stale while armed")]
    refused: Annotated[int, _d("commands refused by validation")]
    restarts: Annotated[int, _d("controller restarts seen (sequence number went back)")]
    armed: Annotated[bool, _d("commands are being forwarded")]
    hold_reason: Annotated[str, _d("why it holds, when not armed")] = ""


class DeviceEvent(Message):
    """Something a device-facing service saw: a watchdog trip, a refused command, a restart, a session change."""

    stamp: Stamp
    source: Annotated[str, _d("service that saw it, e.g. 'egm_gateway'")]
    kind: Annotated[str, _d("'watchdog', 'refused', 'armed', 'restart', 'session', 'io'")]
    text: Annotated[str, _d("what happened and why, for people")]
    fault: Annotated[bool, _d("the robot was stopped because of it")] = False


class ControllerState(Message):
    """The robot controller's state as RWS reports it, polled by the gateway."""

    stamp: Stamp
    reachable: Annotated[bool, _d("the last RWS poll was answered")]
    controller_state: Annotated[str, _d("'motoron', 'motoroff', 'guardstop', 'emergencystop', ...")] = ""
    motors_on: Annotated[bool, _d("controller_state is motoron")] = False
    rapid_running: Annotated[bool, _d("RAPID execution state is running")] = False
    operation_mode: Annotated[str, _d("'AUTO', 'MANR' or 'MANF'")] = ""
    error: Annotated[str, _d("why the poll failed, when not reachable")] = ""


# ---- force/torque -----------------------------------------------------------------------------


class Wrench(Message):
    """A wrench in a named frame, published by ft."""

    stamp: Stamp
    frame: Annotated[str, _d("frame the wrench is expressed in, e.g. 'ft_sensor', 'tool'")]
    force: Annotated[Vec3, _d("force [N]")]
    torque: Annotated[Vec3, _d("torque [N m] about the frame's origin")]
    compensated: Annotated[bool, _d("gravity load and bias removed")] = False
    seq: Annotated[int, _d("sensor sequence number (RDT ft_sequence)")] = 0


class GuardSet(Message):
    """Query to ft: arm (or disarm) the wrench guard with per-axis limits for a process step.

    Limits apply to the compensated wrench in the tool frame, per axis, as absolute values. A sample
    beyond a limit, or no sample for ``stale_s`` while armed, publishes a :class:`ProtectiveStop`.
    """

    armed: Annotated[bool, _d("guard on (True) or off (False)")]
    force_limit: Annotated[Vec3, _d("largest |force| per tool axis x, y, z [N]")] = msgspec.field(
        default_factory=lambda: [500.0, 500.0, 500.0])
    torque_limit: Annotated[Vec3, _d("largest |torque| per tool axis x, y, z [N m]")] = msgspec.field(
        default_factory=lambda: [200.0, 200.0, 200.0])
    stale_s: Annotated[float,
                       Meta(gt=0.0, le=1.0, description="no sample for this long while armed is a stop [s]")] = 0.02
    step: Annotated[str, _d("process step that set the guard (named in the stop's reason)")] = ""


class GuardReply(Message):
    """Answer to :class:`GuardSet`."""

    accepted: Annotated[bool, _d("the guard is set as asked")]
    reason: Annotated[str, _d("why not, when not accepted")] = ""


class ProtectiveStop(Message):
    """Published by ft (or any safety source) when the robot must stop now; motion halts within one cycle."""

    stamp: Stamp
    source: Annotated[str, _d("service that raised it, e.g. 'ft'")]
    kind: Annotated[Literal["force", "torque", "stale", "sensor", "vacuum", "controller"], _d("what tripped")]
    reason: Annotated[str, _d("what happened, for people: axis, value, limit, step")]
    axis: Annotated[str, _d("'fx'..'tz' for a limit; empty otherwise")] = ""
    value: Annotated[float, _d("the value that tripped [N, N m or s]")] = 0.0
    limit: Annotated[float, _d("the limit it crossed [N, N m or s]")] = 0.0
    seq: Annotated[int, _d("sensor sample (RDT ft_sequence) that tripped it; 0 for a stale stop")] = 0


class IdentifyRequest(Message):
    """Query to ft: identify the load (mass, centre of mass, biases) from static poses commanded through motion."""

    payload: Annotated[str, _d("name the result is saved under, e.g. 'gripper' or 'gripper+tip'")]
    poses: Annotated[list[Vec6], _d("joint poses to measure in [rad]; empty: the configured set")] = []
    settle_s: Annotated[float, Meta(ge=0.0, le=10.0, description="wait after each move before averaging [s]")] = 0.5
    average_s: Annotated[float,
                         Meta(gt=0.0, le=10.0, description="average the wrench over this long at each pose [s]")] = 0.5
    timeout_s: Annotated[float, Meta(gt=0.0, le=600.0, description="deadline of the whole identification [s]")] = 120.0


class LoadEstimate(Message):
    """A load identified from the gravity regressor, in the sensor frame."""

    payload: Annotated[str, _d("name it is saved under")]
    mass: Annotated[float, _d("load mass beyond the sensor [kg]")]
    com: Annotated[Vec3, _d("centre of mass in the ft_sensor frame [m]")]
    force_bias: Annotated[Vec3, _d("sensor force offset [N]")]
    torque_bias: Annotated[Vec3, _d("sensor torque offset [N m]")]
    residual_force_rms: Annotated[float, _d("RMS force residual of the fit [N]")] = 0.0
    residual_torque_rms: Annotated[float, _d("RMS torque residual of the fit [N m]")] = 0.0
    poses: Annotated[int, _d("poses the fit used")] = 0
    stamp: Annotated[float, _d("robot time it was identified [s]")] = 0.0


class IdentifyReply(Message):
    """Answer to :class:`IdentifyRequest` (and to :class:`PayloadSelect`)."""

    ok: Annotated[bool, _d("the load is identified (or selected) and used for compensation from now on")]
    reason: Annotated[str, _d("why not, when not ok")] = ""
    load: Annotated[LoadEstimate | None, _d("the estimate in use")] = None


class PayloadSelect(Message):
    """Query to ft: compensate with a saved load from now on (after a grip or a release)."""

    payload: Annotated[str, _d("name of a saved identification, e.g. 'gripper'")]
    tare: Annotated[bool, _d("also re-zero the force and torque bias at the current pose (no contact!)")] = False
    select: Annotated[bool,
                      _d("false: only say whether the load is saved (and give it); "
                         "nothing is selected or tared")] = True


class VibrationMode(Message):
    """The held panel's dominant vibration mode, identified by ft from the compensated torque."""

    stamp: Stamp
    frequency_hz: Annotated[float, _d("damped natural frequency [Hz]")]
    damping: Annotated[float, _d("damping ratio [1]")]
    amplitude: Annotated[float, _d("peak torque amplitude of the oscillation [N m]")] = 0.0
    confidence: Annotated[float, _d("0..1, from the fit's residual and the cycles seen")] = 0.0
    cycles: Annotated[float, _d("oscillation cycles the estimate is from")] = 0.0


class ComplianceSet(Message):
    """Query to ft: start or stop the admittance law along one tool axis (seed §3.4–3.5).

    The law is a generalised damper: ``v = (F_d − F) / damping`` along ``axis`` (the force the tool
    pushes with, positive along ``axis``), with the set point ``force_before`` until contact is seen
    (|F| above ``contact_force``) and ``force_after`` from then on; it is published as the
    :class:`ServoTwist` of source 'compliance' for motion's servo mode.
    """

    enabled: Annotated[bool, _d("start (True) or stop (False) publishing the compliance velocity")]
    axis: Annotated[Vec3, _d("unit direction, tool frame, along which the tool pushes")] = msgspec.field(
        default_factory=lambda: [0.0, 0.0, 1.0])
    force_before: Annotated[float, Meta(ge=0.0, le=1000.0, description="force set point before contact [N]")] = 150.0
    force_after: Annotated[float, Meta(ge=0.0, le=1000.0, description="force set point after contact [N]")] = 200.0
    contact_force: Annotated[float, Meta(ge=0.0, le=1000.0, description="force that counts as contact [N]")] = 50.0
    damping: Annotated[float,
                       Meta(gt=0.0,
                            description="generalised damper [N/(m/s)]; ≥ 20 kN s/m on 60 kN/m cups")] = 20000.0
    max_speed: Annotated[float, Meta(gt=0.0, le=0.25, description="largest compliance speed [m/s]")] = 0.03
    torque_damping: Annotated[float, Meta(ge=0.0, description=(
        "levelling after contact: the tool turns about the two axes across ``axis`` at (measured torque) / this "
        "[N m s/rad], so every cup presses alike on a panel lying tilted; 0: off"))] = 0.0
    max_angular_speed: Annotated[float, Meta(gt=0.0, le=0.5, description="largest levelling speed [rad/s]")] = 0.02


class ComplianceReply(Message):
    """Answer to :class:`ComplianceSet`."""

    accepted: Annotated[bool, _d("the law runs (or stopped) as asked")]
    reason: Annotated[str, _d("why not, when not accepted")] = ""


class ComplianceState(Message):
    """Published by ft at the sensor rate while compliance runs: what the law sees and commands."""

    stamp: Stamp
    force: Annotated[float, _d("measured push along the axis [N]")]
    set_point: Annotated[float, _d("current force set point [N]")]
    contact: Annotated[bool, _d("contact has been seen")]
    speed: Annotated[float, _d("commanded speed along the axis [m/s]")]
    settled: Annotated[bool, _d("within 5 % of the set point for the settle time")] = False


# ---- vision ------------------------------------------------------------------------------------


class CameraFrame(Message):
    """One camera image, on ``camera/<name>/image``."""

    stamp: Stamp
    camera: Annotated[str, _d("camera name from the cell description, e.g. 'overhead'")]
    width: Annotated[int, _d("image width [px]")]
    height: Annotated[int, _d("image height [px]")]
    encoding: Annotated[Literal["mono8", "bgr8", "jpeg", "png"], _d("pixel encoding of data")]
    data: Annotated[bytes, _d("pixels, row-major, or the compressed file")]
    seq: Annotated[int, _d("frame counter of the camera")] = 0


class CameraTrigger(Message):
    """Ask a camera for one frame now (query on ``camera/<name>/trigger``; the reply is the CameraFrame)."""

    publish: Annotated[bool, _d("also publish the frame on camera/<name>/image")] = True


class BoardDetection(Message):
    """One marker board found in one frame."""

    stamp: Stamp
    camera: Annotated[str, _d("camera that saw it")]
    board: Annotated[str, _d("board name from the cell description")]
    T_camera_board: Annotated[Pose, _d("board pose in the camera's optical frame")]
    markers: Annotated[int, _d("number of markers of the board detected")]
    reprojection_error_px: Annotated[float, _d("RMS reprojection error [px]")]
    covariance: Annotated[list[float],
                          _d("6x6 pose covariance row-major [m^2, rad^2], (x y z rx ry rz); empty if unknown")] = []


class BoardDetections(Message):
    """Everything one frame gave, on ``vision/<camera>/boards``."""

    stamp: Stamp
    camera: Annotated[str, _d("camera the frame came from")]
    frame_seq: Annotated[int, _d("seq of the CameraFrame these detections came from")]
    boards: Annotated[list[BoardDetection], _d("boards accepted in this frame")] = []
    rejected: Annotated[dict[str, str], _d("board name -> why its detection was rejected")] = {}


class PanelPose(Message):
    """A localised panel and where to grasp it."""

    stamp: Stamp
    panel: Annotated[str, _d("panel type from the cell description")]
    T_world_panel: Annotated[Pose, _d("panel frame in the world (robot base)")]
    T_world_grasp: Annotated[Pose, _d("tool pose that grasps the panel, in the world")]
    confidence: Annotated[float, _d("0..1")]


class LocaliseRequest(Message):
    """Ask vision where a panel (or a nest) is (query on ``vision/localise``; the reply is a LocaliseReply)."""

    target: Annotated[Literal["panel", "nest"],
                      _d("a panel (by its boards) or a nest (by its reference boards)")] = "panel"
    name: Annotated[str, _d("panel type or nest name from the cell description; empty: the first panel type seen")] = ""
    camera: Annotated[str, _d("camera to use, e.g. 'overhead'")] = "overhead"
    frames: Annotated[int, Meta(ge=1, le=50, description="fresh frames to average over")] = 3
    timeout_s: Annotated[float, Meta(gt=0.0, le=60.0, description="deadline of the whole localisation [s]")] = 10.0


class LocaliseReply(Message):
    """Where the panel or nest is, or why it was not found."""

    found: Annotated[bool, _d("the target was seen in at least one frame and its pose is given")]
    reason: Annotated[str, _d("why it was not found (or what degraded it); empty when all went well")] = ""
    stamp: Annotated[float, _d("robot time of the last frame used [s]")] = 0.0
    panel: Annotated[PanelPose | None, _d("target 'panel': its pose, grasp pose and confidence")] = None
    T_world_nest: Annotated[Pose | None, _d("target 'nest': the nest frame in the world")] = None
    confidence: Annotated[float,
                          _d("0..1, from the markers seen, reprojection error "
                             "and agreement of boards and frames")] = 0.0
    frames: Annotated[int, _d("frames in which the target was seen (of those asked for)")] = 0
    boards: Annotated[list[str], _d("boards the pose was computed from")] = []
    position_spread_m: Annotated[float,
                                 _d("largest distance of one board's or frame's estimate from the mean [m]")] = 0.0
    rotation_spread_rad: Annotated[float,
                                   _d("largest rotation of one board's or frame's estimate from the mean [rad]")] = 0.0


class PbvsTeach(Message):
    """Record the current relative pose of two boards as the desired one (query on ``vision/pbvs/teach``)."""

    moving: Annotated[str, _d("board that moves with the gripper (the held panel's board)")]
    reference: Annotated[str,
                         _d("board it is aligned to: a nest's reference board or the board of the panel placed before")]
    camera: Annotated[str, _d("camera that sees both, e.g. 'gripper'")] = "gripper"
    frames: Annotated[int, Meta(ge=1, le=100, description="frames to average the taught pose over")] = 5
    timeout_s: Annotated[float, Meta(gt=0.0, le=60.0, description="deadline to collect them [s]")] = 5.0
    desired: Annotated[
        Pose | None, _d("teach this T_ref_moving (from the cell's geometry) instead of looking; parent = reference")
    ] = None


class PbvsTrack(Message):
    """Start publishing the PBVS error of a taught pair on ``vision/pbvs/error`` (query on ``vision/pbvs/track``).

    An empty ``moving`` stops tracking.
    """

    moving: Annotated[str, _d("board that moves with the gripper; empty: stop tracking")] = ""
    reference: Annotated[str, _d("the reference board of the pair")] = ""
    camera: Annotated[str, _d("camera that sees both")] = "gripper"
    gain: Annotated[
        float,
        Meta(ge=0.0, le=10.0, description="PBVS gain λ [1/s]: publish V = -λ e as servo source 'pbvs'; 0: error only")
    ] = 0.0
    axes: Annotated[
        list[bool],
        Meta(min_length=6, max_length=6, description="which of x y z rx ry rz (reference board frame) PBVS drives")
    ] = msgspec.field(default_factory=lambda: [True] * 6)
    max_linear_speed: Annotated[float, Meta(gt=0.0, le=0.1, description="largest PBVS speed [m/s]")] = 0.01
    max_angular_speed: Annotated[float, Meta(gt=0.0, le=0.2, description="largest PBVS angular speed [rad/s]")] = 0.02


class PbvsReply(Message):
    """Answer to PbvsTeach and PbvsTrack."""

    accepted: Annotated[bool, _d("the pose was taught / the tracking was set")]
    reason: Annotated[str, _d("why not, when not accepted")] = ""
    T_ref_moving: Annotated[Pose | None,
                            _d("the taught (desired) pose of the moving board in the reference board")] = None
    frames: Annotated[int, _d("frames averaged (teach)")] = 0


class PbvsError(Message):
    """The position-based visual servoing error of the tracked pair, one per camera frame, on ``vision/pbvs/error``.

    Error convention (reference board frame ``ref``): translation ``p_measured - p_desired`` of the moving
    board's origin, and the rotation vector of ``R_measured · R_desiredᵀ`` (the rotation, in ref's axes, that
    takes the desired orientation to the measured one). Driving both to zero aligns the panel.
    """

    stamp: Stamp
    camera: Annotated[str, _d("camera the frame came from")]
    moving: Annotated[str, _d("moving board")]
    reference: Annotated[str, _d("reference board")]
    valid: Annotated[bool, _d("both boards were found in this frame and the error is meaningful")]
    reason: Annotated[str, _d("why not valid")] = ""
    T_ref_moving: Annotated[Pose | None, _d("measured pose of the moving board in the reference board")] = None
    T_ref_moving_desired: Annotated[Pose | None, _d("taught pose of the moving board in the reference board")] = None
    translation_error: Annotated[
        list[float], _d("p_measured - p_desired in the reference board's frame [m]; empty if invalid")
    ] = []
    rotation_error: Annotated[
        list[float],
        _d("rotation vector of R_measured R_desired^T in the reference board's frame [rad]; empty if invalid")
    ] = []
    frame_seq: Annotated[int, _d("seq of the CameraFrame it came from")] = 0


# ---- motion ------------------------------------------------------------------------------------


class MoveJoints(Message, tag="move_joints"):
    """Move to a joint configuration along a smooth, synchronised trajectory."""

    target: Annotated[Vec6, _d("joint target [rad]")]
    speed_scale: Annotated[
        float, Meta(gt=0.0, le=1.0, description="fraction of the joint speed and acceleration limits (0, 1]")
    ] = 0.5
    tolerance: Annotated[float, Meta(gt=0.0, description="per-joint arrival tolerance [rad]")] = 1e-3
    goal_id: Annotated[str, _d("caller's id of the goal, echoed in status; generated if empty")] = ""
    ignore_obstacles: Annotated[list[str],
                                _d("obstacles the barriers leave out for this goal (the nest worked on)")] = []


class Jog(Message, tag="jog"):
    """Enter teleoperation: from now on :class:`TeleopInput` on ``motion/teleop`` drives the robot.

    Frames: 'joint' (axes are the six joints), 'tool' and 'world' (axes are vx vy vz wx wy wz in that
    frame), 'cylindrical' (radial, tangential, vertical speed about the world z axis through
    ``pivot``, then wx wy wz in the tool frame), 'spherical' (radial, azimuth, elevation about the
    point ``pivot``, the tool keeping its aim at it, then wx wy wz in the tool frame). Without input
    for the deadman time the robot stops; the goal ends only with another goal.
    """

    frame: Annotated[Literal["joint", "tool", "world", "cylindrical", "spherical"],
                     _d("how the six axes are read")] = "tool"
    pivot: Annotated[Vec3, _d("cylindrical axis point / sphere centre in world [m]")] = msgspec.field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    speed_scale: Annotated[float,
                           Meta(gt=0.0, le=1.0, description="full deflection as a fraction of the jog speeds")] = 0.25
    goal_id: Annotated[str, _d("caller's id of the goal, echoed in status; generated if empty")] = ""


class TeleopInput(Message):
    """One sample of the operator's jog device (page buttons, gamepad), sent at 20–100 Hz while jogging."""

    stamp: Annotated[float, _d("sender's clock [s] (only its order matters)")]
    axes: Annotated[Vec6, _d("deflection of the six axes in [-1, 1], read as the active Jog's frame says")]
    deadman: Annotated[bool, _d("the enabling button is held; False stops the robot at once")]
    seq: Annotated[int, _d("sender's sample counter; older samples are ignored")] = 0
    user: Annotated[str, _d("who jogs (for the audit log)")] = ""


class Servo(Message, tag="servo"):
    """Enter servo mode: the sum of the latest :class:`ServoTwist` of each source drives the tool.

    A source whose last twist is older than ``timeout_s`` contributes nothing; with every source
    stale the tool stops. The goal ends only with another goal (or Halt).
    """

    sources: Annotated[list[str], _d("sources summed, e.g. ['pbvs', 'compliance']")] = msgspec.field(
        default_factory=lambda: ["pbvs", "compliance"])
    timeout_s: Annotated[float,
                         Meta(gt=0.0, le=1.0, description="a twist expires this long after it arrived [s]")] = 0.15
    max_linear_speed: Annotated[float, Meta(gt=0.0, le=0.5, description="largest tool speed [m/s]")] = 0.05
    max_angular_speed: Annotated[float, Meta(gt=0.0, le=1.0, description="largest tool angular speed [rad/s]")] = 0.1
    goal_id: Annotated[str, _d("caller's id of the goal, echoed in status; generated if empty")] = ""
    ignore_obstacles: Annotated[list[str],
                                _d("obstacles the barriers leave out for this goal (the nest worked on)")] = []


class ServoTwist(Message):
    """An external spatial-velocity set point for servo mode, published on ``motion/servo/<source>``."""

    stamp: Annotated[float, _d("robot time of the measurement it was computed from [s]")]
    source: Annotated[str, _d("which law sent it: 'pbvs', 'compliance', ...")]
    linear: Annotated[Vec3, _d("velocity of the tool centre point [m/s]")]
    angular: Annotated[Vec3, _d("angular velocity of the tool [rad/s]")]
    frame: Annotated[Literal["world", "tool"], _d("frame both vectors are expressed in")] = "world"
    seq: Annotated[int, _d("sender's counter")] = 0


class MoveTool(Message, tag="move_tool"):
    """Move the tool in a straight line (position and orientation interpolated) to a pose in world."""

    target: Annotated[Pose, _d("T_world_tool to reach (parent 'world', child 'tool')")]
    speed_scale: Annotated[float, Meta(gt=0.0, le=1.0, description="fraction of the joint limits")] = 0.5
    tolerance: Annotated[float, Meta(gt=0.0, description="arrival tolerance of the tool position [m]")] = 5e-4
    goal_id: Annotated[str, _d("caller's id of the goal, echoed in status; generated if empty")] = ""
    ignore_obstacles: Annotated[list[str],
                                _d("obstacles the barriers leave out for this goal (the nest worked on)")] = []


class FollowPath(Message, tag="follow_path"):
    """Execute a path planned by ``motion/plan`` (time-parameterised and shaped)."""

    path_id: Annotated[str, _d("id from the PlanReply")]
    speed_scale: Annotated[float, Meta(gt=0.0, le=1.0, description="constant speed scaling along the path")] = 1.0
    shared: Annotated[bool,
                      _d("shared control: SpeedOverride on motion/speed scales "
                         "the speed along the path (deadman)")] = False
    goal_id: Annotated[str, _d("caller's id of the goal, echoed in status; generated if empty")] = ""
    ignore_obstacles: Annotated[list[str],
                                _d("obstacles the barriers leave out for this goal (the nest worked on)")] = []


class SpeedOverride(Message):
    """Shared control: the operator's speed along the planned path, sent at 20–100 Hz while following."""

    stamp: Annotated[float, _d("sender's clock [s]")]
    scale: Annotated[float, Meta(ge=0.0, le=1.0, description="0 stops on the path, 1 full planned speed")]
    seq: Annotated[int, _d("sender's counter")] = 0
    user: Annotated[str, _d("who (for the audit log)")] = ""


class SpeedLimit(Message):
    """A safety source caps the robot's speed (every mode's velocity limit, braked within the acceleration limits).

    Motion applies the smallest cap of all sources; a source lifts its cap with ``scale`` 1. Sent again while it
    holds (a restarted motion learns it within a second) and on every change."""

    stamp: Annotated[float, _d("sender's clock [s]")]
    source: Annotated[str, _d("who caps, e.g. 'vacuum': one cap per source")]
    scale: Annotated[float,
                     Meta(ge=0.0, le=1.0, description="share of the robot's axis speeds allowed; 1 lifts the cap")]
    reason: Annotated[str, _d("why, for people: the cup pair and its vacuum")] = ""


class Halt(Message, tag="halt"):
    """Stop: decelerate within the acceleration limits and hold (keeping the obstacles the goal before left out)."""

    goal_id: Annotated[str, _d("caller's id of the goal, echoed in status; generated if empty")] = ""
    ignore_obstacles: Annotated[list[str],
                                _d("obstacles the barriers leave out while holding, besides the last goal's")] = []


MotionGoal = MoveJoints | Halt | Jog | Servo | MoveTool | FollowPath


class GoalReply(Message):
    """Answer to a motion goal query."""

    accepted: Annotated[bool, _d("the goal replaced the active one")]
    goal_id: Annotated[str, _d("id under which the goal's status is published")]
    reason: Annotated[str, _d("why it was rejected; empty when accepted")] = ""
    duration: Annotated[float, _d("planned duration [s]; 0 if unknown")] = 0.0


class GoalState(enum.StrEnum):
    IDLE = "idle"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"
    FAILED = "failed"


class MotionStatus(Message):
    """Progress of the current goal, published by motion at a few tens of Hz and on every change."""

    stamp: Stamp
    goal_id: Annotated[str, _d("the goal this status is of")]
    state: Annotated[GoalState, _d("idle, active, succeeded, aborted (interrupted) or failed")]
    mode: Annotated[str, _d("active mode: 'hold', 'trajectory', ...")]
    progress: Annotated[float, _d("0..1 of the planned duration")] = 0.0
    error: Annotated[float, _d("largest |target - measured| over the joints [rad]")] = 0.0
    reason: Annotated[str, _d("why it aborted or failed")] = ""
    min_clearance: Annotated[float, _d("smallest robot/panel-obstacle distance this cycle [m]; 0 if unknown")] = 0.0
    clearance_pair: Annotated[str, _d("the two bodies that close")] = ""
    speed_scale: Annotated[float, _d("QP task scaling (min of alpha_r, alpha_p) this cycle: 1 when unhindered")] = 1.0
    limit: Annotated[str, _d("the constraint that binds most, e.g. 'clearance', 'joint 3 limit'; empty if none")] = ""


class SceneObject(Message):
    """A box obstacle motion keeps clear of (a placed panel, a temporary fixture)."""

    name: Annotated[str, _d("unique name, e.g. 'panel:tip-1'")]
    size: Annotated[Vec3, _d("box extents x, y, z [m]")]
    pose: Annotated[Pose, _d("T_world_box of the box's centre")]


class SceneUpdate(Message):
    """Query to motion: change what the collision model holds (reply :class:`SceneReply`)."""

    add: Annotated[list[SceneObject], _d("obstacles to add (or move, by name)")] = []
    remove: Annotated[list[str], _d("names of obstacles to remove")] = []
    attach: Annotated[str, _d("panel type now held by the gripper; '' keeps the attachment, '-' detaches")] = ""
    T_tool_panel: Annotated[Pose | None, _d("grasp: pose of the held panel in the tool frame (with attach)")] = None


class SceneReply(Message):
    """Answer to :class:`SceneUpdate`: what the collision model now holds."""

    accepted: Annotated[bool, _d("all changes were made")]
    reason: Annotated[str, _d("why not, when not accepted (nothing was changed)")] = ""
    obstacles: Annotated[list[str], _d("obstacle names now in the model")] = []
    attached: Annotated[str, _d("panel type held, '' for none")] = ""


class SceneState(Message):
    """What motion's collision model holds, on ``motion/scene/state`` after every change it accepts
    (for the 3D views)."""

    stamp: Stamp
    obstacles: Annotated[list[SceneObject],
                         _d("the obstacles added over the bus (the cell's own walls are not listed)")] = []
    attached: Annotated[str, _d("panel type held by the gripper, '' for none")] = ""
    T_tool_panel: Annotated[Pose | None, _d("the held panel's pose in the tool frame")] = None


class PlanRequest(Message):
    """Query to motion: make a feasible path through operator waypoints (seed §3.2)."""

    waypoints: Annotated[list[Pose], _d("tool poses in world to pass (parent 'world', child 'tool')")]
    start: Annotated[list[float], _d("joint configuration to start from [rad]; empty: where the robot is")] = []
    speed_scale: Annotated[float, Meta(gt=0.0, le=1.0, description="fraction of the joint v, a, j limits")] = 1.0
    shaping: Annotated[Literal["zv", "zvd", "none"], _d("input shaper at the panel's mode frequency")] = "zvd"
    mode_hz: Annotated[float,
                       Meta(ge=0.0, description="mode to shape for [Hz]; 0: identified by ft, else configured")] = 0.0


class WaypointReport(Message):
    """How close the feasible path came to one waypoint."""

    index: Annotated[int, _d("waypoint index, from 0")]
    position_error: Annotated[float, _d("distance of the path's closest tool position to the waypoint [m]")]
    rotation_error: Annotated[float, _d("rotation between the path's tool and the waypoint's there [rad]")]
    reached: Annotated[bool, _d("within the planning tolerance")]
    reason: Annotated[str, _d("what held the path back (a barrier, a joint limit), when not reached")] = ""


class PlanReply(Message):
    """A planned path for the operator to review, then run with :class:`FollowPath`."""

    feasible: Annotated[bool, _d("every waypoint reached within tolerance and no limit touched")]
    path_id: Annotated[str, _d("id to execute it by; empty when planning failed")] = ""
    reason: Annotated[str, _d("why it is not feasible (or failed)")] = ""
    duration: Annotated[float, _d("time to run it at speed scale 1, shaping included [s]")] = 0.0
    min_clearance: Annotated[float, _d("smallest distance to an obstacle along the path [m]")] = 0.0
    clearance_pair: Annotated[str, _d("the two bodies that close")] = ""
    waypoints: Annotated[list[WaypointReport], _d("per waypoint")] = []
    joints: Annotated[list[Vec6], _d("the geometric path, decimated, for preview [rad]")] = []
    tool_path: Annotated[list[Vec3], _d("tool positions along it, decimated, for preview [m]")] = []
    shaping: Annotated[str, _d("shaper used ('zv', 'zvd', 'none')")] = "none"
    mode_hz: Annotated[float, _d("mode frequency shaped for [Hz]")] = 0.0
    planning_time: Annotated[float, _d("wall time spent planning [s]")] = 0.0


# ---- I/O (process -> egm_gateway -> RWS) ------------------------------------------------------


class IoRequest(Message):
    """Read or write a controller signal."""

    signal: Annotated[str, _d("signal name on the controller, e.g. 'Vacuum_enable'")]
    op: Annotated[Literal["read", "write"], _d("read the signal, or write value to it")] = "read"
    value: Annotated[float, _d("value to write (digital: 0 or 1)")] = 0.0
    kind: Annotated[Literal["digital", "analog"], _d("the signal's kind (how a written value is sent)")] = "digital"


class IoReply(Message):
    """Answer to an I/O request."""

    ok: Annotated[bool, _d("the controller did it")]
    signal: Annotated[str, _d("the signal asked for")]
    value: Annotated[float, _d("value read, or written")] = 0.0
    reason: Annotated[str, _d("why not, when not ok")] = ""


# ---- process -----------------------------------------------------------------------------------


class ProcessCommandKind(enum.StrEnum):
    START = "start"
    STEP = "step"
    PAUSE = "pause"
    RESUME = "resume"
    REWIND = "rewind"
    TELEOP = "teleop"
    ABORT = "abort"
    RESET = "reset"
    CLEAR = "clear"


class JobPanel(Message):
    """One panel of a job: which type to pick, which nest to place it in, what to align it to."""

    panel: Annotated[str, _d("panel type from the cell description, e.g. 'tip'")]
    nest: Annotated[str, _d("assembly nest to place it in, e.g. 'assembly_a'")]
    reference: Annotated[str, _d("board PBVS aligns to: the nest's reference board "
                                 "or a board of the panel placed before")] = ""


class ProcessCommand(Message):
    """A command to the process state machine."""

    command: Annotated[ProcessCommandKind, _d("start, step, pause, resume, rewind, teleop, abort, reset or clear")]
    job: Annotated[str, _d("job name for start/step; empty for the configured default")] = ""
    user: Annotated[str, _d("who commands (for the audit log)")] = ""
    panels: Annotated[
        list[JobPanel], _d("start/step: the panels of a new job (job 'assembly' when empty: the configured ones)")
    ] = []
    job_id: Annotated[str,
                      _d("start/step: the id of a job created on ``process/jobs`` (state 'created'), run as it was "
                              "created; ``job`` and ``panels`` must then be empty")] = ""


class CommandReply(Message):
    """Answer to a process command."""

    accepted: Annotated[bool, _d("the command was legal in the state and taken")]
    state: Annotated[str, _d("process state after the command")]
    reason: Annotated[str, _d("why it was refused, naming the state and the legal commands")] = ""


class ProcessState(Message):
    """Where the cell is in its job, published on change and at 2 Hz."""

    stamp: Stamp
    state: Annotated[str, _d("state machine state, e.g. 'home', 'transport', 'held', 'fault'")]
    packml: Annotated[str, _d("the same state in PackML terms (Idle, Execute, Held, ...)")]
    step: Annotated[str, _d("current or interrupted step")] = ""
    job: Annotated[str, _d("job id; empty when none")] = ""
    step_index: Annotated[int, _d("index of the current step in the job, from 0")] = 0
    step_count: Annotated[int, _d("number of steps of the job")] = 0
    reason: Annotated[str, _d("fault or hold reason")] = ""
    steps: Annotated[list[str], _d("names of every step of the job, in order (step_index indexes it)")] = []
    panel_index: Annotated[int, _d("panel of the current step, from 0")] = 0
    panel_count: Annotated[int, _d("panels in the job")] = 0
    percent: Annotated[float, _d("steps done of the job [%]")] = 0.0
    mode: Annotated[str, _d("'auto' (runs the job), 'step' (one step, then held), 'teleop'; empty when idle")] = ""


class PanelEvent(Message):
    """A fault or an operator's intervention while one panel of a job was worked on."""

    stamp: Stamp
    wall: Annotated[float, _d("UTC time [s since the epoch]")]
    kind: Annotated[str, _d("'fault', 'restarted', or the command: 'pause', 'resume', 'step', 'rewind', 'teleop', "
                            "'clear', 'abort'")]
    step: Annotated[str, _d("the step it happened in")]
    text: Annotated[str, _d("what happened, for people")] = ""
    user: Annotated[str, _d("who commanded it; empty for the process itself")] = ""


class SimPlacement(Message):
    """SIMULATION TRUTH (sim/truth), never a measurement: where the simulated panel really lies after its release."""

    stamp: Stamp
    error_xy: Annotated[list[float], _d("true position of the panel in its nest's true frame, in the plane [m]")]
    error_yaw: Annotated[float, _d("true rotation of the panel in its nest's frame about the normal [rad]")]
    relative_to: Annotated[int, _d("panel index it was aligned to; -1 when aligned to the nest's board")] = -1
    relative_error_xy: Annotated[list[float], _d("true pose relative to that panel minus the nominal one, "
                                                 "in the plane [m]; empty when aligned to the nest")] = []
    relative_error_yaw: Annotated[float, _d("the same about the normal [rad]")] = 0.0


class PanelRecord(Message):
    """What happened to one panel of a job, published on ``process/panels`` after each of its steps."""

    stamp: Stamp
    job: Annotated[str, _d("job id")]
    panel_index: Annotated[int, _d("panel of the job, from 0")]
    panel: Annotated[str, _d("panel type")]
    nest: Annotated[str, _d("nest it goes to")]
    reference: Annotated[str, _d("board it is aligned to")] = ""
    status: Annotated[str, _d("'pending', 'in progress', 'placed' or 'failed'")] = "pending"
    step_times: Annotated[dict[str, float],
                          _d("time spent in each step [s] (robot time where known), summed over attempts")] = {}
    peak_force: Annotated[dict[str, float], _d("largest |force| at the tool in each step [N]")] = {}
    placement_error: Annotated[
        list[float], _d("last PBVS translation error at release, reference board frame [m]; empty if unknown")
    ] = []
    rotation_error: Annotated[list[float], _d("last PBVS rotation error at release [rad]; empty if unknown")] = []
    grip_kpa: Annotated[list[float], _d("vacuum of each cup pair when the grip was checked [kPa]")] = []
    grip_attempts: Annotated[int, _d("vacuum attempts the grip took")] = 0
    note: Annotated[str, _d("what degraded it (no PBVS, payload not identified, ...)")] = ""
    step_start: Annotated[dict[str, float], _d("robot time each step first started [s]")] = {}
    step_end: Annotated[dict[str, float], _d("robot time each step last ended, done or interrupted [s]")] = {}
    settled_force: Annotated[dict[str, float], _d("the push the compliance law settled at in each step that presses "
                                                  "(contact and grip: pick-up; place: placement; release) [N]")] = {}
    carry_min_kpa: Annotated[list[float], _d("lowest vacuum of each cup pair the watch read while the panel was "
                                             "carried (lift to place) [kPa]")] = []
    release_kpa: Annotated[list[float], _d("vacuum of each cup pair once the release let the panel go [kPa]")] = []
    events: Annotated[list[PanelEvent], _d("faults and operator interventions while the panel was worked on, in "
                                           "order (the last 100)")] = []
    sim_truth: Annotated[SimPlacement | None, _d("SIMULATION TRUTH, not a measurement: the placed panel's true "
                                                 "placement error from sim/truth (a simulated cell only)")] = None


JobState = Literal["created", "active", "complete", "aborted", "cancelled"]


class JobInfo(Message):
    """A job as the process keeps it: what it builds, where it is, and one record per panel."""

    id: Annotated[str, _d("job id")]
    kind: Annotated[str, _d("'assembly' or 'skeleton'")]
    state: Annotated[JobState, _d("'created' (not started), 'active' (the process's current job, whatever its machine "
                                  "state), 'complete', 'aborted' (stopped, or replaced before complete), 'cancelled'")]
    created: Annotated[float, _d("UTC time of creation [s since the epoch]")]
    order: Annotated[str, _d("the plant's work order (or any label) given at creation")] = ""
    machine_state: Annotated[str, _d("the process state while active; empty otherwise")] = ""
    started: Annotated[float | None, _d("UTC time it started [s]; null if never")] = None
    ended: Annotated[float | None, _d("UTC time it completed, was aborted or cancelled [s]; null if not")] = None
    created_by: Annotated[str, _d("who created it")] = ""
    panels: Annotated[list[JobPanel], _d("its panels, in order")] = []
    step_index: Annotated[int, _d("steps done (while active: the current step)")] = 0
    step_count: Annotated[int, _d("steps of its plan")] = 0
    records: Annotated[list[PanelRecord], _d("one record per panel, in order")] = []


class JobCreate(Message, tag="create"):
    """Create a job (not started): validated against the cell at once, refused with the reason if it cannot run."""

    panels: Annotated[list[JobPanel], Meta(min_length=1, max_length=64, description="panels, in placing order")]
    order: Annotated[str, Meta(max_length=200, description="the plant's work order or label")] = ""
    user: Annotated[str, _d("who creates it")] = ""


class JobList(Message, tag="list"):
    """The jobs, newest first."""

    limit: Annotated[int, Meta(ge=1, le=1000, description="at most this many")] = 100
    state: Annotated[str, _d("only jobs in this state; empty for all")] = ""


class JobGet(Message, tag="get"):
    """One job with its panel records."""

    id: Annotated[str, _d("job id")]


class JobCancel(Message, tag="cancel"):
    """Cancel a job that has not started (a running job is aborted with the process command instead)."""

    id: Annotated[str, _d("job id")]
    user: Annotated[str, _d("who cancels it")] = ""


JobRequest = JobCreate | JobList | JobGet | JobCancel


class JobReply(Message):
    """Answer to a :data:`JobRequest`."""

    ok: Annotated[bool, _d("done as asked")]
    reason: Annotated[str, _d("why not, for people")] = ""
    error: Annotated[Literal["", "invalid", "not_found", "conflict"], _d("what kind of refusal")] = ""
    job: Annotated[JobInfo | None, _d("the job created, fetched or cancelled")] = None
    jobs: Annotated[list[JobInfo], _d("list: the jobs (their records left out)")] = []


class ProcessEvent(Message):
    """Something that happened: a transition, a fault, a command."""

    stamp: Stamp
    kind: Annotated[str, _d("'transition', 'fault', 'command', 'info'")]
    text: Annotated[str, _d("what happened, for people")]
    state: Annotated[str, _d("process state after it")] = ""
    step: Annotated[str, _d("current step then")] = ""


# ---- health ------------------------------------------------------------------------------------


class ServiceHealth(Message):
    """Published by every service at 1 Hz on ``<service>/health``."""

    stamp: Stamp
    service: Annotated[str, _d("the service reporting")]
    ok: Annotated[bool, _d("the service can do its job")]
    detail: Annotated[str, _d("what is wrong when not ok")] = ""
    loop_hz: Annotated[float, _d("measured rate of the service's main loop [Hz]; 0 if none")] = 0.0
    deadline_misses: Annotated[int, _d("main-loop cycles that overran their period")] = 0
    decode_errors: Annotated[int, _d("messages dropped because they did not decode")] = 0
    counters: Annotated[dict[str, float], _d("service specific figures")] = {}


# ---- simulator truth ---------------------------------------------------------------------------


class SimTruth(Message):
    """What the motion-capture stand-in sees: true poses and contact forces (sim only)."""

    stamp: Stamp
    q: Annotated[Vec6, _d("true joint positions [rad]")]
    T_world_tool: Annotated[Pose, _d("true tool (TCP) pose in the world")]
    panels: Annotated[list[Pose], _d("true pose of every panel (child = panel id)")] = []
    nests: Annotated[list[Pose], _d("true pose of every nest")] = []
    contact_force: Annotated[Vec3, _d("total contact force on the gripper/panel [N], world frame")] = msgspec.field(
        default_factory=lambda: [0.0, 0.0, 0.0]
    )
    egm_session: Annotated[bool, _d("EGM session active on the simulated controller")] = False
    held_panel: Annotated[str, _d("id of the panel the gripper holds; empty if none")] = ""
    panel_vibration: Annotated[float, _d("held panel's flexible-mode deflection at its edge [m]")] = 0.0
    vacuum_kpa: Annotated[list[float], _d("vacuum of each cup pair [kPa]")] = []
    dropped: Annotated[list[str], _d("panels the gripper let fall where no nest was (vacuum lost while carrying)")] = []
    clearance: Annotated[float, _d("smallest distance from robot, gripper or held panel to an obstacle [m]")] = 0.0
    clearance_pair: Annotated[str, _d("which two bodies are that close")] = ""


class SimFault(Message):
    """Query to the simulator (tests and the fault campaign only): inject faults a real cell can have.

    Each field left at its default changes nothing; the reply says what is injected now."""

    camera: Annotated[str,
                      _d("camera to change ('' for none): lost, it publishes no frame and fails every trigger")] = ""
    camera_lost: Annotated[bool, _d("with ``camera``: true loses it, false brings it back")] = False
    add: Annotated[list[SceneObject],
                   _d("box obstacles put into the world (or moved, by name); in sim/truth's clearance")] = []
    remove: Annotated[list[str], _d("names of injected obstacles to take out of the world")] = []
    vacuum_leak: Annotated[list[float], Meta(description="per cup pair, a leak [kPa/s] that lowers the vacuum the pump "
                                         "reaches from now on (0 mends it); empty: unchanged", max_length=16)] = []
    vacuum_lost: Annotated[list[int], Meta(description="cup pairs (0-based) whose vacuum is lost at once (a cup torn "
                                       "off, a hose cut) until mended by ``vacuum_leak`` 0", max_length=16)] = []
    controller: Annotated[Literal["", "emergency_stop", "guard_stop", "rapid_stop", "restart"],
                          _d("the controller stops as on its own (motors off and RAPID stopped; or RAPID only), the "
                             "robot braking where it is; 'restart': motors on, the program from main, a new EGM "
                             "session")] = ""


class SimFaultReply(Message):
    """Answer to :class:`SimFault`: what is injected now."""

    accepted: Annotated[bool, _d("every change was made")]
    reason: Annotated[str, _d("why not, when not accepted (nothing was changed)")] = ""
    cameras_lost: Annotated[list[str], _d("cameras lost now")] = []
    obstacles: Annotated[list[str], _d("injected obstacles in the world now")] = []
    vacuum_leak: Annotated[list[float], _d("each cup pair's leak now [kPa/s]; -1 for a pair lost")] = []


ALL_MESSAGES: tuple[type[Message], ...] = (
    SceneState,
    Pose, JointState, JointCommand, ArmRequest, ArmReply, EgmStats, DeviceEvent, ControllerState,
    Wrench, GuardSet, GuardReply, ProtectiveStop, IdentifyRequest, LoadEstimate, IdentifyReply, PayloadSelect,
    VibrationMode, ComplianceSet, ComplianceReply, ComplianceState, CameraFrame, CameraTrigger, BoardDetection,
    BoardDetections,
    LocaliseRequest, LocaliseReply, PbvsTeach, PbvsTrack, PbvsReply, PbvsError,
    PanelPose, MoveJoints, SpeedLimit, Halt, Jog, TeleopInput, Servo, ServoTwist, MoveTool, FollowPath, SpeedOverride,
    SceneObject, SceneUpdate, SceneReply, PlanRequest, WaypointReport, PlanReply, GoalReply, MotionStatus, IoRequest,
    IoReply,
    JobPanel, ProcessCommand,
    CommandReply, ProcessState, PanelEvent, SimPlacement, PanelRecord, JobInfo, JobCreate, JobList, JobGet, JobCancel,
    JobReply, ProcessEvent, ServiceHealth, SimTruth, SimFault,
    SimFaultReply,
)
