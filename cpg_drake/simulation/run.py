"""Running a scenario: build the diagram, simulate with a fall detector and
the scheduled run-time commands, and write what happened.

Every run writes ``metrics.json`` (also when the build or the simulation
fails, then with ``success: false`` and the reason), ``rpy.png`` (the
paper's Figs. 7-9) and ``logs.npz``; optionally a Meshcat replay as a
standalone ``replay.html``.
"""

import dataclasses
import math
import time
import traceback
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                      SimulatorStatus)

from cpg_drake.control.supervisor import WalkingSupervisor
from cpg_drake.io import WriteJsonAtomic, WriteNpzAtomic, WriteTextAtomic


@dataclasses.dataclass
class RunResult:
    """What ``RunScenario`` returns: the metrics and, when the diagram was
    built, its handles and the final context (for notebooks)."""

    metrics: dict
    built: object = None
    simulator: object = None
    logs: dict = None


def _BaseMetrics(scenario, name):
    return {
        "scenario": name,
        "description": scenario.description,
        "seed": scenario.seed,
        "terrain_seed": scenario.terrain.seed,
        "gait": scenario.cpg.gait,
        "commanded_speed_mps": scenario.speed_mps,
        "duration_s": scenario.duration_s,
        "success": False,
        "fell": False,
        "failure_reason": None,
        "sim_time_s": 0.0,
        "wall_time_s": 0.0,
        "realtime_factor": 0.0,
        "distance_m": 0.0,
        "mean_speed_mps": 0.0,
        "lateral_drift_m": 0.0,
        "max_abs_roll_deg": None,
        "max_abs_pitch_deg": None,
    }


def ComputeMetrics(scenario, logs, push_intervals=()):
    """Walking metrics from the logs (see the README for definitions)."""
    t = logs["t"]
    m = {}
    if t.size < 2:
        return m
    pose = logs["body_pose_rpy"]
    x, y, z = pose[0], pose[1], pose[2]
    rpy = pose[3:6]
    distance = float(x[-1] - x[0])
    sim_time = float(t[-1] - t[0])
    steady_from = min(scenario.cpg.startup_s + 1.0, t[-1])
    k = int(np.searchsorted(t, steady_from))
    steady = (float((x[-1] - x[k]) / (t[-1] - t[k]))
              if t[-1] - t[k] > 1.0 else None)
    drift = float(abs(y[-1] - y[0]))
    expected = scenario.speed_mps * scenario.duration_s
    m.update({
        "distance_m": distance,
        "mean_speed_mps": distance / sim_time if sim_time > 0 else 0.0,
        "steady_speed_mps": steady,
        "lateral_drift_m": drift,
        "lateral_drift_per_10m": (10.0 * drift / distance
                                  if distance > 0.5 else None),
        "progress_ratio": distance / expected if expected > 0 else None,
        "max_abs_roll_deg": float(np.degrees(np.max(np.abs(rpy[0])))),
        "max_abs_pitch_deg": float(np.degrees(np.max(np.abs(rpy[1])))),
        "final_yaw_deg": float(np.degrees(rpy[2, -1])),
        "mean_body_height_m": float(np.mean(z)),
    })
    recoveries = []
    for start, end in push_intervals:
        limit = math.radians(scenario.criteria.push_recovery_roll_deg)
        after = t >= end
        if not np.any(after):
            recoveries.append(None)
            continue
        over = np.flatnonzero(after & (np.abs(rpy[0]) >= limit))
        recoveries.append(0.0 if over.size == 0 else
                          float(t[over[-1]] + (t[1] - t[0]) - end))
    if push_intervals:
        m["push_intervals_s"] = [list(p) for p in push_intervals]
        m["push_impulses_Ns"] = [p.force_N * p.duration_s
                                 for p in scenario.pushes]
        m["roll_recovery_time_s"] = recoveries
        m["max_abs_roll_during_push_deg"] = float(np.degrees(np.max(
            np.abs(rpy[0][t >= push_intervals[0][0]])))) if t[-1] >= \
            push_intervals[0][0] else None
    return m


def _Criteria(scenario, metrics, completed):
    """The success checks and whether each passed."""
    c = scenario.criteria
    checks = {"completed_without_fall": completed and not metrics["fell"]}
    if c.min_progress_ratio > 0:
        ratio = metrics.get("progress_ratio")
        checks["progress"] = ratio is not None and \
            ratio >= c.min_progress_ratio
    if c.max_lateral_drift_per_10m is not None:
        drift = metrics.get("lateral_drift_per_10m")
        checks["lateral_drift"] = drift is not None and \
            drift <= c.max_lateral_drift_per_10m
    recoveries = (metrics.get("roll_recovery_time_s", [])
                  if c.check_push_recovery else [])
    for n, rec in enumerate(recoveries):
        start, end = metrics["push_intervals_s"][n]
        if start >= metrics["sim_time_s"]:
            continue  # the run ended before this push: nothing to judge
        settled = metrics["sim_time_s"] >= end + c.push_recovery_time_s
        checks[f"push_{n}_roll_recovered"] = bool(
            rec is not None and settled and rec <= c.push_recovery_time_s)
    return checks


