#!/usr/bin/env python3
"""Learns a dynamic gait's body plan on the robot (cpg_drake/robot/
body_plan.py): the height and pitch over the gait phase its feet are
planned under, iterated to the motion the robot realizes,

    P_{n+1} = P_n + alpha (R(P_n) - P_n).

    python scripts/learn_body_plan.py --gait bound [--iterations 10]
        [--alpha 0.5] [--stride 0.45] [--duration 8] [--window 4 8]
        [--out DIR] [--no-write]

Each iteration builds the gait's k-library on the plan P_n into
models/library/<gait>.npz, runs the default scenario in the gait at the
stride speed (``{cpg: {gait: G, speed_calibration: false}, speed_mps: S,
speed_control: {enabled: false}}``, so the stride is S throughout) and
measures R(P_n) over the window. It starts from the design's prediction
(``BodyMotionSeries``) and ends with one more run on the last plan, whose
residual |R - P| it reports. It then writes the plan to
models/library/<gait>_body_plan.json (unless ``--no-write``) and leaves the
library built on it; a run that falls, or any error, puts the library
back as it was. DIR/learning.json holds every iteration (DIR/iter_<n>/ the
runs). Set ``learned_plan`` for the gait in GAIT_MOTIONS so that
scripts/build_klibrary.py builds on the plan, and measure the gait's
speeds again (scripts/calibrate_speeds.py --gaits G --write).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from cpg_drake.cpg.gaits import GetGait
from cpg_drake.io import WriteJsonAtomic
from cpg_drake.robot.body_plan import (PLAN_HARMONICS, BodyPlanPath,
                                       RealizedBodyPlan, SaveBodyPlan)
from cpg_drake.robot.klibrary import (GAIT_MOTIONS, BuildKLibrary,
                                      LibraryPath)
from cpg_drake.robot.leg_motion import BodyMotionSeries, SeriesValues


def DesignPlan(gait: str, stride: float) -> np.ndarray:
    """The design's predicted height and pitch at ``stride``."""
    motion = GAIT_MOTIONS[gait]
    Z = BodyMotionSeries(stride, motion.period, motion.duty_factor,
                         GetGait(gait).phase_offsets, motion.design)
    plan = Z[:2].copy()
    plan[:, PLAN_HARMONICS + 1:] = 0.0    # the harmonics a plan keeps
    return plan


def Residual(plan, realized) -> dict:
    """RMS over the gait phase of realized - plan: height (cm), pitch
    (deg)."""
    tau = np.arange(200) / 200
    d = SeriesValues(realized - plan, tau)
    return {"height_cm": float(100 * np.sqrt(np.mean(d[0] ** 2))),
            "pitch_deg": float(np.degrees(np.sqrt(np.mean(d[1] ** 2))))}


def Run(gait, plan, args, out_dir):
    """Builds the library on ``plan``, runs the gait; (logs, metrics)."""
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    BuildKLibrary(gait, body_plan=plan).Save(LibraryPath(gait))
    text = (f"{{cpg: {{gait: {gait}, speed_calibration: false}}, "
            f"speed_mps: {args.stride}, duration_s: {args.duration}, "
            f"speed_control: {{enabled: false}}}}")
    result = RunScenario(LoadScenario(scenario_text=text), out_dir)
    logs = dict(np.load(Path(out_dir) / "logs.npz"))
    return logs, result.metrics


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--gait", required=True,
                   choices=[g for g, m in GAIT_MOTIONS.items()
                            if m.design.body_dynamics],
                   help="a gait whose design plans the body's motion")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--alpha", type=float, default=0.5,
                   help="share of the realized - planned difference taken "
                   "per iteration (default 0.5)")
    p.add_argument("--stride", type=float, default=0.45,
                   help="stride speed of the runs, m/s (default 0.45)")
    p.add_argument("--duration", type=float, default=8.0)
    p.add_argument("--window", type=float, nargs=2, default=(4.0, 8.0),
                   metavar=("T0", "T1"),
                   help="where the realized motion is measured, s")
    p.add_argument("--out", type=Path, default=Path("out/body_plan"))
    p.add_argument("--no-write", action="store_true",
                   help="do not write the plan file (the library is put "
                   "back at the end)")
    args = p.parse_args(argv)
    if args.iterations < 0 or not 0.0 < args.alpha <= 1.0:
        p.error("--iterations must be >= 0 and --alpha in (0, 1]")
    if not 0.0 <= args.window[0] < args.window[1] <= args.duration:
        p.error("--window must lie inside [0, --duration]")
    gait = GetGait(args.gait).name
    library_path = LibraryPath(gait)
    original = library_path.read_bytes()
    args.out.mkdir(parents=True, exist_ok=True)
    history = {"gait": gait, "alpha": args.alpha, "stride_mps": args.stride,
               "duration_s": args.duration, "window_s": list(args.window),
               "iterations": []}
    plan = DesignPlan(gait, args.stride)
    keep = False
    try:
        for n in range(args.iterations + 1):
            logs, m = Run(gait, plan, args, args.out / f"iter_{n}")
            row = {"iteration": n, "distance_m": m.get("distance_m"),
                   "fell": m.get("fell"),
                   "failure_reason": m.get("failure_reason")}
            history["iterations"].append(row)
            if m.get("fell"):
                raise RuntimeError(f"iteration {n}: the run fell "
                                   f"({m.get('failure_reason')})")
            realized = RealizedBodyPlan(logs, gait, *args.window)
            row["residual"] = Residual(plan, realized)
            row["mean_pitch_deg"] = float(np.degrees(realized[1, 0].real))
            print(f"iteration {n}: {m['distance_m']:.2f} m, residual "
                  f"pitch {row['residual']['pitch_deg']:.2f} deg, height "
                  f"{row['residual']['height_cm']:.2f} cm, mean pitch "
                  f"{row['mean_pitch_deg']:+.1f} deg", flush=True)
            WriteJsonAtomic(args.out / "learning.json", history)
            if n < args.iterations:
                plan = plan + args.alpha * (realized - plan)
        if args.no_write:
            print(f"{library_path} put back; no plan written (--no-write)")
            return 0
        last = history["iterations"][-1]
        SaveBodyPlan(BodyPlanPath(gait), gait, plan, {
            # The options that decide the plan (not --out).
            "command": (f"python scripts/learn_body_plan.py --gait {gait} "
                        f"--iterations {args.iterations} --alpha "
                        f"{args.alpha:g} --stride {args.stride:g} "
                        f"--duration {args.duration:g} --window "
                        f"{args.window[0]:g} {args.window[1]:g}"),
            "iterations": args.iterations, "alpha": args.alpha,
            "stride_mps": args.stride, "window_s": list(args.window),
            "residual": last["residual"]})
        keep = True
    except BaseException as e:
        history["error"] = f"{type(e).__name__}: {e}"
        WriteJsonAtomic(args.out / "learning.json", history)
        print(f"stopped: {history['error']}; {library_path} put back",
              file=sys.stderr)
        raise SystemExit(1)
    finally:
        if not keep:
            library_path.write_bytes(original)
    print(f"wrote {BodyPlanPath(gait)} and {library_path}; set "
          f"learned_plan for the {gait} in GAIT_MOTIONS and measure its "
          f"speeds again (scripts/calibrate_speeds.py --gaits {gait} "
          f"--write)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
