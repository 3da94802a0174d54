"""What a run measured and whether it succeeded: the metrics computed
from its logs and the success criteria of its scenario."""

import dataclasses
import math
import typing

import numpy as np

from cpg_drake.config_fields import Field, ValidateFields
from cpg_drake.control.commands import GaitIndex
from cpg_drake.cpg.gaits import GetGait
from cpg_drake.robot.terrain import BesideTerrain, TerrainFootprint
from cpg_drake.simulation.energy import CostOfTransport


@dataclasses.dataclass
class CriteriaConfig:
    """What counts as success, beyond finishing without a fall.

    Progress is the distance walked over the distance the commanded speed
    profile asks for in the time simulated (the start-up ramp and the speed
    commands included, ``CommandedDistance``). A criterion the time
    simulated cannot judge (e.g. a recovery window past the end of the run)
    is reported as not judged and does not fail the run. By default a run
    must cover half the commanded distance: one that stands, steps in place
    or goes backwards has not walked, whatever else it did.
    """

    min_progress_ratio: float = Field(0.5, "least distance walked over "
                                      "the commanded distance (0: not "
                                      "checked)", unit="", ge=0, le=2)
    stay_on_terrain: bool = Field(
        True, "on a slope or rock bars, the body must not leave the "
        "terrain's strip to its side (a run that walks around the slope or "
        "the bars has not crossed them)")
    max_lateral_drift_per_10m: typing.Optional[float] = Field(
        None, "largest lateral drift per 10 m walked (null: not checked)",
        unit="m", gt=0)
    check_push_recovery: bool = Field(True, "judge the roll recovery after "
                                      "each push")
    push_recovery_roll_deg: float = Field(5.0, "|roll| the body must be "
                                          "back under after a push", gt=0)
    push_recovery_time_s: float = Field(3.0, "time allowed for that after "
                                        "the push ends", gt=0)
    check_gait_changes: bool = Field(True, "judge each run-time gait "
                                     "change: continuous joint commands "
                                     "and the speed recovered")
    gait_change_window_s: float = Field(1.5, "how long after a gait "
                                        "command its joint-command steps "
                                        "are judged", gt=0)
    gait_change_step_ratio: float = Field(
        2.0, "largest |Δq - q̇Δt| in that window over the steady gaits' "
        "largest (the second before the command and the last second "
        "before the next change or the end)", unit="", gt=0)
    gait_change_speed_band: float = Field(
        0.25, "share of the commanded speed the 1 s mean forward speed "
        "must be back within", unit="", gt=0)
    gait_change_recovery_s: float = Field(
        2.0, "time allowed after a gait command for that speed to be back "
        "in the band and stay there until the next change or the end",
        gt=0)

    def Validate(self, prefix: str = "criteria") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


def BaseMetrics(scenario, name: str) -> dict:
    """The metrics every run reports, before it has run."""
    return {
        "scenario": name,
        "description": scenario.description,
        "terrain_seed": scenario.terrain.seed,
        "gait": scenario.cpg.gait,
        "commanded_speed_mps": scenario.speed_mps,
        "duration_s": scenario.duration_s,
        "success": False,
        "fell": False,
        "failure_reason": None,
        "sim_time_s": 0.0,
        "wall_time_s": 0.0,
        "realtime_factor": 0.0,
        "distance_m": 0.0,
        "mean_speed_mps": 0.0,
        "lateral_drift_m": 0.0,
        "max_abs_roll_deg": None,
        "max_abs_pitch_deg": None,
    }


def CommandedSpeed(scenario, t):
    """The body speed (m/s) the scenario commands at times t: 0 at start,
    the start-up ramp to ``speed_mps`` over ``cpg.startup_s``, then each
    speed command blended in over ``cpg.transition_s`` (the smoothstep
    3u² - 2u³ of the CPG's coefficient blends)."""
    t = np.asarray(t, dtype=float)

    def Step(t0, duration):
        if duration <= 0:
            return (t >= t0).astype(float)
        u = np.clip((t - t0) / duration, 0.0, 1.0)
        return u * u * (3.0 - 2.0 * u)

    speed = scenario.speed_mps * Step(0.0, scenario.cpg.startup_s)
    current = scenario.speed_mps
    for c in sorted(scenario.commands, key=lambda c: c.time_s):
        if c.speed_mps is None:
            continue
        speed = speed + (c.speed_mps - current) * Step(
            c.time_s, scenario.cpg.transition_s)
        current = c.speed_mps
    return speed


