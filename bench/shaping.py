"""Residual panel swing after the default transport: unshaped, ZV, ZVD, and the paper's slow profile.

The transport is planned by ``services/motion`` (panel held), run by motion's loop (FollowPath through
the safe QP) against the simulator's own robot and panel models in lock-step: the joint servo
(``sim_robot.servo``) and the lumped flexible mode (``sim_robot.physics``: 2.23 Hz, 2 % damping,
driven by the tool's acceleration along the panel normal). Figures: the panel edge's swing
amplitude in the 3 s after the motion ends, the peak during it, and the motion's duration.
Variants:

- ``none``: jerk-limited timing, no shaping;
- ``zv``, ``zvd``: the same with a ZV / ZVD shaper at the mode;
- ``slow``: the paper's approach (no shaper; keep the motion's bandwidth below the mode), here as a
  jerk limit so low that each acceleration ramp lasts a whole mode period (j = a·f).

And ``job``: the transport as the process runs it, planned by motion itself (``motion/plan``, ZVD):
from the grasp over the pick-up nest after the 0.1 m lift, the default waypoints from the grasp
(its first and last stretches vertical), then the pre-place tool line down to 2 cm above the nest
(held speed, shaped); its residual is taken after the pre-place. ``job_after_bad_fit``: the same after ft
published a mode fit that is no panel's (1.97 Hz at 85 % damping, seen in a job).

    .venv/bin/python bench/shaping.py
"""

from __future__ import annotations

import json
import os

import numpy as np
from _motion import grasp, pose, transport_request

import schemas
from services.common import config
from services.common.transport import default_transport
from services.motion.planner import TOOL_SPACING
from services.motion.service import MotionController
from services.motion.timing import PathTiming, shaper
from services.sim_robot.physics import ContactModel, Panel, VacuumParams
from services.sim_robot.servo import ServoModel

SETTLE_S = 3.0
GOAL_MM = 0.5
# what ft published in a two-panel job on the lock-step simulator, while no panel was held (localize, panel 2):
# motion shaped the next transport for it and the panel kept 9 mm of swing; motion now leaves such a fit out
BAD_FIT = schemas.VibrationMode(stamp=55.48, frequency_hz=1.966, damping=0.8456, amplitude=1.0, confidence=0.8,
                                cycles=6.0)


def run(cfg, timing: PathTiming | schemas.PlanRequest, q0: np.ndarray, then: schemas.MoveTool | None = None,
        identified: schemas.VibrationMode | None = None) -> dict[str, float]:
    cell = cfg.cell()
    kin = cell.kinematics
    dt = cfg.description.robot.egm_cycle_s
    ctl = MotionController(cfg)
    servo = ServoModel(q0, kin.q_lower, kin.q_upper, kin.v_max, cell.acceleration_limits, cfg.sim.servo_bandwidth_hz)
    nests = {n.name: n.T_world_nest.matrix() for n in cfg.description.nests}
    contact = ContactModel(cfg.description, nests, VacuumParams())
    spec = cell.panel("tip")
    panel = Panel("tip-1", spec, kin.fk(q0, "tool") @ grasp(cell), held=True, T_tool_panel=grasp(cell))
    contact.add_panel(panel)
    contact.pressure[:] = VacuumParams().level_kpa  # gripped: the vacuum is up
    seq = 0

    def tick() -> None:
        nonlocal seq
        seq += 1
        cmd = ctl.step(schemas.JointState(stamp=seq * dt, seq=seq, position=servo.q.tolist(), velocity=servo.v.tolist(),
                                          armed=True))
        servo.set_target(np.asarray(cmd.position), np.asarray(cmd.velocity))
        servo.step(dt)
        contact.step(kin.fk(servo.q, "tool"), True, dt)

    tick()
    if isinstance(timing, schemas.PlanRequest):  # planned by motion, as the process does
        ctl.scene(schemas.SceneUpdate(attach="tip", T_tool_panel=pose(grasp(cell), "panel")))
        if identified is not None:
            ctl.on_mode(identified)  # what ft published before the plan
        reply = ctl.plan(timing)
        assert reply.feasible, reply.reason
        timing, _ = ctl.paths[reply.path_id]
    ctl.paths["bench"] = (timing, frozenset())
    assert ctl.accept(schemas.FollowPath(path_id="bench")).accepted
    during = []
    alpha = 1.0
    while ctl.goal_active and seq < 200_000:
        tick()
        during.append(abs(panel.u))
        alpha = min(alpha, ctl.status.speed_scale)
    if then is not None:
        assert ctl.accept(then).accepted
        while ctl.goal_active and seq < 200_000:
            tick()
            during.append(abs(panel.u))
            alpha = min(alpha, ctl.status.speed_scale)
    t_motion = seq * dt
    after = []
    for _ in range(int(SETTLE_S / dt)):
        tick()
        after.append(abs(panel.u))
    return {"residual_mm": round(max(after) * 1e3, 3), "peak_during_mm": round(max(during) * 1e3, 2),
            "duration_s": round(t_motion, 2), "goal": ctl.status.state.value, "min_alpha": round(alpha, 4)}


