"""The ``cpg-drake`` command line.

    cpg-drake perturb [--out DIR]      the §II-C experiment (Fig. 3)
    cpg-drake train --gait G [--out F] RTRL training of one gait network
    cpg-drake gaits                    Table I and the shipped networks

Bad input ends with one readable line on stderr and a non-zero status.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 1


class CliError(Exception):
    """An error the user can fix; printed as one line."""


def _Perturb(args) -> int:
    from cpg_drake.cpg_unit import CpgParams
    from cpg_drake.gaits import GetGait
    from cpg_drake.io import WriteJsonAtomic
    from cpg_drake.network import AppendixBPreset
    from cpg_drake.networks import LoadGaitNetwork
    from cpg_drake.perturbation import (PerturbationConfig,
                                        PlotPerturbation,
                                        RunPerturbationExperiment)

    out = Path(args.out)
    preset = AppendixBPreset()
    a, b = preset.KneeCoefficients()
    gait = GetGait(preset.gait)
    network = LoadGaitNetwork(gait.name, args.network, preset.period)
    params = CpgParams(network=network, a=a, b=b, period=preset.period,
                       phase_offsets=gait.phase_offsets,
                       regulation_gain=args.regulation_gain)
    config = PerturbationConfig(impact_width_s=args.impact_width)
    metrics, runs = RunPerturbationExperiment(params, config)
    metrics["network"] = args.network
    metrics["gait"] = gait.name
    metrics["target_max_recovery_periods"] = 1.5
    metrics["success"] = bool(metrics["all_recovered"] and
                              metrics["max_recovery_periods"] <= 1.5)
    metrics["failure_reason"] = None if metrics["success"] else (
        "an output did not return within 2% of the pattern within "
        "1.5 periods")
    PlotPerturbation(runs, metrics, out / "perturb.png", config)
    WriteJsonAtomic(out / "metrics.json", metrics)
    print(f"period {metrics['period_s']:.2f} s, steady-state RMSE "
          f"{metrics['steady_state_rmse_rad'] * 1e3:.2f} mrad")
    for case in metrics["cases"]:
        print(f"  {case['name']:9s} recovery {case['recovery_time_s']:.3f} s "
              f"({case['recovery_periods']:.2f} T), max deviation "
              f"{case['max_deviation_rad']:.3f} rad")
    print(f"wrote {out / 'perturb.png'} and {out / 'metrics.json'}")
    return 0 if metrics["success"] else EXIT_RUN_FAILED


def _Train(args) -> int:
    from cpg_drake.training import TrainAndCertify, TrainingConfig

    config = TrainingConfig(seed=args.seed, method=args.method,
                            max_iterations=args.max_iterations)
    net, record = TrainAndCertify(args.gait, args.period, config,
                                  initial=args.init)
    print(json.dumps({"gait": args.gait, **record["training"],
                      "limit_cycle": record["limit_cycle"],
                      "floquet": record["floquet"]}, indent=2))
    if args.out:
        net.Save(args.out, **record)
        print(f"wrote {args.out}")
    return 0 if record["training"]["converged"] else EXIT_RUN_FAILED


def _Gaits(args) -> int:
    from cpg_drake.gaits import GAITS
    from cpg_drake.networks import NetworkPath

    print(f"{'gait':6s} {'LF':>5s} {'RF':>5s} {'LH':>5s} {'RH':>5s}  "
          f"duty  shipped network (|Floquet| nontrivial max)")
    for gait in GAITS.values():
        path = NetworkPath(gait.name)
        note = "-"
        if path.exists():
            from cpg_drake.network import RecurrentNetwork
            net = RecurrentNetwork.Load(path)
            mult = net.floquet_multipliers
            note = f"{path.name} ({mult[1]:.3f})" if len(mult) > 1 else \
                path.name
        offsets = " ".join(f"{o:5.2f}" for o in gait.phase_offsets)
        print(f"{gait.name:6s} {offsets}  {gait.duty_factor:.2f}  {note}")
    return 0


def MakeParser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cpg-drake",
        description="Tran et al. (2009) CPG and quadruped controller on "
                    "Drake.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("perturb", help="the §II-C perturbation experiment")
    p.add_argument("--out", default="out/perturb",
                   help="output directory (default: out/perturb)")
    p.add_argument("--network", default="trained",
                   choices=("trained", "constructed", "appendix_b"))
    p.add_argument("--regulation-gain", type=float, default=2.0,
                   help="c of Eq. 5 (default 2)")
    p.add_argument("--impact-width", type=float, default=0.001,
                   help="width of the 2000 rad/s impact pulse (s)")
    p.set_defaults(func=_Perturb)

    p = sub.add_parser("train", help="train a gait network with RTRL")
    p.add_argument("--gait", required=True)
    p.add_argument("--period", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", default="rk4", choices=("rk4", "euler"))
    p.add_argument("--init", default="random",
                   choices=("random", "constructed"))
    p.add_argument("--max-iterations", type=int, default=1500)
    p.add_argument("--out", help="write the network JSON here")
    p.set_defaults(func=_Train)

    p = sub.add_parser("gaits", help="list the gaits and shipped networks")
    p.set_defaults(func=_Gaits)
    return parser


def main(argv=None) -> int:
    parser = MakeParser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ValueError) as e:
        print(f"cpg-drake {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