def CommandedDistance(scenario, t_end: float, dt: float = 0.005) -> float:
    """∫ CommandedSpeed over [0, t_end] (m)."""
    if t_end <= 0:
        return 0.0
    t = np.linspace(0.0, t_end, max(2, int(round(t_end / dt)) + 1))
    v = CommandedSpeed(scenario, t)
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))


def ComputeMetrics(scenario, logs, push_intervals=()):
    """Walking metrics from the logs (see docs/metrics.md for their
    definitions)."""
    t = logs["t"]
    m = {}
    if t.size < 2:
        return m
    pose = logs["body_pose_rpy"]
    x, y, z = pose[0], pose[1], pose[2]
    rpy = pose[3:6]
    distance = float(x[-1] - x[0])
    sim_time = float(t[-1] - t[0])
    steady_from = min(scenario.cpg.startup_s + 1.0, t[-1])
    k = int(np.searchsorted(t, steady_from))
    steady = (float((x[-1] - x[k]) / (t[-1] - t[k]))
              if t[-1] - t[k] > 1.0 else None)
    drift = float(abs(y[-1] - y[0]))
    commanded = CommandedDistance(scenario, float(t[-1]))
    m.update({
        "distance_m": distance,
        "commanded_distance_m": commanded,
        "mean_speed_mps": distance / sim_time if sim_time > 0 else 0.0,
        "steady_speed_mps": steady,
        "lateral_drift_m": drift,
        "lateral_drift_per_10m": (10.0 * drift / distance
                                  if distance > 0.5 else None),
        "progress_ratio": (distance / commanded if commanded > 0.05
                           else None),
        "max_abs_roll_deg": float(np.degrees(np.max(np.abs(rpy[0])))),
        "max_abs_pitch_deg": float(np.degrees(np.max(np.abs(rpy[1])))),
        "final_yaw_deg": float(np.degrees(rpy[2, -1])),
        "mean_body_height_m": float(np.mean(z)),
    })
    if scenario.terrain.kind != "flat":
        beside = BesideTerrain(scenario.terrain, x, y)
        m["beside_terrain_at_s"] = (float(t[np.argmax(beside)])
                                    if np.any(beside) else None)
    m.update(GaitMetrics(scenario, logs, k))
    if scenario.commands:
        m["gait_changes"] = GaitChangeMetrics(scenario, logs)
    recoveries = []
    limit = math.radians(scenario.criteria.push_recovery_roll_deg)
    for start, end in push_intervals:
        after = t >= end
        if not np.any(after):
            recoveries.append(None)
            continue
        over = np.flatnonzero(after & (np.abs(rpy[0]) >= limit))
        recoveries.append(0.0 if over.size == 0 else
                          float(t[over[-1]] + (t[1] - t[0]) - end))
    if push_intervals:
        m["push_intervals_s"] = [list(p) for p in push_intervals]
        m["push_impulses_Ns"] = [p.force_N * p.duration_s
                                 for p in scenario.pushes]
        m["roll_recovery_time_s"] = recoveries
        # Whether |roll| was still over the limit at the last sample.
        m["roll_over_limit_at_end"] = bool(abs(rpy[0, -1]) >= limit)
        m["max_abs_roll_during_push_deg"] = float(np.degrees(np.max(
            np.abs(rpy[0][t >= push_intervals[0][0]])))) if t[-1] >= \
            push_intervals[0][0] else None
    return m


def GaitChanges(scenario):
    """(time (s), old gait, new gait) of each command that changes the
    gait, in time order."""
    changes, gait = [], GetGait(scenario.cpg.gait).name
    for c in sorted(scenario.commands, key=lambda c: c.time_s):
        if c.gait is not None and GetGait(c.gait).name != gait:
            changes.append((float(c.time_s), gait, GetGait(c.gait).name))
            gait = GetGait(c.gait).name
    return changes


