"""Seed §6 on the simulated cell: the two-panel assembly job, round after round, on the lock-step simulator.

    .venv/bin/python -m bench.assembly [--rounds 5] [--trials 20] [--out docs/bench/assembly.json]
    .venv/bin/python -m bench.assembly --resummarise docs/bench/assembly.json --timing-rounds 16,17,18,19,20
    .venv/bin/python -m bench.results        # docs/results.md and its plots from the JSON

Each round is a fresh private cell (bench/job.py: its own router, ports and databases) with its own simulator
seed, so the fed panels lie at new poses (±5 cm, ±5°), the true nests are off their nominal poses by new errors
(≤ 2 mm, ≤ 0.1°) and the true cameras differ from the model vision is told by new calibration errors. The job is
the configured one (``process.panels``): the tip panel onto assembly nest A against the nest's reference board,
then the mid panel onto nest B against the tip panel's 3x8 board.

Per panel and round it reports, all against ground truth (``sim/truth``, the motion-capture stand-in):
- time per step and per stage of fig. 14 (pick-up, transport, placement), robot time [s];
- the placement error of fig. 11 in x, y [mm] and about z [deg]: the first panel in its nest's true frame, the
  second relative to the first as placed (what it is aligned to), with its error in its own nest beside it;
- the contact force of fig. 8: peak and settled (mean and range over the place step's last 0.2 s), and the
  pick-up press;
- the residual vibration of fig. 12: the amplitude of the held panel's mode at its edge, sqrt(u² + (u̇/ω)²), as the
  transport's path ends (the goal's figure) and as the place step starts; the largest edge deflection during the
  transport and in the 2 s after it; the smallest true clearance while transporting.

Rounds: the first ``--rounds`` (5, as seed §6.4) give the timing; ``--trials`` (20) rounds in all give the
placement trials of each panel (each round places each panel once). The first round's traces (force, PBVS
error, panel deflection, per step) are kept in the JSON for the plots.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench import job
from bench._cell import emit

STAGES: dict[str, tuple[str, ...]] = {
    "pick-up": ("home", "localize", "approach", "contact", "grip", "lift"),
    "transport": ("transport", "pre_place"),
    "placement": ("place", "release", "retreat"),
}
RESIDUAL_WINDOW_S = 2.0  # residual vibration: this long after the transport's path ends [s]

# The reference figures (seed §6, REFERENCE-CELL.md) and the goals of issue 10.
PAPER = {
    "cycle_s": {"tip": [112.62, 18.88], "mid": [114.04, 12.09]},  # mean, std over five rounds (fig. 14)
    "placement_mean_mm": {"tip": [-0.24, 0.48], "mid": [0.78, 0.52]},  # over seven trials (fig. 11)
    "placement_std_mm": {"tip": [0.5, 0.45], "mid": [0.31, 0.18]},
    "placement_note": "all within 1 mm and 0.1° except one run of the second panel over 1 mm in x",
    "force_note": "settled near 200 N with compliance (fig. 8b); no peak figure given",
    "vibration_note": "dominant mode 2.23 Hz; motion kept below it, no residual figure given",
}
GOALS = {"cycle_s": 45.0, "placement_mm": 0.5, "placement_deg": 0.05, "force_n": 200.0, "force_band": 0.05,
         "peak_force_n": 250.0, "vibration_mm": 0.5}


def round_figures(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Per panel of one job run (bench/job.py ``run(trace_on=True)``): the figures above."""
    series = result.get("truth_series")
    steps = result["steps"]
    plan_panel = _panel_of_steps(result)
    out = []
    for i, p in enumerate(result["panels"]):
        mine = [s for s in steps if plan_panel.get(s["index"]) == i]
        by_name = {s["step"]: s for s in mine}
        times = p["step_times_s"]
        entry: dict[str, Any] = {
            "panel": p["panel"], "nest": p["nest"], "reference": p["reference"], "status": p["status"],
            "cycle_s": round(sum(times.values()), 2), "step_s": times,
            "stage_s": {k: round(sum(times.get(n, 0.0) for n in names), 2) for k, names in STAGES.items()},
            "nest_error_xy_mm": p["placement_error_xy_mm"], "nest_error_yaw_deg": p["placement_error_yaw_deg"],
        }
        if "relative_error_xy_mm" in p:
            entry["error_xy_mm"], entry["error_yaw_deg"] = p["relative_error_xy_mm"], p["relative_error_yaw_deg"]
            entry["error_against"] = f"panel {p['relative_to_panel'] + 1} as placed"
        else:
            entry["error_xy_mm"], entry["error_yaw_deg"] = p["placement_error_xy_mm"], p["placement_error_yaw_deg"]
            entry["error_against"] = f"nest {p['nest']} (true)"
        # where the error arose: as vision measured it when the place step ended, and the true one after the
        # place, release and retreat steps (a slip in the release would show between the first two)
        rel = "relative_error_xy_mm" if "relative_error_xy_mm" in p else "placement_error_xy_mm"
        entry["error_after_step_xy_mm"] = {k: e.get(rel) for k, e in p.get("errors_after_step", {}).items()}
        if p.get("pbvs_error_m"):
            entry["pbvs_measured_xy_mm"] = [round(float(x) * 1000, 3) for x in p["pbvs_error_m"][:2]]
        if "place" in by_name:
            s = by_name["place"]
            entry["place_peak_force_n"], entry["place_settled_force_n"] = s["peak_force_n"], s["settled_force_n"]
            entry["place_settled_range_n"] = s["settled_range_n"]
        if "contact" in by_name:
            entry["pickup_peak_force_n"] = max(by_name[n]["peak_force_n"] for n in ("contact", "grip") if n in by_name)
            entry["pickup_settled_force_n"] = by_name["contact"]["settled_force_n"]
        entry["peak_force_by_step_n"] = {s["step"]: s["peak_force_n"] for s in mine}
        if "transport" in by_name:
            tr = by_name["transport"]
            entry["transport_vibration_mm"] = tr["max_vibration_mm"]
            entry["transport_min_clearance_m"] = tr["min_clearance_m"]
            entry["transport_min_clearance_pair"] = tr["min_clearance_pair"]
            entry["residual_vibration_mm"] = tr["end_amplitude_mm"]  # the mode's amplitude as the path ends
            if series is not None and len(series):
                t = series[:, 0]
                window = series[(t > tr["t1"]) & (t <= tr["t1"] + RESIDUAL_WINDOW_S)]
                entry["after_transport_max_mm"] = round(float(np.abs(window[:, 4]).max()) * 1000, 3) \
                    if len(window) else None
        if "place" in by_name:
            # as the panel goes down onto the nest
            entry["place_start_vibration_mm"] = by_name["place"]["start_amplitude_mm"]
        out.append(entry)
    return out


