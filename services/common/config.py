"""Configuration: defaults, then the cell file, then the environment; validated at start.

- Defaults are the struct defaults below.
- The cell file is TOML: ``config/cell.toml``, or the file named by ``CELL_FILE``.
- Environment overrides are ``CELL__<SECTION>__<KEY>=value`` (case-insensitive, ``__`` between
  levels); a value is read as JSON when it parses (numbers, booleans, lists), else as a string.
  Example: ``CELL__EGM__PORT=6511``, ``CELL__BUS__CONNECT='["tcp/10.0.0.2:7447"]'``.

Any unknown key, wrong type or out-of-range value fails with a :class:`ConfigError` naming
the key and where it came from.
"""

from __future__ import annotations

import json
import os
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from services.common.cell import CONFIG_DIR, Cell, CellDescription

ENV_PREFIX = "CELL__"
DEFAULT_CELL_FILE = CONFIG_DIR / "cell.toml"


class ConfigError(ValueError):
    """The configuration is invalid; the message names the key and its source."""


class _Strict(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    def path(self, name: str) -> Path:
        """A file or directory setting as a path (relative ones are relative to the repository)."""
        p = Path(getattr(self, name))
        return p if p.is_absolute() else CONFIG_DIR.parent / p


class Credential(_Strict):
    """One user of the api or the OPC UA server; the secret (token, password) is read from the environment variable
    ``env``, never from a file."""

    user: str
    role: Literal["viewer", "operator", "admin"]
    env: str  # name of the environment variable holding the secret


class BusConfig(_Strict):
    """The Zenoh session every service opens."""

    # The sessions that join as peers (direct links between them, listening on ``listen``): the services of the
    # 4 ms loop, and the two ends of the camera frames (vision, the simulator's camera process: 5-20 MB frames
    # through the router were lost, a localize found no overhead frame in 10 s and a place no gripper frame).
    # Every other session (the process, the api, the simulator's tick loop, the launcher, tools, benches) is a
    # client of the router, whose joining and leaving is the router's business: a peer leaving makes every peer
    # re-route, and the robot states stood still for 40 ms in motion's subscriber, past the gateway's watchdog
    # (docs/design.md, "Bus").
    peers: list[str] = msgspec.field(default_factory=lambda: ["egm_gateway", "motion", "ft", "vision", "sim_cameras"])
    listen: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:0"])
    connect: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    router_listen: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    multicast_scouting: bool = False
    connect_retry_ms: int = 50  # first retry period towards a missing peer/router [ms]
    connect_retry_max_ms: int = 250
    # Zenoh's TLS with mutual authentication and its access control by certificate (services/common/bus_security.py):
    # the directory of ``cell certs``; every endpoint is then tls/. Empty: plaintext (the local cell, on loopback).
    tls_dir: str = ""

    def for_child(self) -> BusConfig:
        """The bus of a session a service's child process opens (the simulator's cameras): ``listen`` on the same
        hosts, any free port. A fixed port is the container's one (compose's ``tcp/0.0.0.0:7448``): a second session
        in the same container taking it fails with 'Address already in use', and its process dies."""
        return msgspec.structs.replace(self, listen=[_ANY_PORT.sub(":0", e) for e in self.listen])


_ANY_PORT = re.compile(r":\d+(?=[?#]|$)")  # an endpoint's port: tcp/host:7448, tcp/[::]:7448#iface=eth0


class LogConfig(_Strict):
    level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = "INFO"
    json: bool = False


class RealtimeConfig(_Strict):
    """How a service that carries the 4 ms loop schedules its threads (``services/common/realtime.py``)."""

    policy: Literal["fifo", "nice", "off"] = "fifo"  # fifo falls back to nice where the host refuses it
    fifo_priority: Annotated[int, msgspec.Meta(ge=1, le=98)] = 80
    nice: Annotated[int, msgspec.Meta(ge=-20, le=19)] = -10
    cpus: list[int] = []  # pin the process to these CPUs (isolated cores on a real cell); empty: any


class EgmConfig(_Strict):
    """The EGM sensor side (egm_gateway) and how it reaches the controller."""

    bind_host: str = "127.0.0.1"  # where the gateway listens for EgmRobot
    port: int = 6510
    controller_host: str = "127.0.0.1"  # only packets from this address are accepted
    # packet k is answered with motion's command computed from state k - pipeline, waited for at most
    # answer_deadline_s: with 1 motion has a whole cycle and the deadline (6 ms) for a command, and the
    # controller gets its answer at once; 0 answers with the command of the packet's own state (2 ms)
    pipeline: Annotated[int, msgspec.Meta(ge=0, le=1)] = 1
    answer_deadline_s: float = 0.002  # wait this long for motion's command to packet k (see pipeline)
    watchdog_cycles: int = 8  # a command older than this many cycles (32 ms) is not used
    # a late answer with nothing newer goes on along the last command at its speed (motion's own next target had it
    # kept its speed) for at most this many cycles in a row, then the stream stands still there; 0: stand at once
    coast_cycles: Annotated[int, msgspec.Meta(ge=0, le=4)] = 2
    # a command may lead the measured position by what the servo's lag and four cycles cover at full speed: the
    # controller's servo follows 10-20 ms behind (ABB), 40 ms on a slow one, and a controller that misses ticks (the
    # simulator on a loaded machine) falls further behind; a jump is the speed check's to refuse
    servo_lag_max_s: Annotated[float, msgspec.Meta(gt=0.0, le=0.2)] = 0.06
    decimate: Annotated[int, msgspec.Meta(ge=1)] = 5  # every 5th state (50 Hz) on robot/state/decimated
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(fifo_priority=80))
    velocity_margin: float = 1.05  # commanded joint speed may exceed the speed limit by this factor
    acceleration_margin: float = 2.0  # commanded joint acceleration may exceed its limit by this factor
    io_timeout_s: float = 1.0  # deadline of each RWS request
    poll_period_s: float = 1.0  # controller state polled over RWS this often
    session_timeout_s: float = 0.5  # no packet for this long: the EGM session is over
    rws_url: str = "http://127.0.0.1:8880"
    rws_user_env: str = "CELL_RWS_USER"  # names of the variables holding the credentials
    rws_password_env: str = "CELL_RWS_PASSWORD"