def RunScenario(scenario, out_dir=None, name: str = "", meshcat=None,
                html: bool = False, progress=None) -> RunResult:
    """Simulates ``scenario``; writes outputs to ``out_dir`` if given.

    Never raises for a failure of the robot or the simulation: it is
    recorded in the metrics (``success: false``, ``failure_reason``).
    """
    from cpg_drake.simulation.diagram import MakeQuadrupedDiagram

    wall_start = time.perf_counter()
    metrics = _BaseMetrics(scenario, name or scenario.description)
    out = Path(out_dir) if out_dir is not None else None
    built = simulator = logs = None
    completed = False
    try:
        built = MakeQuadrupedDiagram(scenario, meshcat)
        simulator = Simulator(built.diagram)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        context = simulator.get_mutable_context()
        built.SetInitialState(context, scenario)
        built.controller.SetSpeed(context, scenario.speed_mps,
                                  scenario.cpg.startup_s)
        built.fall_detector.reason = None
        if built.visualizer is not None and html:
            built.visualizer.StartRecording()
        simulator.Initialize()
        supervisor = WalkingSupervisor(
            scenario.heading, scenario.speed_control, built,
            scenario.initial.y_m,
            start_s=scenario.cpg.startup_s)
        supervisor = supervisor if supervisor.enabled else None
        commands = sorted(scenario.commands, key=lambda c: c.time_s)
        sim_start = time.perf_counter()
        completed = _Advance(simulator, context, built, scenario, commands,
                             supervisor)
        metrics["sim_wall_time_s"] = time.perf_counter() - sim_start
        reason = built.fall_detector.reason
        if reason:
            metrics["fell"] = reason.startswith("fell")
            metrics["failure_reason"] = reason
    except Exception as e:  # a solver failure, bad input reaching a system
        metrics["failure_reason"] = (
            f"{type(e).__name__}: {str(e).strip().splitlines()[0]}"
            if str(e).strip() else type(e).__name__)
        metrics["traceback_tail"] = traceback.format_exc().splitlines()[-3:]
    if built is not None and simulator is not None:
        context = simulator.get_context()
        logs = built.Logs(context)
        metrics["sim_time_s"] = float(context.get_time())
        push_intervals = [(t0, t0 + p.duration_s) for p, t0 in
                          zip(scenario.pushes, built.push_times)]
        metrics.update(ComputeMetrics(scenario, logs, push_intervals))
    metrics["wall_time_s"] = time.perf_counter() - wall_start
    sim_wall = metrics.get("sim_wall_time_s", metrics["wall_time_s"])
    metrics["realtime_factor"] = (metrics["sim_time_s"] / sim_wall
                                  if sim_wall > 0 else 0.0)
    if metrics["failure_reason"] is None and not completed:
        metrics["failure_reason"] = "did not complete"
    checks = _Criteria(scenario, metrics, completed)
    metrics["checks"] = checks
    metrics["success"] = bool(metrics["failure_reason"] is None and
                              all(checks.values()))
    if metrics["failure_reason"] is None and not metrics["success"]:
        failed = [k for k, ok in checks.items() if not ok]
        metrics["failure_reason"] = f"criteria not met: {failed}"
    if out is not None:
        _WriteOutputs(out, scenario, metrics, logs, built, meshcat, html)
    return RunResult(metrics=metrics, built=built, simulator=simulator,
                     logs=logs)


def _Advance(simulator, context, built, scenario, commands, supervisor):
    """Simulates to the end, stopping for the commands and the supervisor's
    ticks. Returns False if the fall detector stopped it."""
    duration = scenario.duration_s
    pending = list(commands)
    next_tick = supervisor.period if supervisor is not None else np.inf
    while True:
        next_command = pending[0].time_s if pending else np.inf
        stop = min(duration, next_command, next_tick)
        status = simulator.AdvanceTo(stop)
        if status.reason() == \
                SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            return False
        while pending and pending[0].time_s <= stop + 1e-12:
            _Apply(built, context, pending.pop(0), scenario)
        if supervisor is not None and next_tick <= stop + 1e-12:
            supervisor.Update(context)
            next_tick += supervisor.period
        if stop >= duration - 1e-12:
            return True


def _Apply(built, context, command, scenario):
    controller = built.controller
    transition = scenario.cpg.transition_s
    if command.gait and command.gait != controller.gait:
        controller.SetGait(context, command.gait, command.speed_mps,
                           transition)
    elif command.speed_mps is not None:
        controller.SetSpeed(context, command.speed_mps, transition)


def _WriteOutputs(out, scenario, metrics, logs, built, meshcat, html):
    from cpg_drake.simulation.scenarios import DumpScenario
    out.mkdir(parents=True, exist_ok=True)
    try:
        WriteTextAtomic(out / "scenario.yaml", DumpScenario(scenario))
    except Exception:  # never lose the metrics over the echo
        pass
    if logs is not None and logs["t"].size > 1:
        if scenario.output.save_logs:
            WriteNpzAtomic(out / "logs.npz", seed=np.array(scenario.seed),
                           **logs)
        if scenario.output.plot:
            from cpg_drake.viz.plotting import PlotRpy
            pose = logs["body_pose_rpy"]
            terrain = None
            if scenario.terrain.kind != "flat" and built is not None:
                terrain = built.terrain.HeightAt(pose[0], pose[1])
            PlotRpy(logs["t"], pose[3:6], out / "rpy.png",
                    title=f"{metrics['scenario']}: {scenario.cpg.gait} at "
                          f"{scenario.speed_mps} m/s",
                    pushes=metrics.get("push_intervals_s", ()),
                    commands=[(c.time_s, c.gait or f"{c.speed_mps} m/s")
                              for c in scenario.commands],
                    x=pose[0] if terrain is not None else None,
                    terrain_height=terrain)
            metrics["rpy_plot"] = str(out / "rpy.png")
    if html and meshcat is not None and built is not None and \
            built.visualizer is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
        WriteTextAtomic(out / "replay.html", meshcat.StaticHtml())
        metrics["replay_html"] = str(out / "replay.html")
    WriteJsonAtomic(out / "metrics.json", metrics)
