"""How a sweep's runs execute: a local process pool, a Dask cluster, or this
process. Each backend takes tasks (plain dicts: ``run_id``, ``run_fn``,
``scenario_yaml``, ``run_dir``, ``name``) and yields ``(task, outcome)`` as
runs finish, in the order they finish; an outcome is the backend's part of
the run's record (``status``, ``metrics``, ``error``, timings, ``host``,
``pid``). A run that raises is ``failed``; a run whose worker died or timed
out is ``crashed``; the other runs go on either way.

* Local (``LocalOutcomes``, the default): a ``pebble.ProcessPool`` of
  worker processes started with the ``spawn`` method. Not ``fork``: the
  parent has threads by then (tqdm's monitor, OpenBLAS's pool, pebble's own,
  in a notebook Meshcat's server and ZMQ), and a forked child inherits
  their locks but not the threads, which can deadlock; pydrake does not
  promise to be fork-safe. Each worker takes one run at a time (scenario
  YAML in, metrics out) and builds its own diagram (diagrams, contexts and
  config structs do not pickle). pebble kills a worker whose run exceeds
  ``timeout_s`` and reports a worker that died as ``ProcessExpired`` for
  that run alone (``concurrent.futures`` fails every pending run with
  ``BrokenProcessPool`` instead, and has no per-run timeout); a fresh
  worker takes the next run. The workers' stdout and stderr go to
  ``DIR/workers.log`` (Drake's warnings would break the progress bar).
  When the workers die before taking any run, the sweep stops with a
  ``WorkerStartError`` (a broken environment, not the runs' fault). Scripts
  that call ``RunSweep`` need the usual ``if __name__ == "__main__":``
  guard, and a custom ``run_fn`` must be a module-level function of an
  importable module.
* Dask (``DaskOutcomes``): ``scheduler`` is the address of a running Dask
  scheduler (or a ``distributed.Client``); cpg-drake must be installed on
  every worker. Start workers with one thread each, e.g. ``dask worker
  tcp://host:8786 --nworkers 8 --nthreads 1``: a simulation holds the GIL
  most of the time (our systems are Python), so threads would not run runs
  in parallel. A run whose worker dies is retried by Dask up to
  ``distributed.scheduler.allowed-failures`` times, then recorded as
  ``crashed`` (``KilledWorker``). ``timeout_s`` is not enforced there, and
  with ``save_runs`` DIR must be on a file system the workers share.
* In this process (``InProcessOutcomes``, ``workers=0``): one run after
  another, for debugging; a crash ends the sweep.
"""

import collections
import concurrent.futures
import multiprocessing
import os
import pickle
import signal
import socket
import sys
import time
import traceback

from cpg_drake.studies.sweep.results import (STATUS_CRASHED, STATUS_FAILED,
                                             STATUS_OK, IsoTime)
from cpg_drake.studies.sweep.spec import JsonSafe

WORKERS_LOG = "workers.log"

# How often the local pool's futures are looked at while none finishes: the
# start time (and so the wall time) of a run that crashes is known to
# within this.
_POLL_S = 0.2


class WorkerStartError(RuntimeError):
    """The local worker processes died before taking any run (an
    environment problem, not a run's): the sweep stops."""


def OneLine(e: BaseException) -> str:
    """An exception as one line: its type and the first line of its
    message."""
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0]}" if text else \
        type(e).__name__


# ----------------------------------------------------------------------------
# One run, wherever it executes.

def ExecuteTask(task: dict) -> dict:
    """Runs one task; never raises (but for KeyboardInterrupt). Returns the
    outcome: the backend's part of the record."""
    outcome = {"host": socket.gethostname(), "pid": os.getpid(),
               "started_at": IsoTime()}
    start = time.perf_counter()
    try:
        metrics = task["run_fn"](task["scenario_yaml"], task["run_dir"],
                                 task["name"])
        if not isinstance(metrics, dict):
            raise TypeError(f"the run function returned "
                            f"{type(metrics).__name__}, not a metrics dict")
        outcome.update(status=STATUS_OK, metrics=JsonSafe(metrics),
                       error=None)
    except (Exception, SystemExit) as e:
        outcome.update(status=STATUS_FAILED, metrics=None, error=OneLine(e),
                       traceback_tail=traceback.format_exc().splitlines()[-6:])
    outcome["wall_time_s"] = time.perf_counter() - start
    outcome["finished_at"] = IsoTime()
    return outcome