def _panel_of_steps(result: dict[str, Any]) -> dict[int, int]:
    """Plan index -> panel index: each panel's cycle starts at a 'home' step of the plan; the job's last 'home' has
    none. Counted over the plan, not over the steps that have truth samples: a home skipped between panels takes
    no robot time, has none, and counting over those gave the second panel's steps to the first."""
    plan = result["plan"]
    panel, out = -1, {}
    n = len(result["panels"])
    for i, name in enumerate(plan):
        if name == "home":
            panel += 1
        out[i] = panel if panel < n else -1
    return out


def traces(result: dict[str, Any]) -> dict[str, Any]:
    """The first round's traces for the plots, 50 Hz: per panel the place step (true force, PBVS error) and the
    transport with the residual window (the held panel's edge deflection)."""
    series, pbvs = result["truth_series"], result["pbvs_series"]
    plan_panel = _panel_of_steps(result)
    out: dict[str, Any] = {}
    for s in result["steps"]:
        i = plan_panel.get(s["index"], -1)
        if i < 0:
            continue
        name = result["panels"][i]["panel"]
        if s["step"] == "place":
            rows = series[series[:, 1] == s["index"]][::2]
            e = pbvs[pbvs[:, 1] == s["index"]]
            out.setdefault(name, {})["place"] = {
                "t": _r(rows[:, 0] - s["t0"], 3), "force_n": _r(rows[:, 2], 1),
                "pbvs_t": _r(e[:, 0] - s["t0"], 3), "pbvs_xy_mm": [_r(e[:, 2] * 1000, 3), _r(e[:, 3] * 1000, 3)],
                "pbvs_rz_deg": _r(np.degrees(e[:, 4]), 4)}
        if s["step"] == "transport":
            t = series[:, 0]
            rows = series[(t >= s["t0"]) & (t <= s["t1"] + RESIDUAL_WINDOW_S)][::2]
            out.setdefault(name, {})["transport"] = {"t": _r(rows[:, 0] - s["t0"], 3),
                                                     "vibration_mm": _r(rows[:, 4] * 1000, 3),
                                                     "path_end_s": round(s["t1"] - s["t0"], 3)}
    return out


