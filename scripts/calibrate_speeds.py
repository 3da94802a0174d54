#!/usr/bin/env python3
"""Measures each gait's body speed per stride speed on flat ground and
writes the speed calibration ``cpg.speed_calibration`` strides with
(cpg_drake/robot/speed_calibration.py).

    python scripts/calibrate_speeds.py [--gaits walk trot ...] [--points 6]
        [--duration 10] [--controller next|gait] [--overrides YAML]
        [--out DIR] [--write models/library/speed_calibration.json]
        [--reuse] [--quick]

Each run is the default scenario in gait G at stride speed S with the speed
loop off and no calibration (``{cpg: {gait: G, speed_calibration: false},
speed_mps: S, speed_control: {enabled: false}}``), so the stride is S
throughout; the body speed is the mean forward speed over the second half
of the run (after the start-up ramp and its settling). The strides are
``--points`` speeds from 0.8 x the bottom of the gait's speed range to its
top (``GaitMotion.speed_range``): a gait that runs fast needs strides below
its range. ``--controller next`` (default) runs every gait with
models/presets/next.yaml's controller, the one that switches the
calibration on and that the transition matrix (scripts/gait_transitions.py)
runs every gait with; ``gait`` uses each gait's own design settings.

``--overrides`` measures a controller of one's own (YAML merged into
every run, under the stride, the calibration and the speed loop set as
above); write its calibration to a file of its own (``--write FILE``) and
point ``cpg.speed_calibration_file`` at it.

A run that falls is left out (and reported). Where the speed does not rise
with the stride, neighbouring points are pooled (``FitCalibration``).
Writes DIR/<gait>_<stride>/ (each run), DIR/calibration.json (every point)
and, with ``--write``, the calibration file. Runs are one after the other;
two processes with different ``--gaits`` and the same DIR can share the
work, and a last ``--reuse --write`` run collects it.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.io import ReadJson
from cpg_drake.resources import LoadPreset
from cpg_drake.robot.klibrary import GAIT_MOTIONS
from cpg_drake.robot.speed_calibration import (CalibrationPath,
                                               FitCalibration,
                                               LoadSpeedCalibrations,
                                               WriteSpeedCalibrations)
from cpg_drake.simulation.fields import MergeInto


def Strides(gait: str, points: int) -> list:
    lo, hi = GAIT_MOTIONS[gait].speed_range
    return [round(float(v), 3) for v in np.linspace(0.8 * lo, hi, points)]


def Text(gait: str, stride: float, duration: float, controller: str,
         overrides=None) -> str:
    data = LoadPreset("next") if controller == "next" else {}
    # A controller of one's own under the fields the measurement sets.
    MergeInto(data, overrides or {})
    MergeInto(data, {"cpg": {"gait": gait,
                             "gait_controller": controller == "gait",
                             "speed_calibration": False},
                     "speed_mps": stride, "duration_s": duration,
                     "speed_control": {"enabled": False},
                     "criteria": {"min_progress_ratio": 0.0}})
    return yaml.safe_dump(data, default_flow_style=True)


def BodySpeed(logs_path: Path, start_s: float) -> float:
    data = np.load(logs_path)
    t, x = data["t"], data["body_pose_rpy"][0]
    m = t >= start_s
    return float((x[m][-1] - x[m][0]) / (t[m][-1] - t[m][0]))


def RunOne(gait, stride, duration, controller, out: Path, reuse: bool,
           overrides=None):
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    run_dir = out / f"{gait}_{stride:.3f}"
    point_path = run_dir / "point.json"
    if reuse and point_path.exists():
        return ReadJson(point_path, "calibration point")
    scenario = LoadScenario(scenario_text=Text(gait, stride, duration,
                                               controller, overrides))
    m = RunScenario(scenario, run_dir, f"{gait} stride {stride:.2f}").metrics
    point = {"gait": gait, "stride_mps": stride, "fell": bool(m["fell"]),
             "failure_reason": m["failure_reason"], "speed_mps": None}
    if not m["fell"] and (run_dir / "logs.npz").exists():
        point["speed_mps"] = BodySpeed(run_dir / "logs.npz", duration / 2)
    point_path.write_text(json.dumps(point, indent=1))
    return point


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gaits", nargs="+", default=list(GAITS),
                   choices=list(GAITS), help="default: all six")
    p.add_argument("--points", type=int, default=6,
                   help="stride speeds per gait (default 6)")
    p.add_argument("--duration", type=float, default=10.0,
                   help="simulated time per run, s (default 10)")
    p.add_argument("--controller", choices=("next", "gait"), default="next",
                   help="next: models/presets/next.yaml for every gait "
                        "(default); gait: each gait's own design settings")
    p.add_argument("--overrides", type=yaml.safe_load, default=None,
                   help="YAML merged into every run (e.g. a controller of "
                        "one's own; the stride, the calibration and the "
                        "speed loop stay as above), e.g. \"{reflexes: "
                        "{posture: {attitude_gain: 2}}}\"")
    p.add_argument("--out", type=Path, default=Path("speed_calibration"),
                   help="output directory (default speed_calibration)")
    p.add_argument("--write", type=Path, nargs="?", const=CalibrationPath(),
                   help="write the calibration file (default path: "
                        "models/library/speed_calibration.json)")
    p.add_argument("--reuse", action="store_true",
                   help="keep runs whose point.json is already in --out")
    p.add_argument("--quick", action="store_true",
                   help="one gait, two strides, 3 s (a check that the "
                        "script works)")
    args = p.parse_args(argv)
    if args.points < 2 or not args.duration > 0:
        p.error("--points must be >= 2 and --duration > 0")
    if args.quick:
        args.gaits, args.points, args.duration = args.gaits[:1], 2, 3.0
    args.out.mkdir(parents=True, exist_ok=True)
    points, calibrations = [], {}
    for gait in args.gaits:
        measured = []
        for stride in Strides(gait, args.points):
            point = RunOne(gait, stride, args.duration, args.controller,
                           args.out, args.reuse, args.overrides)
            points.append(point)
            v = point["speed_mps"]
            print(f"{gait:6s} stride {stride:5.3f} m/s: " +
                  ("FELL " + str(point["failure_reason"]) if v is None
                   else f"body {v:5.3f} m/s (x{v / stride:4.2f})"),
                  flush=True)
            if v is not None and v > 0:
                measured.append((stride, v))
        if not measured:
            print(f"{gait}: no run stayed up and moved forward; no "
                  f"calibration", file=sys.stderr)
            continue
        calibrations[gait] = FitCalibration(gait, *zip(*measured))
    (args.out / "calibration.json").write_text(json.dumps(points, indent=1))
    print(f"wrote {args.out / 'calibration.json'}")
    if args.write:
        if set(calibrations) != set(args.gaits):
            print("not writing the calibration file: some gaits have no "
                  "calibration", file=sys.stderr)
            return 1
        command = ("python scripts/calibrate_speeds.py --gaits "
                   + " ".join(args.gaits) + f" --points {args.points} "
                   f"--duration {args.duration:g} --controller "
                   f"{args.controller}"
                   + (" --overrides \"" + yaml.safe_dump(
                       args.overrides, default_flow_style=True).strip()
                       + "\""
                      if args.overrides else "") + " --write")
        # The gaits not measured here keep their entries.
        kept = {}
        if args.write.exists():
            kept = LoadSpeedCalibrations(args.write)
        about = ReadJson(args.write, "speed calibration").get(
            "commands", {}) if args.write.exists() else {}
        about.update({g: command for g in calibrations})
        WriteSpeedCalibrations(
            args.write, {**kept, **calibrations}, commands=about,
            measured=("flat ground, speed loop off, body speed over the "
                      "second half of each run"))
        print(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
