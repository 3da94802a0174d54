"""``cpg-drake ablation``: which module saves which trial.

Two module sets (``--modules``):

* ``default``: the default controller's modules (collision, posture, foot
  placement, stumble correction, contact-driven phase, yaw strokes) left
  out one at a time: all on, each off in turn, all off (8 runs per trial).
* ``paper``: the paper's three reflexes (RPY, collision, body balance) in
  every combination, 2³ = 8 runs per trial, on the paper's controller
  (``models/presets/paper.yaml`` under the overrides).

Each configuration of each trial (slope, push, rock bars) is a one-run
sweep through the sweep machinery (a process pool, resumable
``results.jsonl``). The result is a table, as Markdown and JSON.
"""

import itertools
from pathlib import Path

from cpg_drake.io import WriteJsonAtomic, WriteTextAtomic

TRIALS = ("slope_12deg", "push_2000N", "rock_bars")
MODULE_SETS = {
    "default": ("collision", "posture", "foot_placement", "stumble",
                "contact_phase", "yaw_stroke"),
    "paper": ("rpy", "collision", "body_balance"),
}
_SHORT = {"rpy": "RPY", "collision": "collision",
          "body_balance": "body balance", "posture": "posture",
          "foot_placement": "foot placement", "stumble": "stumble",
          "contact_phase": "contact phase", "yaw_stroke": "yaw strokes"}


def ConfigName(enabled: dict) -> str:
    """"all on", "all off", "no RPY", "only collision", ..."""
    on = [m for m in enabled if enabled[m]]
    if len(on) == len(enabled):
        return "all on"
    if not on:
        return "all off"
    if len(on) == len(enabled) - 1:
        off = [m for m in enabled if not enabled[m]][0]
        return f"no {_SHORT[off]}"
    if len(on) == 1:
        return f"only {_SHORT[on[0]]}"
    return "only " + " + ".join(_SHORT[m] for m in on)


def Configurations(modules: str) -> list:
    """The switch settings of a module set, as {module: enabled} dicts,
    in table order."""
    names = MODULE_SETS[modules]
    if modules == "paper":
        configs = [dict(zip(names, bits))
                   for bits in itertools.product((True, False),
                                                 repeat=len(names))]
    else:
        configs = [dict.fromkeys(names, True)]
        configs += [{m: m != off for m in names} for off in names]
        configs.append(dict.fromkeys(names, False))
    configs.sort(key=lambda c: (not all(c.values()), not any(c.values()),
                                sum(c.values()) == 1))
    return configs


def AblationSweep(trial: str, enabled: dict, overrides: dict | None = None):
    """The one-run sweep of a trial with the modules switched as given."""
    from cpg_drake.studies.sweep.spec import ParseSweep
    tag = "".join("1" if on else "0" for on in enabled.values())
    return ParseSweep({
        "name": f"ablation_{trial}_{tag}",
        "description": f"{trial}: {ConfigName(enabled)}",
        "base_scenario": trial,
        "overrides": overrides or {},
        "mode": "grid",
        "fields": {f"reflexes.{m}.enabled": [on]
                   for m, on in enabled.items()},
    })


def RunAblation(out_dir, trials=TRIALS, workers=None, overrides=None,
                progress: bool = True, modules: str = "default") -> dict:
    """Runs the ablation; writes ``ablation.json`` and ``ablation.md``."""
    from cpg_drake.studies.sweep.runner import RunSweep
    if modules not in MODULE_SETS:
        raise ValueError(f"modules must be one of {list(MODULE_SETS)}, "
                         f"not {modules!r}")
    from cpg_drake.simulation.fields import MergeInto
    from cpg_drake.resources import LoadPreset
    merged = LoadPreset("paper") if modules == "paper" else {}
    MergeInto(merged, overrides or {})
    overrides = merged
    out = Path(out_dir)
    configs = Configurations(modules)
    table = {}
    for trial in trials:
        for enabled in configs:
            sweep = AblationSweep(trial, enabled, overrides)
            results = RunSweep(sweep, out / modules / trial / sweep.name,
                               workers=workers, progress=progress,
                               summarize=False)
            record = results[0]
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
    result = {"trials": list(trials), "modules": modules,
              "configs": [ConfigName(c) for c in configs], "table": table,
              "overrides": overrides}
    WriteJsonAtomic(out / f"ablation_{modules}.json", result)
    WriteTextAtomic(out / f"ablation_{modules}.md", FormatAblation(result))
    return result


def FormatAblation(result: dict) -> str:
    """The ablation as a Markdown table: success, progress and max |roll|
    per trial and reflex configuration."""
    trials = result["trials"]
    lines = ["| modules | " + " | ".join(trials) + " |",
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
