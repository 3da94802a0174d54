"""``cpg-drake compare``: the paper's CPG (``cpg.model: tran2009``) against
coupled Hopf oscillators (``cpg.model: hopf``, ``cpg_drake.cpg.hopf``) over
the same work, side by side (issue 15; the models and the measures are in
docs/hopf.md).

The parts (``PARTS``; each can be run alone):

* **perturbation**: the four kicks of §II-C (Fig. 3) on the App. B knee
  patterns; for the Hopf model the kicks enter each oscillator's Cartesian
  X_i = r_i cos ψ_i (``cpg_drake.cpg.perturbation``). Recovery in periods,
  to the unperturbed output and to the cycle (up to the lasting common
  phase shift).
* **patterns**: how exactly each reproduces a designed pattern, free
  running: RMSE of the steady-state output against the pattern (as is, and
  at the best common time shift), its period and its phase lags, for the
  App. B knee and the k-library's trot and walk knees.
* **transitions**: trot → walk and walk → trot at 0.5 m/s on the CPG alone
  (the commander and the CPG, no plant): the time until every leg's phase
  lag is within ``LAG_TOLERANCE_CYCLES`` of the new gait's and stays, the
  lags' steady error, and the largest joint-command jump |Δq - q̇Δt| in one
  1 ms step.
* **trials**: the paper's three trials (``TRIALS``), each model: success,
  progress, max |roll|.
* **sweeps**: the shipped robustness sweeps (``SWEEPS``), the Hopf side
  with the overrides ``{cpg: {model: hopf}}`` (what ``cpg-drake sweep FILE
  --overrides "{cpg: {model: hopf}}"`` runs): success rates with 95%
  Wilson intervals.
* **bench**: ``cpg-drake bench``'s timing of the full diagram and of the
  CPG alone, each model.

The trials and the sweeps run as sweeps (resumable ``results.jsonl`` under
``DIR/trials/`` and ``DIR/sweeps/``) on one process pool. ``--quick`` cuts
every part down (short runs, one point per sweep) to check the whole in
about a minute; its numbers are not the comparison.
"""

from __future__ import annotations

import dataclasses
import sys
import time
import typing
from pathlib import Path

import numpy as np

from cpg_drake.io import WriteJsonAtomic, WriteTextAtomic
from cpg_drake.studies.validate import WilsonInterval

MODELS = ("tran2009", "hopf")
MODEL_LABELS = {"tran2009": "Tran 2009 (RNN + Fourier)",
                "hopf": "Hopf (Righetti-Ijspeert)"}
PARTS = ("perturbation", "patterns", "transitions", "trials", "sweeps",
         "bench")
TRIALS = ("slope_12deg", "push_2000N", "rock_bars")
# Run-time commands on the robot, in the full comparison only.
EXTRA_TRIALS = ("gait_change",)
SWEEPS = ("push_sides.yaml", "rock_bar_seeds.yaml")
HOPF_OVERRIDES = {"cpg": {"model": "hopf"}}
LAG_TOLERANCE_CYCLES = 0.05
_DT = 1e-3


@dataclasses.dataclass
class CompareSettings:
    """How much of each part to run (``Full`` or ``Quick``).

    Attributes:
        quick: The cut-down check (numbers not for comparison).
        perturb_duration_s: Length of each §II-C run (the inputs end at
            2 s).
        pattern_periods: Free-running periods per pattern; the last 4 are
            measured.
        transition_at_s: When the gait command comes (after the start-up
            ramp).
        transition_after_s: Time simulated after it.
        trials: The named scenarios run with each model.
        trial_duration_s: Their duration (None: the scenario's).
        sweep_points: Points of each sweep (None: all).
        sweep_duration_s: Duration of each sweep run (None: the sweep's).
        bench_duration_s, bench_repeats: ``cpg-drake bench``'s.
        hopf_coupling: The Hopf model's coupling w (None: the scenario
            default, ``HopfConfig.coupling``).
    """

    quick: bool = False
    perturb_duration_s: float = 10.0
    pattern_periods: int = 16
    transition_at_s: float = 3.0
    transition_after_s: float = 8.0
    trials: tuple = TRIALS + EXTRA_TRIALS
    trial_duration_s: typing.Optional[float] = None
    sweep_points: typing.Optional[int] = None
    sweep_duration_s: typing.Optional[float] = None
    bench_duration_s: float = 4.0
    bench_repeats: int = 3
    hopf_coupling: typing.Optional[float] = None

    def HopfOverrides(self) -> dict:
        """The scenario overrides of the Hopf side (``HOPF_OVERRIDES``, and
        the coupling if set)."""
        overrides = {"cpg": dict(HOPF_OVERRIDES["cpg"])}
        if self.hopf_coupling is not None:
            overrides["cpg"]["hopf"] = {"coupling": self.hopf_coupling}
        return overrides

    @classmethod
    def Full(cls) -> "CompareSettings":
        """The comparison (about 650 s of robot simulation, 15-25 CPU
        minutes: schedule it)."""
        return cls()

    @classmethod
    def Quick(cls) -> "CompareSettings":
        """Every part cut down, about a minute on two cores."""
        return cls(quick=True, perturb_duration_s=6.0, pattern_periods=8,
                   transition_at_s=2.0, transition_after_s=4.0,
                   trials=TRIALS, trial_duration_s=1.0, sweep_points=1,
                   sweep_duration_s=1.0, bench_duration_s=1.0,
                   bench_repeats=1)


# ---------------------------------------------------------------------------
# The CPG alone.

def _HopfConfig(settings: CompareSettings):
    from cpg_drake.control.cpg_commander import HopfConfig
    config = HopfConfig()
    if settings.hopf_coupling is not None:
        config.coupling = settings.hopf_coupling
    return config