def _r(a: np.ndarray, n: int) -> list[float]:
    return [round(float(x), n) for x in a]


def summary(rounds: list[list[dict[str, Any]]], timing_rounds: int | list[int]) -> dict[str, Any]:
    """Per panel type over the rounds: mean and std of the cycle and stages (over ``timing_rounds``: the first so
    many, or these indices), placement statistics, forces, vibration, each with its goal and whether it was met."""
    out: dict[str, Any] = {}
    names = [p["panel"] for p in max(rounds, key=len)]
    timing = list(range(min(timing_rounds, len(rounds)))) if isinstance(timing_rounds, int) else list(timing_rounds)
    for k, name in enumerate(names):
        entries = [r[k] for r in rounds if len(r) > k]
        placed = [e for e in entries if e["status"] == "placed" and e["error_xy_mm"] is not None]
        timed = [rounds[i][k] for i in timing if len(rounds[i]) > k and rounds[i][k]["status"] == "placed"]
        cyc = np.array([e["cycle_s"] for e in timed])
        xy = np.array([e["error_xy_mm"] for e in placed]).reshape(-1, 2)
        yaw = np.array([e["error_yaw_deg"] for e in placed])
        radial = np.hypot(xy[:, 0], xy[:, 1]) if len(xy) else np.zeros(0)
        settled = np.array([e.get("place_settled_force_n", np.nan) for e in placed])
        # the placement's peak: seating (place) and letting go (release, where the cups spring back onto the panel)
        by_step = [e.get("peak_force_by_step_n", {}) for e in placed]
        peak = np.array([max((b[st] for st in ("place", "release") if b.get(st) is not None), default=np.nan)
                         for b in by_step])
        residual = np.array([e.get("residual_vibration_mm") or np.nan for e in placed])
        band = GOALS["force_band"] * GOALS["force_n"]
        out[name] = {
            "rounds": len(entries), "placed": len(placed),
            "cycle_s": _stats(cyc), "cycle_max_s": _max(cyc),
            "cycle_goal_met": bool(len(cyc) and cyc.max() <= GOALS["cycle_s"]),
            "stage_s": {st: _stats(np.array([e["stage_s"][st] for e in timed])) for st in STAGES},
            "step_s": {n: _stats(np.array([e["step_s"].get(n, 0.0) for e in timed]))
                       for n in (timed[0]["step_s"] if timed else {})},
            "error_against": placed[0]["error_against"] if placed else "",
            "placement_mean_mm": _r(xy.mean(axis=0), 3) if len(xy) else None,
            "placement_std_mm": _r(xy.std(axis=0), 3) if len(xy) else None,
            "placement_max_radial_mm": _max(radial), "placement_max_abs_yaw_deg": _max(np.abs(yaw), 4),
            "placement_yaw_mean_std_deg": [round(float(yaw.mean()), 4),
                                           round(float(yaw.std()), 4)] if len(yaw) else None,
            "placement_goal_met": bool(len(radial) and radial.max() <= GOALS["placement_mm"]
                                       and np.abs(yaw).max() <= GOALS["placement_deg"]),
            "placement_over_goal": int(np.sum((radial > GOALS["placement_mm"])
                                              | (np.abs(yaw) > GOALS["placement_deg"]))),
            "placement_over_1mm": int(np.sum(np.abs(xy) > 1.0)) if len(xy) else 0,
            "nest_error_max_radial_mm": _max(np.array([np.hypot(*e["nest_error_xy_mm"]) for e in placed])),
            "force_trials": int(np.sum(np.isfinite(settled) & np.isfinite(peak))),  # placements with both force figures
            "place_settled_force_n": _stats(settled), "place_settled_range_n": [_min(settled), _max(settled)],
            "place_peak_force_max_n": _max(peak),
            "placement_peaks_over_limit": int(np.sum(peak > GOALS["peak_force_n"])),
            "release_peak_force_n": _stats(np.array([e.get("peak_force_by_step_n",
                                                           {}).get("release", np.nan) for e in placed])),
            "force_goal_met": bool(len(settled) and np.nanmax(np.abs(settled - GOALS["force_n"])) <= band
                                   and np.nanmax(peak) <= GOALS["peak_force_n"]),
            "pickup_peak_force_max_n": _max(np.array([e.get("pickup_peak_force_n", np.nan) for e in placed])),
            "pickup_settled_force_n": _stats(np.array([e.get("pickup_settled_force_n", np.nan) for e in placed])),
            "residual_vibration_mm": _stats(residual), "residual_vibration_max_mm": _max(residual, 3),
            "vibration_goal_met": bool(len(residual) and np.nanmax(residual) <= GOALS["vibration_mm"]),
            "transport_vibration_max_mm": _max(np.array([e.get("transport_vibration_mm", np.nan) for e in placed]), 3),
            "place_start_vibration_max_mm": _max(np.array([e.get("place_start_vibration_mm", np.nan) for e in placed]),
                                                 3),
            "transport_min_clearance_m": _min(np.array([e.get("transport_min_clearance_m", np.nan) for e in placed]),
                                              4),
        }
    return out


