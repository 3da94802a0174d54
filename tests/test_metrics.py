"""Metrics and success criteria on synthetic logs (no simulation): progress
against the commanded speed profile, push recovery judged on the time
there is, messages that say which limit was missed by how much."""

import math

import numpy as np
import pytest

from cpg_drake.simulation.metrics import (CommandedDistance, CommandedSpeed,
                                          ComputeMetrics, Criteria)
from cpg_drake.simulation.scenarios import LoadScenario


def _Logs(t, x, roll=None):
    pose = np.zeros((6, t.size))
    pose[0] = x
    pose[2] = 0.6
    if roll is not None:
        pose[3] = roll
    return {"t": t, "body_pose_rpy": pose}


def _Judge(scenario, logs, pushes=()):
    m = {"fell": False, "sim_time_s": float(logs["t"][-1])}
    m.update(ComputeMetrics(scenario, logs, pushes))
    return m, *Criteria(scenario, m, True)


def test_commanded_speed_ramps_and_follows_the_commands():
    s = LoadScenario(None, "speed_change")      # 0.5, then 1.0 from 8 s
    t = np.array([0.0, 0.75, 1.5, 5.0, 8.0, 8.5, 9.0, 12.0])
    v = CommandedSpeed(s, t)
    np.testing.assert_allclose(v, [0, 0.25, 0.5, 0.5, 0.5, 0.75, 1.0, 1.0])
    # The smoothstep ramps give half their length at the lower speed.
    expected = 0.5 * (8.0 - 0.75) + 1.0 * (16.0 - 8.0) - 0.5 * 0.5
    assert CommandedDistance(s, 16.0) == pytest.approx(expected, rel=1e-4)


def test_progress_counts_the_start_up_ramp_for_the_robot():
    s = LoadScenario(None, "flat_trot", "{duration_s: 6.0}")
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    # Walking at exactly the commanded speed, ramp included.
    x = np.concatenate([[0.0], np.cumsum(CommandedSpeed(s, t[1:]) * 0.01)])
    m, checks, notes = _Judge(s, _Logs(t, x))
    assert m["progress_ratio"] == pytest.approx(1.0, abs=0.01)
    assert checks["progress"] is True
    assert notes["progress"].startswith("progress 1.00 >= 0.85")


def test_a_missed_limit_says_by_how_much():
    s = LoadScenario(None, "flat_trot", "{duration_s: 6.0}")
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    m, checks, notes = _Judge(s, _Logs(t, 0.5 * t))
    assert checks["progress"] is False
    assert notes["progress"] == (f"progress {m['progress_ratio']:.2f} < 0.85 "
                                 f"(3.00 m of the "
                                 f"{m['commanded_distance_m']:.2f} m "
                                 f"commanded)")


def _Push(t, recovery_s):
    """A roll of 10 deg from the push (4.0-4.1 s) until recovery_s after."""
    roll = np.where((t >= 4.0) & (t < 4.1 + recovery_s), math.radians(10.0),
                    0.0)
    return roll


def test_a_push_recovery_is_judged_on_the_time_there_is():
    s = LoadScenario(None, "push_2000N", "{duration_s: 6.0}")
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    x = np.concatenate([[0.0], np.cumsum(CommandedSpeed(s, t[1:]) * 0.01)])
    # Back under 5 deg 0.1 s after the push: recovered, though the 3 s
    # window ends after the run.
    m, checks, notes = _Judge(s, _Logs(t, x, _Push(t, 0.1)), [(4.0, 4.1)])
    assert checks["push_0_roll_recovered"] is True
    assert "judged on the 1.90 s simulated after it" in \
        notes["push_0_roll_recovered"]
    # Still rolling at the end, with time left in the window: not judged.
    m, checks, notes = _Judge(s, _Logs(t, x, _Push(t, 5.0)), [(4.0, 4.1)])
    assert checks["push_0_roll_recovered"] is None
    assert notes["push_0_roll_recovered"].startswith("not judged")
    # A long run where the roll took too long: failed, with the numbers.
    s = LoadScenario(None, "push_2000N")
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    x = np.concatenate([[0.0], np.cumsum(CommandedSpeed(s, t[1:]) * 0.01)])
    m, checks, notes = _Judge(s, _Logs(t, x, _Push(t, 3.5)), [(4.0, 4.1)])
    assert checks["push_0_roll_recovered"] is False
    assert notes["push_0_roll_recovered"] == \
        "|roll| back under 5 deg after 3.50 s > 3 s"


def test_drift_is_not_judged_before_the_robot_has_walked():
    s = LoadScenario(None, "flat_trot", "{duration_s: 0.4}")
    t = np.arange(0.0, 0.4 + 1e-9, 0.01)
    m, checks, notes = _Judge(s, _Logs(t, 0.01 * t))
    assert checks["lateral_drift"] is None
    assert checks["progress"] is None        # nothing commanded yet