class CalibrationError(_Strict):
    """How far each true camera is from the model vision is told (1 σ, seeded)."""

    focal_rel: float = 0.001  # relative error of fx, fy
    principal_px: float = 1.0  # error of cx, cy [px]
    position_m: float = 0.0005  # extrinsic position error [m]
    rotation_deg: float = 0.02  # extrinsic rotation error [deg]


class SimConfig(_Strict):
    """The simulated cell."""

    mode: Literal["realtime", "lockstep"] = "realtime"
    seed: int = 0
    egm_remote: str = "127.0.0.1:6510"  # where the simulated controller sends EgmRobot
    egm_bind: str = "127.0.0.1:0"  # its own UDP socket (0: any free port)
    rws_bind: str = "127.0.0.1:8880"  # RWS (HTTP, digest auth) for I/O and controller state
    rws_user: str = "Default User"  # the simulated controller's own account (not a secret)
    rws_password: str = "robotics"
    rdt_bind: str = "127.0.0.1:49152"  # ATI Net F/T RDT (UDP)
    # nice, not FIFO: its physics beside the loop's real-time threads put 2 cores past the kernel's RT budget
    # (sched_rt_runtime_us), which then throttled every FIFO thread for tens of ms (control steps of 40-55 ms)
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(policy="nice", fifo_priority=60))
    rdt_rate_hz: float = 500.0  # the Net F/T box's RDT output rate: twice the robot's, and half the CPU of 1 kHz on 2 cores
    ft_noise_force: float = 0.3  # [N] 1 σ per sample
    ft_noise_torque: float = 0.02  # [N m] 1 σ per sample
    ft_bias_force: float = 5.0  # [N] largest bias per axis (seeded)
    ft_bias_torque: float = 0.5  # [N m]
    lockstep_timeout_s: float = 0.5  # lock-step: longest wait for an answer
    comm_timeout_s: float = 2.0  # no answer for this long ends the EGM session
    servo_bandwidth_hz: float = 12.0  # per-joint position-loop bandwidth of the servo model
    truth_rate_hz: float = 100.0
    initial_joints_deg: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 90.0, 0.0])
    feed: list[str] = msgspec.field(default_factory=lambda: ["tip", "mid"])  # panel types fed, in order
    feed_offset_m: float = 0.05  # a fed panel lies within ± this of the nest's centre
    feed_yaw_deg: float = 5.0
    nest_error_m: float = 0.002  # true nests are off their nominal pose by up to this (seeded)
    nest_error_deg: float = 0.1
    cameras: bool = True  # render and publish camera frames
    calibration_error: CalibrationError = msgspec.field(default_factory=CalibrationError)
    gui: bool = False


