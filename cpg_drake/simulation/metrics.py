"""What a run measured and whether it succeeded: the metrics computed
from its logs and the success criteria of its scenario."""

import dataclasses
import math
import typing

import numpy as np

from cpg_drake.validation import Join, RequireNumber


@dataclasses.dataclass
class CriteriaConfig:
    """What counts as success, beyond finishing without a fall.

    Attributes:
        min_progress_ratio: Forward progress at least this fraction of
            speed_mps × duration_s (issue 4's trials use 0.8).
        max_lateral_drift_per_10m: Lateral drift limit, m per 10 m walked
            (None: not checked).
        check_push_recovery: Judge the roll recovery after each push.
        push_recovery_roll_deg, push_recovery_time_s: After each push ends,
            |roll| must be back under the limit within the time and stay
            there.
    """

    min_progress_ratio: float = 0.0
    max_lateral_drift_per_10m: typing.Optional[float] = None
    check_push_recovery: bool = True
    push_recovery_roll_deg: float = 5.0
    push_recovery_time_s: float = 3.0

    def Validate(self, prefix: str = "criteria") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        RequireNumber(self.min_progress_ratio,
                      Join(prefix, "min_progress_ratio"), ge=0, le=2)
        if self.max_lateral_drift_per_10m is not None:
            RequireNumber(self.max_lateral_drift_per_10m,
                          Join(prefix, "max_lateral_drift_per_10m"), gt=0)
        for name in ("push_recovery_roll_deg", "push_recovery_time_s"):
            RequireNumber(getattr(self, name), Join(prefix, name), gt=0)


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


def ComputeMetrics(scenario, logs, push_intervals=()):
    """Walking metrics from the logs (see the README for definitions)."""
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
    expected = scenario.speed_mps * scenario.duration_s
    m.update({
        "distance_m": distance,
        "mean_speed_mps": distance / sim_time if sim_time > 0 else 0.0,
        "steady_speed_mps": steady,
        "lateral_drift_m": drift,
        "lateral_drift_per_10m": (10.0 * drift / distance
                                  if distance > 0.5 else None),
        "progress_ratio": distance / expected if expected > 0 else None,
        "max_abs_roll_deg": float(np.degrees(np.max(np.abs(rpy[0])))),
        "max_abs_pitch_deg": float(np.degrees(np.max(np.abs(rpy[1])))),
        "final_yaw_deg": float(np.degrees(rpy[2, -1])),
        "mean_body_height_m": float(np.mean(z)),
    })
    recoveries = []
    for start, end in push_intervals:
        limit = math.radians(scenario.criteria.push_recovery_roll_deg)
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
        m["max_abs_roll_during_push_deg"] = float(np.degrees(np.max(
            np.abs(rpy[0][t >= push_intervals[0][0]])))) if t[-1] >= \
            push_intervals[0][0] else None
    return m


def Criteria(scenario, metrics: dict, completed: bool) -> dict:
    """The success checks and whether each passed."""
    c = scenario.criteria
    checks = {"completed_without_fall": completed and not metrics["fell"]}
    if c.min_progress_ratio > 0:
        ratio = metrics.get("progress_ratio")
        checks["progress"] = ratio is not None and \
            ratio >= c.min_progress_ratio
    if c.max_lateral_drift_per_10m is not None:
        drift = metrics.get("lateral_drift_per_10m")
        checks["lateral_drift"] = drift is not None and \
            drift <= c.max_lateral_drift_per_10m
    recoveries = (metrics.get("roll_recovery_time_s", [])
                  if c.check_push_recovery else [])
    for n, rec in enumerate(recoveries):
        start, end = metrics["push_intervals_s"][n]
        if start >= metrics["sim_time_s"]:
            continue  # the run ended before this push: nothing to judge
        settled = metrics["sim_time_s"] >= end + c.push_recovery_time_s
        checks[f"push_{n}_roll_recovered"] = bool(
            rec is not None and settled and rec <= c.push_recovery_time_s)
    return checks
