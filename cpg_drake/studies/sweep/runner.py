"""Running a sweep: ``RunSweep`` resolves every run, skips those already in
``DIR/results.jsonl``, runs the rest on a backend with a progress bar,
appends a record as each finishes, and writes the summary.

    cpg-drake sweep models/sweeps/example_flat.yaml --workers 2
    cpg-drake sweep SWEEP.yaml --scheduler tcp://host:8786 --out DIR

Outputs (DIR, default ``out/sweeps/<name>``, see ``DefaultOutDir``):
``results.jsonl`` (``results``), ``summary.md``, ``summary.json`` and the
heat maps (``report``), ``sweep.yaml`` (the sweep as parsed) and
``workers.log`` (the local workers' stdout and stderr, ``backends``).

Rerunning the same sweep skips every run already recorded (with
``retry_failed``, failed and crashed runs are run again), and says how many
it skipped. Runs are known by their id, which hashes the resolved scenario:
a sweep run again with other overrides runs anew, and its summary counts
its own runs only, whatever else the results file holds.
"""

import hashlib
import json
import os
import pickle
import sys
import typing
import warnings
from pathlib import Path

from cpg_drake.io import WriteTextAtomic
from cpg_drake.studies.sweep.backends import (WORKERS_LOG, DaskOutcomes,
                                              InProcessOutcomes,
                                              LocalOutcomes, OneLine)
from cpg_drake.studies.sweep.report import SummarizeSweep
from cpg_drake.studies.sweep.results import (RESULTS_FILE, STATUS_OK,
                                             AppendResult, CutPartialLine,
                                             LatestResults, MakeRecord,
                                             ReadResults)
from cpg_drake.studies.sweep.spec import JsonSafe, SafeName, Sweep


def RunScenarioYaml(scenario_yaml: str, out_dir=None, name: str = "") -> dict:
    """The default run function: loads the scenario YAML, builds its own
    diagram, simulates with ``RunScenario`` and returns the metrics."""
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    scenario = LoadScenario(scenario_text=scenario_yaml)
    return RunScenario(scenario, out_dir, name).metrics