class MotionConfig(_Strict):
    speed_scale: float = 0.5  # default fraction of the joint limits for move-to goals
    settle_timeout_s: float = 3.0  # after a trajectory ends, time allowed to reach tolerance
    state_timeout_s: float = 0.25  # no robot state for this long [s, wall clock] aborts the goal
    status_rate_hz: float = 20.0
    # the safe QP controller (seed eq. 1–2, §6.2); distances [m], gains [1/s]
    influence_distance: float = 0.5  # walls, floor, posts: start to slow this far away
    security_distance: float = 0.25  # and never come closer than this buffer
    nest_influence_distance: float = 0.15  # nests and placed panels, which the process works right above
    nest_security_distance: float = 0.02
    approach_speed: float = 0.5  # ξ: approach speed the barrier allows at the influence distance [m/s]
    approach_deceleration: float = 1.0  # a_c: never approach faster than braking at this can stop [m/s²]
    barrier_reach: float = 1.0  # pairs closer than this get a barrier row (braking term) [m]
    distance_full_every: int = 4  # all pairs every this many cycles; those within 0.6 m every cycle
    joint_barrier_gain: float = 5.0
    joint_margin: float = 0.01  # [rad] kept inside the joint range
    manipulability_min: float = 0.05  # |det J_wrist|: ~1.6° from the wrist singularity
    manipulability_gain: float = 5.0
    damping: float = 1e-3  # damped least squares weight on |q̇|²
    eps_r: float = 0.05  # ε_r, ε_p of eq. (1) (the reference code's values)
    eps_p: float = 0.05
    jog_linear_speed: float = 0.25  # [m/s] full deflection at speed scale 1
    jog_angular_speed: float = 0.5  # [rad/s]
    deadman_s: float = 0.1  # no teleop input (or speed override) for this long: stop
    servo_speed_scale: float = 0.1  # joint speed bound in servo mode (placement), fraction of the limits
    plan_step_s: float = 0.04  # the planner's step of the controller run faster than real time [s]
    plan_linear_speed: float = 0.5  # [m/s] the planner's tool speed along the waypoints' segments
    plan_angular_speed: float = 0.5  # [rad/s]
    plan_position_tolerance: float = 0.005  # a waypoint is reached within this [m]
    plan_rotation_tolerance: float = 0.01  # and this [rad]
    mode_hz: float = 2.23  # panel mode to shape for when none is identified [Hz]; 0: the held panel's
    mode_damping: float = 0.02
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(fifo_priority=70))


