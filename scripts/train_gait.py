#!/usr/bin/env python3
"""Trains the Eq. 3 network of one gait with RTRL (App. A) and prints its
limit cycle and Floquet multipliers.

    python scripts/train_gait.py [--gait trot] [--period 1.0] [--seed 0]
        [--iterations 1500] [--init random|constructed] [--quick]
        [--out FILE.json]

``--quick`` trains a few gradient steps only (about 5 s; the network is
then usually *not* within the tolerances) and integrates the Floquet
monodromy more coarsely; it shows the steps, not a result. Without it,
training stops when the free-running cycle meets the tolerances of
``cpg_drake.cpg.training.TrainingConfig`` (1 degree, 2 % amplitude, 1 %
period), which takes 10-40 s depending on the gait.

Printed: the training record (iterations, time, final loss), the measured
cycle (period, amplitude and phase of every neuron against its target) and
the moduli of the free-running Floquet multipliers (one is the trivial 1;
the cycle is orbitally stable when the others are < 1) and of the
multipliers with the Eq. 5 phase regulation (all < 1). ``--out`` saves the
network as JSON, like ``models/networks/<gait>.json``.

The exit status is 0 when the network met the tolerances (with ``--quick``:
when it oscillates at all), 1 otherwise, and 2 for bad input.
"""

import argparse
import json
import sys

import numpy as np

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.cpg.construction import ConstructNetwork
from cpg_drake.cpg.stability import (FloquetMultipliers,
                                 RegulatedFloquetMultipliers)
from cpg_drake.cpg.training import TrainingConfig, TrainNetwork

QUICK_ITERATIONS = 150


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gait", default="trot", choices=sorted(GAITS))
    parser.add_argument("--period", type=float, default=1.0,
                        help="design period T (s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int,
                        help="maximum gradient steps (default 1500, or "
                             f"{QUICK_ITERATIONS} with --quick)")
    parser.add_argument("--method", default="rk4", choices=("rk4", "euler"))
    parser.add_argument("--init", default="random",
                        choices=("random", "constructed"),
                        help="start from a random network or from "
                             "ConstructNetwork")
    parser.add_argument("--regulation-gain", type=float, default=2.0,
                        help="c of Eq. 5 for the regulated multipliers")
    parser.add_argument("--quick", action="store_true",
                        help="a few steps only (a demonstration)")
    parser.add_argument("--out", help="save the network JSON here")
    args = parser.parse_args(argv)
    if not (args.period > 0 and np.isfinite(args.period)):
        print(f"train_gait: error: --period must be > 0, got {args.period}",
              file=sys.stderr)
        return 2
    iterations = args.iterations or (QUICK_ITERATIONS if args.quick
                                     else 1500)
    if iterations < 1:
        print("train_gait: error: --iterations must be >= 1",
              file=sys.stderr)
        return 2
    config = TrainingConfig(method=args.method, seed=args.seed,
                            max_iterations=iterations)
    if args.quick:
        config.curriculum_iterations = min(config.curriculum_iterations,
                                           max(1, iterations * 2 // 3))
    initial = (ConstructNetwork(args.gait, args.period)
               if args.init == "constructed" else None)

    def Progress(iteration, loss):
        if iteration % 50 == 0:
            print(f"  iteration {iteration:5d}  loss {loss:.5f}", flush=True)

    print(f"training {args.gait} (T = {args.period:g} s, {args.init} "
          f"start, {args.method}, at most {iterations} steps)", flush=True)
    result = TrainNetwork(args.gait, args.period, config, initial=initial,
                          progress=Progress)
    cycle = result.cycle
    print(json.dumps({
        "gait": args.gait,
        "iterations": result.iterations,
        "wall_time_s": round(result.wall_time_s, 2),
        "converged": result.converged,
        "final_loss": result.loss_history[-1],
    }))
    if not cycle.oscillating:
        print("limit cycle: none (the network settles to a fixed point)")
        return 1
    print(f"limit cycle: period {cycle.period:.4f} s (target "
          f"{args.period:g}), max leg phase error "
          f"{cycle.max_leg_phase_error_deg():.2f} deg, max leg amplitude "
          f"error {100 * cycle.max_leg_amplitude_error():.2f} %")
    print("  neuron  amplitude  phase (deg)  phase error (deg)")
    for k in range(8):
        print(f"  x{k + 1}      {cycle.amplitudes[k]:9.4f}  "
              f"{cycle.phases_deg[k]:11.2f}  "
              f"{cycle.phase_errors_deg[k]:17.2f}")
    steps = 500 if args.quick else 2000
    free = FloquetMultipliers(result.network, cycle, steps_per_period=steps)
    forced = RegulatedFloquetMultipliers(
        result.network, args.regulation_gain, steps_per_period=steps,
        transient_periods=10 if args.quick else 20)
    # The trivial multiplier (a shift along the orbit) is the one nearest 1.
    trivial = int(np.argmin(np.abs(free - 1.0)))
    nontrivial = np.abs(np.delete(free, trivial))
    print("Floquet multipliers |mu|, free-running (one is the trivial 1):")
    print("  " + " ".join(f"{m:.4f}" for m in np.abs(free)))
    print(f"  orbitally stable: {bool(np.all(nontrivial < 1.0))} "
          f"(largest nontrivial {nontrivial.max():.4f})")
    print(f"with the Eq. 5 regulation, c = {args.regulation_gain:g}:")
    print("  " + " ".join(f"{m:.4f}" for m in np.abs(forced)))
    print(f"  all inside the unit circle: "
          f"{bool(np.all(np.abs(forced) < 1.0))}")
    if args.out:
        network = result.network.WithFloquet(free)
        network.Save(args.out, training={
            "method": args.method, "initial": args.init, "seed": args.seed,
            "iterations": result.iterations,
            "converged": result.converged},
            limit_cycle=cycle.Summary())
        print(f"wrote {args.out}")
    ok = cycle.oscillating if args.quick else result.converged
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
