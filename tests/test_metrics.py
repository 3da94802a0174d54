"""Metrics and success criteria on synthetic logs (no simulation): progress
against the commanded speed profile, push recovery judged on the time
there is, messages that say which limit was missed by how much."""

import math

import numpy as np
import pytest

from cpg_drake.control.commands import GaitIndex
from cpg_drake.simulation.metrics import (CommandedDistance, CommandedSpeed,
                                          ComputeMetrics, Criteria,
                                          GaitChanges,
                                          UnexplainedCommandSteps)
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


def test_a_run_that_walks_around_the_slope_has_not_crossed_it():
    """The slope (4 m wide, from x = 2 m) is crossed over its strip; a body
    that walks beside it, level with the slope but |y| > 2 m, fails the
    on_terrain check, with the time it left the strip."""
    s = LoadScenario(None, "slope_12deg", "{duration_s: 62.0}")
    t = np.arange(0.0, 62.0 + 1e-9, 0.01)
    x = np.concatenate([[0.0], np.cumsum(CommandedSpeed(s, t[1:]) * 0.01)])
    logs = _Logs(t, x)
    m, checks, notes = _Judge(s, logs)
    assert checks["on_terrain"] is True
    assert m["beside_terrain_at_s"] is None
    # Sideways off the slope at 10 s, onward beside it.
    logs["body_pose_rpy"][1] = np.where(t >= 10.0, -2.3, 0.0)
    m, checks, notes = _Judge(s, logs)
    assert checks["on_terrain"] is False and checks["progress"] is True
    assert m["beside_terrain_at_s"] == pytest.approx(10.0)
    assert notes["on_terrain"] == ("left the slope strip to its side at "
                                   "t = 10.00 s (|y| > 2 m)")
    # Beside the start, before the slope begins, is not beside it.
    logs["body_pose_rpy"][1] = np.where(x < 1.9, 3.0, 0.0)
    assert _Judge(s, logs)[1]["on_terrain"] is True
    # The check can be switched off; flat ground has no strip.
    off = LoadScenario(None, "slope_12deg",
                       "{criteria: {stay_on_terrain: false}}")
    logs["body_pose_rpy"][1] = -2.3
    assert "on_terrain" not in _Judge(off, logs)[1]
    flat = LoadScenario(None, "flat_trot")
    assert "on_terrain" not in _Judge(flat, logs)[1]


# Gait changes: a trot at 0.5 m/s, a walk commanded at 4 s, 8 s simulated.
_CHANGE = "{speed_mps: 0.5, duration_s: 8.0, commands: [{time_s: 4.0, gait: walk}]}"


def _ChangeLogs(t, v, jump_at=None):
    """Logs of a run at forward speed v(t) (after the start-up ramp) whose
    16 joint commands are a sinusoid with its exact rate, plus a step of
    0.05 rad at ``jump_at``; a k vector that takes the walk in at 4 s."""
    s = LoadScenario(scenario_text=_CHANGE)
    speed = np.where(t < s.cpg.startup_s, CommandedSpeed(s, t), v)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) *
                                         np.diff(t))])
    logs = _Logs(t, x)
    q = np.tile(0.2 * np.sin(2 * np.pi * 2.0 * t), (16, 1))
    qd = np.tile(0.2 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t),
                 (16, 1))
    if jump_at is not None:
        q[:, t >= jump_at] += 0.05
    logs["joint_command"] = np.vstack([q, qd])
    logs["k_vector"] = np.zeros((4, t.size))
    logs["k_vector"][0] = np.where(t >= 4.0, GaitIndex("walk"),
                                   GaitIndex("trot"))
    return s, logs


def _CommandStepsOracle(t, q, qd):
    dq = np.diff(q, axis=1) - 0.5 * (qd[:, 1:] + qd[:, :-1]) * np.diff(t)
    return np.abs(dq).max(axis=0)