def job_transport(cfg, ctl: MotionController) -> tuple[schemas.PlanRequest, np.ndarray, schemas.MoveTool]:
    """The process's transport of the tip panel to assembly_a: plan request, start, and the pre-place after it."""
    cell = cfg.cell()
    T_grasp = cell.nest("pickup").T_world_nest.matrix() @ cell.panel("tip").T_panel_grasp.matrix()
    T_up = T_grasp.copy()
    T_up[2, 3] += cfg.process.lift_height_m
    q_above = cell.joint_pose("above_pickup")
    q0 = ctl.planner.line(q_above, T_up, frozenset(["pickup"]), 1e-4)[-1]  # where the lift leaves the robot
    waypoints = default_transport(cell, T_grasp, "assembly_a", "tip")  # all within reach for assembly_a
    T_place = cell.nest("assembly_a").T_world_nest.matrix() @ cell.panel("tip").T_panel_grasp.matrix()
    T_pre = T_place.copy()
    T_pre[2, 3] += cfg.process.pre_place_height_m
    then = schemas.MoveTool(target=pose(T_pre), speed_scale=cfg.process.held_speed_scale,
                            ignore_obstacles=["assembly_a", "assembly_b"])
    return schemas.PlanRequest(waypoints=[pose(T) for T in waypoints], start=list(q0)), q0, then


def main() -> None:
    cfg = config.load(environ={"CELL__MOTION__STATE_TIMEOUT_S": "600"})
    cell = cfg.cell()
    ctl = MotionController(cfg)
    q0, request = transport_request(cell, shaping="none")
    ctl.step(schemas.JointState(stamp=0.0, seq=0, position=list(q0), velocity=[0.0] * 6, armed=True))
    ctl.scene(schemas.SceneUpdate(attach="tip", T_tool_panel=pose(grasp(cell), "panel")))
    reply = ctl.plan(request)
    base, _ = ctl.paths[reply.path_id]
    path, stops = base.q_path, base.stops
    spec = cell.panel("tip")
    v, a, j = ctl.v_max * 0.95, ctl.a_max * 0.95, ctl.j_max * 0.95
    arc = dict(s_path=ctl.planner.tool_arc_length(path), spacing=TOOL_SPACING)  # as the planner times it
    variants = {
        "none": PathTiming(path, v, a, j, None, stops, **arc),
        "zv": PathTiming(path, v, a, j, shaper("zv", spec.mode_hz, spec.mode_damping), stops, **arc),
        "zvd": PathTiming(path, v, a, j, shaper("zvd", spec.mode_hz, spec.mode_damping), stops, **arc),
        "slow": PathTiming(path, v, a, a * spec.mode_hz, None, stops, **arc),
    }
    results = {name: run(cfg, timing, q0) for name, timing in variants.items()}
    results["job"] = run(cfg, *job_transport(cfg, ctl))
    results["job_after_bad_fit"] = run(cfg, *job_transport(cfg, ctl), identified=BAD_FIT)
    print(json.dumps({
        "bench": "shaping", "mode_hz": spec.mode_hz, "damping": spec.mode_damping, "goal_residual_mm": GOAL_MM,
        "met_with_zvd": results["zvd"]["residual_mm"] <= GOAL_MM, "variants": results,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }, indent=2))


if __name__ == "__main__":
    main()
