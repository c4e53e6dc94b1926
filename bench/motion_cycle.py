"""Per-cycle compute of motion's safe controller: kinematics, Jacobians, all distances, QP build and solve.

Runs the controller of ``services/motion`` on a perfect robot (no bus, no simulator: compute only)
through two motions that load it most: the default transport holding a 2 m panel (FollowPath, the
planned path near the nests and round the camera post) and a jog down into the floor's barrier.
Each cycle's parts are timed as the loop runs them. Goal: p99 of the whole cycle ≤ 0.5 ms.

    .venv/bin/python bench/motion_cycle.py [--cycles N]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import pinocchio as pin
from _motion import grasp, pose, stats_ms, transport_request

import schemas
from services.common import config
from services.motion.service import MotionController

GOAL_P99_MS = 0.5


def instrument(ctl: MotionController) -> dict[str, list[float]]:
    """Wrap the controller's parts with timers (same calls, same order as the loop)."""
    parts: dict[str, list[float]] = {"kinematics": [], "manipulability": [], "distances": [], "build": [], "solve": []}
    safe = ctl.safe

    def timed(name, fn):
        def wrapper(*a, **k):
            t = time.perf_counter()
            out = fn(*a, **k)
            parts[name].append(time.perf_counter() - t)
            return out
        return wrapper

    safe.collision.proximities = timed("distances", safe.collision.proximities)
    safe._w = timed("manipulability", safe._w)
    safe.problem = timed("build", safe.problem)
    safe.solver.solve = timed("solve", safe.solver.solve)
    orig_jac = pin.computeJointJacobians

    def kin(*a):
        t = time.perf_counter()
        out = orig_jac(*a)
        parts["kinematics"].append(time.perf_counter() - t)
        return out
    pin.computeJointJacobians = kin  # the context's and the distances' Jacobians
    return parts


def run(ctl: MotionController, q: np.ndarray, cycles: int, drive) -> tuple[list[float], np.ndarray]:
    seq, totals = 0, []
    for _ in range(cycles):
        seq += 1
        drive(ctl, seq)
        t = time.perf_counter()
        cmd = ctl.step(schemas.JointState(stamp=seq * 0.004, seq=seq, position=list(q), velocity=[0.0] * 6, armed=True))
        totals.append(time.perf_counter() - t)
        q = np.asarray(cmd.position)
        if not ctl.goal_active and drive is None:
            break
    return totals, q


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=4000)
    args = ap.parse_args()
    cfg = config.load(environ={"CELL__MOTION__STATE_TIMEOUT_S": "60"})
    cell = cfg.cell()
    results = {}

    # 1. the default transport holding a panel
    ctl = MotionController(cfg)
    q0, request = transport_request(cell)
    ctl.step(schemas.JointState(stamp=0.0, seq=0, position=list(q0), velocity=[0.0] * 6, armed=True))
    ctl.scene(schemas.SceneUpdate(attach="tip", T_tool_panel=pose(grasp(cell), "panel")))
    plan = ctl.plan(request)
    ctl.accept(schemas.FollowPath(path_id=plan.path_id))
    parts = instrument(ctl)
    totals, _ = run(ctl, q0, args.cycles, lambda c, s: None)
    rows = {"cycle": stats_ms(totals)} | {k: stats_ms(v) for k, v in parts.items() if v}
    results["transport_with_panel"] = {"cycles": len(totals), "feasible_plan": plan.feasible, **rows}

    # 2. a jog down into the floor's barrier (the barrier rows active)
    ctl = MotionController(cfg)
    q0 = cell.joint_pose("home")
    ctl.step(schemas.JointState(stamp=0.0, seq=0, position=list(q0), velocity=[0.0] * 6, armed=True))
    ctl.accept(schemas.Jog(frame="world", speed_scale=1.0))
    parts = instrument(ctl)

    def press(c: MotionController, seq: int) -> None:
        c.inputs.put_teleop(schemas.TeleopInput(stamp=time.monotonic(), axes=[0, 0, -1, 0, 0, 0], deadman=True,
                                                seq=seq))
    totals, _ = run(ctl, q0, args.cycles, press)
    rows = {"cycle": stats_ms(totals)} | {k: stats_ms(v) for k, v in parts.items() if v}
    results["jog_into_floor_barrier"] = {"cycles": len(totals), "limit_at_end": ctl.status.limit, **rows}

    worst = max(r["cycle"]["p99"] for r in results.values())
    print(json.dumps({
        "bench": "motion_cycle", "goal_p99_ms": GOAL_P99_MS, "worst_p99_ms": worst, "met": worst <= GOAL_P99_MS,
        "load_average_1min": round(os.getloadavg()[0], 2), **results,
    }, indent=2))


if __name__ == "__main__":
    main()
