"""``cpg-drake bench``: the controller's cost against the physics floor.

On a scenario (default ``rock_bars``) with the full controller at its time
step, three diagrams are timed, each a few times (medians are reported; the
machine is shared and noisy, so the ratio is the figure that counts):

1. **full**: the closed-loop diagram of ``cpg-drake run`` (plant, sensors,
   state analysis, reflexes, commander, four CpgUnits, supervisor, loggers);
2. **floor**: the same plant and terrain replaying the desired joint states
   that (1) logged, through a ``TrajectorySource``, with no Python systems;
3. **cpg**: the four CpgUnits alone (no plant), reflex inputs at zero, their
   desired states sampled at the plant's rate (with ``cpg.model: hopf`` in
   the scenario: the HopfCpg alone).

The repeats are interleaved (each repeat times every diagram once, and its
floor replays that repeat's commands). Reported for each: wall time,
real-time factor (simulated s per wall s) and wall time per simulated
second; plus the overhead ratio wall(full) / wall(floor), the median over
the repeats of each repeat's own ratio.
"""

import platform
import statistics
import time

from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (MatrixGain, Multiplexer,
                                        TrajectorySource, ZeroOrderHold)
from pydrake.trajectories import PiecewisePolynomial

from cpg_drake.robot.model import AddQuadruped, QuadrupedIndices
from cpg_drake.robot.terrain import AddTerrain


def MakeReplayDiagram(scenario, t, joint_command):
    """The plant and terrain driven by a logged desired joint state.

    Args:
        t: Log times (n,).
        joint_command: [q_cmd (16); v_cmd (16)] in command layout, (32, n).
    """
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(scenario.plant_config, builder)
    model = AddQuadruped(plant, scenario.robot)
    AddTerrain(plant, scenario.terrain)
    plant.Finalize()
    indices = QuadrupedIndices.FromPlant(plant, model)
    source = builder.AddNamedSystem("replay", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, joint_command)))
    gain = builder.AddNamedSystem("command_to_actuator_order",
                                  MatrixGain(indices.DesiredStateGain()))
    builder.Connect(source.get_output_port(), gain.get_input_port())
    builder.Connect(gain.get_output_port(),
                    plant.get_desired_state_input_port(model))
    diagram = builder.Build()
    diagram.set_name("replay")
    return diagram, plant


def MakeCpgOnlyDiagram(params, time_step: float = 1e-3, hopf_params=None):
    """The four CPG units alone (reflex and targets inputs unconnected:
    zero reflex, their own fixed parameters), their desired states sampled
    every ``time_step`` by a ZeroOrderHold (as the discrete plant samples
    them); with ``hopf_params``, the HopfCpg alone instead."""
    from cpg_drake.cpg.unit import CpgUnit
    from cpg_drake.robot.model import JOINT_TYPES
    builder = DiagramBuilder()
    if hopf_params is not None:
        from cpg_drake.cpg.hopf import HopfCpg
        hopf = builder.AddNamedSystem("hopf_cpg",
                                      HopfCpg(params, hopf_params))
        sample = builder.AddNamedSystem(
            "sample", ZeroOrderHold(time_step, 8 * len(JOINT_TYPES)))
        builder.Connect(hopf.get_desired_state_output_port(),
                        sample.get_input_port())
        diagram = builder.Build()
        diagram.set_name("cpg_only")
        return diagram
    stacked = builder.AddNamedSystem(
        "cpg_desired_states", Multiplexer([8] * len(JOINT_TYPES)))
    for k, (joint, p) in enumerate(zip(JOINT_TYPES, params)):
        unit = builder.AddNamedSystem(f"cpg_{joint}", CpgUnit(p, joint))
        builder.Connect(unit.get_desired_state_output_port(),
                        stacked.get_input_port(k))
    sample = builder.AddNamedSystem(
        "sample", ZeroOrderHold(time_step, 8 * len(JOINT_TYPES)))
    builder.Connect(stacked.get_output_port(), sample.get_input_port())
    diagram = builder.Build()
    diagram.set_name("cpg_only")
    return diagram