def _HopfParams(params, duty_factor: float, settings: CompareSettings):
    """The Hopf model at the scenario defaults (``HopfConfig``, the
    coupling of ``settings``) for the unit parameters ``params`` (its λ)
    and a duty factor."""
    from cpg_drake.cpg.hopf import HopfParams, ReflexRate
    config = _HopfConfig(settings)
    return HopfParams(duty_factor=duty_factor,
                      reflex_rate_per_s=ReflexRate(params),
                      convergence=config.convergence,
                      coupling=config.coupling,
                      duty_rate_per_s=config.duty_rate_per_s)


def _Simulate(diagram, duration):
    from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                          SimulatorConfig)
    simulator = Simulator(diagram)
    # The plant's integration: explicit Euler at 1 ms.
    ApplySimulatorConfig(SimulatorConfig(
        integration_scheme="explicit_euler", max_step_size=_DT,
        use_error_control=False), simulator)
    simulator.AdvanceTo(duration)
    return simulator.get_context()


def AppendixBParams():
    """The App. B knee patterns on the shipped trot network, as
    ``cpg-drake perturb`` runs them (T = 1 s, c = 2, κ floor 0.05)."""
    from cpg_drake.cpg.gaits import GetGait
    from cpg_drake.cpg.network import AppendixBPreset
    from cpg_drake.cpg.params import CpgParams
    from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
    preset = AppendixBPreset()
    a, b = preset.KneeCoefficients()
    gait = GetGait(preset.gait)
    return CpgParams(network=LoadGaitNetwork(gait.name, "trained",
                                             preset.period),
                     a=a, b=b, period=preset.period,
                     phase_offsets=gait.phase_offsets, regulation_gain=2.0,
                     reflex_gain_floor=0.05)


def ComparePerturbation(settings: CompareSettings):
    """The §II-C experiment with each model; returns (metrics by model,
    runs by model)."""
    from cpg_drake.cpg.perturbation import (PerturbationConfig,
                                            RunPerturbationExperiment)
    params = AppendixBParams()
    config = PerturbationConfig(duration_s=settings.perturb_duration_s)
    metrics, runs = {}, {}
    for model in MODELS:
        hopf = (_HopfParams(params, 0.5, settings) if model == "hopf"
                else None)
        metrics[model], runs[model] = RunPerturbationExperiment(
            params, config, model, hopf)
    return metrics, runs


def PatternCases():
    """(name, the four joint types' CpgParams, the joint type measured,
    duty factor) of the patterns compared."""
    from cpg_drake.control.cpg_commander import CpgConfig, MakeCpgParams
    from cpg_drake.robot.klibrary import LoadKLibrary
    knee = AppendixBParams()
    cases = [("App. B knee (trot, T = 1 s)", [knee] * 4, 2, 0.5)]
    for gait, speed, height in (("trot", 1.0, 0.08), ("walk", 0.5, 0.06)):
        config = CpgConfig(gait=gait, step_height_m=height)
        cases.append((f"k-library {gait} knee ({speed} m/s, h = {height} m)",
                      MakeCpgParams(config, speed), 2,
                      LoadKLibrary(gait).duty_factor))
    return cases


def _FreeRun(model, params, joint, duty, duration, settings):
    """(t, the measured joint's commands (4, n), phases (4, n))."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput
    from cpg_drake.cpg.hopf import HopfCpg
    from cpg_drake.cpg.unit import CpgUnit
    builder = DiagramBuilder()
    if model == "hopf":
        system = builder.AddSystem(HopfCpg(params, _HopfParams(
            params[0], duty, settings)))
        out = system.get_desired_state_output_port(joint)
    else:
        system = builder.AddSystem(CpgUnit(params[joint]))
        out = system.get_desired_state_output_port()
    q_log = LogVectorOutput(out, builder, _DT)
    phase_log = LogVectorOutput(system.get_phase_output_port(), builder, _DT)
    context = _Simulate(builder.Build(), duration)
    log = q_log.FindLog(context)
    return (log.sample_times(), log.data()[:4],
            phase_log.FindLog(context).data())


def _LagErrors(phase, offsets):
    """Each sample's largest |phase lag error| over the legs (cycles)."""
    offsets = np.asarray(offsets, dtype=float)[:, None]
    err = np.mod(phase - phase[[0]] - (offsets - offsets[0]) + 0.5,
                 1.0) - 0.5
    return np.max(np.abs(err), axis=0)


