#!/usr/bin/env python3
"""Microbenchmark: µs per simulated 1 ms step for the four CPG units of the
walking diagram, the ``CpgUnit`` LeafSystem (its arithmetic compiled with
numba) against ``PrimitivesCpgUnit`` (a Diagram of Drake C++ primitives).

The diagram is the four units (k-library trot coefficients, shipped trot
network) with zero reflex inputs, their desired states (32 numbers) pulled
every step as the plant does: Multiplexer → MatrixGain →
ZeroOrderHold(1 ms). The simulator
uses explicit Euler at 1 ms. A baseline diagram (constant sources instead of
units, same consumer) is timed too, so "per unit" = (units - baseline) / 4.
``--steer`` also calls ``SetFourierCoefficients`` on every unit every 0.1 s
with a 0.2 s transition (as the heading controller does), so the cost of the
Python run-time API is included, amortized per step.

Medians of ``--repeats`` runs are reported (the machine is shared; the ratio
is the robust figure).

    python scripts/bench_cpg_unit.py [--duration 2] [--repeats 5] [--steer]
"""

import argparse
import statistics
import time

import numpy as np
from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                      SimulatorConfig)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, MatrixGain,
                                        Multiplexer, ZeroOrderHold)

from cpg_drake.cpg.unit import CpgUnit
from cpg_drake.cpg.unit_primitives import MakePrimitivesCpgUnit
from cpg_drake.simulation.diagram import MakeCpgParams

STEP = 1e-3


def Build(factory, params):
    """(diagram, units): four units (or, for None, sources) pulled by a ZOH."""
    builder = DiagramBuilder()
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    ports, units = [], []
    for k, p in enumerate(params):
        if factory is None:
            ports.append(builder.AddSystem(
                ConstantVectorSource(np.zeros(8))).get_output_port())
            continue
        unit = builder.AddSystem(factory(p, f"cpg_{k}"))
        builder.Connect(zero.get_output_port(), unit.get_reflex_input_port())
        ports.append(unit.get_desired_state_output_port())
        units.append(unit)
    mux = builder.AddSystem(Multiplexer([p.size() for p in ports]))
    for k, port in enumerate(ports):
        builder.Connect(port, mux.get_input_port(k))
    gain = builder.AddSystem(MatrixGain(np.ones((1, 32))))
    builder.Connect(mux.get_output_port(), gain.get_input_port())
    hold = builder.AddSystem(ZeroOrderHold(STEP, 1))
    builder.Connect(gain.get_output_port(), hold.get_input_port())
    return builder.Build(), units


def TimeOnce(factory, params, duration, steer):
    diagram, units = Build(factory, params)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(
        integration_scheme="explicit_euler", max_step_size=STEP,
        use_error_control=False, target_realtime_rate=0.0,
        publish_every_time_step=False), simulator)
    root = simulator.get_mutable_context()
    contexts = [u.GetMyMutableContextFromRoot(root) for u in units]
    for unit, context in zip(units, contexts):
        unit.SetInitialState(context, 0.0)
    simulator.Initialize()
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    if steer and units:
        t = 0.0
        while t < duration - 1e-9:
            t = min(duration, t + 0.1)
            simulator.AdvanceTo(t)
            scale = 1.0 + 0.02 * rng.normal()
            for unit, context, p in zip(units, contexts, params):
                unit.SetFourierCoefficients(context, p.a * scale, p.b, 0.2)
    else:
        simulator.AdvanceTo(duration)
    return (time.perf_counter() - start) / (duration / STEP) * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steer", action="store_true")
    args = parser.parse_args()
    params = MakeCpgParams("trot", 0.5, 0.08)
    rows = {}
    for name, factory in (("baseline", None), ("CpgUnit", CpgUnit),
                          ("PrimitivesCpgUnit", MakePrimitivesCpgUnit)):
        samples = [TimeOnce(factory, params, args.duration, args.steer)
                   for _ in range(args.repeats)]
        rows[name] = statistics.median(samples)
    base = rows["baseline"]
    print(f"4 units, explicit Euler at 1 ms, outputs pulled every step"
          f"{', SetFourierCoefficients every 0.1 s' if args.steer else ''};"
          f" medians of {args.repeats} x {args.duration:g} s")
    for name, us in rows.items():
        extra = "" if name == "baseline" else \
            f"   per unit {(us - base) / 4:6.2f} µs/step"
        print(f"  {name:17s} {us:7.2f} µs/step{extra}")
    leaf = rows["CpgUnit"] - base
    primitives = rows["PrimitivesCpgUnit"] - base
    print(f"  PrimitivesCpgUnit / CpgUnit cost: {primitives / leaf:.2f}")


if __name__ == "__main__":
    main()
