#!/usr/bin/env python3
"""Builds the k-library (§III-A) of every gait into models/library/.

    python scripts/build_klibrary.py [--gaits trot walk ...]

For each gait: the foot trajectory of every leg over the grid of speeds and
step heights, inverse kinematics, and the 6-harmonic Fourier coefficients
of each joint pattern, stored as numeric npz (no pickle).
"""

import argparse
import sys
import time

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.robot.klibrary import BuildKLibrary, LibraryPath


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--gaits", nargs="+", default=list(GAITS))
    args = parser.parse_args(argv)
    for gait in args.gaits:
        start = time.perf_counter()
        library = BuildKLibrary(gait)
        library.Save(LibraryPath(gait))
        print(f"{gait}: T = {library.period} s, duty "
              f"{library.duty_factor}, speeds {library.speed_range} m/s x "
              f"{len(library.step_heights)} step heights -> "
              f"{LibraryPath(gait)} ({time.perf_counter() - start:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