def ComparePatterns(settings: CompareSettings):
    """How exactly each model reproduces each ``PatternCases`` pattern;
    returns (rows, traces for the figure)."""
    from cpg_drake.cpg.fourier import FourierSeries
    rows, traces = [], []
    for name, params, joint, duty in PatternCases():
        p = params[joint]
        T = p.period
        duration = settings.pattern_periods * T
        entry = {"pattern": name, "period_s": T, "duty_factor": duty,
                 "models": {}}
        trace = {"pattern": name, "models": {}}
        for model in MODELS:
            t, q, phase = _FreeRun(model, params, joint, duty, duration,
                                   settings)
            series = [FourierSeries(p.a[i], p.b[i], T) for i in range(4)]
            design = np.array([s.Evaluate(t, p.phase_offsets[i] * T)
                               for i, s in enumerate(series)])
            steady = t >= duration - 4 * T - 1e-9
            err = q[:, steady] - design[:, steady]
            rmse = float(np.sqrt(np.mean(err ** 2)))
            # The best common time shift (an autonomous oscillator's phase
            # is free): about the mean phase difference to the design,
            # within 5% of a period on a 0.5 ms grid, then to 0.02 ms.
            ts = t[steady]

            def Rmse(shift):
                d = np.array([s.Evaluate(ts + shift, p.phase_offsets[i] * T)
                              for i, s in enumerate(series)])
                return float(np.sqrt(np.mean((q[:, steady] - d) ** 2)))
            lead = 2 * np.pi * (phase[:, steady] - ts / T -
                                np.asarray(p.phase_offsets)[:, None])
            guess = float(np.arctan2(np.mean(np.sin(lead)),
                                     np.mean(np.cos(lead))) / (2 * np.pi) * T)
            coarse = guess + np.arange(-0.05 * T, 0.05 * T + 1e-9, 5e-4)
            best_shift = float(coarse[int(np.argmin([Rmse(x)
                                                     for x in coarse]))])
            fine = best_shift + np.arange(-5e-4, 5e-4 + 1e-9, 2e-5)
            errors = [Rmse(x) for x in fine]
            best_shift = float(fine[int(np.argmin(errors))])
            best = min(float(np.min(errors)), rmse)
            psi = np.unwrap(2 * np.pi * phase[0, steady])
            rate = float(np.polyfit(ts, psi, 1)[0])
            ptp = float(np.max(np.ptp(design[:, steady], axis=1)))
            entry["models"][model] = {
                "rmse_rad": rmse,
                "rmse_best_shift_rad": best,
                "best_shift_s": best_shift,
                "rmse_best_shift_fraction_of_peak_to_peak": best / ptp,
                "period_s": 2 * np.pi / rate,
                "max_lag_error_deg": float(np.max(
                    _LagErrors(phase[:, steady], p.phase_offsets)) * 360),
            }
            last = t >= duration - 2 * T - 1e-9
            shifted = np.array([s.Evaluate(t[last] + best_shift,
                                           p.phase_offsets[i] * T)
                                for i, s in enumerate(series)])
            trace["models"][model] = (t[last], q[:, last],
                                      design[:, last], shifted)
        rows.append(entry)
        traces.append(trace)
    return rows, traces