def UnexplainedCommandSteps(logs):
    """(t (n-1,), the largest |Δq - q̇Δt| over the 16 joint commands
    between consecutive log samples, q̇Δt by the trapezoid): what the
    commanded velocity does not explain. A jump in the commands shows up
    here."""
    t = logs["t"]
    q, v = logs["joint_command"][:16], logs["joint_command"][16:]
    predicted = 0.5 * (v[:, 1:] + v[:, :-1]) * np.diff(t)
    return t[1:], np.max(np.abs(np.diff(q, axis=1) - predicted), axis=0)


def SpeedRecovery(scenario, logs, t_command: float, t_end: float,
                  band: float):
    """When the 1 s mean forward speed (window ending at each sample) was
    back within ``band`` × the commanded speed (at least 0.05 m/s) after
    ``t_command`` for good, up to ``t_end``: s after the command (0: it
    never left the band), or None (still out at ``t_end``, or no window
    ends in [t_command, t_end))."""
    t, x = logs["t"], logs["body_pose_rpy"][0]
    if t.size < 3:
        return None
    window = max(1, int(round(1.0 / float(np.median(np.diff(t))))))
    if t.size <= window:
        return None
    v_mean = (x[window:] - x[:-window]) / (t[window:] - t[:-window])
    t_mid = t[window:]
    commanded = CommandedSpeed(scenario, t_mid)
    ok = np.abs(v_mean - commanded) <= np.maximum(band * np.abs(commanded),
                                                  0.05)
    judged = np.flatnonzero((t_mid >= t_command) & (t_mid < t_end))
    if judged.size == 0:
        return None
    bad = judged[~ok[judged]]
    if bad.size == 0:
        return 0.0
    if bad[-1] == judged[-1]:
        return None
    return float(t_mid[bad[-1] + 1] - t_command)


def GaitChangeStepLimit(criteria, steady_step: float) -> float:
    """The largest joint-command step a gait change may make: ``criteria.
    gait_change_step_ratio`` times the steady gaits' largest, and at least
    1 mrad."""
    return max(criteria.gait_change_step_ratio * steady_step, 1e-3)


def GaitChangeMetrics(scenario, logs) -> list:
    """One entry per gait change (``GaitChanges``): the largest unexplained
    joint-command step in the ``criteria.gait_change_window_s`` after the
    command and the steady gaits' largest (the second before it and the
    last second before the next change or the end, past that window), the
    speed recovery (``SpeedRecovery``), and when the commander took the
    new gait in (its logged k vector; later than the command with
    ``cpg.gait_switch: phase``)."""
    c = scenario.criteria
    t = logs["t"]
    changes = GaitChanges(scenario)
    have_commands = "joint_command" in logs and t.size > 2
    if have_commands:
        tt, unexplained = UnexplainedCommandSteps(logs)
    out = []
    for n, (t_c, old, new) in enumerate(changes):
        t_next = changes[n + 1][0] if n + 1 < len(changes) else np.inf
        t_end = min(t_next, float(t[-1]))
        entry = {"time_s": t_c, "from": old, "to": new,
                 "command_step": None, "steady_step": None,
                 "speed_recovery_s": SpeedRecovery(
                     scenario, logs, t_c, t_end, c.gait_change_speed_band),
                 "taken_in_after_s": None}
        if have_commands:
            after = unexplained[(tt > t_c) &
                                (tt <= t_c + c.gait_change_window_s)]
            before = unexplained[(tt > t_c - 1.0) & (tt <= t_c)]
            late = unexplained[(tt > t_end - 1.0) & (tt <= t_end) &
                               (tt > t_c + c.gait_change_window_s)]
            entry["steady_step"] = max(
                [float(w.max()) for w in (before, late) if w.size],
                default=0.0)
            entry["command_step"] = (float(after.max()) if after.size
                                     else None)
        if "k_vector" in logs:
            gait = logs["k_vector"][0]
            taken = np.flatnonzero((t >= t_c - 1e-9) & (t < t_next) &
                                   (np.round(gait) == GaitIndex(new)))
            if taken.size:
                entry["taken_in_after_s"] = float(t[taken[0]] - t_c)
        out.append(entry)
    return out


