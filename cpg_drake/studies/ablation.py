"""``cpg-drake ablation``: which reflex saves which trial.

Each of the paper's trials (slope, push, rock bars) runs with every
combination of the three reflex modules on and off (2³ = 8 runs per trial:
all on, all off, each off in turn and each alone), through the sweep
machinery (a process pool, resumable ``results.jsonl``). The result is a
table, as Markdown and JSON.
"""

import itertools
from pathlib import Path

from cpg_drake.io import WriteJsonAtomic, WriteTextAtomic

REFLEXES = ("rpy", "collision", "body_balance")
TRIALS = ("slope_12deg", "push_2000N", "rock_bars")
_SHORT = {"rpy": "RPY", "collision": "collision",
          "body_balance": "body balance"}


def ConfigName(enabled: dict) -> str:
    """"all on", "all off", "no RPY", "only collision", ..."""
    on = [r for r in REFLEXES if enabled[r]]
    if len(on) == len(REFLEXES):
        return "all on"
    if not on:
        return "all off"
    if len(on) == len(REFLEXES) - 1:
        off = [r for r in REFLEXES if not enabled[r]][0]
        return f"no {_SHORT[off]}"
    return f"only {_SHORT[on[0]]}"


def AblationSweep(trial: str, overrides: dict | None = None):
    """The sweep of one trial over the reflex switches."""
    from cpg_drake.studies.sweep.spec import ParseSweep
    return ParseSweep({
        "name": f"ablation_{trial}",
        "description": f"{trial}: every combination of the reflexes",
        "base_scenario": trial,
        "overrides": overrides or {},
        "mode": "grid",
        "fields": {f"reflexes.{r}.enabled": [True, False] for r in REFLEXES},
        "axes": ["reflexes.rpy.enabled", "reflexes.body_balance.enabled"],
    })


def RunAblation(out_dir, trials=TRIALS, workers=None, overrides=None,
                progress: bool = True) -> dict:
    """Runs the ablation; writes ``ablation.json`` and ``ablation.md``."""
    from cpg_drake.studies.sweep.runner import RunSweep
    out = Path(out_dir)
    table = {}
    for trial in trials:
        results = RunSweep(AblationSweep(trial, overrides), out / trial,
                           workers=workers, progress=progress)
        for record in results:
            point = record["point"]
            enabled = {r: bool(point[f"reflexes.{r}.enabled"])
                       for r in REFLEXES}
            m = record.get("metrics") or {}
            table.setdefault(ConfigName(enabled), {})[trial] = {
                "enabled": enabled,
                "status": record.get("status"),
                "success": bool(record.get("success")),
                "fell": m.get("fell"),
                "progress_ratio": m.get("progress_ratio"),
                "max_abs_roll_deg": m.get("max_abs_roll_deg"),
                "max_abs_pitch_deg": m.get("max_abs_pitch_deg"),
                "failure_reason": m.get("failure_reason",
                                        record.get("error")),
            }
    order = [ConfigName(dict(zip(REFLEXES, bits)))
             for bits in itertools.product((True, False), repeat=3)]
    order.sort(key=lambda name: (name != "all on", name.startswith("only"),
                                 name == "all off", name))
    result = {"trials": list(trials), "configs": order, "table": table,
              "overrides": overrides or {}}
    WriteJsonAtomic(out / "ablation.json", result)
    WriteTextAtomic(out / "ablation.md", FormatAblation(result))
    return result


def FormatAblation(result: dict) -> str:
    """The ablation as a Markdown table: success, progress and max |roll|
    per trial and reflex configuration."""
    trials = result["trials"]
    lines = ["| reflexes | " + " | ".join(trials) + " |",
             "| --- |" + " --- |" * len(trials)]
    for name in result["configs"]:
        row = result["table"].get(name, {})
        cells = []
        for trial in trials:
            r = row.get(trial)
            if r is None:
                cells.append("-")
                continue
            if r["status"] != "ok":
                cells.append(f"error ({r['status']})")
                continue
            mark = "✓" if r["success"] else ("fell" if r["fell"] else "✗")
            progress = r["progress_ratio"]
            roll = r["max_abs_roll_deg"]
            cells.append(f"{mark} {progress:.2f}, {roll:.0f}°"
                         if progress is not None and roll is not None
                         else mark)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Cells: ✓ success / ✗ criteria not met / fell; then the "
                 "forward progress as a fraction of speed × time and the "
                 "max |roll|.")
    return "\n".join(lines) + "\n"
