"""The ``cpg-drake`` command line.

    cpg-drake run [--scenario NAME]    simulate a scenario (default: trot on
                                       flat ground at 1 m/s for 10 s)
    cpg-drake scenarios                list the named scenarios
    cpg-drake perturb [--out DIR]      the §II-C experiment (Fig. 3)
    cpg-drake bench [--out FILE]       controller cost vs the physics floor
    cpg-drake sweep SWEEP.yaml         a grid or random sample of runs
    cpg-drake validate [SUITE ...]     success rates with 95% intervals on
                                       the robustness suites
    cpg-drake tune TUNE.yaml           optimise gains on the tuning split
    cpg-drake ablation [--out DIR]     the trials with each module on/off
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
EXIT_INTERRUPTED = 130


class CliError(Exception):
    """An error the user can fix; printed as one line."""


def _Perturb(args) -> int:
    from cpg_drake.cpg.params import CpgParams
    from cpg_drake.cpg.gaits import GetGait
    from cpg_drake.io import WriteJsonAtomic
    from cpg_drake.cpg.network import AppendixBPreset
    from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
    from cpg_drake.cpg.perturbation import (CASES, PHASE_CASE,
                                            PerturbationConfig,
                                            RunPerturbationExperiment)
    from cpg_drake.viz.plotting import PlotPerturbation

    out = Path(args.out)
    preset = AppendixBPreset()
    a, b = preset.KneeCoefficients()
    gait = GetGait(preset.gait)
    network = LoadGaitNetwork(gait.name, args.network, preset.period)
    # A floor below the knee's |a_1| = 0.098 keeps Eq. 4 exact.
    params = CpgParams(network=network, a=a, b=b, period=preset.period,
                       phase_offsets=gait.phase_offsets,
                       regulation_gain=args.regulation_gain,
                       reflex_gain_floor=0.05)
    config = PerturbationConfig(impact_width_s=args.impact_width,
                                phase_coupling_per_s=args.phase_coupling)
    cases = CASES + ((PHASE_CASE,) if args.phase_case else ())
    metrics, runs = RunPerturbationExperiment(params, config, cases=cases)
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
    from cpg_drake.cpg.training import TrainAndCertify, TrainingConfig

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
    from cpg_drake.cpg.gaits import GAITS
    from cpg_drake.robot.klibrary import GAIT_MOTIONS
    from cpg_drake.cpg.shipped_networks import NetworkPath

    print(f"{'gait':6s} {'LF':>5s} {'RF':>5s} {'LH':>5s} {'RH':>5s}  "
          f"T(s)  duty  speeds(m/s)  body     shipped network (|Floquet| "
          f"nontrivial max)")
    for gait in GAITS.values():
        path = NetworkPath(gait.name)
        note = "-"
        if path.exists():
            from cpg_drake.cpg.network import RecurrentNetwork
            net = RecurrentNetwork.Load(path)
            mult = net.floquet_multipliers
            note = f"{path.name} ({mult[1]:.3f})" if len(mult) > 1 else \
                path.name
        offsets = " ".join(f"{o:5.2f}" for o in gait.phase_offsets)
        motion = GAIT_MOTIONS[gait.name]
        lo, hi = motion.speed_range
        body = ("learned" if motion.learned_plan else "dynamic"
                if motion.design.body_dynamics else "held")
        print(f"{gait.name:6s} {offsets}  {motion.period:.2f}  "
              f"{motion.duty_factor:.2f}  {lo:.1f}-{hi:.1f}      "
              f"{body:8s} {note}")
    return 0


def _LoadScenarioArgs(args):
    from cpg_drake.simulation.scenarios import LoadScenario
    if args.scenario and args.scenario_file:
        raise CliError("use --scenario NAME or --scenario-file FILE "
                       "--scenario-name NAME, not both")
    if args.scenario_file and not args.scenario_name:
        raise CliError("--scenario-file needs --scenario-name")
    name = args.scenario or args.scenario_name
    scenario = LoadScenario(args.scenario_file, name,
                            args.scenario_text or "{}")
    if getattr(args, "duration", None) is not None:
        if not args.duration > 0:
            raise CliError(f"--duration must be > 0 s, got {args.duration}")
        scenario.duration_s = args.duration
        from cpg_drake.simulation.scenarios import ValidateScenario
        ValidateScenario(scenario)
    return name or "default", scenario


def DefaultRunDir(name: str, scenario_text: str | None,
                  duration: float | None = None) -> Path:
    """out/<name>, or out/<name>-<8 hex digits> when the command line
    changes the scenario (--scenario-text, --duration), so that a run with
    overrides never replaces the plain run of the same name."""
    import hashlib
    changes = ""
    if scenario_text and scenario_text.strip() not in ("", "{}"):
        changes += scenario_text.strip()
    if duration is not None:
        changes += f"\nduration_s: {duration!r}"
    if not changes:
        return Path("out") / name
    digest = hashlib.sha256(changes.encode()).hexdigest()[:8]
    return Path("out") / f"{name}-{digest}"


def _CheckOutDir(out: Path, name: str, scenario, force: bool) -> None:
    """Refuses to write over another scenario's run (unless --force)."""
    from cpg_drake.simulation.scenarios import DumpScenario
    old = out / "scenario.yaml"
    if force or not old.exists():
        return
    if old.read_text() != DumpScenario(scenario):
        raise CliError(f"{out} holds the output of another scenario (its "
                       f"scenario.yaml differs from {name!r} as given); use "
                       f"--out DIR for a new directory or --force to "
                       f"overwrite it")


