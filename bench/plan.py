"""Planning time of the default transport (six waypoints, a 2 m panel held), and what the plan is.

The user-guided planner of ``services/motion`` (the safe controller run faster than real time along
the waypoints' straight segments, then timed by ruckig and shaped) on the cell's default transport
from above the pick-up nest to above assembly nest A. Goal: ≤ 1 s.

    .venv/bin/python bench/plan.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from _motion import grasp, transport_request

from services.common import config
from services.motion.planner import Planner

GOAL_S = 1.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    cfg = config.load(environ={})
    cell = cfg.cell()
    planner = Planner(cell, cfg.motion, 0.004)
    planner.collision.attach("tip", grasp(cell))
    q0, request = transport_request(cell)
    times, reply, ids = [], None, set()
    for _ in range(args.repeats):
        t = time.perf_counter()
        reply, timing = planner.plan(request, q0)
        times.append(time.perf_counter() - t)
        ids.add(reply.path_id)
    assert reply is not None and timing is not None
    med = float(np.median(times))
    print(json.dumps({
        "bench": "plan", "goal_s": GOAL_S, "planning_time_s": {"median": round(med, 3), "max": round(max(times), 3)},
        "met": med <= GOAL_S, "deterministic": len(ids) == 1, "feasible": reply.feasible,
        "waypoints": len(reply.waypoints),
        "worst_waypoint_error_mm": round(max(w.position_error for w in reply.waypoints) * 1e3, 2),
        "worst_waypoint_error_deg": round(float(np.degrees(max(w.rotation_error for w in reply.waypoints))), 3),
        "min_clearance_m": round(reply.min_clearance, 3), "clearance_pair": reply.clearance_pair,
        "path_duration_s": round(reply.duration, 2), "path_samples": int(timing.q_path.shape[0]),
        "shaping": reply.shaping, "mode_hz": reply.mode_hz,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }, indent=2))


if __name__ == "__main__":
    main()
