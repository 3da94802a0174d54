"""The report of a sweep: ``summary.md`` and ``summary.json`` (the counts,
the success rate overall and per value of each field, a table over the two
axes, common failure reasons and the errored runs) and success-rate heat
maps.

* Success rates are over the runs that completed (status ``ok``); failed
  and crashed runs are counted separately, as errors.
* Numeric fields with many distinct values (e.g. random ``uniform`` ones)
  are shown in 6 equal bins.
* ``heatmap.png`` shows the two axes and, with three or four fields,
  ``heatmap_<x>_vs_<y>.png`` the other pairs: success rate per cell,
  annotated with the rate and successes/completed runs.
"""

import itertools
import json
import os
import re
import typing
from pathlib import Path

from cpg_drake.io import WriteJsonAtomic, WriteTextAtomic
from cpg_drake.studies.sweep.results import (RESULTS_FILE, STATUS_CRASHED,
                                             STATUS_FAILED, STATUS_OK,
                                             IsoTime, LatestResults)
from cpg_drake.studies.sweep.spec import (FormatPoint, FormatValue, JsonSafe,
                                          SafeName, Sweep)

SUMMARY_FILE = "summary.md"

_MAX_CATEGORIES = 12
_BINS = 6


def _IsNumber(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _SortKey(value):
    if value is None:
        return (0, 0, "")
    if isinstance(value, bool):
        return (1, int(value), "")
    if _IsNumber(value):
        return (2, value, "")
    if isinstance(value, str):
        return (3, 0, value)
    return (4, 0, json.dumps(value, sort_keys=True))


def Categories(values, bounds=None, bins: typing.Optional[int] = None):
    """(labels in order, value -> label) for a field's values: the distinct
    values, or for many distinct numbers (more than 12), equal-width bins
    over ``bounds`` (the declared range, if any) or the values' range.

    ``bins`` (>= 1) always bins numbers in that many bins, however few
    distinct values there are (the same columns at any sample size).
    """
    distinct = {}
    for value in values:
        distinct.setdefault(FormatValue(value), value)
    numbers = [v for v in distinct.values() if _IsNumber(v)]
    if numbers and len(numbers) == len(distinct) and (
            bins or len(distinct) > _MAX_CATEGORIES):
        count = int(bins or _BINS)
        lo, hi = bounds if bounds else (min(numbers), max(numbers))
        edges = [lo + (hi - lo) * i / count for i in range(count + 1)]
        labels = [f"[{edges[i]:.3g}, {edges[i + 1]:.3g}"
                  f"{']' if i == count - 1 else ')'}" for i in range(count)]

        def Bin(value):
            i = int((value - lo) / (hi - lo) * count) if hi > lo else 0
            return labels[min(max(i, 0), count - 1)]
        return labels, Bin
    ordered = sorted(distinct.values(), key=_SortKey)
    return [FormatValue(v) for v in ordered], FormatValue


class _Tally:
    def __init__(self):
        self.runs = self.ok = self.successes = 0

    def Add(self, record):
        self.runs += 1
        self.ok += record.get("status") == STATUS_OK
        self.successes += bool(record.get("success"))

    @property
    def errors(self):
        return self.runs - self.ok

    @property
    def rate(self):
        return self.successes / self.ok if self.ok else None

    def Cell(self) -> str:
        if not self.runs:
            return "–"
        text = (f"{100 * self.rate:.0f}% ({self.successes}/{self.ok})"
                if self.ok else "n/a")
        return text + (f" +{self.errors} err" if self.errors else "")

    def ToData(self):
        """Plain data for JSON/YAML."""
        return {"runs": self.runs, "completed": self.ok,
                "successes": self.successes, "errors": self.errors,
                "success_rate": self.rate}


def _Dedupe(results):
    return list(LatestResults(r for r in results if "run_id" in r).values())


def _Grid(results, x_field, y_field, bounds=None, bins=None):
    """(x labels, y labels, {(x, y): _Tally})."""
    bounds = bounds or {}
    bins = bins or {}
    xs = [r["point"].get(x_field) for r in results]
    x_labels, x_key = Categories(xs, bounds.get(x_field), bins.get(x_field))
    if y_field is None:
        y_labels, y_key = ["all"], (lambda value: "all")
    else:
        y_labels, y_key = Categories((r["point"].get(y_field)
                                      for r in results),
                                     bounds.get(y_field), bins.get(y_field))
    cells = {(x, y): _Tally() for x in x_labels for y in y_labels}
    for r in results:
        cells[(x_key(r["point"].get(x_field)),
               y_key(r["point"].get(y_field) if y_field else None))].Add(r)
    return x_labels, y_labels, cells


def PlotSuccessHeatMap(results, x_field: str, y_field: typing.Optional[str],
                       path, title: str = "",
                       bounds: typing.Optional[dict] = None,
                       bins: typing.Optional[dict] = None) -> Path:
    """A heat map of the success rate over two swept fields (one with
    ``y_field=None``), each cell annotated with the rate and
    successes/completed runs (and errors); cells with no completed run are
    gray. Drawn with matplotlib's Agg canvas (no pyplot, no backend change).

    ``bounds`` maps a field to its (lo, hi) range, for binning many distinct
    numbers (e.g. random uniform values) in equal bins over that range;
    ``bins`` maps a field to a number of bins to use always (``Categories``).
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    results = [r for r in _Dedupe(results) if x_field in r.get("point", {})]
    x_labels, y_labels, cells = _Grid(results, x_field, y_field, bounds,
                                      bins)
    nx, ny = len(x_labels), len(y_labels)
    rates = np.full((ny, nx), np.nan)
    for (x, y), tally in cells.items():
        if tally.rate is not None:
            rates[y_labels.index(y), x_labels.index(x)] = tally.rate
    fig = Figure(figsize=(min(18.0, max(5.5, 1.0 * nx + 2.8)),
                          min(14.0, max(3.2, 0.7 * ny + 2.0))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    import matplotlib
    cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.85")
    image = ax.imshow(np.ma.masked_invalid(rates), cmap=cmap, vmin=0.0,
                      vmax=1.0, origin="lower", aspect="auto")
    colorbar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    colorbar.set_label("success rate")
    if nx * ny <= 400:
        size = 9 if nx <= 10 else 7
        for (x, y), tally in cells.items():
            j, i = x_labels.index(x), y_labels.index(y)
            if not tally.runs:
                text = ""
            elif tally.ok:
                text = f"{100 * tally.rate:.0f}%\n{tally.successes}/{tally.ok}"
            else:
                text = "n/a"
            if tally.errors:
                text += f"\n+{tally.errors} err"
            rgba = cmap(rates[i, j]) if not np.isnan(rates[i, j]) else \
                (0.85, 0.85, 0.85, 1)
            luminance = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2]
            ax.text(j, i, text, ha="center", va="center", fontsize=size,
                    color="black" if luminance > 0.5 else "white")
    ax.set_xticks(range(nx))
    if nx > 8 or max(map(len, x_labels)) * nx > 60:
        ax.set_xticklabels(x_labels, rotation=30, ha="right",
                           rotation_mode="anchor")
    else:
        ax.set_xticklabels(x_labels)
    ax.set_yticks(range(ny))
    ax.set_yticklabels(y_labels)
    ax.set_xlabel(x_field)
    ax.set_ylabel(y_field or "")
    completed = sum(t.ok for t in cells.values())
    successes = sum(t.successes for t in cells.values())
    ax.set_title(f"{title or 'success rate'}\n{successes}/{completed} "
                 f"completed runs succeeded"
                 + (f", {len(results) - completed} error"
                    f"{'s' if len(results) - completed > 1 else ''}"
                    if len(results) > completed else ""), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    return path


def ReasonPattern(reason: str) -> str:
    """A failure reason with its numbers masked as ``#``, to group alike
    failures (``fell: tilted # deg at t = # s (limit # deg)``)."""
    return re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", reason)


def _MdCell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def SummarizeSweep(results, out_dir, sweep: typing.Optional[Sweep] = None,
                   axes: typing.Optional[typing.List[str]] = None,
                   run_ids: typing.Optional[typing.Iterable[str]] = None
                   ) -> dict:
    """Writes ``summary.md``, ``summary.json`` and the heat maps.

    Args:
        results: Run records (``RunSweep``'s return value, or
            ``ReadResults``); the last record of a run id wins.
        out_dir: Where to write.
        sweep: The sweep (its description, fields, axes and run count);
            without it, the fields are the records' point keys.
        axes: Heat-map axes (default ``sweep.axes`` or the first two
            fields).
        run_ids: Count only the records of these runs (e.g. the ids of
            ``sweep.Runs()``: a results file may also hold the runs of the
            same sweep with other overrides); default every record given.

    Returns:
        The statistics written to ``summary.json``, with the file paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = _Dedupe(results)
    if run_ids is not None:
        run_ids = set(run_ids)
        results = [r for r in results if r["run_id"] in run_ids]
    results.sort(key=lambda r: (r.get("index", 0), r["run_id"]))
    if sweep is not None:
        fields = sweep.field_paths
    else:
        fields = []
        for r in results:
            fields += [k for k in r.get("point", {}) if k not in fields]
    axes = list(axes or (sweep.axes if sweep is not None else fields[:2]))
    for axis in axes:
        if axis not in fields:
            raise ValueError(f"axes: {axis!r} is not a swept field; the "
                             f"fields are {fields}")
    bounds = {f.path: (f.low, f.high) for f in (sweep.fields if sweep
                                                  else ())
              if f.kind in ("uniform", "integers")}
    total = _Tally()
    status_counts = {STATUS_OK: 0, STATUS_FAILED: 0, STATUS_CRASHED: 0}
    for r in results:
        total.Add(r)
        status_counts[r.get("status")] = status_counts.get(
            r.get("status"), 0) + 1
    planned = len(sweep.Points()) if sweep is not None else len(results)
    pending = max(0, planned - len(results))
    per_field = {}
    for field in fields:
        labels, key = Categories((r["point"].get(field) for r in results),
                                 bounds.get(field))
        tallies = {label: _Tally() for label in labels}
        for r in results:
            tallies[key(r["point"].get(field))].Add(r)
        per_field[field] = tallies
    reasons = {}
    for r in results:
        if r.get("status") == STATUS_OK and not r.get("success"):
            pattern = ReasonPattern(str(r.get("failure_reason")))
            reasons[pattern] = reasons.get(pattern, 0) + 1
    errored = [r for r in results if r.get("status") != STATUS_OK]
    walls = sorted(r["wall_time_s"] for r in results
                   if isinstance(r.get("wall_time_s"), (int, float)))
    hosts = sorted({str(r.get("host")) for r in results if r.get("host")})

    heatmaps = []
    name = sweep.name if sweep is not None else out.name
    if axes and results:
        pairs = [tuple(axes) if len(axes) == 2 else (axes[0], None)]
        if 3 <= len(fields) <= 4:
            pairs += [p for p in itertools.combinations(fields, 2)
                      if set(p) != set(pairs[0])]
        for n, (x, y) in enumerate(pairs):
            file = out / ("heatmap.png" if n == 0 else
                          f"heatmap_{SafeName(x)}_vs_{SafeName(y)}.png")
            others = [f for f in fields if f not in (x, y)]
            title = f"{name}: success rate" + (
                f" (over all {', '.join(others)})" if others else "")
            PlotSuccessHeatMap(results, x, y, file, title, bounds)
            heatmaps.append({"x": x, "y": y, "path": str(file)})

    lines = [f"# Sweep `{name}`", ""]
    if sweep is not None and sweep.description:
        lines += [sweep.description, ""]
    if sweep is not None:
        lines += [f"* source: `{sweep.source}`" if sweep.source else
                  "* source: (in memory)",
                  f"* base scenario: `{sweep.base_scenario or '(defaults)'}`"
                  + (f" from `{sweep.base_scenario_file}`"
                     if sweep.base_scenario_file else ""),
                  f"* overrides: `{json.dumps(JsonSafe(sweep.overrides))}`",
                  f"* mode: {sweep.mode}" + (
                      f" ({sweep.samples} samples, seed {sweep.seed})"
                      if sweep.mode == "random" else
                      f" ({planned} combinations)"),
                  "* fields:"]
        lines += [f"  * `{f.path}`: {f.Describe()}" for f in sweep.fields]
    lines += [f"* written: {IsoTime()}", "", "## Counts", ""]
    rate = total.rate
    lines += [
        f"* runs recorded: {len(results)} of {planned}"
        + (f" ({pending} not run yet)" if pending else ""),
        f"* completed (status ok): {status_counts[STATUS_OK]}; failed "
        f"(exception): {status_counts[STATUS_FAILED]}; crashed (worker "
        f"died or timed out): {status_counts[STATUS_CRASHED]}",
        "* **success rate: " + (f"{100 * rate:.1f}% ({total.successes}/"
                                 f"{total.ok} completed runs)**"
                                 if rate is not None else "n/a**"),
    ]
    if walls:
        lines.append(f"* run wall time: median {walls[len(walls) // 2]:.1f}"
                     f" s, total {sum(walls):.0f} s"
                     + (f", hosts: {', '.join(hosts)}" if hosts else ""))
    lines += ["", "Success rates are over the completed runs; errors (failed"
              " or crashed runs) are counted separately.", ""]
    if axes and results:
        x, y = (axes + [None])[:2]
        x_labels, y_labels, cells = _Grid(results, x, y, bounds)
        lines += [f"## `{y}` (rows) × `{x}` (columns)" if y else
                  f"## `{x}`", ""]
        lines += ["![success rate](heatmap.png)", ""]
        corner = f"{y} \\ {x}" if y else x
        lines.append("| " + " | ".join([_MdCell(corner)] + [
            _MdCell(label) for label in x_labels]) + " |")
        lines.append("|" + "---|" * (len(x_labels) + 1))
        for yl in reversed(y_labels):
            lines.append("| " + " | ".join(
                [f"**{_MdCell(yl)}**"] + [cells[(xl, yl)].Cell()
                                          for xl in x_labels]) + " |")
        lines.append("")
    lines += ["## Success rate per value", ""]
    for field, tallies in per_field.items():
        lines += [f"### `{field}`", "",
                  "| value | runs | successes | success rate | errors |",
                  "|---|---|---|---|---|"]
        for label, t in tallies.items():
            lines.append(f"| {_MdCell(label)} | {t.runs} | {t.successes} | "
                         + (f"{100 * t.rate:.0f}%" if t.rate is not None
                            else "n/a") + f" | {t.errors} |")
        lines.append("")
    if len(heatmaps) > 1:
        lines += ["## Other heat maps", ""]
        lines += [f"* `{h['y']}` × `{h['x']}`: "
                  f"[{Path(h['path']).name}]({Path(h['path']).name})"
                  for h in heatmaps[1:]]
        lines.append("")
    if reasons:
        lines += ["## Why completed runs failed", "",
                  "| reason (numbers as #) | runs |", "|---|---|"]
        for reason, count in sorted(reasons.items(),
                                    key=lambda kv: -kv[1])[:10]:
            lines.append(f"| {_MdCell(reason)} | {count} |")
        lines.append("")
    if errored:
        lines += ["## Errors (failed or crashed runs)", ""]
        for r in errored[:20]:
            lines.append(f"* `{r['run_id']}` {FormatPoint(r.get('point', {}))}"
                         f": {r.get('status')}: {r.get('error')}")
        if len(errored) > 20:
            lines.append(f"* ... and {len(errored) - 20} more (see "
                         f"{RESULTS_FILE})")
        lines += ["", "Worker output is in `workers.log` (local pool)."
                  " Rerun with `--retry-failed` to run these again.", ""]
    WriteTextAtomic(out / SUMMARY_FILE, "\n".join(lines))
    stats = {
        "sweep": name,
        "runs_planned": planned,
        "runs_recorded": len(results),
        "runs_pending": pending,
        "status_counts": status_counts,
        "overall": total.ToData(),
        "per_field": {field: {label: t.ToData() for label, t in
                              tallies.items()}
                      for field, tallies in per_field.items()},
        "failure_reasons": reasons,
        "errors": [{"run_id": r["run_id"], "point": r.get("point"),
                    "status": r.get("status"), "error": r.get("error")}
                   for r in errored],
        "heatmaps": heatmaps,
        "summary_md": str(out / SUMMARY_FILE),
    }
    WriteJsonAtomic(out / "summary.json", stats)
    stats["summary_json"] = str(out / "summary.json")
    return stats


