#!/usr/bin/env python3
"""Where a closed-loop run spends its wall time, per Python callback.

Wraps every Drake callback of the diagram's Python systems (output ``_Calc*``
methods, ``DoCalcTimeDerivatives``, the observer's update, the fall check)
and the supervisor's tick with a timer, runs a scenario, and prints each
callback's calls, wall ms per simulated second, its own (excluding the
timed callbacks it pulls through its input ports) and inclusive, and µs
per call (every call of the run, the set-up included). The rest of the
simulated wall time is the plant and Drake's framework (C++).

Timers cost about 0.3 µs per call, and a callback's time includes the cache
misses it suffers after the plant's step, which is what it costs in the
loop (two to three times its cost when timed alone).

    python scripts/profile_controller.py [--scenario rock_bars] [--duration 3]
"""

import argparse
import collections
import functools
import inspect
import time

from cpg_drake.control import (commands, cpg_commander, reflexes, sensors,
                               state_analysis, supervisor)
from cpg_drake.cpg import unit as cpg_unit
from cpg_drake.simulation import fall

_CLASSES = (cpg_unit.CpgUnit, state_analysis.StateAnalysisObserver,
            reflexes._ReflexModule, reflexes.ReflexSum,
            sensors.BodyStateSensor, sensors.FootContactSensor,
            fall.FallDetector, supervisor.WalkingSupervisor,
            cpg_commander.CpgCommander, commands.CommandSource)


def Instrument(totals, own, calls):
    """Wraps the callbacks of _CLASSES (inclusive and own times: a callback
    that another one pulls counts in its caller's inclusive time only);
    returns a function that undoes it."""
    undo = []
    children = []   # per active callback, the time spent in timed callees
    for cls in _CLASSES:
        for name, method in list(vars(cls).items()):
            if not inspect.isfunction(method) or not (
                    name.startswith("_Calc") or name in (
                        "DoCalcTimeDerivatives", "_Update", "_Check",
                        "Update")):
                continue
            key = f"{cls.__name__}.{name}"

            def Timed(*args, _f=method, _key=key, **kwargs):
                children.append(0.0)
                start = time.perf_counter()
                try:
                    return _f(*args, **kwargs)
                finally:
                    elapsed = time.perf_counter() - start
                    inner = children.pop()
                    if children:
                        children[-1] += elapsed
                    totals[_key] += elapsed
                    own[_key] += elapsed - inner
                    calls[_key] += 1
            setattr(cls, name, functools.wraps(method)(Timed))
            undo.append((cls, name, method))

    def Undo():
        for cls, name, method in undo:
            setattr(cls, name, method)
    return Undo


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="rock_bars")
    parser.add_argument("--duration", type=float, default=3.0)
    args = parser.parse_args(argv)
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    scenario = LoadScenario(None, args.scenario)
    scenario.duration_s = args.duration
    scenario.output.plot = False
    totals, own = collections.Counter(), collections.Counter()
    calls = collections.Counter()
    undo = Instrument(totals, own, calls)
    try:
        metrics = RunScenario(scenario).metrics
    finally:
        undo()
    sim = metrics["sim_time_s"]
    wall = metrics["sim_wall_time_s"]
    print(f"{args.scenario}: {sim:g} s simulated in {wall:.2f} s wall "
          f"({1e3 * wall / sim:.0f} ms per simulated s)")
    print(f"  {'callback':40s} {'calls':>7s} {'own ms/sim-s':>13s} "
          f"{'incl.':>7s} {'own µs/call':>12s}")
    for key, mine in own.most_common():
        print(f"  {key:40s} {calls[key]:7d} {1e3 * mine / sim:13.1f} "
              f"{1e3 * totals[key] / sim:7.1f} "
              f"{1e6 * mine / calls[key]:12.1f}")
    python = sum(own.values())
    print(f"  {'all timed Python callbacks':40s} {'':7s} "
          f"{1e3 * python / sim:13.1f}   ({100 * python / wall:.0f}% of the "
          f"simulated wall time)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