def _TimeAdvance(diagram, scenario, duration, setup=None):
    """Wall time of AdvanceTo(duration) (the build and setup not timed)."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    if setup is not None:
        setup(context)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def RunBenchmark(scenario_name: str = "rock_bars", duration: float = 4.0,
                 repeats: int = 3, progress=None,
                 scenario_text: str = "{}") -> dict:
    """Times the three diagrams; returns the medians and every sample.

    Args:
        scenario_text: YAML applied on top of the named scenario (e.g.
            ``{cpg: {model: hopf}}``).
    """
    from cpg_drake.control.cpg_commander import (MakeCpgParams,
                                                 MakeHopfParams)
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario

    scenario = LoadScenario(None, scenario_name, scenario_text)
    scenario.duration_s = duration
    # The replay needs the commands at every plant step; the other loggers
    # keep their usual period, as in a normal run.
    scenario.output.command_log_period_s = \
        scenario.plant_config.time_step or 1e-3
    scenario.output.plot = False
    samples = {"full": [], "floor": [], "cpg": []}
    params = MakeCpgParams(scenario.cpg, scenario.speed_mps)
    hopf_params = (MakeHopfParams(scenario.cpg, params)
                   if scenario.cpg.model == "hopf" else None)
    ratios = []
    # Interleaved: each repeat times every diagram once, so a slow spell of
    # the shared machine hits all of them, and each repeat's floor replays
    # that repeat's own commands.
    for n in range(repeats):
        result = RunScenario(scenario)
        reason = result.metrics["failure_reason"]
        if reason and not reason.startswith("criteria"):
            raise RuntimeError(f"benchmark run failed: {reason}")
        samples["full"].append(result.metrics["sim_wall_time_s"])
        logs = result.logs
        if progress:
            progress("full", n)
        diagram, plant = MakeReplayDiagram(scenario, logs["t_joint_command"],
                                           logs["joint_command"])
        built_q0 = logs["plant_state"][:plant.num_positions(), 0]

        def Setup(context, plant=plant, q0=built_q0):
            plant.SetPositions(plant.GetMyMutableContextFromRoot(context),
                               q0)
        samples["floor"].append(_TimeAdvance(diagram, scenario, duration,
                                             Setup))
        ratios.append(samples["full"][-1] / samples["floor"][-1])
        if progress:
            progress("floor", n)
        samples["cpg"].append(_TimeAdvance(
            MakeCpgOnlyDiagram(params, hopf_params=hopf_params), scenario,
            duration))
        if progress:
            progress("cpg", n)
    results = {}
    for name, walls in samples.items():
        median = statistics.median(walls)
        results[name] = {
            "median_wall_s": median,
            "realtime_factor": duration / median,
            "wall_per_sim_s": median / duration,
            "samples_wall_s": walls,
        }
    return {
        "scenario": scenario_name,
        "scenario_text": scenario_text,
        "cpg_model": scenario.cpg.model,
        "sim_duration_s": duration,
        "repeats": repeats,
        "time_step_s": scenario.plant_config.time_step,
        "integration_scheme": scenario.simulator_config.integration_scheme,
        "observer_rate_hz": scenario.reflexes.rate_hz,
        # wall(full) / wall(floor) of the same repeat, median over repeats
        # (the medians' ratio is in the entries below).
        "overhead_ratio": statistics.median(ratios),
        "overhead_ratio_samples": ratios,
        "overhead_ratio_of_medians": (results["full"]["median_wall_s"] /
                                      results["floor"]["median_wall_s"]),
        "targets": {"overhead_ratio_max": 1.25,
                    "full_realtime_factor_min": 3.0},
        "machine": {"python": platform.python_version(),
                    "processor": platform.processor() or platform.machine()},
        **results,
    }
