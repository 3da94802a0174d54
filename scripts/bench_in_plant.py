#!/usr/bin/env python3
"""What four CPG-sized systems cost next to the plant, against alone.

Replays logged rock-bar commands into the plant (the ``cpg-drake bench``
floor) and adds four systems whose desired states a 1 kHz ZeroOrderHold
samples, as the plant samples the CPG's: ``trivial`` Python LeafSystems
(12 continuous states, an 8-vector output, no arithmetic) or the
``CpgUnit`` LeafSystem. Each set is also timed without the plant. The repeats are interleaved and medians reported; "in the loop" is
(with plant - floor) and "alone" is the set without the plant, both per
1 ms step.

The gap between the two columns is what a system costs beyond its own work
when the plant's contact solve runs between its calls (cold caches): the
reason the closed loop's Python systems cost two to three times what they
cost when timed alone.

    python scripts/bench_in_plant.py [--duration 2] [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (ConstantVectorSource, MatrixGain,
                                        Multiplexer, TrajectorySource,
                                        ZeroOrderHold)
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.trajectories import PiecewisePolynomial

from cpg_drake.control.cpg_commander import MakeCpgParams
from cpg_drake.cpg.unit import CpgUnit
from cpg_drake.robot.model import JOINT_TYPES, AddQuadruped, QuadrupedIndices
from cpg_drake.robot.terrain import AddTerrain
from cpg_drake.simulation.run import RunScenario
from cpg_drake.simulation.scenarios import LoadScenario


class TrivialUnit(LeafSystem):
    """A CpgUnit's shape (12 states, reflex in, 8 out) with no arithmetic."""

    def __init__(self):
        super().__init__()
        self.DeclareContinuousState(12)
        self._reflex = self.DeclareVectorInputPort("reflex", 4)
        self._out = self.DeclareVectorOutputPort("desired_state", 8,
                                                 self._CalcDesiredState)

    def get_reflex_input_port(self):
        return self._reflex

    def get_desired_state_output_port(self):
        return self._out

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().get_mutable_value()[:] = 0.0

    def _CalcDesiredState(self, context, output):
        output.get_mutable_value()[:] = 0.0


FACTORIES = {
    "trivial": lambda params, name: TrivialUnit(),
    "cpg_unit": CpgUnit,
}


def Build(scenario, t, command, kind, with_plant):
    """(diagram, plant or None, units)."""
    builder = DiagramBuilder()
    plant = None
    if with_plant:
        plant, _ = AddMultibodyPlant(scenario.plant_config, builder)
        model = AddQuadruped(plant, scenario.robot)
        AddTerrain(plant, scenario.terrain)
        plant.Finalize()
        indices = QuadrupedIndices.FromPlant(plant, model)
        replay = builder.AddSystem(TrajectorySource(
            PiecewisePolynomial.FirstOrderHold(t, command)))
        gain = builder.AddSystem(MatrixGain(indices.DesiredStateGain()))
        builder.Connect(replay.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(),
                        plant.get_desired_state_input_port(model))
    units = []
    if kind is not None:
        params = MakeCpgParams(scenario.cpg, scenario.speed_mps)
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
        stacked = builder.AddSystem(Multiplexer([8] * len(JOINT_TYPES)))
        for k, (joint, p) in enumerate(zip(JOINT_TYPES, params)):
            unit = builder.AddSystem(FACTORIES[kind](p, f"cpg_{joint}"))
            builder.Connect(zero.get_output_port(),
                            unit.get_reflex_input_port())
            builder.Connect(unit.get_desired_state_output_port(),
                            stacked.get_input_port(k))
            units.append(unit)
        hold = builder.AddSystem(ZeroOrderHold(1e-3, 8 * len(JOINT_TYPES)))
        builder.Connect(stacked.get_output_port(), hold.get_input_port())
    return builder.Build(), plant, units


def TimeOnce(scenario, t, command, q0, kind, with_plant, duration):
    """Wall µs per simulated 1 ms step."""
    diagram, plant, units = Build(scenario, t, command, kind, with_plant)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    if plant is not None:
        plant.SetPositions(plant.GetMyMutableContextFromRoot(context),
                           q0[:plant.num_positions()])
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return (time.perf_counter() - start) / (duration / 1e-3) * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    scenario = LoadScenario(None, "rock_bars")
    scenario.duration_s = args.duration
    scenario.output.command_log_period_s = 1e-3
    scenario.output.plot = False
    logs = RunScenario(scenario).logs
    t, command = logs["t_joint_command"], logs["joint_command"]
    q0 = logs["plant_state"][:, 0]
    kinds = [None, "trivial", "cpg_unit"]
    samples = {(k, p): [] for k in kinds for p in (True, False)
               if k is not None or p}
    for _ in range(args.repeats):
        for key in samples:
            samples[key].append(TimeOnce(scenario, t, command, q0, *key,
                                         args.duration))
    median = {key: statistics.median(v) for key, v in samples.items()}
    floor = median[(None, True)]
    print(f"rock_bars replay at 1 ms, medians of {args.repeats} x "
          f"{args.duration:g} s (µs per step)")
    print(f"  floor (plant replaying)       {floor:7.1f}")
    print(f"  {'four units':28s} {'in the loop':>12s} {'alone':>8s} "
          f"{'ratio':>6s}")
    for kind in kinds[1:]:
        in_loop = median[(kind, True)] - floor
        alone = median[(kind, False)]
        print(f"  {kind:28s} {in_loop:12.1f} {alone:8.1f} "
              f"{in_loop / alone:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