class FtConfig(_Strict):
    """The F/T service: where the Net F/T box is and how its counts read (its own section, owned by ft)."""

    rdt_address: str = "127.0.0.1:49152"  # the Net F/T box's RDT UDP endpoint (host:port)
    realtime: RealtimeConfig = msgspec.field(default_factory=lambda: RealtimeConfig(fifo_priority=50))
    counts_per_force: float = 1_000_000.0  # the box's calibration: counts per N
    counts_per_torque: float = 1_000_000.0  # counts per N m
    sample_timeout_s: float = 0.02  # no sample for this long: the sensor is reported stale
    data_dir: str = "var/ft"  # identified loads (one JSON per payload)
    restart_after_s: float = 0.1  # no RDT record for this long: the stream is requested again
    publish_rate_hz: float = 250.0  # ft/wrench (tool) at most this often, the peak kept (guard, compliance: every sample)
    diagnostic_rate_hz: float = 25.0  # ft/wrench/raw and ft/wrench/sensor (diagnostics), the latest sample
    batch_period_s: float = 0.004  # samples taken in as one batch at most this often (0: each as it comes) [s]
    payload: str = "gripper"  # load compensated from the start (a saved identification; else the nominal gripper)
    # identification: static joint poses [deg] turning gravity through the sensor frame, and their speed
    identify_poses_deg: list[list[float]] = msgspec.field(default_factory=lambda: [
        [0.0, 0.0, 0.0, 0.0, 90.0, 0.0], [0.0, 0.0, 0.0, 0.0, 45.0, 0.0], [0.0, 0.0, 0.0, 90.0, 45.0, 0.0],
        [0.0, 0.0, 0.0, -90.0, 45.0, 0.0], [0.0, 0.0, 0.0, 0.0, 110.0, 45.0], [0.0, 0.0, 0.0, 60.0, 30.0, -90.0]])
    identify_speed_scale: float = 0.3
    tare_s: float = 0.2  # a tare averages this long [s, robot time]
    history_s: float = 5.0  # raw samples kept for averaging [s]
    mode_window_s: float = 4.0  # vibration mode: analysis window [s, robot time]
    mode_period_s: float = 1.0  # one analysis this often
    mode_min_amplitude: float = 0.2  # [N m] weaker oscillations are not reported
    mode_min_confidence: float = 0.5
    compliance_settle_s: float = 0.3  # within 5 % of the set point this long counts as settled
    compliance_filter_hz: float = 8.0  # low-pass of the measured push the admittance law sees [Hz]
    compliance_max_acceleration: float = 0.5  # the law's commanded speed changes at most this fast [m/s²]


