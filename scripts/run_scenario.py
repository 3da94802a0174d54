#!/usr/bin/env python3
"""Runs a named scenario with overrides from the command line and prints
its metrics.

    python scripts/run_scenario.py [--scenario push_2000N]
        [--scenario-text '{speed_mps: 0.8}'] [--set FIELD=VALUE ...]
        [--duration 2.0] [--no-criteria] [--out DIR] [--json FILE]

Examples:

    # The paper's push trial without the body balance reflex:
    python scripts/run_scenario.py --scenario push_2000N \\
        --set reflexes.body_balance.enabled=false
    # Two seconds of the rock bars, judged only on not falling:
    python scripts/run_scenario.py --scenario rock_bars --duration 2 \\
        --no-criteria --set initial.x_m=0.6

Overrides are applied in order: the named scenario, then
``--scenario-text`` (YAML, as for ``cpg-drake run``), then each ``--set``
(a field path like ``cpg.gait`` or ``pushes[0].force_N`` and a YAML value),
then ``--duration``. ``--no-criteria`` drops the scenario's progress
and drift criteria, which judge a whole trial, so a short run succeeds when
it finishes without a fall (a push is still judged on the roll recovery
after it, which needs ``push_recovery_time_s`` of simulation after the
push). The exit status is 0
if the run succeeded, 1 if it failed (fall, criteria, simulation error)
and 2 for bad input.
"""

import argparse
import json
import sys

import yaml

from cpg_drake.simulation.fields import SetField
from cpg_drake.simulation.metrics import CriteriaConfig
from cpg_drake.simulation.run import RunScenario
from cpg_drake.simulation.scenarios import (DumpScenario, LoadScenario,
                                            Scenario, ValidateScenario)

# The metrics printed first, in this order; the rest follow as JSON.
SUMMARY_KEYS = ("scenario", "success", "failure_reason", "sim_time_s",
                "wall_time_s", "realtime_factor", "distance_m",
                "mean_speed_mps", "lateral_drift_m", "max_abs_roll_deg",
                "max_abs_pitch_deg", "roll_recovery_time_s")


def ParseAssignment(text: str):
    """'cpg.gait=walk' -> ('cpg.gait', 'walk'); the value is read as YAML
    (so 'false', '0.8' and '[1, 2]' are a bool, a float and a list)."""
    path, sep, value = text.partition("=")
    if not sep or not path.strip():
        raise ValueError(f"--set {text!r}: expected FIELD=VALUE, e.g. "
                         f"speed_mps=0.8")
    try:
        return path.strip(), yaml.safe_load(value)
    except yaml.YAMLError as e:
        raise ValueError(f"--set {text!r}: the value is not valid YAML: "
                         f"{str(e).splitlines()[0]}") from None


def MakeScenario(name, scenario_text="{}", assignments=(), duration=None,
                 no_criteria=False):
    """The scenario ``name`` with the command line's overrides applied.

    Raises:
        ValueError: an unknown scenario or field, or an out-of-range value.
    """
    scenario = LoadScenario(None, name, scenario_text or "{}")
    if assignments:
        data = yaml.safe_load(DumpScenario(scenario))
        for text in assignments:
            path, value = ParseAssignment(text)
            SetField(data, path, value, schema=Scenario)
        scenario = LoadScenario(scenario_text=yaml.safe_dump(data))
    if duration is not None:
        scenario.duration_s = float(duration)
    if no_criteria:
        scenario.criteria = CriteriaConfig(min_progress_ratio=0.0)
    ValidateScenario(scenario)
    return scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="flat_trot",
                        help="a named scenario (cpg-drake scenarios lists "
                             "them; default flat_trot)")
    parser.add_argument("--scenario-text", default="{}",
                        help="YAML applied on top of the named scenario")
    parser.add_argument("--set", dest="assignments", action="append",
                        default=[], metavar="FIELD=VALUE",
                        help="override one field (repeatable), e.g. "
                             "reflexes.rpy.enabled=false")
    parser.add_argument("--duration", type=float,
                        help="override duration_s (seconds)")
    parser.add_argument("--no-criteria", action="store_true",
                        help="drop the progress and drift criteria (judge "
                             "a short run on not falling)")
    parser.add_argument("--out", help="write metrics.json, logs.npz and "
                                      "rpy.png to this directory")
    parser.add_argument("--json", metavar="FILE",
                        help="also write the metrics to this JSON file")
    args = parser.parse_args(argv)
    try:
        scenario = MakeScenario(args.scenario, args.scenario_text,
                                args.assignments, args.duration,
                                args.no_criteria)
    except ValueError as e:
        print(f"run_scenario: error: {e}", file=sys.stderr)
        return 2
    print(f"running {args.scenario}: {scenario.description} "
          f"({scenario.duration_s:g} s simulated)", flush=True)
    result = RunScenario(scenario, args.out, args.scenario)
    metrics = result.metrics
    width = max(len(k) for k in SUMMARY_KEYS)
    for key in SUMMARY_KEYS:
        if key in metrics:
            value = metrics[key]
            if isinstance(value, float):
                value = f"{value:.3f}"
            print(f"  {key:{width}s}  {value}")
    rest = {k: v for k, v in metrics.items() if k not in SUMMARY_KEYS}
    print(json.dumps(rest, indent=2, default=str))
    if args.json:
        from cpg_drake.io import WriteJsonAtomic
        WriteJsonAtomic(args.json, metrics)
        print(f"wrote {args.json}")
    return 0 if metrics["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