def GaitMetrics(scenario, logs, start: int = 0) -> dict:
    """Contact and energy metrics over the samples from ``start`` on (the
    run after the start-up ramp and one more second, or the whole run if
    it is shorter): the flight fraction (no foot bearing more than
    ``reflexes.load_threshold_N``), the peak vertical foot force and the
    force above the sliders' capacity (the share of loaded foot samples
    over it and its impulse), and the actuators' work and cost of transport over the distance walked in that
    window (``cpg_drake.simulation.energy``)."""
    t = logs["t"]
    start = int(min(start, max(t.size - 2, 0)))
    m = {}
    forces = logs.get("foot_forces")
    if forces is not None and forces.shape[1] == t.size:
        fz = forces[2::3, start:]
        loaded = fz > scenario.reflexes.load_threshold_N
        m["flight_fraction"] = float(np.mean(~np.any(loaded, axis=0)))
        m["peak_foot_force_N"] = float(np.max(fz))
        # Above the slider's capacity a foot is on its stop: the force the
        # legs' compliance is there to keep it under.
        over = np.clip(fz - scenario.robot.slider_capacity_N, 0.0, None)
        m["foot_overload_fraction"] = float(
            np.sum(over > 0) / max(np.sum(loaded), 1))
        m["foot_overload_impulse_Ns"] = float(
            np.sum(over) * scenario.output.log_period_s)
        m["mean_feet_loaded"] = float(np.mean(np.sum(loaded, axis=0)))
    work = logs.get("actuator_work")
    mass = float(logs.get("robot_mass_kg", 0.0))
    if work is not None and work.shape[1] == t.size and mass > 0:
        x = logs["body_pose_rpy"][0]
        distance = float(x[-1] - x[start])
        duration = float(t[-1] - t[start])
        done = work[:, -1] - work[:, start]
        m.update({
            "energy_window_s": duration,
            "energy_distance_m": distance,
            "work_net_J": float(done[0]),
            "work_positive_J": float(done[1]),
            "mean_net_power_W": float(done[0] / duration) if duration > 0
            else None,
            "mean_positive_power_W": float(done[1] / duration)
            if duration > 0 else None,
            "cot_mechanical": CostOfTransport(done[0], mass, distance),
            "cot_positive_work": CostOfTransport(done[1], mass, distance),
        })
    return m


