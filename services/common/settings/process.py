"""The process's settings (services/process): the job and its steps."""

from __future__ import annotations

from typing import Annotated

import msgspec

from services.common.settings.base import Section


class ProcessConfig(Section):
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
    # pre-place: above the placed grasp pose [m] (the seed: 5 cm; the nests are within 2 mm)
    pre_place_height_m: float = 0.02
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
    # ft guard, tool x y z [N]
    guard_force_n: list[float] = msgspec.field(default_factory=lambda: [300.0, 300.0, 450.0])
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
    # the planned transport, timed within the joint limits and shaped for the panel's mode
    transport_speed_scale: float = 1.0
    place_dwell_s: float = 0.3  # place: seated and aligned, the press runs on this long [s]
    # straight tool lines of the empty gripper (approach, retreat), fraction of the joint limits
    tool_speed_scale: float = 0.5
    held_speed_scale: float = 0.3  # straight tool lines holding a panel (lift, pre-place; shaped for its mode)
    payload_gripper: str = "gripper"  # ft payload names: the empty gripper, and the gripper holding a panel
    payload_held: str = "gripper+{panel}"

    def __post_init__(self) -> None:
        if not self.release_kpa < self.vacuum_trip_kpa < self.vacuum_slow_kpa <= self.grip_kpa:
            raise ValueError(f"process vacuum thresholds must rise release_kpa < vacuum_trip_kpa < vacuum_slow_kpa <= "
                             f"grip_kpa, not {self.release_kpa} < {self.vacuum_trip_kpa} < {self.vacuum_slow_kpa} <= "
                             f"{self.grip_kpa}")
