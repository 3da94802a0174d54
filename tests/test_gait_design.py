"""The per-gait design of issue 14 without simulating: the dynamic gaits'
planned body motion, the k-library's gait data, the gait's designed
controller as a scenario's defaults, and the energy metrics."""

import numpy as np
import pytest

from cpg_drake.cpg.gaits import GetGait
from cpg_drake.robot.klibrary import GAIT_MOTIONS, BuildKLibrary, KLibrary
from cpg_drake.robot.leg_motion import (GRAVITY, BodyMotionSeries,
                                        LegLoadShape, LegMotionDesign,
                                        SeriesValues)
from cpg_drake.simulation.energy import ActuatorWork, CostOfTransport
from cpg_drake.simulation.metrics import GaitMetrics
from cpg_drake.simulation.scenarios import LoadScenario


def test_leg_load_averages_the_standing_share_and_is_zero_in_swing():
    u = (np.arange(4000) + 0.5) / 4000
    for beta in (0.4, 0.6):
        f = LegLoadShape(u, beta)
        assert np.mean(f) == pytest.approx(1.0, rel=1e-3)
        assert np.all(f[u >= beta] == 0) and np.all(f[u < beta] > 0)


def test_held_design_plans_no_body_motion():
    Z = BodyMotionSeries(0.5, 0.5, 0.6, GetGait("trot").phase_offsets,
                         LegMotionDesign())
    assert not np.any(Z)


def test_pronk_flight_is_ballistic_in_the_plan():
    motion = GAIT_MOTIONS["pronk"]
    design = LegMotionDesign(body_dynamics=True)
    Z = BodyMotionSeries(0.5, motion.period, motion.duty_factor,
                         GetGait("pronk").phase_offsets, design)
    tau = np.linspace(0, 1, 801)[:-1]
    z = SeriesValues(Z[0], tau)
    dt = motion.period / tau.size
    zdd = (np.roll(z, -1) - 2 * z + np.roll(z, 1)) / dt ** 2
    # All four feet are off the ground between β and 1 (the pronk's legs
    # are in phase): the body falls at g there.
    flight = (tau > motion.duty_factor + 0.05) & (tau < 0.95)
    assert np.median(zdd[flight]) == pytest.approx(-GRAVITY, rel=0.05)
    # It rises while the legs push (the height is periodic, zero-mean).
    assert abs(np.mean(z)) < 1e-6 and np.ptp(z) > 0.005


def test_klibrary_keeps_its_body_motion_and_gait_data(tmp_path):
    lib = BuildKLibrary("bound", speeds=[0.0, 0.5], step_heights=[0.08],
                        num_harmonics=3)
    assert lib.common_clock and lib.operating_speeds == (0.3, 0.8)
    assert np.any(lib.body_motion)
    lib.Save(tmp_path / "bound.npz")
    back = KLibrary.Load(tmp_path / "bound.npz")
    np.testing.assert_allclose(back.body_motion, lib.body_motion)
    assert back.gait_data == lib.gait_data
    a = lib.BodyMotion(0.5, 0.08, np.array([0.0, 0.3]))
    np.testing.assert_allclose(back.BodyMotion(0.5, 0.08,
                                               np.array([0.0, 0.3])), a)


def test_walk_and_trot_keep_the_default_controller():
    for gait in ("walk", "trot"):
        assert GAIT_MOTIONS[gait].controller is None
        assert not GAIT_MOTIONS[gait].design.body_dynamics
    trot = LoadScenario(scenario_text="{cpg: {gait: trot}}")
    assert trot.reflexes == LoadScenario().reflexes


@pytest.mark.parametrize("gait", ["pace", "bound", "jump", "pronk"])
def test_gait_controller_is_the_default_under_the_scenario(gait):
    s = LoadScenario(scenario_text=f"{{cpg: {{gait: {gait}}}}}")
    assert s.reflexes.posture.enabled and s.reflexes.contact_phase.enabled
    # The pronk, which does not rock by design, keeps the RPY module.
    rpy = gait == "pronk"
    assert s.reflexes.rpy.enabled == rpy
    # What the scenario sets wins over the gait's design ...
    s = LoadScenario(scenario_text=f"{{cpg: {{gait: {gait}}}, reflexes: "
                     f"{{rpy: {{enabled: {str(not rpy).lower()}}}, "
                     f"posture: {{enabled: false}}}}}}")
    assert s.reflexes.rpy.enabled == (not rpy)
    assert not s.reflexes.posture.enabled
    assert s.reflexes.contact_phase.enabled
    # ... and the switch turns the design off: the plain defaults (the
    # pace's design also raises its step to 0.10 m).
    plain = LoadScenario(scenario_text=f"{{cpg: {{gait: {gait}, "
                         f"gait_controller: false}}}}")
    assert plain.reflexes == LoadScenario().reflexes
    designed = LoadScenario(scenario_text=f"{{cpg: {{gait: {gait}}}}}")
    if gait == "pace":
        assert designed.cpg.step_height_m == pytest.approx(0.10)
        assert plain.cpg.step_height_m != pytest.approx(0.10)


def test_actuator_work_increment_and_cost_of_transport():
    dW = ActuatorWork.Increment([2.0, -3.0], [1.0, 1.0], 0.01)
    np.testing.assert_allclose(dW, [-0.01, 0.02, 0.05])
    assert CostOfTransport(150 * GRAVITY * 2.0, 150.0, 2.0) == \
        pytest.approx(1.0)
    assert CostOfTransport(100.0, 150.0, 0.2) is None


def test_gait_metrics_flight_peak_force_and_cot():
    s = LoadScenario()
    t = np.arange(0, 4.0, 0.01)
    n = t.size
    fz = np.zeros((4, n))
    fz[:, (t % 0.5) < 0.25] = 800.0       # all four feet, half the time
    forces = np.zeros((12, n))
    forces[2::3] = fz
    pose = np.zeros((6, n))
    pose[0] = 0.5 * t
    work = np.zeros((3, n))
    work[0] = 100.0 * t
    work[1] = 300.0 * t
    logs = {"t": t, "foot_forces": forces, "body_pose_rpy": pose,
            "actuator_work": work, "robot_mass_kg": np.array(150.0)}
    m = GaitMetrics(s, logs, start=100)
    assert m["flight_fraction"] == pytest.approx(0.5, abs=0.02)
    assert m["peak_foot_force_N"] == 800.0
    d = 0.5 * (t[-1] - t[100])
    assert m["cot_mechanical"] == pytest.approx(
        100.0 * (t[-1] - t[100]) / (150 * GRAVITY * d))
    assert m["cot_positive_work"] == pytest.approx(3 * m["cot_mechanical"])
    assert m["foot_overload_fraction"] == 0.0
    assert m["foot_overload_impulse_Ns"] == 0.0


def test_gait_metrics_overload_above_the_slider_capacity():
    s = LoadScenario()
    capacity = s.robot.slider_capacity_N
    assert capacity == pytest.approx(100.0 + 40000.0 * 0.05)
    t = np.arange(0, 2.0, 0.01)
    forces = np.zeros((12, t.size))
    forces[2] = 500.0                      # LF always loaded
    forces[2, [150, 160]] = capacity + 1000.0   # two samples on its stop
    logs = {"t": t, "foot_forces": forces,
            "body_pose_rpy": np.zeros((6, t.size))}
    m = GaitMetrics(s, logs, start=100)
    assert m["foot_overload_fraction"] == pytest.approx(2 / 100)
    assert m["foot_overload_impulse_Ns"] == pytest.approx(2 * 1000.0 * 0.01)
