#!/usr/bin/env python3
"""The Hopf model's coupling w against what it costs: the phase lags' steady
error, the gait-transition time and the §II-C recovery, on the CPG alone
(no plant; about 15 s per value on one core).

    python scripts/hopf_coupling.py [--couplings 0.25 0.5 1 2] [--quick]
                                    [--out FILE]

With a duty factor other than 0.5 the constant phase biases of the Hopf
network do not fit the designed cycle, so a stronger coupling pulls the
gait off Table I's phase lags while it speeds up transitions and the
return of the relative phases after a kick (docs/hopf.md). Prints a
Markdown table; ``--out`` writes the numbers as JSON.
"""

import argparse
import dataclasses
import json
import sys

from cpg_drake.studies.compare import (CompareSettings, ComparePerturbation,
                                       CompareTransitions)


def Measure(coupling: float, quick: bool) -> dict:
    """The transition and perturbation figures of the Hopf model at one
    coupling."""
    settings = dataclasses.replace(
        CompareSettings.Quick() if quick else CompareSettings.Full(),
        hopf_coupling=coupling)
    transitions, _ = CompareTransitions(settings)
    perturbation, _ = ComparePerturbation(settings)
    row = {"coupling": coupling}
    for t in transitions:
        m = t["models"]["hopf"]
        key = f"{t['from']}_to_{t['to']}"
        row[f"{key}_s"] = m["transition_time_s"]
        row[f"{t['to']}_lag_error_deg"] = m["lag_error_after_deg"]
    for case in perturbation["hopf"]["cases"]:
        row[f"{case['name']}_cycle_recovery_periods"] = \
            case["cycle_recovery_periods"]
        row[f"{case['name']}_cycle_recovered"] = case["cycle_recovered"]
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=(
        argparse.RawDescriptionHelpFormatter))
    parser.add_argument("--couplings", type=float, nargs="+",
                        default=[0.25, 0.5, 1.0, 2.0], metavar="W",
                        help="coupling values w, >= 0 (default 0.25 0.5 1 "
                             "2)")
    parser.add_argument("--quick", action="store_true",
                        help="the cut-down runs of compare --quick "
                             "(default: off)")
    parser.add_argument("--out", metavar="FILE",
                        help="write the rows as JSON (default: print only)")
    args = parser.parse_args(argv)
    rows = [Measure(w, args.quick) for w in args.couplings]

    def Time(value):
        return "not reached" if value is None else f"{value:.2f}"

    def Recovery(row, case):
        mark = "" if row[f"{case}_cycle_recovered"] else "≥ "
        return f"{mark}{row[f'{case}_cycle_recovery_periods']:.2f}"
    print("| w | trot lag error (°) | walk lag error (°) | trot → walk (s) "
          "| walk → trot (s) | §II-C recovery to the cycle: constant / "
          "ramp / periodic / all (T) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for row in rows:
        print(f"| {row['coupling']:g} | {row['trot_lag_error_deg']:.1f} | "
              f"{row['walk_lag_error_deg']:.1f} | "
              f"{Time(row['trot_to_walk_s'])} | "
              f"{Time(row['walk_to_trot_s'])} | "
              + " / ".join(Recovery(row, c) for c in
                           ("constant", "ramp", "periodic", "all")) + " |")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=2)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
