#!/usr/bin/env python3
"""How long RTRL takes to train one gait from a random initialisation.

    python scripts/bench_rtrl.py [--gait trot] [--repeats 3] [--out FILE]

Runs the training ``--repeats`` times with different seeds on one core
(numpy's BLAS is limited to one thread) and prints the median wall time,
the iterations and the time per iteration. The machine is shared and
noisy: read the median, not a single run.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402

from cpg_drake.cpg.training import TrainingConfig, TrainNetwork  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--gait", default="trot")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    runs = []
    for seed in range(args.repeats):
        result = TrainNetwork(args.gait, 1.0, TrainingConfig(seed=seed))
        runs.append({"seed": seed, "wall_time_s": result.wall_time_s,
                     "iterations": result.iterations,
                     "converged": result.converged,
                     "ms_per_iteration": 1e3 * result.wall_time_s /
                     result.iterations,
                     "max_phase_error_deg":
                     result.cycle.max_leg_phase_error_deg(),
                     "max_amplitude_error":
                     result.cycle.max_leg_amplitude_error()})
        print(json.dumps(runs[-1]), flush=True)
    summary = {
        "gait": args.gait,
        "repeats": args.repeats,
        "median_wall_time_s": statistics.median(r["wall_time_s"]
                                                for r in runs),
        "median_ms_per_iteration": statistics.median(
            r["ms_per_iteration"] for r in runs),
        "all_converged": all(r["converged"] for r in runs),
        "runs": runs,
    }
    print(json.dumps({k: v for k, v in summary.items() if k != "runs"}))
    if args.out:
        from cpg_drake.io import WriteJsonAtomic
        WriteJsonAtomic(args.out, summary)
    return 0 if summary["all_converged"] else 1


if __name__ == "__main__":
    sys.exit(main())