class ProcessConfig(_Strict):
    job: str = "skeleton"
    goal_timeout_s: float = 60.0  # a step's motion deadline
    transport_margin_s: float = 30.0  # transport's wall-clock allowance beyond its path's duration [s]
    service_timeout_s: float = 2.0  # deadline of each query to another service
    db: str = "var/process/process.db"  # SQLite (WAL): transitions, jobs, step start poses, panel records
    # the 'assembly' job: (panel type, assembly nest, reference board PBVS aligns to)
    panels: list[list[str]] = msgspec.field(default_factory=lambda: [["tip", "assembly_a", "nest_a_ref"],
                                                                     ["mid", "assembly_b", "tip_3x8"]])
    step_deadline_s: float = 180.0  # a step that takes longer is a fault
    step_deadlines_s: dict[str, float] = msgspec.field(default_factory=dict)  # per step name, overriding it
    # localize: a panel vision gives with a lower confidence (vision/localise.py: frames seen, markers, fit, spread) is
    # not grasped; the simulated job's overhead localisations score 0.4-0.7
    localise_min_confidence: float = 0.2
    localise_frames: int = 3  # localize: overhead frames vision fuses for the panel's pose
    localise_timeout_s: float = 10.0  # localize: vision's own deadline for those frames [s] (the query waits 2 s more)
    approach_height_m: float = 0.015  # the approach ends this far above the grasp pose [m] (the nest's height is known)
    lift_height_m: float = 0.1  # lift: straight up off the pick-up nest [m]
    retreat_height_m: float = 0.3  # retreat: straight up off the placed panel [m]
    pre_place_height_m: float = 0.02  # pre-place: above the placed grasp pose [m] (the seed: 5 cm; the nests are within 2 mm)
    # contact: press the cups on with this force [N]. The seed pressed 250 N; the cups seal from 2 mm (120 N for six),
    # and what they are pressed with at the grip comes back as a push on the seated panel when the vacuum lets go
    contact_force_n: float = 200.0
    grip_retry_force_n: float = 250.0  # grip: the second attempt presses this hard (the seed's force) [N]
    place_force_n: float = 200.0  # place: seat the panel with this force (pre_contact_force_n before contact) [N]
    # contact and place: the law's set point until the cups touch [N] (at compliance_damping: 15 mm/s down)
    pre_contact_force_n: float = 150.0
    # transport: a default waypoint farther than this from the base axis is left out: beyond the IRB 6640's reach
    # with the gripper (2.55 m at the flange) [m]
    reach_m: float = 2.3
    release_force_n: float = 20.0  # release: ease the press to this before the vacuum goes off [N]
    guard_force_n: list[float] = msgspec.field(default_factory=lambda: [300.0, 300.0, 450.0])  # ft guard, tool x y z [N]
    guard_torque_nm: list[float] = msgspec.field(default_factory=lambda: [300.0, 300.0, 300.0])  # [N m]
    # the guard stops the robot when the sensor is silent this long [s]; ft's GuardSet takes at most 1 s, so a longer
    # one is refused here, at load, not at the first guarded step
    guard_stale_s: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] = 0.02
    compliance_damping: float = 10000.0  # [N/(m/s)]: 15 mm/s before contact at 150 N, τ = D/k ≈ 0.17 s on the cups
    compliance_max_speed: float = 0.015  # [m/s]
    # pick-up: the law turns the gripper about its x and y at (torque) / this until the cups press alike [N m s/rad]:
    # τ = D_r / k_r ≈ 0.2 s on the cups' 32 kN m/rad; 0 turns it off
    compliance_torque_damping: float = 6000.0
    grip_kpa: float = 45.0  # every cup pair at least this vacuum: gripped [kPa]
    release_kpa: float = 10.0  # every cup pair below this: released [kPa]
    vacuum_wait_s: float = 3.0  # wait this long for the vacuum to rise or fall [s]
    # while a panel is carried (lift to place, held or faulted there, teleop): every cup pair read this often [Hz];
    # one below slow_kpa caps the robot at slow_scale of its axis speeds, one below trip_kpa stops it and faults;
    # pressures unreadable for unreadable_s stop it too (no reading is no proof the panel holds)
    vacuum_watch_hz: Annotated[float, msgspec.Meta(ge=1.0, le=50.0)] = 10.0
    vacuum_slow_kpa: float = 40.0
    vacuum_trip_kpa: float = 30.0
    vacuum_slow_scale: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] = 0.25
    vacuum_unreadable_s: Annotated[float, msgspec.Meta(gt=0.0, le=10.0)] = 1.0
    pbvs_gain: float = 1.0  # [1/s] PBVS gain for vision's law (used when PbvsTrack has a gain field); 0: no PBVS motion
    pbvs_tolerance_m: float = 0.0002  # place: aligned within this [m] (as measured; the goal is 0.5 mm, true)
    transport_speed_scale: float = 1.0  # the planned transport, timed within the joint limits and shaped for the panel's mode
    place_dwell_s: float = 0.3  # place: seated and aligned, the press runs on this long [s]
    tool_speed_scale: float = 0.5  # straight tool lines of the empty gripper (approach, retreat), fraction of the joint limits
    held_speed_scale: float = 0.3  # straight tool lines holding a panel (lift, pre-place; shaped for its mode)
    payload_gripper: str = "gripper"  # ft payload names: the empty gripper, and the gripper holding a panel
    payload_held: str = "gripper+{panel}"

    def __post_init__(self) -> None:
        if not self.release_kpa < self.vacuum_trip_kpa < self.vacuum_slow_kpa <= self.grip_kpa:
            raise ValueError(f"process vacuum thresholds must rise release_kpa < vacuum_trip_kpa < vacuum_slow_kpa <= "
                             f"grip_kpa, not {self.release_kpa} < {self.vacuum_trip_kpa} < {self.vacuum_slow_kpa} <= "
                             f"{self.grip_kpa}")


