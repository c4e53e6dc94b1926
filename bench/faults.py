"""The fault campaign of tests/e2e with more seeded random moments; prints JSON counts per fault kind.

    .venv/bin/python -m bench.faults [--rounds 2] [--seed 1] [--out docs/bench/faults.json]

Each round is a fresh cell under the launcher (bench/faultkit.py: the simulator in lock-step, or with
``--mode realtime`` never waiting, UDP proxies in the EGM and RDT links, a monitor of sim/truth) running the
configured two-panel job (tip onto assembly_a, then mid onto assembly_b against it), which takes the whole
campaign of tests/e2e/test_faults.py (the overhead camera lost before localize, then one fault per step at a
seeded step and moment: a SIGKILL of each cell service, bad API input, EGM packets dropped and delayed, the EGM
link cut, the F/T stream lost in a guarded step, an obstacle in the transport path, a cup pair's vacuum leaking
or lost while carrying, the controller's emergency stop and RAPID stop). Per fault kind: how often it was
injected, ended held, ended faulted, was ridden out (the job carried on), the job completed after its
recovery, panel records lost (must be 0), limit violations against ground truth (must be 0: true contact
force in the tool frame over the guard's limits, true clearance to walls, floor and post under motion's
security distance, an injected obstacle touched; the smallest true clearance to it is reported), recovery
time (injection until the job runs again, wall clock) and the reasons the process gave.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import schemas  # noqa: E402
from bench import faultkit  # noqa: E402
from bench._cell import emit  # noqa: E402

# the configured two-panel job, as tests/e2e/test_faults.py runs it: its 23 steps hold the campaign's faults one per
# step (a one-panel job's 12 do not)
PANELS = [schemas.JobPanel(panel="tip", nest="assembly_a", reference="nest_a_ref"),
          schemas.JobPanel(panel="mid", nest="assembly_b", reference="tip_3x8")]


def _job(c: faultkit.Cell, faults: list[faultkit.Fault], rng: random.Random,
         panels: list[schemas.JobPanel]) -> dict[str, Any]:
    """One job with its faults: outcomes, records lost, violations by fault, or the error that ended it."""
    out: dict[str, Any] = {"panels": [p.panel for p in panels], "faults": [f.kind for f in faults]}
    try:
        job, outcomes = faultkit.run_job(c, faults, rng, panels)
        out["completed"] = True
        out["record_problems"] = faultkit.check_records(c, job, len(panels))
    except AssertionError as exc:  # the job did not complete (or a wait ran out): counted, the round goes on
        out["completed"] = False
        out["error"] = str(exc)[:500]
        outcomes = c.outcomes
        out["trail"] = [f"{s.state} {s.step_index} {s.step} {s.reason}"[:200] for s in c.states[-12:]]
    out["outcomes"] = [o.__dict__ for o in outcomes]
    out["violations"] = faultkit.limit_violations(c)
    near = faultkit.obstacle_clearance(c)
    out["obstacle_clearance_m"] = round(near, 4) if near is not None else None
    return out


def run_round(r: int, seed: int, realtime: bool = False) -> dict[str, Any]:
    rng = random.Random(seed * 1000 + r)
    t0 = time.monotonic()
    jobs = []
    with tempfile.TemporaryDirectory(prefix="faults-") as d:
        try:
            with faultkit.Cell(Path(d), seed=seed * 1000 + r, realtime=realtime) as c:
                jobs.append(_job(c, faultkit.campaign(), rng, PANELS))
        except Exception as exc:  # noqa: BLE001 - a round that cannot even start is reported, not fatal
            jobs.append({"completed": False, "error": f"{type(exc).__name__}: {exc}"[:500],
                         "trace": traceback.format_exc()[-1500:], "faults": [], "outcomes": [], "violations": []})
    return {"round": r, "wall_s": round(time.monotonic() - t0, 1), "jobs": jobs}


def counts(rounds: list[dict[str, Any]]) -> dict[str, Any]:
    kinds = list(faultkit.all_faults())
    per: dict[str, dict[str, Any]] = {k: {"injected": 0, "ended_held": 0, "ended_faulted": 0, "rode_out": 0,
                                          "completed_after_recovery": 0, "records_lost": 0, "limit_violations": 0,
                                          "problems": 0, "recovery_s": [], "reasons": {}} for k in kinds}
    for rnd in rounds:
        for job in rnd["jobs"]:
            lost = len(job.get("record_problems", []))  # a job that did not complete is counted there, not here
            for o in job["outcomes"]:
                k = per[o["kind"]]
                if o["ended"] == "not injected":
                    continue
                k["injected"] += 1
                k["ended_held"] += o["ended"] == "held"
                k["ended_faulted"] += o["ended"] == "fault"
                k["rode_out"] += o["ended"] == "continued"
                k["completed_after_recovery"] += bool(job["completed"] and o["recovered"])
                k["records_lost"] += lost
                k["problems"] += len(o["problems"])
                k["recovery_s"].append(o["recovery_s"])
                reason = o["reason"][:120]
                k["reasons"][reason] = k["reasons"].get(reason, 0) + 1
            for v in job["violations"]:
                kind = v.split("/", 1)[0] if "/" in v.split(":", 1)[0] else ""
                if kind in per:
                    per[kind]["limit_violations"] += 1
    for k in per.values():
        times = k.pop("recovery_s")
        k["recovery_s"] = {"mean": round(sum(times) / len(times), 1), "max": max(times)} if times else None
    return per


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=2,
                    help="fresh cells, each running the two-panel job with every fault")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                    help="the simulated controller waits for each answer, or never waits (a real controller's 4 ms)")
    args = ap.parse_args()
    t0 = time.monotonic()
    rounds = []
    for r in range(args.rounds):
        rounds.append(run_round(r, args.seed, args.mode == "realtime"))
        print(json.dumps({"round": r, "wall_s": rounds[-1]["wall_s"],
                          "completed": [j["completed"] for j in rounds[-1]["jobs"]],
                          "errors": [j.get("error", "") for j in rounds[-1]["jobs"] if not j["completed"]]}),
              file=sys.stderr, flush=True)
    jobs = [j for rnd in rounds for j in rnd["jobs"]]
    result = {
        "mode": args.mode, "rounds": args.rounds, "seed": args.seed, "wall_s": round(time.monotonic() - t0, 1),
        "jobs": len(jobs), "jobs_completed": sum(j["completed"] for j in jobs),
        "obstacle_clearance_min_m": min((j["obstacle_clearance_m"] for j in jobs
                                         if j.get("obstacle_clearance_m") is not None), default=None),
        "baseline_violations": [v for j in jobs for v in j["violations"] if "/" not in v.split(":", 1)[0]],
        "by_fault": counts(rounds),
        "errors": [j["error"] for j in jobs if not j["completed"]],
        "problems": [f"{o['kind']} in {o['step']}: {p}" for j in jobs for o in j["outcomes"] for p in o["problems"]],
        "violations": [v for j in jobs for v in j["violations"]],
        "runs": rounds,
    }
    emit(result, args.out)


if __name__ == "__main__":
    main()
