"""``DIR/results.jsonl``: one JSON object per finished run of a sweep.

Each record is appended as its run finishes, with one write + flush +
fsync, so a killed sweep loses no finished run: ``run_id`` (see
``spec.RunId``), ``sweep``, ``index``, ``point`` (field -> value),
``status`` (``ok``: the run function returned metrics; ``failed``: it
raised; ``crashed``: the worker process died or timed out), ``success``
(``ok`` and ``metrics.success``), ``failure_reason``, ``error``,
``metrics``, ``wall_time_s``, ``host``, ``pid``, ``backend``,
``started_at``, ``finished_at``, ``scenario_sha256`` and ``scenario_yaml``
(rerun one with ``cpg-drake run --scenario-text "$(jq -r .scenario_yaml
...)"``). Non-finite floats are written as null (the file is strict JSON).

The last record of a run id wins (``LatestResults``): a run retried with
``--retry-failed`` appends a new line. A truncated last line (the sweep was
killed mid-write) is skipped when reading and cut off before appending.
"""

import datetime
import json
import os
import typing
import warnings
from pathlib import Path

from cpg_drake.studies.sweep.spec import JsonSafe, Sweep, SweepRun

RESULTS_FILE = "results.jsonl"
STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_CRASHED = "crashed"


def AppendResult(path, record: dict) -> None:
    """Appends ``record`` to a JSON-lines file as one complete line, with a
    single write, flush and fsync (so a kill never leaves half a line
    behind a finished one)."""
    line = json.dumps(JsonSafe(record), allow_nan=False,
                      separators=(",", ":")) + "\n"
    data = line.encode("utf-8")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        view = memoryview(data)
        while view:
            written = os.write(fd, view)
            view = view[written:]
        os.fsync(fd)
    finally:
        os.close(fd)


def ReadResults(path) -> typing.List[dict]:
    """The records of a results file, in file order; a missing file is
    empty. Lines that are not complete JSON objects (a truncated last line
    of an interrupted sweep) are skipped with a warning."""
    path = Path(path)
    if not path.exists():
        return []
    records = []
    lines = path.read_bytes().split(b"\n")
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line.decode("utf-8"))
            if not isinstance(record, dict) or "run_id" not in record:
                raise ValueError("not a run record")
        except ValueError:
            last = number >= len(lines) - 1
            what = "the truncated last" if last else "corrupt"
            warnings.warn(f"{path}: skipping {what} line {number}",
                          stacklevel=2)
            continue
        records.append(record)
    return records


def CutPartialLine(path: Path) -> None:
    """Drops an unterminated last line so the next append starts clean."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with open(path, "rb+") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        data = f.read()
        keep = data.rfind(b"\n") + 1
        warnings.warn(f"{path}: cutting off a truncated last line "
                      f"({len(data) - keep} bytes)", stacklevel=3)
        f.truncate(keep)
        f.flush()
        os.fsync(f.fileno())


def LatestResults(records) -> typing.Dict[str, dict]:
    """run_id -> its last record."""
    latest = {}
    for record in records:
        latest[record["run_id"]] = record
    return latest


def IsoTime(timestamp: typing.Optional[float] = None) -> str:
    """A time as records hold it (ISO 8601 UTC, to the second): the
    ``time.time()`` value ``timestamp``, default now."""
    moment = datetime.datetime.now(datetime.timezone.utc) if timestamp is \
        None else datetime.datetime.fromtimestamp(timestamp,
                                                  datetime.timezone.utc)
    return moment.isoformat(timespec="seconds")


def MakeRecord(sweep: Sweep, run: SweepRun, outcome: dict, backend: str,
               run_dir: typing.Optional[str]) -> dict:
    """The record of one finished run.

    Args:
        sweep: The sweep (its name).
        run: The run (id, index, point, scenario).
        outcome: The backend's part (status, metrics, error, timings, host,
            pid; see ``backends.ExecuteTask``).
        backend: ``local``, ``dask`` or ``in-process``.
        run_dir: Where the run wrote its outputs (``save_runs``), or None.
    """
    metrics = outcome.get("metrics")
    ok = outcome["status"] == STATUS_OK
    record = {
        "run_id": run.run_id,
        "sweep": sweep.name,
        "index": run.index,
        "point": JsonSafe(run.point),
        "status": outcome["status"],
        "success": bool(ok and metrics and metrics.get("success")),
        "failure_reason": (metrics.get("failure_reason") if ok and metrics
                           else outcome.get("error")),
        "error": outcome.get("error"),
        "metrics": metrics,
        "wall_time_s": outcome.get("wall_time_s"),
        "host": outcome.get("host"),
        "pid": outcome.get("pid"),
        "backend": backend,
        "started_at": outcome.get("started_at"),
        "finished_at": outcome.get("finished_at"),
    }
    if run.sample is not None:
        record["sample"] = run.sample
    if outcome.get("traceback_tail"):
        record["traceback_tail"] = outcome["traceback_tail"]
    if run_dir is not None:
        record["run_dir"] = run_dir
    record["scenario_sha256"] = run.scenario_sha256
    record["scenario_yaml"] = run.scenario_yaml
    return record