class VisionConfig(_Strict):
    """The vision service: where calibrations and taught poses live, and how strict detection is."""

    calibration_dir: str = "config/calibration"  # <camera>.json files (calibration.py, calibrate.py)
    data_dir: str = "var/vision"  # taught PBVS poses (taught.json)
    min_markers: int = 3  # a board pose needs at least this many of its markers
    max_reprojection_px: float = 1.5  # RMS reprojection error above which a board pose is rejected [px]
    # and by refinement: the fitted edges' boards fit to ~0.03 px, 1.2 px with a third of their markers partly hidden
    max_reprojection_px_by_refinement: dict[str, float] = msgspec.field(default_factory=lambda: {"edges": 0.5})
    # a marker whose worst corner misses the board's fit by this many times the median marker's, and by at least the
    # floor, is left out (a marker partly hidden, found narrower; detector.py's board_pose)
    outlier_ratio: float = 4.0
    outlier_floor_px: float = 0.3
    ambiguity_ratio: float = 1.5  # IPPE's two solutions are ambiguous when err2 < ratio * max(err1, floor)
    ambiguity_floor_px: float = 0.15  # RMS errors below this are corner noise, not evidence for one solution [px]
    min_marker_perimeter_rate: float = 0.01  # of the image's larger side: the overhead camera's 25 mm markers
    # how marker corners are refined (bench/vision.py --independent --refine; docs/design.md, Vision): "subpix"
    # (cornerSubPix, ~30 ms a gripper frame, but its corners sit inside the marker: +100-1300 ppm of range);
    # "apriltag" (edge lines fitted over the whole frame: within +-50 ppm, seconds a frame; apriltag_quad_decimate 2-4
    # is fast and loses it); "apriltag_roi" (subpix finds the markers, the edges are fitted in a box around each:
    # within ~50 ppm, ~100 ms an overhead frame but ~300 ms a gripper frame, too slow for PBVS's 10 Hz); "edges"
    # (subpix finds the markers, each outer edge is fitted from profiles across it, services/vision/edges.py: within
    # ~25 ppm over blur 0.5-1.5 px, ~5 ms on top of subpix a gripper frame; markers too small keep subpix's corners)
    corner_refinement: Literal["subpix", "apriltag", "apriltag_roi", "edges"] = "subpix"
    corner_refinement_by_camera: dict[str, Literal["subpix", "apriltag", "apriltag_roi", "edges"]] = msgspec.field(
        default_factory=lambda: {"overhead": "apriltag_roi", "gripper": "edges"})  # overhead: localise, on trigger
    apriltag_quad_decimate: Annotated[float, msgspec.Meta(ge=0.0, le=8.0)] = 0.0
    # markers found on the frame reduced this many times, corners refined at full size (detector.py; not "apriltag")
    detect_downscale: Annotated[int, msgspec.Meta(ge=1, le=4)] = 1
    detect_downscale_by_camera: dict[str, Annotated[int, msgspec.Meta(ge=1, le=4)]] = msgspec.field(
        default_factory=lambda: {"gripper": 2})  # "edges" 48 -> 25 ms a PBVS frame, one core (bench/vision.py --times)
    # a board whose corners miss the target fitted to all its boards by more than this RMS contradicts the target's
    # geometry: localise refuses the frame (a 5 mm displaced board at the overhead camera's 3.2 m is ~8 px)
    max_board_disagreement_px: float = 2.0
    # two boards further apart across the line of sight than the geometry says by more than this contradict it: the
    # overhead camera at 3.2 m measures the tip's boards' 1.8 m gap to 1.5 mm when calibrated, but 7 mm off with the
    # simulator's seeded 0.26 % focal error on the nominal model (a scale error is a longer gap)
    max_board_gap_m: float = 0.012
    max_panel_tilt_deg: float = 10.0  # a panel localised further than this from top face up is refused
    # corner error the pose fit absorbs whole, so that no residual shows it, in the pose covariance [px] (pose.py):
    # cornerSubPix's (measured on tests/renderer.py's frames, bench/vision.py --aspect), and by refinement
    sigma_floor_px: float = 0.07
    sigma_floor_px_by_refinement: dict[str, float] = msgspec.field(
        default_factory=lambda: {"apriltag": 0.03, "apriltag_roi": 0.03, "edges": 0.006})
    # a board's corners shifted alike [px], along u and along v: the fit takes it whole as the board's position across
    # the line of sight, so no residual shows it (0.03-0.07 px on tests/renderer.py's frames)
    sigma_shift_px: float = 0.03
    sigma_shift_px_by_refinement: dict[str, float] = msgspec.field(
        default_factory=lambda: {"edges": 0.005})  # its lateral error is ~0.005 px (bench/vision.py --independent)
    queue_size: int = 1  # frames waiting per camera; older ones are dropped
    idle_rate_hz: float = 1.0  # frames detected per second of a camera PBVS does not track
    preview_rate_hz: float = 2.0  # small JPEGs of processed frames per second and camera, for people (preview.py)
    preview_width_px: int = 960  # their width
    robot_state_max_age_s: float = 0.05  # a tool camera's frame needs robot state this close to its stamp [s]
    # the camera's aspect fy/fx refined from the boards it sees (detector.py): relative board positions across the
    # image scale with fx and fy separately, a 0.1 % difference is 0.3 mm over the 0.32 m between a PBVS pair
    refine_aspect: bool = True
    # not the overhead camera's (bench/vision.py --aspect): its boards are small at 3.2 m, a frame tells fy/fx to 0.15 %
    # (σ) and errs by as much alike every frame; localise fits the panel with the calibration's camera matrix anyway
    refine_aspect_by_camera: dict[str, bool] = msgspec.field(default_factory=lambda: {"overhead": False})
    aspect_memory_frames: float = 50.0  # the running estimate forgets older frames with this time constant [frames]
    max_aspect_error: float = 0.005  # a frame whose estimate is further than this from nominal is not used (relative)
    aspect_prior_sigma: float = 0.001  # how well the calibration's own fy/fx is known (1 σ, relative): the prior's weight
    # the estimate leaves the calibration's ratio only when it is further than this many of its σ (noise never moves it)
    aspect_evidence_sigma: float = 3.0
    # a frame's estimate errs by about this share of its σ alike frame after frame (the corners' systematic error, a
    # frame's residual is mostly that): the running estimate's σ never falls below it. On tests/renderer.py's frames
    # of an exact calibration the gripper's frames are +38 ppm off at σ 69, the overhead's -400..+1400 at σ 1500
    aspect_systematic: float = 0.5