def _FailedOutcome(error: str) -> dict:
    return {"status": STATUS_FAILED, "metrics": None, "error": error,
            "host": socket.gethostname(), "pid": os.getpid(),
            "wall_time_s": 0.0, "started_at": IsoTime(),
            "finished_at": IsoTime()}


def InProcessOutcomes(tasks):
    """Runs tasks in this process, one after another; yields (task,
    outcome)."""
    for task in tasks:
        yield task, ExecuteTask(task)


# ----------------------------------------------------------------------------
# The local pool.

def _WorkerInit(log_path) -> None:
    """Starts a local worker (pebble's initializer): its fds 1 and 2 (so
    also Drake's C++ output) go to the log file."""
    if log_path:
        fd = os.open(log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
    print(f"[{IsoTime()}] worker pid {os.getpid()} started", flush=True)


def _PoolTask(payload: bytes) -> dict:
    """Runs one pickled task in a local worker. The task travels pickled so
    that a run function the worker cannot import fails that run, not the
    worker (pebble would lose the run)."""
    try:
        task = pickle.loads(payload)
    except Exception as e:
        return _FailedOutcome(f"the worker could not load the task: "
                              f"{OneLine(e)}")
    # Which run each worker had, for the output in the log around a crash.
    print(f"[{IsoTime()}] worker pid {os.getpid()}: {task['name']} "
          f"({task['run_id']})", flush=True)
    try:
        return ExecuteTask(task)
    except BaseException as e:  # in a worker, even ^C is the run's failure
        return _FailedOutcome(OneLine(e))
    finally:
        sys.stdout.flush()
        sys.stderr.flush()


class _TrackingContext:
    """A multiprocessing context that remembers the worker processes it
    started. pebble forgets a worker that dies before taking a run, and its
    exit code is what says why it could not start."""

    def __init__(self, start_method: str):
        self._context = multiprocessing.get_context(start_method)
        self.processes = []

    def Process(self, *args, **kwargs):
        """The context's Process, remembered."""
        process = self._context.Process(*args, **kwargs)
        self.processes.append(process)
        return process

    def __getattr__(self, name):
        if name.startswith("_"):  # (never for pickling's lookups)
            raise AttributeError(name)
        return getattr(self._context, name)  # Pipe, RLock, ...


def _ExitReason(exitcode) -> str:
    if exitcode is None:
        return "the worker process died (exit code unknown)"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the worker process was killed by {name}"
    return f"the worker process died (exit code {exitcode})"


def _StartError(context, start_method, log_path) -> WorkerStartError:
    dead = [p for p in context.processes if p.exitcode not in (None, 0)]
    reason = _ExitReason(dead[-1].exitcode) if dead else \
        "the worker processes died"
    return WorkerStartError(
        f"a local sweep worker failed to start ({reason}); see "
        f"{log_path or 'its output'} and any error printed above. A script "
        f"that calls RunSweep must do so under `if __name__ == "
        f"'__main__':` (workers are started with {start_method!r})")


def _CrashOutcome(reason, pid, started) -> dict:
    return {"status": STATUS_CRASHED, "metrics": None, "error": reason,
            "host": socket.gethostname(), "pid": pid,
            "wall_time_s": time.time() - started,
            "started_at": IsoTime(started),
            "finished_at": IsoTime()}


def LocalOutcomes(tasks, workers: int, start_method: str = "spawn",
                  timeout_s=None, log_path=None):
    """Runs tasks on ``workers`` local processes (a ``pebble.ProcessPool``);
    yields (task, outcome) as each finishes.

    Args:
        tasks: The tasks, in the order to start them.
        workers: The number of worker processes (>= 1).
        start_method: The multiprocessing start method.
        timeout_s: The wall-clock limit of one run (from when a worker takes
            it), or None; a run past it is killed and ``crashed``.
        log_path: Where the workers' stdout and stderr go (None: here).

    Raises:
        WorkerStartError: the workers died before taking any run.
    """
    import pebble
    from concurrent.futures.process import BrokenProcessPool

    context = _TrackingContext(start_method)
    pool = pebble.ProcessPool(max_workers=workers, initializer=_WorkerInit,
                              initargs=(log_path,), context=context)
    pending = collections.deque(tasks)
    # future -> [task, the last time it was seen not yet running, whether
    # it was seen running]: a run that crashes started after that time.
    running = {}
    try:
        while pending or running:
            # A few runs queued beyond the busy workers keep them busy; the
            # rest wait here, so stopping drops them at once.
            while pending and len(running) < 2 * workers:
                task = pending.popleft()
                try:
                    future = pool.schedule(_PoolTask,
                                           args=(pickle.dumps(task),),
                                           timeout=timeout_s)
                except RuntimeError:  # "Unexpected error within the Pool"
                    raise _StartError(context, start_method,
                                      log_path) from None
                running[future] = [task, time.time(), False]
            done, _ = concurrent.futures.wait(
                running, timeout=_POLL_S,
                return_when=concurrent.futures.FIRST_COMPLETED)
            now = time.time()
            for future, entry in running.items():
                if future not in done and not entry[2]:
                    if future.running():
                        entry[2] = True
                    else:
                        entry[1] = now
            broken = False
            for future in done:
                task, started, _ = running.pop(future)
                try:
                    outcome = future.result()
                except concurrent.futures.TimeoutError:
                    outcome = _CrashOutcome(
                        f"timed out after {timeout_s:g} s (the worker was "
                        f"killed)", None, started)
                except pebble.ProcessExpired as e:
                    outcome = _CrashOutcome(_ExitReason(e.exitcode), e.pid,
                                            started)
                except BrokenProcessPool:
                    broken = True  # every worker died without a run
                    continue
                except Exception as e:  # pebble's own trouble with this run
                    outcome = _CrashOutcome(f"the local pool: {OneLine(e)}",
                                            None, started)
                yield task, outcome
            if broken or (running and not done and not pool.active):
                raise _StartError(context, start_method, log_path)
    finally:
        pool.stop()
        pool.join()


# ----------------------------------------------------------------------------
# Dask.

def DaskOutcomes(tasks, scheduler):
    """Runs tasks on a Dask cluster; yields (task, outcome) as each
    finishes.

    Args:
        tasks: The tasks.
        scheduler: A scheduler address (``tcp://host:8786``), a
            ``distributed.Client`` or a cluster object.

    Raises:
        ValueError: Dask is not installed, or the scheduler is unreachable.
    """
    try:
        import distributed
    except ImportError:
        raise ValueError("--scheduler needs Dask distributed: pip install "
                         "'cpg-drake[dask]'") from None
    own_client = None
    if isinstance(scheduler, distributed.Client):
        client = scheduler
    else:
        address = getattr(scheduler, "scheduler_address", scheduler)
        try:
            # The connect timeout is distributed.comm.timeouts.connect.
            client = own_client = distributed.Client(address)
        except (OSError, TimeoutError, ValueError) as e:
            raise ValueError(f"cannot connect to the Dask scheduler at "
                             f"{address}: {OneLine(e)}") from None
    token = os.urandom(4).hex()
    futures = {}
    try:
        for task in tasks:
            future = client.submit(
                ExecuteTask, task, pure=False,
                key=f"cpg-sweep-{task['run_id']}-{token}")
            futures[future] = task
        for future in distributed.as_completed(list(futures)):
            task = futures.pop(future)
            try:
                outcome = future.result()
            except Exception as e:  # KilledWorker, a lost connection, ...
                outcome = {"status": STATUS_CRASHED, "metrics": None,
                           "error": f"Dask: {OneLine(e)}",
                           "host": None, "pid": None, "wall_time_s": None,
                           "started_at": None, "finished_at": IsoTime()}
            future.release()
            yield task, outcome
    finally:
        if futures:
            try:
                client.cancel(list(futures))
            except Exception:
                pass
        if own_client is not None:
            own_client.close()
