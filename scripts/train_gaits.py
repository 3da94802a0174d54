#!/usr/bin/env python3
"""Trains one network per gait of Table I with RTRL from a random
initialisation and writes them to models/networks/<gait>.json.

    python scripts/train_gaits.py [--gaits trot walk ...] [--seed 0]
"""

import argparse
import json
import sys

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.cpg.shipped_networks import NetworkPath
from cpg_drake.cpg.training import TrainAndCertify, TrainingConfig


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--gaits", nargs="+", default=list(GAITS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--period", type=float, default=1.0)
    args = parser.parse_args(argv)
    for gait in args.gaits:
        net, record = TrainAndCertify(gait, args.period,
                                      TrainingConfig(seed=args.seed))
        if not record["training"]["converged"]:
            print(f"{gait}: did not converge: {record['limit_cycle']}",
                  file=sys.stderr)
            return 1
        net.Save(NetworkPath(gait), **record)
        print(json.dumps({"gait": gait, **record["training"],
                          "max_phase_error_deg":
                          record["limit_cycle"]["max_leg_phase_error_deg"],
                          "max_amplitude_error":
                          record["limit_cycle"]["max_leg_amplitude_error"],
                          "floquet_nontrivial_max":
                          record["floquet"]["nontrivial_max_abs"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