class ApiConfig(_Strict):
    """The api service: where it listens, who may use it, where it keeps its audit log and recordings."""

    host: str = "127.0.0.1"
    port: int = 8080
    ws_rate_hz: float = 20.0  # joint state decimation for WebSocket clients
    # "dev": no token needed, every request is admin (logged loudly); "tokens": bearer tokens only;
    # "auto": dev when listening on loopback with no tokens configured, else tokens
    auth: Literal["auto", "tokens", "dev"] = "auto"
    tokens: list[Credential] = msgspec.field(default_factory=list)  # bearer tokens
    audit_log: str = "var/api/audit.jsonl"  # append-only JSON lines: who commanded what, when
    recordings_dir: str = "var/recordings"  # one MCAP file per job
    record: bool = True  # record every job


class OpcuaConfig(_Strict):
    """The opcua service: the cell's PackML object (OPC 30050) for the plant's MES and SCADA."""

    host: str = "127.0.0.1"
    port: int = 4840  # OPC UA's registered port
    endpoint_path: str = "/panel-cell"  # opc.tcp://host:port/panel-cell
    # "dev": anonymous sessions and the None policy too (logged loudly); "users": user name and password over
    # Basic256Sha256 only; "auto": dev when listening on loopback with no users configured, else users
    auth: Literal["auto", "users", "dev"] = "auto"
    users: list[Credential] = msgspec.field(default_factory=list)  # passwords
    data_dir: str = "var/opcua"  # the server's certificate (pki/) and its audit log
    publish_hz: float = 10.0  # the PackML variables change at most this often

    def __post_init__(self) -> None:
        if not 0.0 < self.publish_hz <= 10.0:
            raise ValueError(f"opcua.publish_hz must be in (0, 10] Hz, got {self.publish_hz}")
        if not self.endpoint_path.startswith("/"):
            raise ValueError(f"opcua.endpoint_path must start with '/', got {self.endpoint_path!r}")


