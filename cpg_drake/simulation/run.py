"""Running a scenario: build the diagram, ``Simulator.AdvanceTo`` its
duration once (the commands, the supervisor and the fall detector are
systems in the diagram), and write what happened.

Every run writes ``metrics.json`` (also when the build or the simulation
fails, then with ``success: false`` and the reason), ``rpy.png`` (the
paper's Figs. 7-9) and ``logs.npz``; optionally a Meshcat replay as a
standalone ``replay.html``.
"""

import dataclasses
import time
import traceback
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                      SimulatorStatus)

from cpg_drake.io import WriteJsonAtomic, WriteNpzAtomic, WriteTextAtomic
from cpg_drake.simulation.diagram import MakeQuadrupedDiagram
from cpg_drake.simulation.metrics import (BaseMetrics, ComputeMetrics,
                                          Criteria)


@dataclasses.dataclass
class RunResult:
    """What ``RunScenario`` returns: the metrics and, when the diagram was
    built, its handles and the final context (for notebooks)."""

    metrics: dict
    built: object = None
    simulator: object = None
    logs: dict = None


def RunScenario(scenario, out_dir=None, name: str = "", meshcat=None,
                html: bool = False, progress=None) -> RunResult:
    """Simulates ``scenario``; writes outputs to ``out_dir`` if given.

    Never raises for a failure of the robot or the simulation: it is
    recorded in the metrics (``success: false``, ``failure_reason``).
    """
    wall_start = time.perf_counter()
    metrics = BaseMetrics(scenario, name or scenario.description)
    out = Path(out_dir) if out_dir is not None else None
    built = simulator = logs = None
    completed = False
    try:
        built = MakeQuadrupedDiagram(scenario, meshcat)
        simulator = Simulator(built.diagram)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        if built.visualizer is not None and html:
            built.visualizer.StartRecording()
        simulator.Initialize()
        metrics["build_time_s"] = time.perf_counter() - wall_start
        sim_start = time.perf_counter()
        status = simulator.AdvanceTo(scenario.duration_s)
        metrics["sim_wall_time_s"] = time.perf_counter() - sim_start
        completed = status.reason() != \
            SimulatorStatus.ReturnReason.kReachedTerminationCondition
        if not completed:
            reason = status.message()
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
    checks, notes = Criteria(scenario, metrics, completed)
    metrics["checks"] = checks
    metrics["check_notes"] = notes
    metrics["not_judged"] = [k for k, ok in checks.items() if ok is None]
    metrics["success"] = bool(metrics["failure_reason"] is None and
                              all(ok is not False for ok in checks.values()))
    if metrics["failure_reason"] is None and not metrics["success"]:
        failed = [notes[k] for k, ok in checks.items() if ok is False]
        metrics["failure_reason"] = "criteria not met: " + "; ".join(failed)
    if out is not None:
        _WriteOutputs(out, scenario, metrics, logs, built, meshcat, html)
    return RunResult(metrics=metrics, built=built, simulator=simulator,
                     logs=logs)


def _WriteOutputs(out, scenario, metrics, logs, built, meshcat, html):
    from cpg_drake.simulation.scenarios import DumpScenario
    out.mkdir(parents=True, exist_ok=True)
    files = []
    try:
        WriteTextAtomic(out / "scenario.yaml", DumpScenario(scenario))
        files.append(str(out / "scenario.yaml"))
    except Exception:  # never lose the metrics over the echo
        pass
    if logs is not None and logs["t"].size > 1:
        if scenario.output.save_logs:
            WriteNpzAtomic(out / "logs.npz",
                           terrain_seed=np.array(scenario.terrain.seed),
                           **logs)
            files.append(str(out / "logs.npz"))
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
            files.append(str(out / "rpy.png"))
    if html and meshcat is not None and built is not None and \
            built.visualizer is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
        WriteTextAtomic(out / "replay.html", meshcat.StaticHtml())
        metrics["replay_html"] = str(out / "replay.html")
        files.append(str(out / "replay.html"))
    metrics["files"] = [str(out / "metrics.json")] + files
    WriteJsonAtomic(out / "metrics.json", metrics)