def test_unexplained_command_steps_find_a_jump_and_nothing_else():
    t = np.arange(0.0, 8.0 + 1e-9, 0.002)
    s, logs = _ChangeLogs(t, 0.5 + 0 * t, jump_at=4.5)
    tt, steps = UnexplainedCommandSteps(logs)
    q, qd = logs["joint_command"][:16], logs["joint_command"][16:]
    np.testing.assert_allclose(steps, _CommandStepsOracle(t, q, qd))
    assert steps[np.argmin(np.abs(tt - 4.5))] == pytest.approx(0.05, abs=1e-4)
    assert np.max(np.delete(steps, np.argmin(np.abs(tt - 4.5)))) < 1e-4


def test_a_gait_change_at_the_commanded_speed_is_judged_a_success():
    t = np.arange(0.0, 8.0 + 1e-9, 0.002)
    s, logs = _ChangeLogs(t, 0.5 + 0 * t)
    m, checks, notes = _Judge(s, logs)
    (change,) = m["gait_changes"]
    assert (change["from"], change["to"], change["time_s"]) == ("trot",
                                                                "walk", 4.0)
    assert change["speed_recovery_s"] == 0.0
    assert change["taken_in_after_s"] == pytest.approx(0.0, abs=1e-9)
    assert checks["gait_change_0_continuous"] is True
    assert checks["gait_change_0_speed_recovered"] is True


def test_a_jump_in_the_commands_after_a_gait_change_fails_it():
    t = np.arange(0.0, 8.0 + 1e-9, 0.002)
    s, logs = _ChangeLogs(t, 0.5 + 0 * t, jump_at=4.5)
    m, checks, notes = _Judge(s, logs)
    assert checks["gait_change_0_continuous"] is False
    assert "largest joint-command step 0.0500 rad >= 0.0010" in \
        notes["gait_change_0_continuous"]
    # Outside the 1.5 s window it is not the change's.
    s, logs = _ChangeLogs(t, 0.5 + 0 * t, jump_at=5.7)
    m, checks, notes = _Judge(s, logs)
    assert checks["gait_change_0_continuous"] is True


@pytest.mark.parametrize("slow_s, recovered", [(1.0, True), (1.8, False)])
def test_the_speed_must_be_back_in_its_band_within_two_seconds(slow_s,
                                                               recovered):
    """The robot stops for ``slow_s`` after the change, then walks at the
    command again: the 1 s mean (window ending at each sample) is back
    within 25% (0.125 m/s) once the stop's share of the window is under
    25%, i.e. 0.75 s after the stop ends."""
    t = np.arange(0.0, 8.0 + 1e-9, 0.002)
    v = np.where((t >= 4.0) & (t < 4.0 + slow_s), 0.0, 0.5)
    s, logs = _ChangeLogs(t, v)
    m, checks, notes = _Judge(s, logs)
    rec = m["gait_changes"][0]["speed_recovery_s"]
    assert rec == pytest.approx(slow_s + 0.75, abs=0.005)
    assert checks["gait_change_0_speed_recovered"] is recovered
    if not recovered:
        assert "only 2.55 s after it (allowed 2 s)" in \
            notes["gait_change_0_speed_recovered"]


def test_a_speed_that_never_comes_back_fails_and_a_short_run_is_not_judged():
    t = np.arange(0.0, 8.0 + 1e-9, 0.002)
    s, logs = _ChangeLogs(t, np.where(t >= 4.0, 0.2, 0.5))
    m, checks, notes = _Judge(s, logs)
    assert m["gait_changes"][0]["speed_recovery_s"] is None
    assert checks["gait_change_0_speed_recovered"] is False
    assert "not back within 25% of the command for good" in \
        notes["gait_change_0_speed_recovered"]
    short = t <= 5.0
    s, logs = _ChangeLogs(t[short], np.where(t[short] >= 4.0, 0.2, 0.5))
    m, checks, notes = _Judge(s, logs)
    assert checks["gait_change_0_speed_recovered"] is None
    assert "not judged" in notes["gait_change_0_speed_recovered"]


def test_gait_changes_lists_only_commands_that_change_the_gait():
    s = LoadScenario(scenario_text="{commands: [{time_s: 1, speed_mps: 0.8}, "
                     "{time_s: 2, gait: trot}, {time_s: 3, gait: pace}, "
                     "{time_s: 5, gait: walk}]}")
    assert GaitChanges(s) == [(3.0, "trot", "pace"), (5.0, "pace", "walk")]