def _stats(a: np.ndarray) -> list[float] | None:
    a = a[np.isfinite(a)] if a.size else a
    return [round(float(a.mean()), 3), round(float(a.std()), 3)] if a.size else None


def _max(a: np.ndarray, n: int = 3) -> float | None:
    a = a[np.isfinite(a)] if a.size else a
    return round(float(a.max()), n) if a.size else None


def _min(a: np.ndarray, n: int = 3) -> float | None:
    a = a[np.isfinite(a)] if a.size else a
    return round(float(a.min()), n) if a.size else None


def resummarise(path: Path, timing_rounds: list[int], note: str) -> None:
    """Recompute the summary of a finished bench's JSON with the timing over other rounds (e.g. after a fix that
    landed while it ran), saying why in ``timing_note``."""
    data = json.loads(path.read_text())
    data["timing_rounds"], data["timing_note"] = timing_rounds, note
    data["summary"] = summary([r["panels"] for r in data["runs"]], timing_rounds)
    path.write_text(json.dumps(data, indent=1) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5, help="rounds timed (seed §6.4: five)")
    ap.add_argument("--trials", type=int, default=20, help="placement trials per panel (rounds run in all)")
    ap.add_argument("--seed", type=int, default=1, help="simulator seed of the first round (then +1 per round)")
    ap.add_argument("--timeout", type=float, default=900.0, help="per round [s, wall]")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--resummarise", type=Path, help="recompute this JSON's summary only (no rounds are run)")
    ap.add_argument("--timing-rounds", default="",
                    help="with --resummarise: the rounds (from 1, comma separated) timed")
    ap.add_argument("--timing-note", default="", help="with --resummarise: why those")
    args = ap.parse_args()
    if args.resummarise:
        resummarise(args.resummarise, [int(r) - 1 for r in args.timing_rounds.split(",") if r], args.timing_note)
        return
    n = max(args.rounds, args.trials)
    rounds: list[list[dict[str, Any]]] = []
    runs: list[dict[str, Any]] = []
    first_traces: dict[str, Any] = {}
    t_start = time.monotonic()
    for k in range(n):
        seed = args.seed + k
        with tempfile.TemporaryDirectory(prefix="assembly-") as d:
            try:
                result = job.run(Path(d), args.timeout, trace_on=True, CELL__SIM__SEED=str(seed))
            except Exception as exc:  # a round that could not run is a result too: recorded, and the next one runs
                print(f"round {k + 1}/{n} seed {seed}: could not run: {exc}", file=sys.stderr)
                runs.append({"round": k, "seed": seed, "final": "error", "reason": str(exc), "wall_s": 0.0,
                             "panels": [], "events": []})
                rounds.append([])
                continue
        figures = round_figures(result)
        rounds.append(figures)
        runs.append({"round": k, "seed": seed, "final": result["final"], "reason": result["reason"],
                     "wall_s": result["wall_s"], "panels": figures,
                     "events": result["events"][-10:] if result["final"] != "complete" else []})
        if not first_traces:
            first_traces = traces(result)
        brief = [(f["panel"], f["cycle_s"], f["error_xy_mm"], f["error_yaw_deg"]) for f in figures]
        why = f" ({result['reason']})" if result["final"] != "complete" else ""
        print(f"round {k + 1}/{n} seed {seed}: {result['final']}{why} in {result['wall_s']:.0f} s wall; {brief}",
              file=sys.stderr)
    out = {"bench": "assembly", "rounds": n, "timing_rounds": list(range(min(args.rounds, n))), "first_seed": args.seed,
           "wall_s": round(time.monotonic() - t_start, 1), "completed": sum(r["final"] == "complete" for r in runs),
           "goals": GOALS, "paper": PAPER, "summary": summary(rounds, args.rounds), "runs": runs,
           "traces": first_traces}
    emit(out, args.out, indent=1)


if __name__ == "__main__":
    main()
