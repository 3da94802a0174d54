#!/usr/bin/env python3
"""Regenerates the pictures of the README and docs/ (docs/images/).

    python scripts/make_figures.py [--only NAME ...] [--out docs/images]
        [--runs out/figures]

Figures (``--only`` picks some; default all):

* ``architecture``: the walking diagram by the paper's parts
  (``cpg_drake.viz.system_graph``; needs Graphviz's ``dot``).
* ``perturb``: Fig. 3, the CPG under the §II-C perturbations
  (``cpg-drake perturb``).
* ``trials``: the paper's three trials (Figs. 7-9): each is run with
  ``RunScenario`` into ``--runs``/<trial>, its RPY figure copied to
  ``rpy_<trial>.png`` and an offscreen frame rendered
  (``frame_<trial>.png``).
* ``gaits``: one RPY figure per gait of Table I on flat ground
  (``rpy_<gait>_flat.png``).

Every figure is written atomically; the script prints each file.
"""

import argparse
import shutil
import sys
from pathlib import Path

TRIALS = ("slope_12deg", "push_2000N", "rock_bars")
# When to take each trial's frame: mid-climb, just after the push, among
# the bars.
FRAME_TIMES = {"slope_12deg": 22.0, "push_2000N": 4.35, "rock_bars": 7.0}
FIGURES = ("architecture", "perturb", "trials", "gaits")


def Architecture(out: Path) -> list:
    from cpg_drake.simulation.diagram import MakeQuadrupedDiagram
    from cpg_drake.simulation.scenarios import LoadScenario
    from cpg_drake.viz.system_graph import ArchitectureDot, RenderDot
    built = MakeQuadrupedDiagram(LoadScenario(None, "push_2000N"))
    path = out / "architecture.png"
    RenderDot(ArchitectureDot(built.diagram), path)
    return [path]


def Perturb(out: Path, runs: Path) -> list:
    from cpg_drake.cli import main
    main(["perturb", "--out", str(runs / "perturb")])
    path = out / "perturb.png"
    shutil.copyfile(runs / "perturb" / "perturb.png", path)
    return [path]


def _RunAndFrame(name, scenario, runs, out, frame_time=None):
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.viz.video import SaveFrame
    result = RunScenario(scenario, runs / name, name)
    written = []
    rpy = out / f"rpy_{name}.png"
    shutil.copyfile(runs / name / "rpy.png", rpy)
    written.append(rpy)
    if frame_time is not None and result.logs is not None:
        frame = out / f"frame_{name}.png"
        SaveFrame(scenario, result.logs, frame_time, frame)
        written.append(frame)
    status = "success" if result.metrics["success"] else \
        f"FAILED ({result.metrics['failure_reason']})"
    print(f"  {name}: {status}")
    return written


def Trials(out: Path, runs: Path) -> list:
    from cpg_drake.simulation.scenarios import LoadScenario
    written = []
    for trial in TRIALS:
        written += _RunAndFrame(trial, LoadScenario(None, trial), runs, out,
                                FRAME_TIMES[trial])
    return written


def Gaits(out: Path, runs: Path) -> list:
    from cpg_drake.cpg.gaits import GAITS
    from cpg_drake.simulation.scenarios import LoadScenario, ScenarioNames
    written = []
    names = ScenarioNames()
    for gait in GAITS:
        name = f"{gait}_flat" if f"{gait}_flat" in names else f"flat_{gait}"
        if name not in names:
            continue
        written += _RunAndFrame(name, LoadScenario(None, name), runs, out)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", choices=FIGURES,
                        help="the figures to make (default: all)")
    parser.add_argument("--out", default="docs/images",
                        help="where the pictures go (default docs/images)")
    parser.add_argument("--runs", default="out/figures",
                        help="where the runs behind them go (default "
                             "out/figures)")
    args = parser.parse_args(argv)
    out, runs = Path(args.out), Path(args.runs)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in args.only or FIGURES:
        print(f"{name}:", flush=True)
        try:
            if name == "architecture":
                written += Architecture(out)
            elif name == "perturb":
                written += Perturb(out, runs)
            elif name == "trials":
                written += Trials(out, runs)
            elif name == "gaits":
                written += Gaits(out, runs)
        except RuntimeError as e:
            print(f"make_figures: {name}: {e}", file=sys.stderr)
            return 1
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
