#!/usr/bin/env python3
"""Run-time transitions between every ordered pair of the six Table I gaits
at a common speed (issue 14), and a 6x6 figure of the outcomes.

    python scripts/gait_transitions.py [--gaits walk trot ...] [--speed 0.5]
        [--switch 4 | --switches 4 4.08 ...] [--duration 8]
        [--controller next|gait] [--out DIR] [--overrides YAML]
        [--pairs A:B ...] [--gait-switch immediate|phase] [--workers N]
        [--reuse [--rejudge]] [--compare BASELINE_DIR] [--quick]

Each pair (A, B) is the default scenario in gait A at ``--speed`` with one
command, ``{time_s: SWITCH, gait: B}`` (the CPG blends the networks,
leg offsets and patterns over ``cpg.gait_transition_s`` and takes in the
new gait's neuron-gain signs). ``--controller next`` (default) runs
every pair with models/presets/next.yaml's controller, the one the pace,
bound, jump and pronk are designed with (``GaitMotion.controller``), so
that both gaits of a pair run with the controller they work with (the walk
and the trot also walk with it); ``gait`` keeps the starting gait's own
defaults. ``--gait-switch`` sets ``cpg.gait_switch`` (default: the
config's): phase takes the command in at a moment of the legs' phases
(within one old-gait period of it); the times below still count from the
command. Runs are one after the other in this process, or with
``--workers N`` on N local processes (the sweeps' pool: a run that
crashes fails alone; the workers' output goes to DIR/workers.log).

Judged per pair by the library's gait-change criteria (``criteria.
gait_change_*``, cpg_drake/simulation/metrics.py, which every run with a
gait command is judged by): no fall; the joint commands continuous (the
largest step |Δq - q̇ Δt| between 2 ms log samples from the switch to
1.5 s after it under twice the largest one of the steady gaits, in the
second before the switch and the run's last second); and the transition
time: from the switch until the forward speed (over one second) is within
25% of the command and stays there to the end of the run (None: not
recovered). A pair succeeds with no fall, continuous commands and the
speed recovered within 2 s.

One switch time is one sample of the old gait's phase at the command, and
a pair's outcome can turn on it; ``--switches`` runs every pair at each of
several times (e.g. ``4 4.08 4.16 4.24 4.32``, spread over the flight
gaits' whole cycle and half the walk's) and counts the successes per pair.

``--compare BASELINE_DIR`` matches the runs with another output of this
script (same pair and switch time) and lists those whose outcome
flipped, with the exact two-sided sign test's p over them
(``cpg_drake.studies.validate.SignTest``), in DIR/compare.json.

Writes DIR/<A>_to_<B>/ (each run's outputs; DIR/<A>_to_<B>_at_<T>/ with
``--switches``), DIR/transitions.json and DIR/transitions.png (the
matrix: green succeeded, orange no fall but not recovered in 2 s or a
command jump, red fell; the number is the transition time in s, or the
time of the fall after the switch; with ``--switches`` each cell is the
successes out of the runs, coloured by their share, and the summary line
gives the 95% Wilson interval of the whole matrix's share).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.resources import LoadPreset
from cpg_drake.simulation.fields import MergeInto
from cpg_drake.simulation.metrics import (GaitChangeMetrics,
                                          GaitChangeStepLimit)
from cpg_drake.simulation.scenarios import LoadScenario
from cpg_drake.studies.validate import SignTest, WilsonInterval

LOG_PERIOD_S = 0.002


def Text(a, b, speed, switch, duration, controller,
         gait_switch=None, overrides=None) -> str:
    data = {}
    if controller == "next":
        data.update(LoadPreset("next"))
    cpg = {"gait": a, "gait_controller": controller == "gait"}
    if gait_switch is not None:
        cpg["gait_switch"] = gait_switch
    MergeInto(data, {"cpg": cpg})
    data.update({"speed_mps": speed, "duration_s": duration,
                 "commands": [{"time_s": switch, "gait": b}],
                 "output": {"log_period_s": LOG_PERIOD_S},
                 "criteria": {"min_progress_ratio": 0.0}})
    if overrides:
        MergeInto(data, overrides)
    return yaml.safe_dump(data, default_flow_style=True)


def Judge(logs, metrics, scenario) -> dict:
    """The pair's outcome from its run's logs, by the library's gait-change
    criteria (``criteria.gait_change_*``, ``GaitChangeMetrics``)."""
    c = scenario.criteria
    change = GaitChangeMetrics(scenario, logs)[0]
    switch = change["time_s"]
    steady = change["steady_step"] or 0.0
    jump = change["command_step"] or 0.0
    continuous = bool(jump < GaitChangeStepLimit(c, steady))
    recovered = None if metrics["fell"] else change["speed_recovery_s"]
    fell_after = (float(metrics["sim_time_s"]) - switch
                  if metrics["fell"] else None)
    return {"fell": bool(metrics["fell"]), "fell_after_switch_s": fell_after,
            "failure_reason": metrics["failure_reason"],
            "continuous": continuous, "command_step_after": jump,
            "taken_in_after_s": change["taken_in_after_s"],
            "command_step_steady": steady, "transition_time_s": recovered,
            "success": bool(not metrics["fell"] and continuous and
                            recovered is not None and
                            recovered <= c.gait_change_recovery_s)}


def RunDir(a, b, switch, args) -> Path:
    return args.out / (f"{a}_to_{b}" if len(args.switches) == 1
                       else f"{a}_to_{b}_at_{switch:g}")


def KeptRow(a, b, switch, args):
    """The pair's row already in --out (with --reuse; judged again with
    --rejudge), or None."""
    run_dir = RunDir(a, b, switch, args)
    path = run_dir / "pair.json"
    if not (args.reuse and path.exists()):
        return None
    row = json.loads(path.read_text())
    if args.rejudge and (run_dir / "logs.npz").exists():
        logs = dict(np.load(run_dir / "logs.npz"))
        m = json.loads((run_dir / "metrics.json").read_text())
        scenario = LoadScenario(
            scenario_text=(run_dir / "scenario.yaml").read_text())
        row.update(Judge(logs, m, scenario))
        row.pop("command_step_before", None)
        path.write_text(json.dumps(row, indent=1))
    return row


def PairRow(a, b, switch, args, logs, metrics) -> dict:
    """Judges one run (``logs`` None: it has none) and writes its
    pair.json."""
    row = {"from": a, "to": b, "speed_mps": args.speed,
           "switch_s": switch, "controller": args.controller,
           "gait_switch": args.gait_switch, "overrides": args.overrides}
    if logs is None:
        row.update({"fell": bool(metrics.get("fell", False)),
                    "success": False,
                    "failure_reason": metrics.get("failure_reason")})
    else:
        row.update(Judge(logs, metrics, LoadScenario(scenario_text=Text(
            a, b, args.speed, switch, args.duration, args.controller,
            args.gait_switch, args.overrides))))
    row["distance_m"] = metrics.get("distance_m")
    run_dir = RunDir(a, b, switch, args)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "pair.json").write_text(json.dumps(row, indent=1))
    return row


def RunPairs(jobs, args):
    """Runs the (a, b, switch) jobs, one after the other in this process
    or with ``args.workers`` > 1 on that many local processes (the sweeps'
    backends, ``cpg_drake.studies.sweep.backends``); yields each job and
    its row as its run finishes. A run writes its outputs as
    ``RunScenario`` does, and is judged from its logs.npz."""
    from cpg_drake.studies.sweep.backends import (InProcessOutcomes,
                                                  LocalOutcomes)
    from cpg_drake.studies.sweep.runner import RunScenarioYaml
    tasks = [{"run_id": str(RunDir(a, b, t, args).name),
              "run_fn": RunScenarioYaml,
              "scenario_yaml": Text(a, b, args.speed, t, args.duration,
                                    args.controller, args.gait_switch,
                                    args.overrides),
              "run_dir": str(RunDir(a, b, t, args)), "name": f"{a} to {b}",
              "job": (a, b, t)} for a, b, t in jobs]
    outcomes = (LocalOutcomes(tasks, args.workers,
                              log_path=args.out / "workers.log")
                if args.workers > 1 else InProcessOutcomes(tasks))
    for task, outcome in outcomes:
        a, b, t = task["job"]
        run_dir = Path(task["run_dir"])
        metrics = outcome.get("metrics") or {
            "fell": False, "failure_reason": outcome.get("error")}
        logs = (dict(np.load(run_dir / "logs.npz"))
                if outcome.get("metrics") and (run_dir / "logs.npz").exists()
                else None)
        yield (a, b, t), PairRow(a, b, t, args, logs, metrics)


def ComparePairs(rows, baseline_rows) -> dict:
    """The runs of ``rows`` whose outcome flipped against ``baseline_rows``
    (another output's transitions.json), matched by (from, to, switch
    time): counts, the flipped runs and the sign test's p
    (``cpg_drake.studies.validate.SignTest``)."""
    def Key(r):
        return (r["from"], r["to"], round(float(r["switch_s"]), 6))
    old = {Key(r): r for r in baseline_rows}
    gained, lost, same, unmatched = [], [], 0, 0
    for r in rows:
        b = old.get(Key(r))
        if b is None:
            unmatched += 1
        elif bool(r["success"]) == bool(b["success"]):
            same += 1
        else:
            (gained if r["success"] else lost).append(
                {"from": r["from"], "to": r["to"], "switch_s": r["switch_s"],
                 "reason": r.get("failure_reason") if not r["success"]
                 else b.get("failure_reason")})
    return {"matched": same + len(gained) + len(lost), "unchanged": same,
            "gained": gained, "lost": lost, "unmatched": unmatched,
            "sign_test_p": SignTest(len(gained), len(lost))}


def Cells(rows) -> dict:
    """(from, to) -> that pair's rows."""
    cells = {}
    for r in rows:
        cells.setdefault((r["from"], r["to"]), []).append(r)
    return cells