def _MakeMeshcat(announce: bool = True):
    """Meshcat on localhost only (never on all interfaces)."""
    import logging

    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = "localhost"
    # Drake logs the server's URL at INFO; a replay-only run keeps quiet.
    logger = logging.getLogger("drake")
    level = logger.level
    if not announce:
        logger.setLevel(logging.WARNING)
    try:
        meshcat = Meshcat(params)
    finally:
        logger.setLevel(level)
    if announce:
        print(f"meshcat: {meshcat.web_url()}")
    return meshcat


def _Run(args) -> int:
    from cpg_drake.simulation.run import RunScenario

    name, scenario = _LoadScenarioArgs(args)
    out = Path(args.out) if args.out else DefaultRunDir(
        name, args.scenario_text, args.duration)
    _CheckOutDir(out, name, scenario, args.force)
    # --html alone records for the replay without announcing a live view.
    meshcat = (_MakeMeshcat(announce=args.meshcat)
               if (args.meshcat or args.html) else None)
    result = RunScenario(scenario, out, name, meshcat=meshcat,
                         html=args.html)
    m = result.metrics
    if args.video and result.logs is not None and result.logs["t"].size > 1:
        from tqdm import tqdm

        from cpg_drake.io import WriteJsonAtomic
        from cpg_drake.viz.video import RenderVideo
        bar = tqdm(desc="rendering", unit="frame", file=sys.stderr,
                   disable=args.no_progress, dynamic_ncols=True)

        def Progress(done, total):
            bar.total = total
            bar.update(done - bar.n)
        try:
            video = RenderVideo(scenario, result.logs, args.video,
                                fps=args.video_fps, start_s=args.video_start,
                                end_s=args.video_end, progress=Progress)
        finally:
            bar.close()
        m["video"] = {k: v for k, v in video.items()
                      if isinstance(v, (int, float, str))}
        m["files"] = m.get("files", []) + [video["path"]]
        WriteJsonAtomic(out / "metrics.json", m)
    status = "success" if m["success"] else f"FAILED ({m['failure_reason']})"
    print(f"{name}: {status}")
    if m.get("not_judged"):
        print(f"  not judged in {m['sim_time_s']:.1f} s: "
              f"{', '.join(m['not_judged'])}")
    build = m.get("build_time_s", 0.0)
    simulate = m.get("sim_wall_time_s", 0.0)
    print(f"  built in {build:.1f} s; {m['sim_time_s']:.1f} s simulated in "
          f"{simulate:.1f} s ({m['realtime_factor']:.2f}x real time)")
    if m.get("max_abs_roll_deg") is not None:
        print(f"  distance {m['distance_m']:.2f} m of "
              f"{m.get('commanded_distance_m', 0.0):.2f} m commanded, mean "
              f"speed {m['mean_speed_mps']:.3f} m/s (commanded "
              f"{m['commanded_speed_mps']}), lateral drift "
              f"{m['lateral_drift_m']:.2f} m, max |roll| "
              f"{m['max_abs_roll_deg']:.1f} deg, max |pitch| "
              f"{m['max_abs_pitch_deg']:.1f} deg")
    if m.get("flight_fraction") is not None:
        cot = m.get("cot_mechanical")
        positive = m.get("cot_positive_work")
        print(f"  flight fraction {m['flight_fraction']:.2f}, peak foot "
              f"force {m['peak_foot_force_N']:.0f} N, cost of transport "
              + ("-" if cot is None else
                 f"{cot:.2f} (net) / {positive:.2f} (positive work)"))
    for path in m.get("files", [str(out / "metrics.json")]):
        print(f"  wrote {path}")
    if "video" in m:
        print(f"  video: {m['video']['frames']} frames at "
              f"{m['video']['fps']:g} fps, {m['video']['width']}x"
              f"{m['video']['height']}, "
              f"{m['video']['file_size_bytes'] / 1e6:.1f} MB")
    return 0 if m["success"] else EXIT_RUN_FAILED