class VizConfig(_Strict):
    """The viz service: the Foxglove WebSocket server (read-only: it takes nothing from its clients)."""

    host: str = "127.0.0.1"  # Foxglove's protocol has no authentication: loopback unless the network is the cell's
    port: int = 8765  # Foxglove's usual port
    tf_hz: float = 30.0  # the links' transforms and joint states at most this often
    wrench_hz: float = 30.0  # the wrench (plot and arrow) at most this often

    def __post_init__(self) -> None:
        if not 0.0 < self.tf_hz <= 250.0 or not 0.0 < self.wrench_hz <= 500.0:
            raise ValueError(f"viz rates must be positive and at most the streams' (got tf {self.tf_hz}, "
                             f"wrench {self.wrench_hz} Hz)")


class CellConfig(_Strict):
    """The whole configuration of one cell."""

    cell_id: str = "cell1"
    bus: BusConfig = msgspec.field(default_factory=BusConfig)
    log: LogConfig = msgspec.field(default_factory=LogConfig)
    egm: EgmConfig = msgspec.field(default_factory=EgmConfig)
    sim: SimConfig = msgspec.field(default_factory=SimConfig)
    motion: MotionConfig = msgspec.field(default_factory=MotionConfig)
    process: ProcessConfig = msgspec.field(default_factory=ProcessConfig)
    api: ApiConfig = msgspec.field(default_factory=ApiConfig)
    opcua: OpcuaConfig = msgspec.field(default_factory=OpcuaConfig)
    viz: VizConfig = msgspec.field(default_factory=VizConfig)
    vision: VisionConfig = msgspec.field(default_factory=VisionConfig)
    ft: FtConfig = msgspec.field(default_factory=FtConfig)
    description: CellDescription = msgspec.field(default_factory=CellDescription)

    def cell(self) -> Cell:
        return Cell(self.description)


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _env_layer(environ: Mapping[str, str]) -> dict[str, Any]:
    layer: dict[str, Any] = {}
    for name, raw in environ.items():
        if not name.upper().startswith(ENV_PREFIX):
            continue
        path = [p.lower() for p in name[len(ENV_PREFIX):].split("__")]
        if not all(path):
            raise ConfigError(f"environment variable {name}: empty key part")
        try:
            value: Any = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        node = layer
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"environment variable {name}: {part} is both a value and a section")
        node[path[-1]] = value
    return layer


def load(path: str | Path | None = None, environ: Mapping[str, str] | None = None) -> CellConfig:
    """Load and validate the configuration (defaults → cell file → environment)."""
    environ = os.environ if environ is None else environ
    if path is None:
        path = environ.get("CELL_FILE") or DEFAULT_CELL_FILE
    path = Path(path)
    try:
        file_layer = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"cell file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"cell file {path}: {exc}") from None
    try:
        msgspec.convert(file_layer, CellConfig)
    except msgspec.ValidationError as exc:
        raise ConfigError(f"cell file {path}: {_explain(exc)}") from None
    env_layer = _env_layer(environ)
    try:
        return msgspec.convert(_merge(file_layer, env_layer), CellConfig)
    except (msgspec.ValidationError, ValueError) as exc:
        names = ", ".join(sorted(k for k in environ if k.upper().startswith(ENV_PREFIX)))
        raise ConfigError(f"environment ({names}): {_explain(exc)}") from None


def _explain(exc: Exception) -> str:
    """msgspec says '... - at `$.egm.port`'; say it as the dotted key."""
    text = str(exc)
    return text.replace("`$.", "key `").replace("`$`", "the top level")
