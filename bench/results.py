"""docs/results.md and its plots, from the benchmarks' JSON (no cell is run here).

    .venv/bin/python -m bench.results [--bench docs/bench] [--out docs/results.md]

``make results`` runs bench/assembly.py (and bench/faults.py) first, then this. The plots redraw the paper's
figures from the first round's traces (fig. 8, 9, 12) and from every round (fig. 11, 14); the tables put each
figure beside the paper's and the goal of issue 10.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STAGE_COLOURS = {"pick-up": "#4c72b0", "transport": "#dd8452", "placement": "#55a868"}


def _fmt(ms: list[float] | None, unit: str = "", n: int = 1) -> str:
    return "—" if ms is None else f"{ms[0]:.{n}f} ± {ms[1]:.{n}f}{unit}"


def _timing(a: dict[str, Any]) -> list[int]:
    t = a["timing_rounds"]
    return list(range(t)) if isinstance(t, int) else list(t)


def _met(ok: bool) -> str:
    return "✓" if ok else "✗"


def plot_timing(a: dict[str, Any], path: Path) -> None:
    runs = [a["runs"][i] for i in _timing(a) if a["runs"][i]["panels"]]
    names = [p["panel"] for p in runs[0]["panels"]] if runs else []
    fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 3.6), sharey=True)
    for ax, (k, name) in zip(np.atleast_1d(axes), enumerate(names), strict=True):
        bottom = np.zeros(len(runs))
        for stage, colour in STAGE_COLOURS.items():
            v = np.array([r["panels"][k]["stage_s"][stage] for r in runs])
            ax.bar(np.arange(1, len(runs) + 1), v, bottom=bottom, color=colour, label=stage)
            bottom += v
        paper = a["paper"]["cycle_s"].get(name)
        if paper:
            ax.axhline(paper[0], color="grey", ls="--", lw=1, label=f"paper {paper[0]:.0f} s")
        ax.axhline(a["goals"]["cycle_s"], color="red", ls=":", lw=1, label=f"goal {a['goals']['cycle_s']:.0f} s")
        ax.set_title(f"panel {k + 1} ({name})")
        ax.set_xticks(np.arange(1, len(runs) + 1), [str(r["round"] + 1) for r in runs])
        ax.set_xlabel("round")
        ax.set_ylabel("robot time [s]")
    np.atleast_1d(axes)[-1].legend(fontsize=8, loc="upper right")
    fig.suptitle("Time per stage and round (cf. seed fig. 14)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_placement(a: dict[str, Any], path: Path) -> None:
    names = list(a["summary"])
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 3.8))
    goal_mm, goal_deg = a["goals"]["placement_mm"], a["goals"]["placement_deg"]
    for k, name in enumerate(names):
        ax = axes[k]
        xy = np.array([r["panels"][k]["error_xy_mm"] for r in a["runs"]
                       if len(r["panels"]) > k and r["panels"][k]["error_xy_mm"] is not None]).reshape(-1, 2)
        ax.add_patch(plt.Circle((0, 0), goal_mm, fill=False, color="red", ls=":", label=f"goal {goal_mm} mm"))
        ax.add_patch(plt.Rectangle((-1, -1), 2, 2, fill=False, color="grey", ls="--", label="paper's 1 mm"))
        if len(xy):
            ax.plot(xy[:, 0], xy[:, 1], "o", ms=4, label=f"{len(xy)} trials")
        mean = a["paper"]["placement_mean_mm"].get(name)
        std = a["paper"]["placement_std_mm"].get(name)
        if mean and std:
            ax.errorbar([mean[0]], [mean[1]], xerr=[std[0]], yerr=[std[1]], fmt="s", color="grey", ms=5,
                        label="paper mean ± std")
        ax.set_xlim(-1.6, 1.6)
        ax.set_ylim(-1.6, 1.6)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x error [mm]")
        ax.set_ylabel("y error [mm]")
        ax.set_title(f"panel {k + 1} ({name}): vs {a['summary'][name]['error_against']}", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    ax = axes[-1]
    for k in range(len(names)):
        yaw = [r["panels"][k]["error_yaw_deg"] for r in a["runs"]
               if len(r["panels"]) > k and r["panels"][k]["error_yaw_deg"] is not None]
        ax.plot(np.arange(1, len(yaw) + 1), yaw, "o-", ms=3, label=f"panel {k + 1}")
    for s in (-1, 1):
        ax.axhline(s * goal_deg, color="red", ls=":", lw=1)
        ax.axhline(s * 0.1, color="grey", ls="--", lw=1)
    ax.set_xlabel("trial")
    ax.set_ylabel("rotation error about z [deg]")
    ax.set_title("rotation (goal ±0.05°, paper ±0.1°)", fontsize=9)
    ax.legend(fontsize=7)
    fig.suptitle("Placement error against ground truth (cf. seed fig. 11)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_force(a: dict[str, Any], path: Path) -> None:
    tr = a["traces"]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    g = a["goals"]
    ax.axhspan(g["force_n"] * (1 - g["force_band"]), g["force_n"] * (1 + g["force_band"]), color="green", alpha=0.12,
               label="200 N ± 5 %")
    ax.axhline(g["peak_force_n"], color="red", ls=":", lw=1, label="peak limit 250 N")
    for k, (name, t) in enumerate(tr.items()):
        if "place" in t:
            ax.plot(t["place"]["t"], t["place"]["force_n"], lw=1.2, label=f"panel {k + 1} ({name})")
    ax.set_xlabel("time in the place step [s]")
    ax.set_ylabel("true contact force [N]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("Placement force with compliance, round 1 (cf. seed fig. 8b, 9)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_pbvs(a: dict[str, Any], path: Path) -> None:
    tr = a["traces"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.4))
    for k, t in enumerate(tr.values()):
        if "place" not in t or not t["place"]["pbvs_t"]:
            continue
        p = t["place"]
        ax1.plot(p["pbvs_t"], p["pbvs_xy_mm"][0], lw=1, label=f"panel {k + 1} x")
        ax1.plot(p["pbvs_t"], p["pbvs_xy_mm"][1], lw=1, ls="--", label=f"panel {k + 1} y")
        ax2.plot(p["pbvs_t"], p["pbvs_rz_deg"], lw=1, label=f"panel {k + 1}")
    ax1.set_ylabel("PBVS error [mm]")
    ax2.set_ylabel("PBVS error about z [deg]")
    for ax in (ax1, ax2):
        ax.set_xlabel("time in the place step [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("PBVS convergence as the gripper camera measures it, round 1 (cf. seed fig. 9, 10)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_vibration(a: dict[str, Any], path: Path) -> None:
    tr = a["traces"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6))
    for k, (name, t) in enumerate(tr.items()):
        if "transport" not in t:
            continue
        v = t["transport"]
        tt, u = np.asarray(v["t"]), np.asarray(v["vibration_mm"])
        ax1.plot(tt, u, lw=1, label=f"panel {k + 1} ({name})")
        ax1.axvline(v["path_end_s"], color=f"C{k}", ls=":", lw=1)
        during = u[tt <= v["path_end_s"]]
        if len(during) > 64:
            dt = float(np.median(np.diff(tt)))
            spectrum = np.abs(np.fft.rfft(during - during.mean()))
            f = np.fft.rfftfreq(len(during), dt)
            ax2.plot(f, spectrum / spectrum.max(), lw=1, label=f"panel {k + 1}")
    lim = a["goals"]["vibration_mm"]
    ax1.axhspan(-lim, lim, color="green", alpha=0.12, label=f"±{lim} mm")
    ax1.set_xlabel("time from the transport's start [s] (dotted: the path ends)")
    ax1.set_ylabel("edge deflection [mm]")
    ax1.legend(fontsize=7)
    ax1.grid(alpha=0.3)
    ax2.axvline(2.23, color="grey", ls="--", lw=1, label="2.23 Hz")
    ax2.set_xlim(0, 8)
    ax2.set_xlabel("frequency [Hz]")
    ax2.set_ylabel("normalised amplitude")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3)
    fig.suptitle("Held panel's edge deflection during transport, round 1 (cf. seed fig. 12)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(a: dict[str, Any], faults: dict[str, Any] | None, plots: dict[str, str]) -> str:
    g, s, paper = a["goals"], a["summary"], a["paper"]
    names = list(s)
    lines = [
        "# Results: seed §6 on the simulated cell",
        "",
        "Generated by `make results` (`bench/assembly.py` writes `docs/bench/assembly.json`, `bench/faults.py` writes",
        "`docs/bench/faults.json`, `bench/results.py` writes this page and `docs/results/*.png`); do not edit by hand.",
        "",
        f"**How.** {a['rounds']} rounds of the two-panel job on the lock-step simulator, "
        "each a fresh cell with its own",
        f"simulator seed (seeds {a['first_seed']}–{a['first_seed'] + a['rounds'] - 1}): new panel poses in the "
        "pick-up nest (±5 cm, ±5°), new true nest poses (≤ 2 mm, ≤ 0.1° off nominal) and new camera "
        "calibration errors. The first panel",
        "(tip) is placed against assembly nest A's reference board, the second (mid) against the first panel's "
        "3x8 board.",
        "Every figure is against ground truth (`sim/truth`, the simulator's motion-capture stand-in), in robot time.",
        f"Timing is over {len(_timing(a))} rounds ({', '.join(str(i + 1) for i in _timing(a))}; seed §6.4: five), "
        f"placement over all {a['rounds']} (seed §6.3.2: seven). {a['completed']} of {a['rounds']} rounds completed; "
        f"bench wall time {a['wall_s'] / 60:.0f} min. {a.get('timing_note', '')}",
        "",
        "## Against the paper and the goals",
        "",
        "| figure | panel | this cell | paper | goal | met |",
        "|---|---|---|---|---|---|",
    ]
    for k, n in enumerate(names):
        x = s[n]
        p = paper["cycle_s"].get(n)
        lines.append(f"| cycle per panel [s] | {k + 1} ({n}) | {_fmt(x['cycle_s'])} (max {x['cycle_max_s']}) | "
                     f"{p[0]:.1f} ± {p[1]:.1f} | ≤ {g['cycle_s']:.0f} | {_met(x['cycle_goal_met'])} |")
    for k, n in enumerate(names):
        x = s[n]
        pm, ps = paper["placement_mean_mm"].get(n), paper["placement_std_mm"].get(n)
        mean, std = x["placement_mean_mm"], x["placement_std_mm"]
        ours = (f"mean ({mean[0]:+.3f}, {mean[1]:+.3f}), std ({std[0]:.3f}, {std[1]:.3f}); "
                f"max {x['placement_max_radial_mm']:.3f} mm, {x['placement_max_abs_yaw_deg']:.4f}°" if mean else "—")
        lines.append(f"| placement error [mm] ({x['error_against']}) | {k + 1} ({n}) | {ours} | "
                     f"mean ({pm[0]:+.2f}, {pm[1]:+.2f}), std ({ps[0]:.2f}, {ps[1]:.2f}) | "
                     f"every ≤ {g['placement_mm']} mm and ≤ {g['placement_deg']}° | "
                     f"{_met(x['placement_goal_met'])} ({x['placement_over_goal']} of {x['placed']} over) |")
    for k, n in enumerate(names):
        x = s[n]
        lo, hi = x["place_settled_range_n"]
        lines.append(f"| placement force [N]: settled | {k + 1} ({n}) | {_fmt(x['place_settled_force_n'])} "
                     f"(range {lo}–{hi}); peak in place and release ≤ {x['place_peak_force_max_n']} "
                     f"({x.get('placement_peaks_over_limit', 0)} of {x.get('force_trials', x['placed'])} over 250) | "
                     f"≈ 200 (fig. 8b) | 200 ± 5 %, peak ≤ {g['peak_force_n']:.0f} | "
                     f"{_met(x['force_goal_met'])} |")
    for k, n in enumerate(names):
        x = s[n]
        lines.append(f"| residual vibration at the edge [mm] | {k + 1} ({n}) | max {x['residual_vibration_max_mm']} "
                     f"(mean {_fmt(x['residual_vibration_mm'], n=3)}); during transport ≤ "
                     f"{x['transport_vibration_max_mm']} | mode 2.23 Hz, motion kept below it | "
                     f"≤ {g['vibration_mm']} | {_met(x['vibration_goal_met'])} |")
    lines += ["", f"Paper: placement {paper['placement_note']}; force {paper['force_note']}; "
              f"vibration {paper['vibration_note']}.", ""]

    lines += ["## Time per stage (robot time, mean ± std)", "",
              "| panel | pick-up | transport | placement | cycle |", "|---|---|---|---|---|"]
    for k, n in enumerate(names):
        x = s[n]
        st = x["stage_s"]
        lines.append(f"| {k + 1} ({n}) | {_fmt(st['pick-up'])} | {_fmt(st['transport'])} | {_fmt(st['placement'])} | "
                     f"{_fmt(x['cycle_s'])} |")
    lines += ["", "Stages as fig. 14: pick-up = home, localize, approach, contact, grip, lift; transport = transport,",
              "pre_place; placement = place, release, retreat. Per step:", "",
              "| step | " + " | ".join(f"panel {k + 1}" for k in range(len(names))) + " |",
              "|---|" + "---|" * len(names)]
    steps = list(s[names[0]]["step_s"])
    for step in steps:
        lines.append(f"| {step} | " + " | ".join(_fmt(s[n]["step_s"].get(step)) for n in names) + " |")
    lines += ["", "## Forces and clearance", "", "| panel | pick-up press: peak max, settled | placement peak max | "
              "smallest true clearance in transport [m] |", "|---|---|---|---|"]
    for k, n in enumerate(names):
        x = s[n]
        lines.append(f"| {k + 1} ({n}) | {x['pickup_peak_force_max_n']} N, {_fmt(x['pickup_settled_force_n'])} N | "
                     f"{x['place_peak_force_max_n']} N | {x['transport_min_clearance_m']} |")
    lines += ["", "Peak force by step, every round (the largest true contact force while the step ran) is in the JSON",
              "(`runs[].panels[].peak_force_by_step_n`).", ""]

    lines += ["## Plots", ""]
    for title, rel in plots.items():
        lines += [f"### {title}", "", f"![{title}]({rel})", ""]

    if faults:
        lines += ["## Fault campaign", "",
                  f"From `docs/bench/faults.json` (`bench/faults.py`, {faults.get('rounds', '?')} rounds, "
                  f"{faults.get('jobs', '?')} jobs, {faults.get('jobs_completed', '?')} completed). Each fault at a "
                  "seeded moment of a job on the lock-step cell; limits are checked against ground truth.", ""]
        cols = ["injected", "ended_held", "ended_faulted", "rode_out", "completed_after_recovery", "records_lost",
                "limit_violations"]
        rows = faults.get("by_fault") or {}
        lines += ["| fault | " + " | ".join(c.replace("_", " ") for c in cols)
                  + " | recovery [s] mean / max | reasons |",
                  "|---|" + "---|" * (len(cols) + 2)]
        for kind, v in rows.items():
            rec = v.get("recovery_s") or {}
            rec_text = f"{rec.get('mean', '—')} / {rec.get('max', '—')}" if rec else "—"
            reasons = "; ".join(f"{r} ({n})" for r, n in (v.get("reasons") or {}).items())
            lines.append(f"| {kind} | " + " | ".join(str(v.get(c, "")) for c in cols) + f" | {rec_text} | {reasons} |")
        for key in ("errors", "problems", "baseline_violations"):
            if faults.get(key):
                lines += ["", f"{key.replace('_', ' ').capitalize()}:", *[f"- {e}" for e in faults[key]]]
        lines.append("")
    return "\n".join(lines) + "\n"


def main_with(bench: Path, out: Path) -> list[str]:
    """Write ``out`` and its plots (beside it, in ``results/``) from the JSON in ``bench``; the plots' paths."""
    a = json.loads((bench / "assembly.json").read_text())
    faults_path = bench / "faults.json"
    faults = json.loads(faults_path.read_text()) if faults_path.exists() else None
    plot_dir = out.parent / "results"
    plot_dir.mkdir(parents=True, exist_ok=True)
    plots = {"Time per stage (fig. 14)": ("fig14_timing.png", plot_timing),
             "Placement error (fig. 11)": ("fig11_placement.png", plot_placement),
             "Placement force (fig. 8)": ("fig8_force.png", plot_force),
             "PBVS convergence (fig. 9, 10)": ("fig9_pbvs.png", plot_pbvs),
             "Panel vibration (fig. 12)": ("fig12_vibration.png", plot_vibration)}
    rel = {}
    for title, (name, draw) in plots.items():
        draw(a, plot_dir / name)
        rel[title] = f"{plot_dir.name}/{name}"
    out.write_text(markdown(a, faults, rel))
    return sorted(rel.values())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", type=Path, default=ROOT / "docs" / "bench")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md")
    args = ap.parse_args()
    print(json.dumps({"results": str(args.out), "plots": main_with(args.bench, args.out)}))


if __name__ == "__main__":
    main()
