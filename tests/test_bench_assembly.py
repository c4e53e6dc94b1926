"""bench/assembly.py's figures and bench/results.py's page, on made-up rounds (the real rounds run in the bench)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench import assembly, job, results


def _entry(name: str, err: list[float], yaw: float, settled: float = 199.0, peak: float = 201.0, residual: float = 0.2,
           cycle: float = 40.0) -> dict:
    stages = {"pick-up": cycle * 0.4, "transport": cycle * 0.35, "placement": cycle * 0.25}
    return {"panel": name, "nest": "n", "reference": "r", "status": "placed", "cycle_s": cycle,
            "step_s": {"home": 1.0, "place": 3.0}, "stage_s": stages, "nest_error_xy_mm": err,
            "nest_error_yaw_deg": yaw,
            "error_xy_mm": err, "error_yaw_deg": yaw, "error_against": "nest n (true)", "place_peak_force_n": peak,
            "place_settled_force_n": settled, "place_settled_range_n": [settled - 1, settled + 1],
            "pickup_peak_force_n": 205.0, "pickup_settled_force_n": 198.0, "peak_force_by_step_n": {"place": peak},
            "transport_vibration_mm": 3.0, "transport_min_clearance_m": 0.3, "transport_min_clearance_pair": "a - b",
            "residual_vibration_mm": residual}


def test_summary_meets_the_goals_only_when_every_trial_does() -> None:
    good = [[_entry("tip", [0.1, -0.2], 0.01), _entry("mid", [0.0, 0.3], -0.02)] for _ in range(4)]
    s = assembly.summary(good, timing_rounds=3)
    assert s["tip"]["placement_goal_met"] and s["tip"]["force_goal_met"] and s["tip"]["vibration_goal_met"]
    assert s["tip"]["cycle_goal_met"] and s["tip"]["cycle_s"] == [40.0, 0.0]
    assert s["tip"]["placement_mean_mm"] == [0.1, -0.2] and s["tip"]["placed"] == 4
    bad = [row[:] for row in good]
    bad[2] = [_entry("tip", [0.4, 0.4], 0.01, peak=260.0), _entry("mid", [0.0, 0.3], 0.06, settled=185.0, residual=0.7)]
    s = assembly.summary(bad, timing_rounds=3)
    assert not s["tip"]["placement_goal_met"] and s["tip"]["placement_over_goal"] == 1  # 0.57 mm radially
    assert s["tip"]["placement_max_radial_mm"] == pytest.approx(0.566, abs=1e-3)
    assert not s["tip"]["force_goal_met"]  # the 260 N peak
    assert not s["mid"]["placement_goal_met"]  # 0.06° about z
    assert not s["mid"]["force_goal_met"]  # settled 185 N is 7.5 % off
    assert not s["mid"]["vibration_goal_met"] and s["mid"]["residual_vibration_max_mm"] == 0.7
    slow = [[_entry("tip", [0.0, 0.0], 0.0, cycle=c), _entry("mid", [0.0, 0.0], 0.0)] for c in (40.0, 50.0, 40.0, 99.0)]
    s = assembly.summary(slow, timing_rounds=3)
    assert not s["tip"]["cycle_goal_met"] and s["tip"]["cycle_max_s"] == 50.0  # round 4 is not a timing round


def test_round_figures_split_the_job_into_panels_and_stages() -> None:
    steps = ["home", "localize", "contact", "transport", "place", "release", "home", "contact", "transport", "place",
             "home"]
    t = np.arange(0.0, 11.0, 0.01)
    idx = np.minimum((t // 1.0).astype(int), len(steps) - 1)
    force = np.where(np.isin(idx, [4, 9]), 200.0, 0.0)
    force[(idx == 4) & (t % 1.0 < 0.1)] = 230.0  # the place step's peak, early
    vib = (np.where((idx == 3) & (t % 1.0 < 0.8), 0.004, 0.0) + np.where((idx == 3) & (t % 1.0 >= 0.8), 0.0003, 0.0)
           + np.where((idx == 4) & (t % 1.0 < 0.5), 0.0002, 0.0))
    series = np.column_stack([t, idx, force, np.full_like(t, 0.4), vib, np.zeros((t.size, 3))])
    series = series[idx != 6]  # the home between the panels was skipped: no robot time, no truth samples
    step_rows = job.step_figures(series, {}, steps)
    panel = {"status": "placed", "placement_error_xy_mm": [0.1, 0.2], "placement_error_yaw_deg": 0.01, "nest": "a",
             "reference": "r", "step_times_s": {"home": 1.0, "transport": 1.0, "place": 1.0, "release": 1.0}}
    result = {"steps": step_rows, "truth_series": series, "plan": steps,
              "panels": [dict(panel, panel="tip"), dict(panel, panel="mid", relative_error_xy_mm=[0.0, 0.1],
                                                         relative_error_yaw_deg=0.0, relative_to_panel=0)]}
    first, second = assembly.round_figures(result)
    assert first["place_peak_force_n"] == 230.0 and first["place_settled_force_n"] == 200.0
    assert first["residual_vibration_mm"] == pytest.approx(0.3)  # the mode's amplitude as the path ends, not during it
    assert first["after_transport_max_mm"] == pytest.approx(0.2) \
        and first["place_start_vibration_mm"] == pytest.approx(0.2)
    assert first["transport_vibration_mm"] == pytest.approx(4.0)
    assert first["stage_s"] == {"pick-up": 1.0, "transport": 1.0, "placement": 2.0}
    assert second["error_xy_mm"] == [0.0, 0.1] and second["error_against"] == "panel 1 as placed"
    assert "place" in second["peak_force_by_step_n"] and "release" not in second["peak_force_by_step_n"]
    assert second["place_settled_force_n"] == 200.0 and "release" in first["peak_force_by_step_n"]


def test_results_page_and_plots_from_the_json(tmp_path) -> None:
    rounds = [[_entry("tip", [0.1, -0.2], 0.01), _entry("mid", [0.0, 0.3], -0.02)] for _ in range(3)]
    runs = [{"round": k, "seed": k + 1, "final": "complete", "reason": "", "wall_s": 90.0, "panels": r, "events": []}
            for k, r in enumerate(rounds)]
    tr = {"t": [0.0, 0.01, 0.02], "force_n": [0.0, 150.0, 200.0], "pbvs_t": [0.0, 0.1],
          "pbvs_xy_mm": [[1.0, 0.1], [0.5, 0.0]],
          "pbvs_rz_deg": [0.02, 0.0]}
    vib = {"t": list(np.arange(0, 3, 0.02)), "vibration_mm": list(np.sin(np.arange(0, 3, 0.02) * 14.0)),
           "path_end_s": 2.0}
    data = {"bench": "assembly", "rounds": 3, "timing_rounds": 3, "first_seed": 1, "wall_s": 300.0, "completed": 3,
            "goals": assembly.GOALS, "paper": assembly.PAPER, "summary": assembly.summary(rounds, 3), "runs": runs,
            "traces": {"tip": {"place": tr, "transport": vib}, "mid": {"place": tr, "transport": vib}}}
    bench_dir = tmp_path / "bench"
    bench_dir.mkdir()
    (bench_dir / "assembly.json").write_text(json.dumps(data))
    faults = {"rounds": 2, "jobs": 4, "jobs_completed": 4, "errors": [], "problems": [], "baseline_violations": [],
              "by_fault": {"kill_motion": {"injected": 2, "ended_held": 0, "ended_faulted": 2, "rode_out": 0,
                                           "completed_after_recovery": 2, "records_lost": 0, "limit_violations": 0,
                                           "reasons": {"service motion lost": 2},
                                           "recovery_s": {"mean": 6.1, "max": 7.0}}}}
    (bench_dir / "faults.json").write_text(json.dumps(faults))
    out = tmp_path / "results.md"
    results.main_with(bench_dir, out)
    text = out.read_text()
    assert "| cycle per panel [s] | 1 (tip) | 40.0 ± 0.0" in text and "112.6 ± 18.9" in text
    assert text.count("✓") >= 8 and "✗" not in text
    assert "| kill_motion | 2 | 0 | 2 | 0 | 2 | 0 | 0 | 6.1 / 7.0 | service motion lost (2) |" in text
    for png in ("fig14_timing", "fig11_placement", "fig8_force", "fig9_pbvs", "fig12_vibration"):
        assert (tmp_path / "results" / f"{png}.png").stat().st_size > 5000
        assert f"results/{png}.png" in text