def Criteria(scenario, metrics: dict, completed: bool):
    """The success checks: name -> True (met), False (missed) or None (not
    judged: the run was too short to say), and name -> a message saying
    what was measured against which limit."""
    c = scenario.criteria
    checks, notes = {}, {}
    checks["completed_without_fall"] = bool(completed and
                                            not metrics["fell"])
    notes["completed_without_fall"] = (
        "completed" if checks["completed_without_fall"] else
        metrics.get("failure_reason") or "did not complete")
    if c.min_progress_ratio > 0:
        ratio = metrics.get("progress_ratio")
        commanded = metrics.get("commanded_distance_m")
        if ratio is None:
            checks["progress"] = None
            notes["progress"] = "not judged: no commanded distance yet"
        else:
            checks["progress"] = bool(ratio >= c.min_progress_ratio)
            notes["progress"] = (
                f"progress {ratio:.2f} {'>=' if checks['progress'] else '<'}"
                f" {c.min_progress_ratio:.2f} ({metrics['distance_m']:.2f} m"
                f" of the {commanded:.2f} m commanded)")
    if c.max_lateral_drift_per_10m is not None:
        drift = metrics.get("lateral_drift_per_10m")
        if drift is None:
            checks["lateral_drift"] = None
            notes["lateral_drift"] = ("not judged: walked less than "
                                      "0.5 m")
        else:
            checks["lateral_drift"] = bool(
                drift <= c.max_lateral_drift_per_10m)
            notes["lateral_drift"] = (
                f"lateral drift {drift:.2f} "
                f"{'<=' if checks['lateral_drift'] else '>'} "
                f"{c.max_lateral_drift_per_10m:g} m per 10 m")
    if c.stay_on_terrain and scenario.terrain.kind != "flat":
        at = metrics.get("beside_terrain_at_s")
        checks["on_terrain"] = at is None
        footprint = TerrainFootprint(scenario.terrain)
        notes["on_terrain"] = (
            f"stayed on the {scenario.terrain.kind} strip" if at is None
            else f"left the {scenario.terrain.kind} strip to its side at "
            f"t = {at:.2f} s (|y| > {footprint[2]:g} m)")
    recoveries = (metrics.get("roll_recovery_time_s", [])
                  if c.check_push_recovery else [])
    sim_time = metrics["sim_time_s"]
    for n, rec in enumerate(recoveries):
        name = f"push_{n}_roll_recovered"
        start, end = metrics["push_intervals_s"][n]
        window = end + c.push_recovery_time_s
        if start >= sim_time:
            continue  # the run ended before this push: nothing to judge
        if rec is not None and rec > c.push_recovery_time_s:
            checks[name] = False
            notes[name] = (f"|roll| back under "
                           f"{c.push_recovery_roll_deg:g} deg after "
                           f"{rec:.2f} s > {c.push_recovery_time_s:g} s")
        elif rec is None or (sim_time < window and
                             metrics.get("roll_over_limit_at_end")):
            # Still rolling (or the push not over) when the run ended,
            # with time left in the window: cannot say.
            checks[name] = None
            notes[name] = (f"not judged: the run ended {window - sim_time:.2f}"
                           f" s before the {c.push_recovery_time_s:g} s "
                           f"recovery window did")
        else:
            checks[name] = True
            notes[name] = (f"|roll| back under "
                           f"{c.push_recovery_roll_deg:g} deg {rec:.2f} s "
                           f"after the push"
                           + ("" if sim_time >= window else
                              f" (judged on the {sim_time - end:.2f} s "
                              f"simulated after it)"))
    if c.check_gait_changes and not metrics["fell"]:
        _GaitChangeChecks(c, metrics, checks, notes)
    return checks, notes


def _GaitChangeChecks(c, metrics, checks, notes):
    sim_time = metrics["sim_time_s"]
    for n, g in enumerate(metrics.get("gait_changes", [])):
        what = (f"gait change {n} ({g['from']} to {g['to']} at "
                f"{g['time_s']:g} s)")
        if g["time_s"] >= sim_time:
            continue  # the run ended before it
        name = f"gait_change_{n}_continuous"
        step, steady = g["command_step"], g["steady_step"]
        if step is None:
            checks[name] = None
            notes[name] = f"{what}: not judged: no joint commands logged"
        else:
            limit = GaitChangeStepLimit(c, steady)
            checks[name] = bool(step < limit)
            notes[name] = (f"{what}: largest joint-command step {step:.4f} "
                           f"rad {'<' if checks[name] else '>='} {limit:.4f}"
                           f" ({c.gait_change_step_ratio:g} x the steady "
                           f"{steady:.4f})")
        name = f"gait_change_{n}_speed_recovered"
        rec = g["speed_recovery_s"]
        band = f"{c.gait_change_speed_band:.0%} of the command"
        if rec is not None and rec <= c.gait_change_recovery_s:
            checks[name] = True
            notes[name] = (f"{what}: 1 s mean speed back within {band} "
                           f"{rec:.2f} s after it")
        elif rec is None and sim_time < g["time_s"] + \
                c.gait_change_recovery_s:
            checks[name] = None
            notes[name] = (f"{what}: not judged: the run ended "
                           f"{sim_time - g['time_s']:.2f} s after it")
        else:
            checks[name] = False
            notes[name] = (f"{what}: 1 s mean speed " +
                           (f"back within {band} only {rec:.2f} s after it"
                            if rec is not None else
                            f"not back within {band} for good") +
                           f" (allowed {c.gait_change_recovery_s:g} s)")