def Plot(rows, gaits, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(gaits)
    color = np.ones((n, n, 3))
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    cells = Cells(rows)
    several = any(len(c) > 1 for c in cells.values())
    for (a, b), runs in cells.items() if several else ():
        i, j = gaits.index(a), gaits.index(b)
        ok = [r for r in runs if r["success"]]
        share = len(ok) / len(runs)
        green, orange = np.array((0.55, 0.85, 0.55)), np.array((1, 0.8, 0.45))
        color[i, j] = green if share == 1 else (
            (0.95, 0.5, 0.5) if not ok else orange + share * (green - orange))
        falls = sum(r["fell"] for r in runs)
        label = f"{len(ok)}/{len(runs)}" + (
            f"\n{np.mean([r['transition_time_s'] for r in ok]):.2f} s"
            if ok else "") + (f"\n{falls} fell" if falls else "")
        ax.text(j, i, label, ha="center", va="center", fontsize=8)
    for r in rows if not several else ():
        i, j = gaits.index(r["from"]), gaits.index(r["to"])
        if r["success"]:
            c, label = (0.55, 0.85, 0.55), f"{r['transition_time_s']:.2f}"
        elif r["fell"]:
            c = (0.95, 0.5, 0.5)
            label = (f"fell\n+{r['fell_after_switch_s']:.1f}"
                     if r.get("fell_after_switch_s") is not None else "fell")
        else:
            c = (1.0, 0.8, 0.45)
            tt = r.get("transition_time_s")
            label = ("no rec." if tt is None else f"{tt:.2f}") + \
                ("" if r.get("continuous", True) else "\njump")
        color[i, j] = c
        ax.text(j, i, label, ha="center", va="center", fontsize=8)
    for k in range(n):
        color[k, k] = (0.85, 0.85, 0.85)
    ax.imshow(color)
    ax.set_xticks(range(n), gaits)
    ax.set_yticks(range(n), gaits)
    ax.set_xlabel(
        "to\n(successes of the switch times, the mean time of the "
        "successes;\ngreen: all, red: none; a success: speed back within "
        "25% in 2 s)" if several else
        "to\n(green: speed back within 25% in 2 s, the number its "
        "time in s; orange: later,\nnot recovered or a command "
        "jump; red: fell, time after the switch)", fontsize=8)
    ax.set_ylabel("from")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gaits", nargs="+", default=list(GAITS),
                   choices=list(GAITS),
                   help="the gaits whose ordered pairs are run (default: all "
                        "six)")
    p.add_argument("--speed", type=float, default=0.5,
                   help="commanded speed, m/s (default 0.5)")
    p.add_argument("--switch", type=float, default=4.0,
                   help="time of the gait command, s (default 4)")
    p.add_argument("--switches", type=float, nargs="+", default=None,
                   metavar="T", help="run every pair at each of these "
                   "switch times, s (instead of --switch)")
    p.add_argument("--duration", type=float, default=8.0,
                   help="simulated time per pair, s (default 8)")
    p.add_argument("--controller", choices=("next", "gait"), default="next",
                   help="next: models/presets/next.yaml for every pair; "
                        "gait: each gait's own design settings (default "
                        "next)")
    p.add_argument("--gait-switch", choices=("immediate", "phase"),
                   default=None,
                   help="cpg.gait_switch for every pair (default: the "
                        "config's default)")
    p.add_argument("--overrides", type=yaml.safe_load, default=None,
                   help="YAML merged into every pair's scenario last, e.g. "
                        "\"{speed_control: {max_slowdown_mps: 0.1}}\"")
    p.add_argument("--pairs", nargs="+", default=None, metavar="A:B",
                   help="run only these ordered pairs (e.g. walk:bound)")
    p.add_argument("--out", type=Path, default=Path("gait_transitions"),
                   help="output directory (default gait_transitions)")
    p.add_argument("--workers", type=int, default=1,
                   help="local worker processes (default 1: one run after "
                        "the other in this process)")
    p.add_argument("--reuse", action="store_true",
                   help="keep pairs whose pair.json is already in --out")
    p.add_argument("--rejudge", action="store_true",
                   help="with --reuse, judge the kept runs again from their "
                        "logs.npz")
    p.add_argument("--compare", type=Path, default=None,
                   metavar="BASELINE_DIR",
                   help="another output directory of this script: list the "
                        "runs (same pair and switch time) whose outcome "
                        "flipped, with the sign test's p, and write "
                        "DIR/compare.json (default: none)")
    p.add_argument("--quick", action="store_true",
                   help="one pair (the first two gaits), switch at 0.5 s, "
                        "1 s")
    args = p.parse_args(argv)
    gaits = list(args.gaits)
    pairs = [(a, b) for a in gaits for b in gaits if a != b]
    if args.pairs:
        wanted = [tuple(w.split(":")) for w in args.pairs]
        unknown = [w for w in wanted if w not in pairs]
        if unknown:
            p.error(f"--pairs: not an ordered pair of two --gaits: {unknown}")
        pairs = wanted
    if args.overrides is not None and not isinstance(args.overrides, dict):
        p.error("--overrides must be a YAML mapping")
    args.switches = list(args.switches or [args.switch])
    if args.quick:
        pairs = pairs[:1]
        args.switches, args.duration = [0.5], 1.0
    if args.workers < 1:
        p.error("--workers must be >= 1")
    if not all(0 < t < args.duration for t in args.switches) or \
            len(set(args.switches)) != len(args.switches):
        p.error("--switch/--switches: distinct times inside (0, --duration)")
    baseline = None
    if args.compare is not None:
        path = args.compare / "transitions.json"
        if not path.is_file():
            p.error(f"--compare: no {path} (an output directory of this "
                    f"script)")
        baseline = json.loads(path.read_text())
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(a, b, t) for a, b in pairs for t in args.switches]
    several = len(args.switches) > 1

    def Report(job, row):
        a, b, switch = job
        at = f" at {switch:g} s" if several else ""
        print(f"{a:5s} -> {b:5s}{at}: "
              f"{'ok  ' if row['success'] else 'FAIL'} "
              f"fell {row['fell']}, continuous {row.get('continuous')}, "
              f"transition {row.get('transition_time_s')} s, "
              f"{row.get('failure_reason') or ''}", flush=True)

    done = {job: KeptRow(*job, args) for job in jobs}
    for job in jobs:
        if done[job] is not None:
            Report(job, done[job])
    todo = [job for job in jobs if done[job] is None]
    if todo:
        # Bad input (an unknown field in --overrides) is named here, not
        # recorded as a failed run per pair.
        from cpg_drake.simulation.scenarios import LoadScenario
        LoadScenario(scenario_text=Text(
            todo[0][0], todo[0][1], args.speed, todo[0][2], args.duration,
            args.controller, args.gait_switch, args.overrides))
    for job, row in RunPairs(todo, args):     # as each run finishes
        done[job] = row
        Report(job, row)
    rows = [done[job] for job in jobs]
    (args.out / "transitions.json").write_text(json.dumps(rows, indent=1))
    ok = sum(r["success"] for r in rows)
    lo, hi = WilsonInterval(ok, len(rows))
    pairs_ok = sum(all(r["success"] for r in c)
                   for c in Cells(rows).values())
    at = (f"switch at {args.switches[0]:g} s" if len(args.switches) == 1
          else f"{len(args.switches)} switch times")
    Plot(rows, gaits, args.out / "transitions.png",
         f"gait transitions at {args.speed} m/s, {at} "
         f"({args.controller} controller"
         + (f", {args.gait_switch} switch" if args.gait_switch else "")
         + f"): {ok}/{len(rows)} succeeded")
    print(f"{ok}/{len(rows)} succeeded (95% interval {100 * lo:.0f}-"
          f"{100 * hi:.0f}%; {pairs_ok}/{len(Cells(rows))} pairs every "
          f"time); wrote {args.out / 'transitions.json'} and "
          f"{args.out / 'transitions.png'}")
    if baseline is not None:
        compare = ComparePairs(rows, baseline)
        compare["baseline"] = str(args.compare)
        (args.out / "compare.json").write_text(json.dumps(compare, indent=1))
        for kind in ("gained", "lost"):
            for f in compare[kind]:
                print(f"  {kind}: {f['from']} -> {f['to']} at "
                      f"{f['switch_s']:g} s ({f['reason']})")
        print(f"against {args.compare}: {compare['matched']} runs matched, "
              f"{len(compare['gained'])} gained, {len(compare['lost'])} "
              f"lost (sign test p = {compare['sign_test_p']:.3g}), "
              f"{compare['unmatched']} not in the baseline; wrote "
              f"{args.out / 'compare.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
