"""How a sweep's runs execute: a local process pool, a Dask cluster, or this
process. Each backend takes tasks (plain dicts: ``run_id``, ``run_fn``,
``scenario_yaml``, ``run_dir``, ``name``) and yields ``(task, outcome)`` as
runs finish, in the order they finish; an outcome is the backend's part of
the run's record (``status``, ``metrics``, ``error``, timings, ``host``,
``pid``). A run that raises is ``failed``; a run whose worker died or timed
out is ``crashed``; the other runs go on either way.

* Local (``LocalOutcomes``, the default): ``workers`` processes started
  with the ``spawn`` method. Not ``fork``: the parent has threads by then
  (tqdm's monitor, OpenBLAS's pool, in a notebook Meshcat's server and
  ZMQ), and a forked child inherits their locks but not the threads, which
  can deadlock; pydrake does not promise to be fork-safe. Each worker gets
  one run at a time (scenario YAML in, metrics out) and builds its own
  diagram (diagrams, contexts and config structs do not pickle), so when a
  worker dies the run it had is known: it is recorded as ``crashed`` with
  the exit code or signal, and a fresh worker takes the next run. The
  workers' stdout and stderr go to ``DIR/workers.log`` (Drake's warnings
  would break the progress bar). A worker that dies before it is ready
  stops the sweep with a ``WorkerStartError``. Scripts that call
  ``RunSweep`` need the usual ``if __name__ == "__main__":`` guard, and a
  custom ``run_fn`` must be a module-level function of an importable
  module.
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

import json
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


class WorkerStartError(RuntimeError):
    """A local worker process died before it was ready (an environment
    problem, not a run's): the sweep stops."""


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


def InProcessOutcomes(tasks):
    """Runs tasks in this process, one after another; yields (task,
    outcome)."""
    for task in tasks:
        yield task, ExecuteTask(task)


# ----------------------------------------------------------------------------
# The local pool.

def _ExecutePayload(payload: bytes) -> dict:
    try:
        task = pickle.loads(payload)
    except Exception as e:
        return {"status": STATUS_FAILED, "metrics": None,
                "error": f"the worker could not load the task: {OneLine(e)}",
                "host": socket.gethostname(), "pid": os.getpid(),
                "wall_time_s": 0.0, "started_at": IsoTime(),
                "finished_at": IsoTime()}
    return ExecuteTask(task)



def _WorkerMain(conn, log_path) -> None:
    """A local worker: one pickled task in, one JSON outcome out, until an
    empty message or the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles ^C
    if log_path:
        try:
            fd = os.open(log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT,
                         0o666)
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            os.close(fd)
            print(f"[{IsoTime()}] worker pid {os.getpid()} started",
                  flush=True)
        except OSError:
            pass
    try:
        conn.send_bytes(_READY)
    except (OSError, ValueError):
        return
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if not payload:
            return
        outcome = _ExecutePayload(payload)
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            conn.send_bytes(json.dumps(outcome).encode("utf-8"))
        except (OSError, ValueError):
            return


_READY = b"ready"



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


class _LocalWorker:
    def __init__(self, ctx, log_path, number):
        parent, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_WorkerMain,
                                   args=(child, log_path),
                                   name=f"cpg-sweep-worker-{number}",
                                   daemon=True)
        self.process.start()
        child.close()
        self.conn = parent
        self.task = None
        self.started = None
        self.ready = False

    def Stop(self, wait_s: float) -> None:
        try:
            if self.task is None and self.process.is_alive():
                self.conn.send_bytes(b"")
                self.process.join(wait_s)
        except (OSError, ValueError):
            pass
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(2.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(2.0)
        self.conn.close()


def LocalOutcomes(tasks, workers, start_method, timeout_s, log_path):
    """Runs tasks on ``workers`` local processes; yields (task, outcome) as
    each finishes. A worker that dies or times out is replaced.

    Raises:
        WorkerStartError: a worker died before it was ready.
    """
    import multiprocessing
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context(start_method)
    pending = list(reversed(tasks))
    pool = []
    started = 0
    try:
        while pending or any(w.task is not None for w in pool):
            for worker in [w for w in pool if w.task is None and
                           not w.process.is_alive()]:
                worker.Stop(0.0)  # died while idle (killed from outside)
                pool.remove(worker)
            while pending and (len(pool) < workers or
                               any(w.task is None for w in pool)):
                idle = [w for w in pool if w.task is None]
                if idle:
                    worker = idle[0]
                else:
                    started += 1
                    worker = _LocalWorker(ctx, log_path, started)
                    pool.append(worker)
                task = pending.pop()
                worker.task, worker.started = task, time.time()
                try:
                    worker.conn.send_bytes(pickle.dumps(task))
                except (OSError, ValueError):
                    pass  # died already: found below by its sentinel
            busy = [w for w in pool if w.task is not None]
            wait_s = 1.0
            if timeout_s:
                wait_s = max(0.01, min([wait_s] + [
                    w.started + timeout_s - time.time() for w in busy
                    if w.ready]))
            ready = set(wait([w.conn for w in busy] +
                             [w.process.sentinel for w in busy], wait_s))
            for worker in busy:
                outcome = None
                if worker.conn in ready or worker.process.sentinel in ready:
                    try:
                        while outcome is None and worker.conn.poll():
                            message = worker.conn.recv_bytes()
                            if message == _READY:
                                worker.ready = True
                                worker.started = time.time()  # for timeout_s
                            else:
                                outcome = json.loads(message)
                    except (EOFError, OSError):
                        outcome = None
                    if outcome is None and not worker.process.is_alive():
                        worker.process.join(1.0)
                        reason = _ExitReason(worker.process.exitcode)
                        if not worker.ready:
                            raise WorkerStartError(
                                f"a local sweep worker failed to start "
                                f"({reason}); see its error above. A script "
                                f"that calls RunSweep must do so under "
                                f"`if __name__ == '__main__':` (workers are "
                                f"started with {start_method!r})")
                        outcome = _CrashOutcome(worker, reason)
                elif timeout_s and worker.ready and \
                        time.time() - worker.started > timeout_s:
                    worker.process.kill()
                    worker.process.join(2.0)
                    outcome = _CrashOutcome(
                        worker, f"timed out after {timeout_s:g} s (the worker"
                                f" was killed)")
                if outcome is None:
                    continue
                task = worker.task
                worker.task = None
                if not worker.process.is_alive():
                    worker.Stop(0.0)
                    pool.remove(worker)
                yield task, outcome
    finally:
        for worker in pool:
            worker.Stop(2.0 if worker.task is None else 0.0)


def _CrashOutcome(worker, reason) -> dict:
    return {"status": STATUS_CRASHED, "metrics": None, "error": reason,
            "host": socket.gethostname(), "pid": worker.process.pid,
            "wall_time_s": time.time() - worker.started,
            "started_at": IsoTime(worker.started),
            "finished_at": IsoTime()}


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