def _Scenarios(args) -> int:
    from cpg_drake.simulation.scenarios import (DefaultScenariosFile,
                                                LoadScenario, Scenario,
                                                ScenarioNames)
    if args.fields is not None:
        from cpg_drake.simulation.schema import (FormatReference,
                                                 FormatReferenceText,
                                                 ReferenceRows)
        rows = ReferenceRows(Scenario)
        prefix = args.fields
        if prefix:
            rows = [r for r in rows if r.path == prefix or
                    r.path.startswith(prefix + ".") or
                    r.path.startswith(prefix + "[")]
            if not rows:
                tops = sorted({r.path.split(".")[0].split("[")[0]
                               for r in ReferenceRows(Scenario)})
                raise CliError(f"no scenario field starts with {prefix!r}; "
                               f"the top-level fields are {tops}")
        print(FormatReference(rows, title=not prefix) if args.markdown
              else FormatReferenceText(rows), end="")
        return 0
    path = args.scenario_file or DefaultScenariosFile()
    print(f"{'default':18s} (no --scenario) the defaults: "
          f"{Scenario().cpg.gait} on flat ground at {Scenario().speed_mps} "
          f"m/s for {Scenario().duration_s:g} s")
    for name in ScenarioNames(path):
        scenario = LoadScenario(path, name)
        print(f"{name:18s} {scenario.description}")
    return 0


def _Bench(args) -> int:
    from cpg_drake.studies.bench import RunBenchmark
    from cpg_drake.io import WriteJsonAtomic

    if args.repeats < 1 or args.duration <= 0:
        raise CliError("--repeats must be >= 1 and --duration > 0")
    result = RunBenchmark(args.scenario, args.duration, args.repeats,
                          progress=lambda what, n: print(
                              f"  {what} run {n + 1}/{args.repeats}",
                              flush=True))
    print(f"{args.scenario}, {args.duration} s simulated at "
          f"{result['time_step_s'] * 1e3:g} ms, median of {args.repeats}:")
    for name in ("full", "floor", "cpg"):
        r = result[name]
        print(f"  {name:6s} {r['realtime_factor']:6.2f}x real time "
              f"({r['wall_per_sim_s'] * 1e3:.0f} ms per simulated s)")
    print(f"  overhead ratio wall(full)/wall(floor) = "
          f"{result['overhead_ratio']:.2f}")
    if args.out:
        WriteJsonAtomic(args.out, result)
        print(f"  wrote {args.out}")
    return 0


def _Ablation(args) -> int:
    import yaml
    from cpg_drake.studies.ablation import RunAblation
    overrides = yaml.safe_load(args.overrides) if args.overrides else None
    if overrides is not None and not isinstance(overrides, dict):
        raise CliError("--overrides must be a YAML mapping")
    result = RunAblation(args.out, args.trials, args.workers, overrides,
                         progress=not args.no_progress, modules=args.modules)
    from cpg_drake.studies.ablation import FormatAblation
    print(FormatAblation(result))
    stem = Path(args.out) / f"ablation_{args.modules}"
    print(f"wrote {stem}.json and {stem}.md")
    return 0


def _Compare(args) -> int:
    from cpg_drake.studies.compare import PARTS, RunComparison
    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers must be >= 0, got {args.workers}")
    parts = args.parts or list(PARTS)
    out = Path(args.out or ("out/compare-quick" if args.quick
                            else "out/compare"))
    print(f"compare{' --quick' if args.quick else ''}: {', '.join(parts)} "
          f"into {out}", flush=True)
    result = RunComparison(out, quick=args.quick, workers=args.workers,
                           parts=parts, progress=not args.no_progress)
    print((out / "compare.md").read_text(), end="")
    for path in [out / "compare.md", out / "compare.json",
                 *result["figures"]]:
        print(f"wrote {path}")
    return 0