def DefaultWorkers() -> int:
    """The CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def DefaultOutDir(sweep_name: str,
                  extra_overrides: typing.Optional[dict] = None) -> Path:
    """``out/sweeps/<name>``, or with ``extra_overrides`` (``cpg-drake sweep
    --overrides``) ``out/sweeps/<name>-<8 hex digits of their hash>``: the
    same sweep with other overrides gets its own summary and heat maps."""
    out = Path("out") / "sweeps" / SafeName(sweep_name)
    if not extra_overrides:
        return out
    return out.with_name(f"{out.name}-{OverridesDigest(extra_overrides)}")


def OverridesDigest(overrides) -> str:
    """8 hex digits of a SHA-256 over ``overrides`` as sorted, compact JSON:
    the suffix that keeps the output of runs with other overrides apart
    (``DefaultOutDir``, ``cpg-drake validate`` and ``tune``)."""
    key = json.dumps(JsonSafe(overrides), sort_keys=True,
                     separators=(",", ":"))
    return hashlib.sha256(key.encode()).hexdigest()[:8]


def RunSweep(sweep: Sweep, out_dir, workers: typing.Optional[int] = None,
             scheduler=None, progress: bool = True,
             retry_failed: bool = False, run_fn=None,
             start_method: str = "spawn",
             summarize: bool = True) -> typing.List[dict]:
    """Runs every run of ``sweep`` not yet recorded in
    ``out_dir/results.jsonl``, appending a record as each finishes.

    Args:
        sweep: From ``LoadSweep`` or ``ParseSweep``.
        out_dir: The output directory (created).
        workers: Local worker processes (default: the CPU count; 0: run in
            this process). Not with ``scheduler``.
        scheduler: A Dask scheduler address (``tcp://host:8786``), a
            ``distributed.Client`` or a cluster object.
        progress: Show a tqdm bar on stderr (runs, failures, errors, ETA).
        retry_failed: Run failed and crashed runs again.
        run_fn: ``fn(scenario_yaml, run_dir, name) -> metrics dict``
            (default ``RunScenarioYaml``); module-level, so it pickles.
        start_method: The multiprocessing start method of local workers.
        summarize: Write the summary and heat maps at the end (also when
            interrupted).

    Returns:
        The records of the sweep's runs (also those recorded before), in
        sweep order; runs that never finished are missing.

    Raises:
        ValueError: a bad sweep (before anything runs) or bad arguments.
        WorkerStartError: the local workers could not start.
    """
    if workers is not None and scheduler is not None:
        raise ValueError("use workers (a local pool) or scheduler (Dask), "
                         "not both")
    if workers is not None and (isinstance(workers, bool) or
                                not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    run_fn = run_fn or RunScenarioYaml
    if not callable(run_fn):
        raise ValueError(f"run_fn must be callable, got {run_fn!r}")
    if scheduler is not None or workers != 0:
        try:
            pickle.dumps(run_fn)
        except Exception as e:
            raise ValueError(f"run_fn must be a module-level function (it is "
                             f"sent to worker processes): {OneLine(e)}"
                             ) from None
    runs = sweep.Runs()  # fails fast, before anything is simulated
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    WriteTextAtomic(out / "sweep.yaml", sweep.ToYaml())
    results_path = out / RESULTS_FILE
    CutPartialLine(results_path)
    latest = LatestResults(ReadResults(results_path))
    ids = {run.run_id for run in runs}
    done = {}
    for run_id, record in latest.items():
        if run_id in ids and (record.get("status") == STATUS_OK or
                              not retry_failed):
            done[run_id] = record
    todo = [run for run in runs if run.run_id not in done]
    by_id = {run.run_id: run for run in runs}
    if done:
        retried = sum(run.run_id in latest for run in todo)
        print(f"resuming: {len(done)} of {len(runs)} runs already in "
              f"{results_path}"
              + (f"; {retried} failed or crashed runs run again"
                 if retried else "")
              + ("; nothing to run" if not todo else ""), file=sys.stderr)

    if scheduler is not None:
        backend = "dask"
    elif workers == 0:
        backend = "in-process"
    else:
        backend = "local"
        workers = min(workers or DefaultWorkers(), max(1, len(todo)))
    tasks = []
    for run in todo:
        run_dir = (str((out / "runs" / run.run_id).resolve())
                   if sweep.save_runs else None)
        tasks.append({"run_id": run.run_id, "run_fn": run_fn,
                      "scenario_yaml": run.scenario_yaml,
                      "run_dir": run_dir,
                      "name": f"{sweep.name}[{run.index}]"})
    from tqdm import tqdm
    counts = {"failures": sum(not r["success"] for r in done.values()),
              "errors": sum(r["status"] != STATUS_OK for r in done.values())}
    bar = tqdm(total=len(runs), initial=len(done), desc=sweep.name,
               unit="run", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)
    bar.set_postfix(counts, refresh=False)
    new = {}
    try:
        if not tasks:
            outcomes = iter(())
        elif backend == "dask":
            outcomes = DaskOutcomes(tasks, scheduler)
        elif backend == "in-process":
            outcomes = InProcessOutcomes(tasks)
        else:
            outcomes = LocalOutcomes(tasks, workers, start_method,
                                     sweep.timeout_s,
                                     str((out / WORKERS_LOG).resolve()))
        try:
            for task, outcome in outcomes:
                record = MakeRecord(sweep, by_id[task["run_id"]], outcome,
                                    backend, task["run_dir"])
                AppendResult(results_path, record)
                new[record["run_id"]] = record
                counts["failures"] += not record["success"]
                counts["errors"] += record["status"] != STATUS_OK
                bar.set_postfix(counts, refresh=False)
                bar.update(1)
        finally:
            close = getattr(outcomes, "close", None)
            if close is not None:
                close()  # stops the pool's workers, cancels Dask futures
    finally:
        bar.close()
        # Only this sweep's runs: the file may hold other runs too (another
        # sweep into the same directory, or other overrides).
        results = []
        for run in runs:
            record = new.get(run.run_id) or done.get(run.run_id)
            if record is not None:  # (the index in this sweep)
                results.append(dict(record, index=run.index))
        if summarize:
            try:
                SummarizeSweep(results, out, sweep, run_ids=ids)
            except Exception as e:  # never hide the sweep's own error
                warnings.warn(f"could not write the sweep summary: "
                              f"{OneLine(e)}")
    return results