def RunCpgAlone(model: str, gait: str, speed_mps: float, step_height_m,
                commands, duration: float, hopf_config=None):
    """The commander and the CPG (``model``) alone, from the scenario's
    start (the start-up ramp), with run-time ``commands`` (and the Hopf
    model's ``hopf_config``, default ``HopfConfig()``); returns (t, phases
    (4, n), joint commands (32, n): angles then rates)."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput
    from cpg_drake.control.controller import AddCpgController
    from cpg_drake.control.cpg_commander import CpgConfig
    config = CpgConfig(model=model, gait=gait, step_height_m=step_height_m)
    if hopf_config is not None:
        config.hopf = hopf_config
    builder = DiagramBuilder()
    cpg = AddCpgController(builder, None, None, config, speed_mps, commands)
    phase_log = LogVectorOutput(cpg.get_phase_output_port(), builder, _DT)
    q_log = LogVectorOutput(cpg.joint_command.get_output_port(), builder,
                            _DT)
    context = _Simulate(builder.Build(), duration)
    log = phase_log.FindLog(context)
    return log.sample_times(), log.data(), q_log.FindLog(context).data()


def CompareTransitions(settings: CompareSettings):
    """Trot → walk and walk → trot at 0.5 m/s (step height 0.06 m, as the
    ``gait_change`` scenario), each model, on the CPG alone; returns (rows,
    traces)."""
    from cpg_drake.control.commands import CommandEvent
    from cpg_drake.control.cpg_commander import CpgConfig
    from cpg_drake.cpg.gaits import GetGait
    t_c = settings.transition_at_s
    duration = t_c + settings.transition_after_s
    rows, traces = [], []
    for g0, g1 in (("trot", "walk"), ("walk", "trot")):
        entry = {"from": g0, "to": g1, "command_time_s": t_c,
                 "blend_s": CpgConfig().gait_transition_s,
                 "tolerance_cycles": LAG_TOLERANCE_CYCLES, "models": {}}
        trace = {"from": g0, "to": g1, "models": {}}
        for model in MODELS:
            t, phase, q = RunCpgAlone(model, g0, 0.5, 0.06,
                                      [CommandEvent(time_s=t_c, gait=g1)],
                                      duration, _HopfConfig(settings))
            before = _LagErrors(phase, GetGait(g0).phase_offsets)
            after = _LagErrors(phase, GetGait(g1).phase_offsets)
            steady_before = (t >= t_c - 1.0) & (t < t_c)
            steady_after = t >= duration - 1.5
            outside = np.flatnonzero((after > LAG_TOLERANCE_CYCLES) &
                                     (t >= t_c))
            reached = not (outside.size and t[outside[-1]] >=
                           duration - 1.0)
            transition = (float(t[outside[-1]] + _DT - t_c) if outside.size
                          else 0.0)
            # The largest jump of a command in one step beyond its rate:
            # |q(t + Δt) - q(t) - q̇ Δt|, q̇ the mean of the step's end rates
            # (as tests/test_walking.py measures it on the robot).
            jump = np.abs(np.diff(q[:16], axis=1) - 0.5 * _DT *
                          (q[16:, 1:] + q[16:, :-1]))
            ts = t[:-1]
            entry["models"][model] = {
                "lag_error_before_deg": float(
                    np.max(before[steady_before]) * 360),
                "lag_error_after_deg": float(
                    np.max(after[steady_after]) * 360),
                "reached": bool(reached),
                "transition_time_s": transition if reached else None,
                "max_jump_rad": float(np.max(jump[:, ts >= t_c])),
                "max_jump_before_rad": float(np.max(
                    jump[:, (ts >= t_c - 1.0) & (ts < t_c)])),
            }
            trace["models"][model] = (t, after * 360, q[8], phase)
        rows.append(entry)
        traces.append(trace)
    return rows, traces


# ---------------------------------------------------------------------------
# The robot: trials and sweeps, on one pool.

def ShortOverrides(scenario_name: str, duration_s: float) -> dict:
    """Overrides that cut a named scenario to ``duration_s``, its pushes and
    commands past the end moved to half of it (``--quick``)."""
    import yaml

    from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario
    data = yaml.safe_load(DumpScenario(LoadScenario(None, scenario_name)))
    overrides = {"duration_s": duration_s}
    for key in ("pushes", "commands"):
        items = data.get(key) or []
        if any(item["time_s"] >= 0.5 * duration_s for item in items):
            overrides[key] = [dict(item, time_s=min(item["time_s"],
                                                    0.5 * duration_s))
                              for item in items]
    return overrides


def TrialSweep(trial: str, settings: CompareSettings):
    """A sweep of one named scenario over the two models."""
    from cpg_drake.studies.sweep.spec import ParseSweep
    overrides = {}
    if settings.trial_duration_s is not None:
        overrides = ShortOverrides(trial, settings.trial_duration_s)
    if settings.hopf_coupling is not None:
        # (tran2009 ignores it)
        overrides["cpg"] = {"hopf": {"coupling": settings.hopf_coupling}}
    return ParseSweep({
        "name": f"compare_{trial}",
        "description": f"{trial} with each CPG model",
        "base_scenario": trial,
        "overrides": overrides,
        "mode": "grid",
        "fields": {"cpg.model": list(MODELS)},
        "axes": ["cpg.model"],
        "save_runs": True,
    })


def RobustnessSweep(filename: str, model: str, settings: CompareSettings):
    """A shipped sweep (``models/sweeps/``), with ``HOPF_OVERRIDES`` for the
    Hopf side, cut to ``settings``; returns (sweep, the overrides added)."""
    from cpg_drake.simulation.fields import MergeInto
    from cpg_drake.studies.sweep.spec import LoadSweep, ShippedSweepsDir
    sweep = LoadSweep(ShippedSweepsDir() / filename)
    extra = {}
    if model == "hopf":
        MergeInto(extra, settings.HopfOverrides())
    if settings.sweep_duration_s is not None:
        extra.update(ShortOverrides(sweep.base_scenario,
                                    settings.sweep_duration_s))
    if extra:
        MergeInto(sweep.overrides, extra)
    if settings.sweep_points is not None:
        # The first values of each field: a point of the same grid.
        n = settings.sweep_points
        for field in sweep.fields:
            if field.values is not None:
                field.values = field.values[:n]
            n = 1
    return sweep, extra


def RunSweeps(jobs, workers: typing.Optional[int] = None,
              progress: bool = True, log_path=None) -> list:
    """Runs several sweeps on one backend (as ``RunSweep`` runs one: each
    into its own directory's ``results.jsonl``, resumable, with its
    summary), so that a pool never waits on one sweep's last run.

    Args:
        jobs: (sweep, out_dir) pairs.
        workers: Local worker processes (default: the CPUs; 0: in this
            process).
        log_path: Where the local workers' output goes (default
            ``workers.log`` beside the first job's directory).

    Returns:
        Each job's records, in sweep order.
    """
    from tqdm import tqdm

    from cpg_drake.studies.sweep.backends import (WORKERS_LOG,
                                                  InProcessOutcomes,
                                                  LocalOutcomes)
    from cpg_drake.studies.sweep.report import SummarizeSweep
    from cpg_drake.studies.sweep.results import (RESULTS_FILE, AppendResult,
                                                 CutPartialLine,
                                                 LatestResults, MakeRecord,
                                                 ReadResults)
    from cpg_drake.studies.sweep.runner import (DefaultWorkers,
                                                RunScenarioYaml)
    prepared, tasks = [], []
    for n, (sweep, out) in enumerate(jobs):
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        WriteTextAtomic(out / "sweep.yaml", sweep.ToYaml())
        runs = sweep.Runs()
        path = out / RESULTS_FILE
        CutPartialLine(path)
        latest = LatestResults(ReadResults(path))
        done = {run.run_id: latest[run.run_id] for run in runs
                if run.run_id in latest}
        prepared.append((sweep, out, runs, done, {}))
        for run in runs:
            if run.run_id in done:
                continue
            run_dir = (str((out / "runs" / run.run_id).resolve())
                       if sweep.save_runs else None)
            tasks.append({"run_id": run.run_id, "run_fn": RunScenarioYaml,
                          "scenario_yaml": run.scenario_yaml,
                          "run_dir": run_dir, "job": n,
                          "name": f"{sweep.name}[{run.index}]"})
    skipped = sum(len(p[3]) for p in prepared)
    if skipped:
        print(f"resuming: {skipped} runs already recorded", file=sys.stderr)
    workers = DefaultWorkers() if workers is None else workers
    if not tasks:
        outcomes = iter(())
    elif workers == 0:
        backend = "in-process"
        outcomes = InProcessOutcomes(tasks)
    else:
        backend = "local"
        log = Path(log_path or Path(jobs[0][1]).parent / WORKERS_LOG)
        outcomes = LocalOutcomes(tasks, min(workers, len(tasks)), "spawn",
                                 None, str(log.resolve()))
    bar = tqdm(total=len(tasks), desc="robot runs", unit="run",
               file=sys.stderr, disable=not progress, dynamic_ncols=True)
    try:
        for task, outcome in outcomes:
            sweep, out, runs, done, new = prepared[task["job"]]
            run = next(r for r in runs if r.run_id == task["run_id"])
            record = MakeRecord(sweep, run, outcome, backend,
                                task["run_dir"])
            AppendResult(out / RESULTS_FILE, record)
            new[run.run_id] = record
            bar.update(1)
    finally:
        close = getattr(outcomes, "close", None)
        if close is not None:
            close()
        bar.close()
    results = []
    for sweep, out, runs, done, new in prepared:
        records = [dict(new.get(r.run_id) or done[r.run_id], index=r.index)
                   for r in runs if r.run_id in new or r.run_id in done]
        SummarizeSweep(records, out, sweep,
                       run_ids=[r.run_id for r in runs])
        results.append(records)
    return results


def _TrialRow(record: dict) -> dict:
    m = record.get("metrics") or {}
    return {
        "status": record.get("status"),
        "success": bool(record.get("success")),
        "fell": m.get("fell"),
        "progress_ratio": m.get("progress_ratio"),
        "distance_m": m.get("distance_m"),
        "lateral_drift_m": m.get("lateral_drift_m"),
        "max_abs_roll_deg": m.get("max_abs_roll_deg"),
        "failure_reason": m.get("failure_reason", record.get("error")),
        "sim_time_s": m.get("sim_time_s"),
        "run_dir": record.get("run_dir"),
    }


def CompareRobot(out, settings: CompareSettings, parts=PARTS,
                 workers: typing.Optional[int] = None,
                 progress: bool = True) -> dict:
    """The trials and the robustness sweeps (as ``parts`` asks) on one
    pool; returns {"trials": ..., "sweeps": ...}."""
    from cpg_drake.studies.sweep.runner import DefaultOutDir
    out = Path(out)
    jobs, kinds = [], []
    if "trials" in parts:
        for trial in settings.trials:
            jobs.append((TrialSweep(trial, settings), out / "trials" / trial))
            kinds.append(("trial", trial, None))
    if "sweeps" in parts:
        for filename in SWEEPS:
            for model in MODELS:
                sweep, extra = RobustnessSweep(filename, model, settings)
                # The directory ``cpg-drake sweep --overrides`` would use.
                name = DefaultOutDir(sweep.name, extra or None).name
                jobs.append((sweep, out / "sweeps" / name))
                kinds.append(("sweep", sweep.name, model))
    result = {"trials": {}, "sweeps": {}}
    if not jobs:
        return result
    for (kind, name, model), records, (sweep, job_out) in zip(
            kinds, RunSweeps(jobs, workers, progress,
                             out / "workers.log"), jobs):
        if kind == "trial":
            result["trials"][name] = {
                r["point"]["cpg.model"]: _TrialRow(r) for r in records}
            continue
        ok = [r for r in records if r.get("status") == "ok"]
        successes = sum(bool(r.get("success")) for r in ok)
        low, high = WilsonInterval(successes, len(ok)) or (0.0, 1.0)
        reasons = {}
        for r in ok:
            if not r.get("success"):
                key = str(r.get("failure_reason")).split(":")[0]
                reasons[key] = reasons.get(key, 0) + 1
        result["sweeps"].setdefault(name, {})[model] = {
            "runs": len(records), "completed": len(ok),
            "successes": successes,
            "success_rate": successes / len(ok) if ok else None,
            "wilson_95": [low, high],
            "failures": reasons,
            "overrides": sweep.overrides,
            "out_dir": str(job_out),
        }
    return result


def CompareBench(settings: CompareSettings, progress=None) -> dict:
    """``cpg-drake bench`` on rock_bars with each model."""
    import json

    from cpg_drake.studies.bench import RunBenchmark
    result = {}
    for model in MODELS:
        text = json.dumps(settings.HopfOverrides() if model == "hopf" else
                          {"cpg": {"model": model}})
        bench = RunBenchmark("rock_bars", settings.bench_duration_s,
                             settings.bench_repeats, progress=progress,
                             scenario_text=text)
        result[model] = {
            "full_wall_per_sim_s": bench["full"]["wall_per_sim_s"],
            "floor_wall_per_sim_s": bench["floor"]["wall_per_sim_s"],
            "cpg_wall_per_sim_s": bench["cpg"]["wall_per_sim_s"],
            "overhead_ratio": bench["overhead_ratio"],
            "full_realtime_factor": bench["full"]["realtime_factor"],
            "samples_full_wall_s": bench["full"]["samples_wall_s"],
            "samples_cpg_wall_s": bench["cpg"]["samples_wall_s"],
            "sim_duration_s": bench["sim_duration_s"],
            "repeats": bench["repeats"],
        }
    return result


# ---------------------------------------------------------------------------
# The whole comparison.

def RunComparison(out_dir, quick: bool = False,
                  workers: typing.Optional[int] = None, parts=PARTS,
                  progress: bool = True, log=print,
                  hopf_coupling: typing.Optional[float] = None) -> dict:
    """Runs the ``parts`` of the comparison; writes ``compare.json``,
    ``compare.md`` and the figures into ``out_dir``; returns the result.

    Args:
        quick: ``CompareSettings.Quick`` (a check, not the comparison).
        workers: Local worker processes for the robot runs (default: the
            CPUs; 0: in this process).
        log: Where progress lines go (None: nowhere).
        hopf_coupling: The Hopf model's coupling (None: the scenario
            default).
    """
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        raise ValueError(f"unknown comparison part(s) {unknown}; the parts "
                         f"are {list(PARTS)}")
    log = log or (lambda *args, **kwargs: None)
    settings = CompareSettings.Quick() if quick else CompareSettings.Full()
    settings.hopf_coupling = hopf_coupling
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = {"quick": quick, "parts": list(parts),
              "settings": dataclasses.asdict(settings), "timings_s": {},
              "figures": []}
    figures = result["figures"]

    def Timed(name, fn):
        start = time.perf_counter()
        value = fn()
        result["timings_s"][name] = time.perf_counter() - start
        log(f"  {name}: {result['timings_s'][name]:.1f} s")
        return value

    if "perturbation" in parts:
        metrics, runs = Timed("perturbation",
                              lambda: ComparePerturbation(settings))
        result["perturbation"] = metrics
        figures.append(str(PlotPerturbationComparison(
            runs, metrics, out / "perturbation.png")))
    if "patterns" in parts:
        rows, traces = Timed("patterns", lambda: ComparePatterns(settings))
        result["patterns"] = rows
        figures.append(str(PlotPatternComparison(traces,
                                                 out / "patterns.png")))
    if "transitions" in parts:
        rows, traces = Timed("transitions",
                             lambda: CompareTransitions(settings))
        result["transitions"] = rows
        figures.append(str(PlotTransitionComparison(
            traces, rows, out / "transitions.png")))
    if "trials" in parts or "sweeps" in parts:
        robot = Timed("robot runs", lambda: CompareRobot(
            out, settings, parts, workers, progress))
        if "trials" in parts:
            result["trials"] = robot["trials"]
            figures.append(str(PlotTrialComparison(robot["trials"],
                                                   out / "trials.png")))
        if "sweeps" in parts:
            result["sweeps"] = robot["sweeps"]
            figures.append(str(PlotRobustness(robot["sweeps"],
                                              out / "robustness.png")))
    if "bench" in parts:
        result["bench"] = Timed("bench", lambda: CompareBench(settings))
    WriteJsonAtomic(out / "compare.json", result)
    WriteTextAtomic(out / "compare.md", FormatComparison(result))
    return result


# ---------------------------------------------------------------------------
# The report.

def _Number(value, fmt="{:.2f}", none="-"):
    return none if value is None else fmt.format(value)


def FormatComparison(result: dict) -> str:
    """The comparison as Markdown (``compare.md``)."""
    lines = ["# The paper's CPG against coupled Hopf oscillators", ""]
    if result.get("quick"):
        lines += ["**Quick check (`--quick`): every part cut down; these "
                  "numbers are not the comparison.**", ""]
    lines += [f"Models: `tran2009` = {MODEL_LABELS['tran2009']}; `hopf` = "
              f"{MODEL_LABELS['hopf']}, same k-library patterns (see "
              f"docs/hopf.md).", ""]
    if "perturbation" in result:
        p = result["perturbation"]
        lines += ["## §II-C perturbations (Fig. 3), App. B knee, T = 1 s",
                  "",
                  "Recovery (periods) from the end of the input until every "
                  "output stays within 2% of the peak-to-peak of the "
                  "unperturbed one: to the unperturbed output / to the cycle "
                  "(the unperturbed output shifted by the lasting common "
                  "phase shift, in cycles). '≥' : not within the run.", "",
                  "| case | tran2009 | hopf | hopf phase shift (cycles) | "
                  "max deviation tran2009 / hopf (rad) |",
                  "| --- | --- | --- | --- | --- |"]
        for a, b in zip(p["tran2009"]["cases"], p["hopf"]["cases"]):
            def Cell(c):
                mark = "" if c["recovered"] else "≥ "
                cmark = "" if c["cycle_recovered"] else "≥ "
                return (f"{mark}{c['recovery_periods']:.2f} / "
                        f"{cmark}{c['cycle_recovery_periods']:.2f}")
            lines.append(f"| {a['name']} | {Cell(a)} | {Cell(b)} | "
                         f"{b['phase_shift_cycles']:+.3f} | "
                         f"{a['max_deviation_rad']:.2f} / "
                         f"{b['max_deviation_rad']:.2f} |")
        lines += ["", f"Steady-state RMSE before the inputs: tran2009 "
                  f"{p['tran2009']['steady_state_rmse_rad'] * 1e3:.2f} mrad,"
                  f" hopf {p['hopf']['steady_state_rmse_rad'] * 1e3:.2g} "
                  f"mrad.", ""]
    if "patterns" in result:
        lines += ["## Reproducing a designed pattern (free running)", "",
                  "RMSE of the steady-state output (last 4 periods, 4 legs) "
                  "against the designed pattern, as is and at the best "
                  "common time shift; the measured period; the largest "
                  "phase-lag error.", "",
                  "| pattern | model | RMSE (mrad) | RMSE best shift (mrad) "
                  "| period (s) | max lag error (°) |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for row in result["patterns"]:
            for model in MODELS:
                m = row["models"][model]
                lines.append(
                    f"| {row['pattern']} | {model} | "
                    f"{m['rmse_rad'] * 1e3:.2f} | "
                    f"{m['rmse_best_shift_rad'] * 1e3:.2f} | "
                    f"{m['period_s']:.4f} (of {row['period_s']:g}) | "
                    f"{m['max_lag_error_deg']:.2f} |")
        lines.append("")
    if "transitions" in result:
        lines += ["## Gait transitions (CPG alone, 0.5 m/s)", "",
                  f"Time from the command until every phase lag stays "
                  f"within {LAG_TOLERANCE_CYCLES * 360:.0f}° of the new "
                  f"gait's (the commander blends the leg offsets over 1 s); "
                  f"the lags' steady error before and after; the largest "
                  f"joint-command jump |Δq - q̇Δt| in a 1 ms step (q̇ the "
                  f"mean of the step's end rates) after the command (and in "
                  f"the second before it).", "",
                  "| transition | model | time (s) | lag error before / "
                  "after (°) | max jump after (before) (mrad) |",
                  "| --- | --- | --- | --- | --- |"]
        for row in result["transitions"]:
            for model in MODELS:
                m = row["models"][model]
                time_text = (f"{m['transition_time_s']:.2f}" if m["reached"]
                             else "not reached")
                lines.append(
                    f"| {row['from']} → {row['to']} | {model} | {time_text}"
                    f" | {m['lag_error_before_deg']:.1f} / "
                    f"{m['lag_error_after_deg']:.1f} | "
                    f"{m['max_jump_rad'] * 1e3:.3f} "
                    f"({m['max_jump_before_rad'] * 1e3:.3f}) |")
        lines.append("")
    if "trials" in result:
        lines += ["## The paper's trials", "",
                  "Cells: ✓ success / ✗ criteria not met / fell; progress "
                  "(distance over the commanded distance), max |roll|.", "",
                  "| trial | " + " | ".join(MODELS) + " |",
                  "| --- |" + " --- |" * len(MODELS)]
        for trial, by_model in result["trials"].items():
            cells = []
            for model in MODELS:
                r = by_model.get(model)
                if r is None:
                    cells.append("-")
                elif r["status"] != "ok":
                    cells.append(f"error ({r['failure_reason']})")
                else:
                    mark = "✓" if r["success"] else (
                        "fell" if r["fell"] else "✗")
                    cells.append(f"{mark} {_Number(r['progress_ratio'])}, "
                                 f"{_Number(r['max_abs_roll_deg'], '{:.1f}')}"
                                 f"°")
            lines.append(f"| {trial} | " + " | ".join(cells) + " |")
        lines.append("")
    if "sweeps" in result:
        lines += ["## Robustness sweeps", "",
                  "Success rate over the completed runs, 95% Wilson "
                  "interval.", "",
                  "| sweep | model | successes | rate | 95% interval | "
                  "failures |", "| --- | --- | --- | --- | --- | --- |"]
        for name, by_model in result["sweeps"].items():
            for model in MODELS:
                s = by_model.get(model)
                if s is None:
                    continue
                rate = (f"{100 * s['success_rate']:.0f}%"
                        if s["success_rate"] is not None else "n/a")
                low, high = s["wilson_95"]
                failures = ", ".join(f"{k} ({v})" for k, v in
                                     s["failures"].items()) or "-"
                lines.append(f"| {name} | {model} | {s['successes']}/"
                             f"{s['completed']} | {rate} | "
                             f"[{100 * low:.0f}%, {100 * high:.0f}%] | "
                             f"{failures} |")
        lines.append("")
    if "bench" in result:
        lines += ["## Cost (rock_bars, `cpg-drake bench`)", "",
                  "Wall time per simulated second, median of the repeats "
                  "(the machine is shared: compare within a row).", "",
                  "| model | full diagram (ms/s) | CPG alone (ms/s) | "
                  "physics floor (ms/s) | full / floor |",
                  "| --- | --- | --- | --- | --- |"]
        for model in MODELS:
            b = result["bench"][model]
            lines.append(f"| {model} | {b['full_wall_per_sim_s'] * 1e3:.0f}"
                         f" | {b['cpg_wall_per_sim_s'] * 1e3:.1f} | "
                         f"{b['floor_wall_per_sim_s'] * 1e3:.0f} | "
                         f"{b['overhead_ratio']:.2f} |")
        lines.append("")
    if result.get("figures"):
        lines += ["## Figures", ""]
        lines += [f"![{Path(f).stem}]({Path(f).name})"
                  for f in result["figures"]]
        lines.append("")
    timings = result.get("timings_s", {})
    if timings:
        lines.append("Wall time: " + ", ".join(
            f"{k} {v:.0f} s" for k, v in timings.items()) + ".")
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# Figures.

def _Save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


def _Colors():
    import matplotlib
    return matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]


def PlotPerturbationComparison(runs, metrics, path) -> Path:
    """Fig. 3 for both models: each case's knee outputs (solid) against
    the unperturbed ones (dashed), a column per model."""
    from cpg_drake.cpg.perturbation import CASES
    from cpg_drake.viz.plotting import NewFigure
    colors = _Colors()
    fig = NewFigure(figsize=(12, 2.0 * len(CASES) + 0.6))
    axes = fig.subplots(len(CASES), len(MODELS), sharex=True, sharey=True,
                        squeeze=False)
    for col, model in enumerate(MODELS):
        t, ref, _, _ = runs[model]["unperturbed"]
        for row, case in enumerate(CASES):
            ax = axes[row, col]
            tc, y, _, u = runs[model][case]
            for i in range(4):
                ax.plot(t, ref[i], "--", color=colors[i], lw=0.7, alpha=0.7)
                ax.plot(tc, y[i], color=colors[i], lw=1.0)
            active = np.any(u != 0, axis=0)
            if np.any(active):
                ax.axvspan(tc[active][0], tc[active][-1] + _DT,
                           color="0.85", zorder=0)
            c = metrics[model]["cases"][row]
            # "≥": still outside 2 T before the end of the run.
            mark = "" if c["recovered"] else "≥ "
            cmark = "" if c["cycle_recovered"] else "≥ "
            ax.set_title(f"{MODEL_LABELS[model]}: {case}, recovered "
                         f"{mark}{c['recovery_periods']:.2f} T (to the "
                         f"cycle {cmark}{c['cycle_recovery_periods']:.2f} T)",
                         fontsize=8, loc="left")
            if col == 0:
                ax.set_ylabel("knee (rad)")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("§II-C perturbations: knee outputs (solid) vs unperturbed "
                 "(dashed); grey: input active", fontsize=10)
    fig.tight_layout()
    return _Save(fig, path)


def PlotPatternComparison(traces, path) -> Path:
    """Each pattern over its last 2 periods: the designed pattern and each
    model's output (leg LF), and each model's error against the pattern
    (all legs, at the best common time shift)."""
    from cpg_drake.viz.plotting import NewFigure
    colors = _Colors()
    fig = NewFigure(figsize=(12, 2.6 * len(traces) + 0.4))
    axes = fig.subplots(len(traces), 2, squeeze=False)
    for row, trace in enumerate(traces):
        ax, ax_err = axes[row]
        for n, model in enumerate(MODELS):
            t, q, design, shifted = trace["models"][model]
            if n == 0:
                ax.plot(t, design[0], "k--", lw=1.0, label="designed (LF)")
            ax.plot(t, q[0], color=colors[n], lw=1.0, alpha=0.8,
                    label=f"{model} (LF)")
            for i in range(4):
                ax_err.plot(t, 1e3 * (q[i] - shifted[i]), color=colors[n],
                            lw=0.8, alpha=0.8,
                            label=model if i == 0 else None)
        ax.set_title(trace["pattern"], fontsize=9, loc="left")
        ax.set_ylabel("knee (rad)")
        ax.legend(fontsize=7, loc="upper right")
        ax_err.set_title("output - pattern (best common shift), 4 legs",
                         fontsize=9, loc="left")
        ax_err.set_ylabel("mrad")
        ax_err.legend(fontsize=7, loc="upper right")
        for a in (ax, ax_err):
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    fig.tight_layout()
    return _Save(fig, path)


def PlotTransitionComparison(traces, rows, path) -> Path:
    """Each transition: the largest phase-lag error against the new gait
    over time, and the LF knee command, each model."""
    from cpg_drake.viz.plotting import NewFigure
    colors = _Colors()
    fig = NewFigure(figsize=(12, 2.8 * len(traces) + 0.4))
    axes = fig.subplots(len(traces), 2, squeeze=False)
    for row, (trace, entry) in enumerate(zip(traces, rows)):
        ax, ax_q = axes[row]
        t_c = entry["command_time_s"]
        for n, model in enumerate(MODELS):
            t, err_deg, knee, _ = trace["models"][model]
            m = entry["models"][model]
            label = (f"{model}: {m['transition_time_s']:.2f} s"
                     if m["reached"] else f"{model}: not reached")
            ax.plot(t, err_deg, color=colors[n], lw=1.0, label=label)
            ax_q.plot(t, knee, color=colors[n], lw=0.9, alpha=0.8,
                      label=model)
        ax.axhline(entry["tolerance_cycles"] * 360, color="0.3", ls=":",
                   lw=0.8)
        for a in (ax, ax_q):
            a.axvline(t_c, color="0.4", ls="--", lw=0.8)
            a.axvspan(t_c, t_c + entry["blend_s"], color="0.9", zorder=0)
            a.grid(alpha=0.3)
        ax.set_ylim(0, 180)
        ax.set_ylabel(f"lag error vs {entry['to']} (°)")
        ax.set_title(f"{entry['from']} → {entry['to']} at "
                     f"{t_c:g} s (grey: the commander's 1 s blend)",
                     fontsize=9, loc="left")
        ax.legend(fontsize=7, loc="upper right")
        ax_q.set_ylabel("LF knee command (rad)")
        ax_q.set_xlim(t_c - 1.0, t_c + 3.0)
        ax_q.legend(fontsize=7, loc="upper right")
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    fig.tight_layout()
    return _Save(fig, path)


def PlotTrialComparison(trials, path) -> Path:
    """The roll of each trial, each model (from the runs' logs)."""
    from cpg_drake.viz.plotting import NewFigure
    colors = _Colors()
    names = list(trials)
    fig = NewFigure(figsize=(10, 2.2 * max(1, len(names)) + 0.4))
    axes = fig.subplots(max(1, len(names)), 1, squeeze=False)[:, 0]
    for ax, name in zip(axes, names):
        for n, model in enumerate(MODELS):
            r = trials[name].get(model)
            logs = None
            if r and r.get("run_dir"):
                file = Path(r["run_dir"]) / "logs.npz"
                if file.exists():
                    logs = np.load(file, allow_pickle=False)
            if logs is None:
                continue
            mark = "✓" if r["success"] else ("fell" if r["fell"] else "✗")
            ax.plot(logs["t"], np.degrees(logs["body_pose_rpy"][3]),
                    color=colors[n], lw=0.9, label=f"{model} {mark}")
        ax.set_title(name, fontsize=9, loc="left")
        ax.set_ylabel("roll (deg)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return _Save(fig, path)


def PlotRobustness(sweeps, path) -> Path:
    """Each sweep's success rate per model, with its 95% Wilson interval."""
    from cpg_drake.viz.plotting import NewFigure
    colors = _Colors()
    fig = NewFigure(figsize=(7, 3.2))
    ax = fig.subplots()
    names = list(sweeps)
    width = 0.36
    for n, model in enumerate(MODELS):
        rates, lows, highs, labels = [], [], [], []
        for name in names:
            s = sweeps[name].get(model, {})
            rate = s.get("success_rate")
            low, high = s.get("wilson_95", (0.0, 1.0))
            rates.append(100 * (rate or 0.0))
            # Clipped: at 0/n or n/n the interval's end is the rate to
            # rounding, and matplotlib refuses a negative error bar.
            lows.append(max(0.0, 100 * ((rate or 0.0) - low)))
            highs.append(max(0.0, 100 * (high - (rate or 0.0))))
            labels.append(f"{s.get('successes', 0)}/{s.get('completed', 0)}")
        x = np.arange(len(names)) + (n - 0.5) * width
        ax.bar(x, rates, width, yerr=[lows, highs], capsize=4,
               color=colors[n], label=model)
        for xi, rate, label in zip(x, rates, labels):
            ax.annotate(label, (xi, rate), ha="center", va="bottom",
                        fontsize=7, xytext=(0, 2),
                        textcoords="offset points")
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylim(0, 125)
    ax.set_yticks(np.arange(0, 101, 20))
    ax.set_ylabel("success rate (%)")
    ax.set_title("robustness sweeps: success with 95% Wilson intervals",
                 fontsize=9)
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return _Save(fig, path)
