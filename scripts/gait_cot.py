#!/usr/bin/env python3
"""Runs every gait over its speed range on flat ground and plots the cost of
transport against speed (issue 14), with each run's progress, fall, flight
fraction and peak vertical foot force.

    python scripts/gait_cot.py [--gaits walk trot ...] [--points 3]
        [--speeds V ...] [--duration 10] [--out DIR] [--reuse] [--quick]

Each run is the default scenario with ``{cpg: {gait: G}, speed_mps: V,
duration_s: D}`` (what a user sets), at ``--points`` speeds spread over the
gait's ``GaitMotion.speed_range`` (the low end, the middle and the top for
3). Runs are one after the other in this process (one simulation at a
time). ``--reuse`` keeps a run whose metrics.json is already in DIR (so an
interrupted sweep resumes). ``--quick`` is one gait at one speed for 1 s
(a check that the script works).

Writes DIR/<gait>_<speed>/ (the run's outputs), DIR/gait_cot.json (one row
per run) and DIR/gait_cot.png: the mechanical (net) and the positive-work
cost of transport against the speed achieved, one line per gait, a run
that fell or covered less than 85% of the commanded distance drawn as an
open marker. A cost of transport is only defined for a run that got more
than 0.5 m over the measuring window (``energy.CostOfTransport``).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.robot.klibrary import GAIT_MOTIONS

KEYS = ("success", "fell", "failure_reason", "sim_time_s",
        "commanded_speed_mps", "commanded_distance_m", "distance_m",
        "mean_speed_mps", "progress_ratio", "lateral_drift_m",
        "max_abs_roll_deg", "max_abs_pitch_deg", "flight_fraction",
        "peak_foot_force_N", "mean_feet_loaded", "energy_distance_m",
        "energy_window_s", "cot_mechanical", "cot_positive_work")


def Speeds(gait: str, points: int) -> list:
    lo, hi = GAIT_MOTIONS[gait].speed_range
    if points == 1:
        return [round(0.5 * (lo + hi), 3)]
    return [round(float(v), 3) for v in np.linspace(lo, hi, points)]


def RunOne(gait: str, speed: float, duration: float, out: Path,
           reuse: bool) -> dict:
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    run_dir = out / f"{gait}_{speed:.2f}"
    path = run_dir / "metrics.json"
    if reuse and path.exists():
        m = json.loads(path.read_text())
        if abs(m.get("sim_time_s", 0) - duration) < 1e-6 or m.get("fell"):
            return m
    text = (f"{{cpg: {{gait: {gait}}}, speed_mps: {speed}, "
            f"duration_s: {duration}}}")
    s = LoadScenario(scenario_text=text)
    return RunScenario(s, run_dir, f"{gait} {speed:.2f} m/s").metrics


def Row(gait, speed, m) -> dict:
    row = {"gait": gait, "speed_mps": speed}
    row.update({k: m.get(k) for k in KEYS})
    if row["progress_ratio"] is None and m.get("commanded_distance_m"):
        row["progress_ratio"] = m["distance_m"] / m["commanded_distance_m"]
    return row


def Plot(rows, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for key, ax, title in (("cot_mechanical", axes[0],
                            "mechanical (net) cost of transport"),
                           ("cot_positive_work", axes[1],
                            "positive-work cost of transport")):
        for i, gait in enumerate(GAITS):
            mine = [r for r in rows if r["gait"] == gait and
                    r[key] is not None]
            if not mine:
                continue
            color = f"C{i}"
            v = [r["mean_speed_mps"] for r in mine]
            c = [r[key] for r in mine]
            ax.plot(v, c, "-", color=color, label=gait)
            good = [not r["fell"] and (r["progress_ratio"] or 0) >= 0.85
                    for r in mine]
            ax.scatter([x for x, g in zip(v, good) if g],
                       [y for y, g in zip(c, good) if g], color=color)
            ax.scatter([x for x, g in zip(v, good) if not g],
                       [y for y, g in zip(c, good) if not g],
                       facecolors="none", edgecolors=color)
        ax.set_title(title)
        ax.set_xlabel("mean speed achieved (m/s)")
        ax.set_ylabel("W / (m g d)")
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.suptitle("Cost of transport per gait on flat ground (open marker: "
                 "fell or < 85% of the commanded distance)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gaits", nargs="+", default=list(GAITS),
                   choices=list(GAITS),
                   help="the gaits to run (default: all six)")
    p.add_argument("--points", type=int, default=3,
                   help="speeds per gait over its range (default 3)")
    p.add_argument("--speeds", type=float, nargs="+",
                   help="these speeds (m/s) for every gait instead of "
                        "--points over each gait's range")
    p.add_argument("--duration", type=float, default=10.0,
                   help="simulated time per run, s (default 10)")
    p.add_argument("--out", type=Path, default=Path("gait_cot"),
                   help="output directory (default gait_cot)")
    p.add_argument("--reuse", action="store_true",
                   help="keep runs whose metrics.json is already in --out")
    p.add_argument("--quick", action="store_true",
                   help="one gait, one speed, 1 s")
    args = p.parse_args(argv)
    if args.points < 1 or not args.duration > 0:
        p.error("--points must be >= 1 and --duration > 0")
    plan = [(g, v) for g in args.gaits
            for v in (args.speeds or Speeds(g, args.points))]
    if args.quick:
        plan = [(args.gaits[0], Speeds(args.gaits[0], 1)[0])]
        args.duration = 1.0
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for gait, speed in plan:
        m = RunOne(gait, speed, args.duration, args.out, args.reuse)
        row = Row(gait, speed, m)
        rows.append(row)
        cot = row["cot_mechanical"]
        pos = row["cot_positive_work"]
        print(f"{gait:6s} {speed:4.2f} m/s: {row['mean_speed_mps'] or 0:5.2f}"
              f" m/s, progress {row['progress_ratio'] or 0:4.2f}, "
              f"{'FELL' if row['fell'] else 'up'}, flight "
              f"{row['flight_fraction'] or 0:.2f}, peak fz "
              f"{row['peak_foot_force_N'] or 0:.0f} N, CoT "
              + ("-" if cot is None else f"{cot:.2f} / {pos:.2f}"),
              flush=True)
    (args.out / "gait_cot.json").write_text(json.dumps(rows, indent=1))
    Plot(rows, args.out / "gait_cot.png")
    print(f"wrote {args.out / 'gait_cot.json'} and "
          f"{args.out / 'gait_cot.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