def _Sweep(args) -> int:
    import yaml
    from cpg_drake.simulation.fields import MergeInto
    from cpg_drake.studies.sweep.report import SUMMARY_FILE, SummarizeSweep
    from cpg_drake.studies.sweep.results import (RESULTS_FILE, STATUS_OK,
                                                 ReadResults)
    from cpg_drake.studies.sweep.backends import WorkerStartError
    from cpg_drake.studies.sweep.runner import DefaultOutDir, RunSweep
    from cpg_drake.studies.sweep.spec import FormatPoint, LoadSweep

    sweep = LoadSweep(args.sweep_file)
    extra = None
    if args.overrides:
        try:
            extra = yaml.safe_load(args.overrides)
        except yaml.YAMLError as e:
            raise CliError(f"--overrides is not valid YAML: "
                           f"{str(e).splitlines()[0]}") from None
        if not isinstance(extra, dict):
            raise CliError(f"--overrides must be a YAML mapping, got "
                           f"{args.overrides!r}")
        MergeInto(sweep.overrides, extra)
    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers must be >= 0, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise CliError("use --workers (local pool) or --scheduler (Dask), "
                       "not both")
    out = Path(args.out) if args.out else DefaultOutDir(sweep.name, extra)
    if args.dry_run:
        runs = sweep.Runs()
        print(f"{sweep.name}: {len(runs)} runs, all valid; output: {out}")
        for run in runs[:20]:
            print(f"  {run.index:4d} {run.run_id} {FormatPoint(run.point)}")
        if len(runs) > 20:
            print(f"  ... and {len(runs) - 20} more")
        return 0
    if args.summary_only:
        ids = [run.run_id for run in sweep.Runs()]
        stats = SummarizeSweep(ReadResults(out / RESULTS_FILE), out, sweep,
                               run_ids=ids)
        print(f"wrote {stats['summary_md']} ({stats['runs_recorded']} runs)")
        return 0
    try:
        results = RunSweep(sweep, out, workers=args.workers,
                           scheduler=args.scheduler,
                           progress=not args.no_progress,
                           retry_failed=args.retry_failed)
    except WorkerStartError as e:
        print(f"cpg-drake sweep: error: {e}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        recorded = len(ReadResults(out / RESULTS_FILE))
        print(f"cpg-drake sweep: interrupted; {recorded} records in "
              f"{out / RESULTS_FILE}; run the same command again to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    ok = [r for r in results if r["status"] == STATUS_OK]
    successes = sum(r["success"] for r in ok)
    errors = len(results) - len(ok)
    rate = f"{100 * successes / len(ok):.1f}%" if ok else "n/a"
    print(f"{sweep.name}: {len(results)} runs; {successes}/{len(ok)} "
          f"completed runs succeeded ({rate}); {errors} errors")
    print(f"  wrote {out / SUMMARY_FILE}, {out / 'heatmap.png'} and "
          f"{out / RESULTS_FILE}")
    return EXIT_RUN_FAILED if errors else 0


def _AddSweepParser(sub) -> None:
    p = sub.add_parser(
        "sweep", help="run a grid or random sample of scenarios",
        description="Runs a sweep file (see models/sweeps/ and the "
                    "cpg_drake.studies.sweep.spec docstring): appends one "
                    "line per run to DIR/results.jsonl (rerun to resume), "
                    "writes DIR/summary.md and heat maps.")
    p.add_argument("sweep_file", metavar="SWEEP.yaml",
                   help="the sweep file (YAML; the format is in the "
                        "cpg_drake.studies.sweep.spec docstring)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes, an integer >= 0; 0 runs "
                        "in this process, one run after another (default: "
                        "the CPUs this process may use, at most one per "
                        "run; not with --scheduler)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="the address of a running Dask scheduler, e.g. "
                        "tcp://host:8786, to run on its workers (needs the "
                        "dask extra; default: none, the local pool)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default out/sweeps/<name>, with "
                        "--overrides out/sweeps/<name>-<hash of the "
                        "overrides>)")
    p.add_argument("--overrides", metavar="YAML",
                   help="a YAML mapping merged into the sweep's overrides, "
                        "e.g. '{duration_s: 0.5}' for a quick check "
                        "(default: none)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run failed and crashed runs again (default: off, "
                        "they count as done)")
    p.add_argument("--dry-run", action="store_true",
                   help="resolve and validate every run, list them and the "
                        "output directory, run nothing (default: off)")
    p.add_argument("--summary-only", action="store_true",
                   help="rewrite the summary and heat maps from "
                        "DIR/results.jsonl, run nothing (default: off)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar on stderr (default: a tqdm bar "
                        "with runs done, failures, errors and time left)")
    p.set_defaults(func=_Sweep)


def _Validate(args) -> int:
    from cpg_drake.studies.sweep.backends import WorkerStartError
    from cpg_drake.studies.validate import (REPORT_JSON, REPORT_MD,
                                            DefaultValidateDir,
                                            FormatSummaryLines,
                                            ParseSelection, ReadOverrides,
                                            RunValidate)

    _CheckPoolArgs(args)
    overrides = ReadOverrides(args.overrides)
    selection = ParseSelection(args.suites)
    out = Path(args.out) if args.out else DefaultValidateDir(args.split,
                                                             overrides)
    if args.compare and not (Path(args.compare) / REPORT_JSON).exists():
        raise CliError(f"--compare: no {REPORT_JSON} in {args.compare} (a "
                       f"cpg-drake validate output directory)")
    if args.dry_run:
        total = 0
        for suite, set_names in selection:
            for set_name in set_names:
                sweep = suite.SetSweep(set_name, args.split, args.limit,
                                       overrides)
                runs = sweep.Runs()
                total += len(runs)
                print(f"{suite.name}:{set_name}: {len(runs)} runs "
                      f"({args.split} split, seed {sweep.seed}), all valid")
                for line in suite.Describe(set_name, args.split):
                    print(f"    {line}")
        print(f"{total} runs; output: {out}")
        return 0
    try:
        report = RunValidate(selection, out, split=args.split,
                             workers=args.workers, scheduler=args.scheduler,
                             overrides=overrides, limit=args.limit,
                             progress=not args.no_progress,
                             retry_failed=args.retry_failed,
                             compare_dir=args.compare)
    except WorkerStartError as e:
        print(f"cpg-drake validate: error: {e}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print(f"cpg-drake validate: interrupted; the report in {out} has "
              f"the runs that finished; run the same command again to "
              f"resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"{args.split} split: success rate (successes/completed) "
          f"[95% Wilson interval]")
    for line in FormatSummaryLines(report):
        print(line)
    compare = report.get("compare")
    if compare:
        t = compare["total"]
        print(f"compared with {args.compare}: {t['matched']} matched runs, "
              f"{t['success_to_failure']} success -> failure, "
              f"{t['failure_to_success']} failure -> success")
        for name, c in compare["sets"].items():
            for f in c["flipped"]:
                print(f"  {name} sample {f['sample']}: "
                      f"{f['flip'].replace('_', ' ')}")
    print(f"  wrote {out / REPORT_MD}, {out / REPORT_JSON} and "
          f"{out / 'figures'}/")
    return EXIT_RUN_FAILED if report["total"]["errors"] else 0


def _Tune(args) -> int:
    from cpg_drake.studies.sweep.backends import WorkerStartError
    from cpg_drake.studies.tune import DefaultTuneDir, FindTune, RunTune
    from cpg_drake.studies.validate import FormatRate, ReadOverrides

    _CheckPoolArgs(args)
    if args.trials is not None and args.trials < 1:
        raise CliError(f"--trials must be >= 1, got {args.trials}")
    tune = FindTune(args.tune_file)
    overrides = ReadOverrides(args.overrides)
    out = Path(args.out) if args.out else DefaultTuneDir(tune.name,
                                                         overrides,
                                                         args.limit)
    try:
        report = RunTune(tune, out, trials=args.trials, workers=args.workers,
                         scheduler=args.scheduler, storage=args.storage,
                         sampler=args.sampler, seed=args.seed,
                         limit=args.limit, overrides=overrides,
                         progress=not args.no_progress,
                         validate=not args.no_validate)
    except WorkerStartError as e:
        print(f"cpg-drake tune: error: {e}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print(f"cpg-drake tune: interrupted; the study and the recorded "
              f"runs are kept in {out}; run the same command again to "
              f"resume (an interrupted trial is run again, from the runs "
              f"it had recorded)", file=sys.stderr)
        return EXIT_INTERRUPTED
    best = report["best"]
    print(f"{tune.name}: {report['trials_complete']} trials; best trial "
          f"{best['number']}, objective {best['value']:.4f} (tuning split)"
          + (f"; the defaults (trial {report['defaults_trial']['number']}): "
             f"{report['defaults_trial']['value']:.4f}"
             if report.get("defaults_trial") else ""))
    for path, value in best["params"].items():
        print(f"  {path}: {value!r} (default "
              f"{report['default_values'].get(path)!r})")
    validation = report.get("validation")
    if validation:
        print("validation split, success rate (successes/completed) [95% "
              "Wilson interval]: defaults -> best")
        for label, v in validation["sets"].items():
            print(f"  {label}: {FormatRate(v['defaults'])} -> "
                  f"{FormatRate(v['best'])}; flips: "
                  f"{v['flips']['success_to_failure']} success -> failure, "
                  f"{v['flips']['failure_to_success']} failure -> success")
    print(f"  wrote {report['best_yaml']}, {report['report_md']}"
          + "".join(f", {path}" for name, path in report["plots"].items()
                    if not name.endswith("_error")))
    return 0


def _AddTuneParser(sub) -> None:
    from cpg_drake.studies.tune import SAMPLERS
    p = sub.add_parser(
        "tune", help="optimise gains with Optuna on the suites' tuning "
                     "split",
        description="Searches the scenario fields of a tune file "
                    "(models/tune/; the format is in the "
                    "cpg_drake.studies.tune docstring) with Optuna, scoring "
                    "each trial on the tuning split of its suite sets; the "
                    "study lives in DIR/study.db (resumable; several "
                    "processes may share it). When the study has its "
                    "trials, writes DIR/best.yaml, Optuna's plots and "
                    "DIR/tune_report.md with the best parameters and the "
                    "defaults on the validation split.")
    p.add_argument("tune_file", metavar="TUNE.yaml",
                   help="a shipped tune file by name (reflex_gains) or the "
                        "path of one")
    p.add_argument("--trials", type=int, metavar="N",
                   help="the study's total of completed trials, >= 1: a "
                        "study that has them runs no more (default: the "
                        "tune file's trials)")
    _AddPoolArgs(p, "each trial's runs")
    p.add_argument("--storage", metavar="URL",
                   help="an Optuna storage URL, e.g. sqlite:///study.db or "
                        "postgresql://user@host/db, to share one study "
                        "between processes (default sqlite:///DIR/study.db)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default out/tune/<name>; with "
                        "--overrides or --limit, -<hash of them> appended)")
    p.add_argument("--sampler", choices=SAMPLERS,
                   help="Optuna's sampler: tpe or cmaes (default: the tune "
                        "file's, else tpe)")
    p.add_argument("--seed", type=int, metavar="S",
                   help="the sampler's seed, an integer: the same seed "
                        "proposes the same trials (default: the tune "
                        "file's, else 0)")
    p.add_argument("--limit", type=int, metavar="K",
                   help="at most K runs per suite set, tuning and "
                        "validation alike, an integer >= 1, for smoke "
                        "checks (default: all)")
    p.add_argument("--overrides", metavar="YAML",
                   help="scenario YAML applied to every run (tuning and "
                        "validation), as text (e.g. '{duration_s: 0.5}') "
                        "or the path of a .yaml file (default: none)")
    p.add_argument("--no-validate", action="store_true",
                   help="skip the validation split at the end, e.g. in all "
                        "but one of several processes sharing a study "
                        "(default: off, validate)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar on stderr (default: a tqdm bar "
                        "of the trials)")
    p.set_defaults(func=_Tune)


def _CheckPoolArgs(args) -> None:
    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers must be >= 0, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise CliError("use --workers (local pool) or --scheduler (Dask), "
                       "not both")
    if getattr(args, "limit", None) is not None and args.limit < 1:
        raise CliError(f"--limit must be >= 1, got {args.limit}")


def _AddPoolArgs(p, what: str) -> None:
    p.add_argument("--workers", type=int, metavar="N",
                   help=f"local worker processes for {what}, an integer "
                        f">= 0; 0 runs in this process, one run after "
                        f"another (default: the CPUs this process may use, "
                        f"at most one per run; not with --scheduler)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="the address of a running Dask scheduler, e.g. "
                        "tcp://host:8786, to run on its workers (needs the "
                        "dask extra; default: none, the local pool)")


def _AddValidateParser(sub) -> None:
    from cpg_drake.studies.validate import SPLITS
    p = sub.add_parser(
        "validate", help="success rates with 95%% intervals on the "
                         "robustness suites",
        description="Runs the robustness suites (models/suites/; the format "
                    "is in the cpg_drake.studies.validate docstring) set by "
                    "set through the sweep runner (resumable: DIR/runs/"
                    "<suite>/<set>/results.jsonl) and writes DIR/report.md, "
                    "report.json, figures/ and failures/ (the scenario of "
                    "each failure).")
    p.add_argument("suites", nargs="*", metavar="SUITE",
                   help="a shipped suite (flat, push, rock_bars, slope, "
                        "transitions), a suite file, or SUITE:SET[,SET...] "
                        "for some of its sets (default: every shipped "
                        "suite, all sets)")
    p.add_argument("--split", default="validation", choices=SPLITS,
                   help="which split to run: validation (cases the gains "
                        "were not tuned on) or tuning (default validation)")
    _AddPoolArgs(p, "the runs")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default out/validate; "
                        "out/validate-tuning for the tuning split; with "
                        "--overrides, -<hash of the overrides> appended)")
    p.add_argument("--compare", metavar="BASELINE_DIR",
                   help="another validate output directory (same split) to "
                        "compare with: lists the runs that flipped between "
                        "success and failure, with counts per set "
                        "(default: none)")
    p.add_argument("--overrides", metavar="YAML",
                   help="scenario YAML applied to every run, as text (e.g. "
                        "'{duration_s: 0.5}') or the path of a .yaml file "
                        "(e.g. a tune's best.yaml) (default: none)")
    p.add_argument("--limit", type=int, metavar="K",
                   help="at most K runs per set, the first K of the split, "
                        "an integer >= 1, for smoke checks (default: all)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run failed and crashed runs again (default: off, "
                        "they count as done)")
    p.add_argument("--dry-run", action="store_true",
                   help="resolve and validate every run, list the sets, "
                        "their factors and the output directory, run "
                        "nothing (default: off)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars on stderr (default: a tqdm bar "
                        "per set)")
    p.set_defaults(func=_Validate)


def _AddScenarioArgs(p):
    p.add_argument("--scenario", metavar="NAME",
                   help="a named scenario of models/scenarios.yaml "
                        "(cpg-drake scenarios lists them; default: the "
                        "defaults, 'default')")
    p.add_argument("--scenario-file", metavar="FILE",
                   help="a YAML file of named scenarios (with "
                        "--scenario-name; default models/scenarios.yaml)")
    p.add_argument("--scenario-name", metavar="NAME",
                   help="the scenario in --scenario-file")
    p.add_argument("--scenario-text", metavar="YAML",
                   help="YAML applied on top, e.g. '{speed_mps: 0.8}' "
                        "(cpg-drake scenarios --fields lists the fields; "
                        "default: none)")


def MakeParser() -> argparse.ArgumentParser:
    """The argparse parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="cpg-drake",
        description="Tran et al. (2009) CPG and quadruped controller on "
                    "Drake.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "run", help="simulate a scenario",
        description="Simulates a scenario (the defaults: a trot on flat "
                    "ground at 1 m/s for 10 s) and writes metrics.json, "
                    "rpy.png, logs.npz and the resolved scenario.yaml.")
    _AddScenarioArgs(p)
    p.add_argument("--duration", type=float, metavar="S",
                   help="override duration_s, in s, > 0 (default: the "
                        "scenario's)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default out/<scenario>, or "
                        "out/<scenario>-<hash> with --scenario-text or "
                        "--duration)")
    p.add_argument("--force", action="store_true",
                   help="write into --out even if it holds another "
                        "scenario's run (default: refuse)")
    p.add_argument("--meshcat", action="store_true",
                   help="show the run live in Meshcat, on localhost only "
                        "(default: off)")
    p.add_argument("--html", action="store_true",
                   help="save a standalone Meshcat replay, replay.html "
                        "(default: off)")
    p.add_argument("--video", metavar="FILE",
                   help="render the run offscreen (camera following the "
                        "robot) to FILE.mp4 (default format; 640x480, 30 "
                        "fps) or FILE.gif (400x300, 15 fps) (default: no "
                        "video)")
    p.add_argument("--video-fps", type=float, metavar="FPS",
                   help="frames per second of the video, in (0, 120], at "
                        "most 50 for a GIF (default 30 for MP4, 15 for GIF)")
    p.add_argument("--video-start", type=float, metavar="S",
                   help="render the video from this time, in s (default: "
                        "the start of the run)")
    p.add_argument("--video-end", type=float, metavar="S",
                   help="render the video up to this time, in s (default: "
                        "the end of the run)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar while rendering the video "
                        "(default: a tqdm bar on stderr)")
    p.set_defaults(func=_Run)

    p = sub.add_parser(
        "bench", help="time the controller against the physics floor",
        description="Times the closed-loop diagram, the plant replaying its "
                    "commands (the floor) and the CPG units alone; repeats "
                    "interleaved, medians reported.")
    p.add_argument("--scenario", default="rock_bars", metavar="NAME",
                   help="a named scenario (default rock_bars)")
    p.add_argument("--duration", type=float, default=4.0, metavar="S",
                   help="simulated time of each run, in s, > 0 (default 4)")
    p.add_argument("--repeats", type=int, default=3, metavar="N",
                   help="interleaved repeats, >= 1 (default 3)")
    p.add_argument("--out", metavar="FILE",
                   help="write the figures as JSON here (default: print "
                        "only)")
    p.set_defaults(func=_Bench)

    p = sub.add_parser(
        "ablation", help="the paper's trials with each module on and off",
        description="Runs each trial with the default controller's modules "
                    "left out one at a time (--modules default), or with "
                    "every combination of the paper's three reflexes on the "
                    "paper's controller (--modules paper), 8 runs per trial, "
                    "through the sweep machinery; writes "
                    "ablation_<modules>.md and .json.")
    p.add_argument("--modules", choices=("default", "paper"),
                   default="default",
                   help="which modules to switch (default: default)")
    p.add_argument("--trials", nargs="+", metavar="NAME",
                   default=["slope_12deg", "push_2000N", "rock_bars"],
                   help="named scenarios (default: slope_12deg push_2000N "
                        "rock_bars)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes, >= 0 (default: the CPUs "
                        "this process may use)")
    p.add_argument("--out", default="out/ablation", metavar="DIR",
                   help="output directory (default out/ablation)")
    p.add_argument("--overrides", metavar="YAML",
                   help="YAML applied to every run, e.g. '{duration_s: 2}' "
                        "(default: none)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (default: a tqdm bar on stderr)")
    p.set_defaults(func=_Ablation)

    p = sub.add_parser(
        "compare", help="the paper's CPG against coupled Hopf oscillators",
        description="Runs both CPG models (cpg.model: tran2009 and hopf) "
                    "over the same work: the §II-C perturbations, pattern "
                    "accuracy, gait transitions, the paper's trials, the "
                    "robustness sweeps and the cost; writes compare.md, "
                    "compare.json and figures (docs/hopf.md).")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default out/compare, with "
                        "--quick out/compare-quick)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes for the robot runs, an "
                        "integer >= 0; 0 runs them in this process "
                        "(default: the CPUs this process may use)")
    p.add_argument("--quick", action="store_true",
                   help="cut every part down (1 s robot runs, one point "
                        "per sweep, one 1 s bench repeat): a check in about "
                        "a minute, not the comparison (default: off, the "
                        "full comparison: about 650 s simulated, 15-25 "
                        "CPU minutes)")
    p.add_argument("--parts", nargs="+", metavar="PART",
                   choices=("perturbation", "patterns", "transitions",
                            "trials", "sweeps", "bench"),
                   help="run only these parts, of perturbation, patterns, "
                        "transitions, trials, sweeps, bench (default: all)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar for the robot runs (default: a "
                        "tqdm bar on stderr)")
    p.set_defaults(func=_Compare)

    p = sub.add_parser(
        "scenarios", help="list the named scenarios or the scenario fields",
        description="Lists the named scenarios (with 'default', the "
                    "scenario without --scenario), or with --fields the "
                    "reference of every scenario field.")
    p.add_argument("--scenario-file", metavar="FILE",
                   help="a YAML file of named scenarios (default "
                        "models/scenarios.yaml)")
    p.add_argument("--fields", nargs="?", const="", default=None,
                   metavar="PREFIX",
                   help="print the field reference instead: every field "
                        "(or those under PREFIX, e.g. reflexes.rpy) with "
                        "its type, default, unit, allowed values and "
                        "meaning")
    p.add_argument("--markdown", action="store_true",
                   help="with --fields: as the Markdown table of "
                        "docs/scenario_reference.md (default: plain text)")
    p.set_defaults(func=_Scenarios)

    p = sub.add_parser(
        "perturb", help="the §II-C perturbation experiment",
        description="Runs a CpgUnit with the App. B knee patterns and the "
                    "four neuron perturbations of §II-C (Fig. 3).")
    p.add_argument("--out", default="out/perturb", metavar="DIR",
                   help="output directory (default out/perturb)")
    p.add_argument("--network", default="trained",
                   choices=("trained", "constructed", "appendix_b"),
                   help="the trot network: shipped RTRL-trained, "
                        "constructed, or the paper's App. B W (default "
                        "trained)")
    p.add_argument("--regulation-gain", type=float, default=2.0,
                   metavar="C", help="c of Eq. 5, >= 0 (default 2)")
    p.add_argument("--impact-width", type=float, default=0.001,
                   metavar="S",
                   help="width of the 2000 rad/s impact pulse, in s "
                        "(default 0.001)")
    p.add_argument("--phase-coupling", type=float, default=0.0,
                   metavar="K",
                   help="beyond the paper: the inter-leg phase coupling of "
                        "the contact-driven phase, in 1/s, >= 0 (default 0, "
                        "the paper's CPG)")
    p.add_argument("--phase-case", action="store_true",
                   help="also kick leg 1's oscillator phase by a quarter "
                        "period (the case 'phase'; default: off)")
    p.set_defaults(func=_Perturb)

    p = sub.add_parser(
        "train", help="train a gait network with RTRL",
        description="Trains the 8-neuron network of Eq. 3 for one gait by "
                    "Real-Time Recurrent Learning (App. A) and prints its "
                    "limit cycle and Floquet multipliers.")
    p.add_argument("--gait", required=True,
                   choices=("walk", "trot", "pace", "jump", "bound",
                            "pronk"),
                   help="the Table I gait (required)")
    p.add_argument("--period", type=float, default=1.0, metavar="S",
                   help="the period T it is trained at, in s, > 0 "
                        "(default 1)")
    p.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the random initialisation and segments "
                        "(default 0)")
    p.add_argument("--method", default="rk4", choices=("rk4", "euler"),
                   help="the network map RTRL differentiates: App. A's "
                        "Euler step or RK4 (default rk4)")
    p.add_argument("--init", default="random",
                   choices=("random", "constructed"),
                   help="start from random weights or the constructed "
                        "network (default random)")
    p.add_argument("--max-iterations", type=int, default=1500, metavar="N",
                   help="gradient steps at most (default 1500)")
    p.add_argument("--out", metavar="FILE",
                   help="write the network JSON here (default: print "
                        "only)")
    p.set_defaults(func=_Train)

    p = sub.add_parser("gaits", help="list the gaits and shipped networks",
                       description="Table I, the leg-motion design of each "
                                   "gait and its shipped network.")
    p.set_defaults(func=_Gaits)

    _AddSweepParser(sub)
    _AddValidateParser(sub)
    _AddTuneParser(sub)
    return parser


def main(argv=None) -> int:
    """Runs ``cpg-drake``; returns the exit status (0 ok, 1 run failed, 2
    bad input)."""
    parser = MakeParser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ValueError) as e:
        print(f"cpg-drake {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
