"""The foot-offset modules (posture, foot placement, stumble correction)
and the system that turns offsets into the neurons' reflex input, with
fixed ports against the closed forms."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from cpg_drake.control.compliance import FootCompliance, ForceExcess
from cpg_drake.control.foot_offsets import FootOffsetReflex
from cpg_drake.control.foot_placement import FootPlacementReflex
from cpg_drake.control.posture import StancePostureController
from cpg_drake.control.reflex_config import (ComplianceConfig, FootPlacementConfig,
                                             PostureConfig, ReflexConfig,
                                             StumbleConfig)
from cpg_drake.control.state_analysis import (GroundPlane, RotationRpy,
                                              StateAnalysisObserver)
from cpg_drake.control.stumble import StumbleCorrection
from cpg_drake.robot.model import StandingPose

Q = StandingPose(0.64)


def _Analysis(**changes):
    """A StateAnalysis standing level at 0.64 m, all feet loaded."""
    observer = StateAnalysisObserver(ReflexConfig(), duty_factor=0.6)
    joint_state = np.concatenate([Q.reshape(-1), np.zeros(16)])
    pose = np.array([0, 0, 0.64, 0, 0, 0.0])
    forces = np.tile([0.0, 0.0, 370.0], 4)
    initial = observer.GetOutputPort("state_analysis").Eval(
        observer.CreateDefaultContext())
    a = observer.Analyze(0.0, joint_state, pose, np.zeros(6), np.zeros(3),
                         forces, np.array([0.1, 0.1, 0.1, 0.1]), initial)
    return dataclasses.replace(a, **changes)


def _Run(module, analysis, seconds=0.2, k_vector=None):
    context = module.CreateDefaultContext()
    module.GetInputPort("state_analysis").FixValue(
        context, AbstractValue.Make(analysis))
    if k_vector is not None:
        module.GetInputPort("k_vector").FixValue(context, k_vector)
    Simulator(module, context).AdvanceTo(seconds)
    out = module.GetOutputPort("foot_offsets").Eval(context)
    return out[:12].reshape(4, 3), out[12:].reshape(4, 3)


def test_the_ground_plane_through_the_contact_points():
    # Feet on a 10 deg incline rising along +x, heading along +x.
    slope = math.tan(math.radians(10.0))
    pts = np.array([[0.32, 0.2, 0.32 * slope], [0.32, -0.2, 0.32 * slope],
                    [-0.32, 0.2, -0.32 * slope],
                    [-0.32, -0.2, -0.32 * slope]])
    rp, h = GroundPlane(pts, np.ones(4, bool), 0.0, np.array([0.0, 0.0]),
                        np.zeros(2), 0.0)
    np.testing.assert_allclose(rp, [0.0, -math.radians(10.0)], atol=1e-12)
    assert h == pytest.approx(0.0)
    # Heading across the slope (yaw 90 deg): the ground rises to the right.
    rp, _ = GroundPlane(pts, np.ones(4, bool), math.pi / 2,
                        np.zeros(2), np.zeros(2), 0.0)
    np.testing.assert_allclose(rp, [-math.radians(10.0), 0.0], atol=1e-12)
    # Two known points: the previous estimate stays.
    rp, h = GroundPlane(pts, np.array([1, 1, 0, 0], bool), 0.0, np.zeros(2),
                        np.array([0.1, 0.2]), 0.3)
    np.testing.assert_allclose(rp, [0.1, 0.2])


def test_posture_moves_stance_feet_to_rotate_the_body_back():
    config = PostureConfig(enabled=True, rate_gain_s=0.0, height_gain=0.0,
                           max_rate_mps=100.0)
    roll = math.radians(3.0)              # body rolled left side up
    a = _Analysis(rpy=np.array([roll, 0.0, 0.0]), R_WB=RotationRpy(
        (roll, 0.0, 0.0)))
    d, _ = _Run(StancePostureController(config, 200.0), a)
    y = a.p_BH[:, 1]
    # Undo the roll: left feet (y > 0) up relative to the body, right down:
    # d_z = -δ_roll y with δ_roll = k (0 - roll).
    np.testing.assert_allclose(d[:, 2], config.attitude_gain * roll * y,
                               atol=1e-9)
    assert np.all(d[:, :2] == 0.0)


def test_posture_follows_the_ground_and_leaves_swinging_legs_alone():
    config = PostureConfig(enabled=True, rate_gain_s=0.0, height_gain=0.0,
                           max_rate_mps=100.0)
    pitch = -math.radians(8.0)            # climbing, body parallel to it
    a = _Analysis(rpy=np.array([0.0, pitch, 0.0]),
                  ground_rp=np.array([0.0, pitch]))
    d, _ = _Run(StancePostureController(config, 200.0), a)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    # Level with gravity instead (ground_following 0): the front legs
    # shorten (feet up relative to the body, d_z > 0) and the hind ones
    # lengthen, to pitch the nose back down.
    level = dataclasses.replace(config, ground_following=0.0)
    d, _ = _Run(StancePostureController(level, 200.0), a)
    assert d[0, 2] > 0 and d[1, 2] > 0 and d[2, 2] < 0 and d[3, 2] < 0
    # Swinging legs keep no offset; an unloaded stance foot is not
    # retracted.
    swing = dataclasses.replace(a, in_swing=np.array([True, False, False,
                                                      True]))
    d, _ = _Run(StancePostureController(level, 200.0), swing)
    assert d[0, 2] == 0.0 and d[3, 2] == 0.0 and d[1, 2] > 0
    light = dataclasses.replace(a, foot_load=np.array([0, 0, 0, 0.0]))
    d, _ = _Run(StancePostureController(level, 200.0), light)
    assert np.all(d[:, 2] <= 0.0)       # extends only


def test_foot_placement_steps_toward_the_capture_point_while_swinging():
    config = FootPlacementConfig(enabled=True, max_rate_mps=100.0,
                                 lateral_deadband_mps=0.0)
    # Moving left at 0.8 m/s: swinging feet step left by v sqrt(h/g).
    a = _Analysis(v_H=np.array([1.0, 0.8, 0.0]),
                  in_swing=np.array([True, False, False, True]),
                  phase=np.array([0.7, 0.1, 0.1, 0.7]))
    d, _ = _Run(FootPlacementReflex(config, 200.0), a,
                k_vector=np.array([1.0, 1.0, 1.0, 0.0]))
    expected = 0.8 * math.sqrt(config.com_height_m / 9.81)
    np.testing.assert_allclose(d[[0, 3], 1], expected, rtol=1e-9)
    np.testing.assert_allclose(d[[0, 3], 0], 0.0, atol=1e-12)   # on speed
    np.testing.assert_allclose(d[[1, 2]], 0.0)                  # planted
    # Capped at max_step_m.
    fast = dataclasses.replace(a, v_H=np.array([1.0, 5.0, 0.0]))
    d, _ = _Run(FootPlacementReflex(config, 200.0), fast,
                k_vector=np.array([1.0, 1.0, 1.0, 0.0]))
    np.testing.assert_allclose(d[0, 1], config.max_step_m)


def test_foot_placement_steps_each_foot_for_its_own_hips_velocity():
    # Moving left at 0.3 m/s and yawing left at 1 rad/s, every foot
    # swinging: with hip_velocity a hip at x moves sideways at 0.3 + x, so
    # the front feet step further left and the hind ones less (beyond the
    # deadband); without it every foot steps for the body's 0.3 m/s.
    config = FootPlacementConfig(enabled=True, max_rate_mps=100.0,
                                 lateral_deadband_mps=0.1)
    a = _Analysis(v_H=np.array([1.0, 0.3, 0.0]),
                  omega_B=np.array([0.0, 0.0, 1.0]),
                  in_swing=np.ones(4, bool), phase=np.full(4, 0.7))
    k = np.array([1.0, 1.0, 1.0, 0.0])
    scale = math.sqrt(config.com_height_m / 9.81)
    d, _ = _Run(FootPlacementReflex(config, 200.0), a, k_vector=k)
    np.testing.assert_allclose(d[:, 1], (0.3 - 0.1) * scale, rtol=1e-9)
    turned = dataclasses.replace(config, hip_velocity=True)
    d, _ = _Run(FootPlacementReflex(turned, 200.0), a, k_vector=k)
    v_hip = 0.3 + a.p_BH[:, 0]
    expected = np.sign(v_hip) * np.maximum(np.abs(v_hip) - 0.1, 0.0) * scale
    np.testing.assert_allclose(d[:, 1], expected, rtol=1e-9)
    assert d[0, 1] > d[2, 1]                 # front further than hind


def test_the_line_holding_step_puts_feet_on_the_side_the_body_drifted_to():
    config = FootPlacementConfig(enabled=True, max_rate_mps=100.0,
                                 line_gain=0.4, max_line_step_m=0.05,
                                 line_fade_speed_mps=0.4)
    swinging = dict(v_H=np.array([0.2, 0.0, 0.0]),
                    in_swing=np.array([True, False, False, True]),
                    phase=np.array([0.7, 0.1, 0.1, 0.7]))
    k = np.array([0.2, 0.2, 0.2, 0.0])
    # 0.1 m left of the line y = 0.3, striding at half the fade speed:
    # swinging feet step 0.4 × 0.5 × 0.1 m left.
    a = _Analysis(p_WB=np.array([1.0, 0.4, 0.64]), **swinging)
    d, _ = _Run(FootPlacementReflex(config, 200.0, y0=0.3), a, k_vector=k)
    np.testing.assert_allclose(d[[0, 3], 1], 0.4 * 0.5 * 0.1, rtol=1e-9)
    np.testing.assert_allclose(d[[1, 2]], 0.0)
    # At the fade speed the heading loop holds the line alone.
    d, _ = _Run(FootPlacementReflex(config, 200.0, y0=0.3), a,
                k_vector=np.array([0.4, 0.4, 0.4, 0.0]))
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    # Far right of it: capped.
    a = _Analysis(p_WB=np.array([1.0, -2.0, 0.64]), **swinging)
    d, _ = _Run(FootPlacementReflex(config, 200.0, y0=0.3), a, k_vector=k)
    np.testing.assert_allclose(d[[0, 3], 1], -0.05, rtol=1e-9)
    # Off by default.
    d, _ = _Run(FootPlacementReflex(FootPlacementConfig(), 200.0), a,
                k_vector=k)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)


def test_foot_placement_lands_feet_where_a_level_body_would_put_them():
    config = FootPlacementConfig(enabled=True, max_rate_mps=100.0,
                                 attitude_compensation=1.0,
                                 attitude_deadband_deg=0.0)
    # Rolled 20 deg right side down and pitched 5 deg over level ground:
    # the swinging feet, seen from a body level with the ground, are back
    # under their hips at the design height; the planted ones are left.
    rpy = np.radians([20.0, 5.0, 0.0])
    a = _Analysis(rpy=rpy, R_WB=RotationRpy(rpy),
                  in_swing=np.array([True, False, False, True]),
                  phase=np.array([0.7, 0.1, 0.1, 0.7]))
    d, _ = _Run(FootPlacementReflex(config, 200.0), a,
                k_vector=np.array([1.0, 0.0, 0.0, 0.0]))
    p0 = a.p_BH - np.array([0.0, 0.0, config.hip_height_m])
    level = (RotationRpy(rpy) @ (p0 + d).T).T
    np.testing.assert_allclose(level[[0, 3]], p0[[0, 3]], atol=1e-9)
    np.testing.assert_allclose(d[[1, 2]], 0.0)
    # In B, the right hind foot moves out and up (its side is down); the
    # left front foot moves toward the low side too.
    assert d[3, 1] < -0.1 and d[3, 2] > 0.05
    assert d[0, 1] < -0.1
    # Within the deadband, and with the compensation off, nothing moves.
    for off in (dataclasses.replace(config, attitude_deadband_deg=25.0),
                dataclasses.replace(config, attitude_compensation=0.0)):
        d, _ = _Run(FootPlacementReflex(off, 200.0), a,
                    k_vector=np.array([1.0, 0.0, 0.0, 0.0]))
        np.testing.assert_allclose(d, 0.0, atol=1e-12)


def _StumbleSimulator(config, analysis):
    """A StumbleCorrection with ``analysis`` fixed on its input: (module,
    context, the input port, a simulator)."""
    module = StumbleCorrection(config, 200.0)
    context = module.CreateDefaultContext()
    port = module.GetInputPort("state_analysis")
    port.FixValue(context, AbstractValue.Make(analysis))
    return module, context, port, Simulator(module, context)


def test_stumble_lifts_a_blocked_swinging_foot_for_the_rest_of_the_swing():
    config = StumbleConfig(enabled=True, max_rate_mps=100.0)
    # LF swinging, a bar's face pushing it back.
    f_B = np.zeros((4, 3))
    f_B[0] = [-300.0, 0.0, 50.0]
    a = _Analysis(f_B=f_B, in_swing=np.array([True, False, False, False]),
                  phase=np.array([0.9, 0.1, 0.1, 0.1]))
    module, context, port, simulator = _StumbleSimulator(config, a)
    simulator.AdvanceTo(0.05)
    d = module.GetOutputPort("foot_offsets").Eval(context)[:12].reshape(4, 3)
    np.testing.assert_allclose(d[0], [-config.pull_back_m, 0.0,
                                      config.lift_m])
    np.testing.assert_allclose(d[1:], 0.0)
    # The obstacle gone, still in the same swing: the foot stays up.
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=np.zeros((4, 3)))))
    simulator.AdvanceTo(0.1)
    d = module.GetOutputPort("foot_offsets").Eval(context)[:12].reshape(4, 3)
    assert d[0, 2] == pytest.approx(config.lift_m)
    # Landed (stance): released.
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=np.zeros((4, 3)), in_swing=np.zeros(4, bool))))
    simulator.AdvanceTo(0.5)
    d = module.GetOutputPort("foot_offsets").Eval(context)[:12].reshape(4, 3)
    assert abs(d[0, 2]) < 1e-3


def test_an_acceleration_limit_ramps_the_lift_and_the_release():
    """With max_accel_mps2 the rate of a blocked foot's offset changes by
    at most a dt per tick (the first tick: rate a dt toward the lift
    target), brakes onto the target, and ramps the release in stance."""
    a_max, dt = 200.0, 1.0 / 200.0
    config = StumbleConfig(enabled=True, max_accel_mps2=a_max)
    f_B = np.zeros((4, 3))
    f_B[0] = [-300.0, 0.0, 50.0]
    a = _Analysis(f_B=f_B, in_swing=np.array([True, False, False, False]),
                  phase=np.array([0.9, 0.1, 0.1, 0.1]))
    module, context, port, simulator = _StumbleSimulator(config, a)
    out = module.GetOutputPort("foot_offsets")
    target = np.array([-config.pull_back_m, 0.0, config.lift_m])
    rates = []
    for k in range(1, 41):
        # k ticks (the first at t = 0).
        simulator.AdvanceTo((k - 1) * dt + 1e-9)
        rates.append(out.Eval(context)[12:15].copy())
        if k == 1:
            d = out.Eval(context)[:3]
            np.testing.assert_allclose(
                d, target / np.linalg.norm(target) * a_max * dt * dt)
    rates = np.array(rates)
    np.testing.assert_array_less(
        np.linalg.norm(np.diff(rates, axis=0), axis=1), a_max * dt + 1e-9)
    assert np.max(np.linalg.norm(rates, axis=1)) <= config.max_rate_mps + 1e-9
    d = out.Eval(context)[:12].reshape(4, 3)
    np.testing.assert_allclose(d[0], target, atol=2e-3)
    np.testing.assert_allclose(d[1:], 0.0)
    # Landed: the release starts at a dt (the exponential asks d/τ, 1.5
    # m/s), back toward the pattern.
    assert np.linalg.norm(rates[-1]) < 1e-3
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=np.zeros((4, 3)), in_swing=np.zeros(4, bool))))
    simulator.AdvanceTo(40 * dt + 1e-9)
    rate = out.Eval(context)[12:15]
    np.testing.assert_allclose(
        rate, -target / np.linalg.norm(target) * a_max * dt, atol=2e-2)
    simulator.AdvanceTo(0.6)
    assert np.all(np.abs(out.Eval(context)[:12]) < 1e-3)
    # Without the limit the first tick moves at the full rate.
    module, context, port, simulator = _StumbleSimulator(
        StumbleConfig(enabled=True), a)
    simulator.AdvanceTo(dt + 1e-9)
    assert np.linalg.norm(module.GetOutputPort("foot_offsets").Eval(
        context)[12:15]) == pytest.approx(config.max_rate_mps)


def test_with_clearance_a_foot_still_pushing_off_is_not_blocked():
    config = StumbleConfig(enabled=True, max_rate_mps=100.0,
                           require_clearance=True)
    # LF just lifted in its pattern and still loaded, mostly horizontally:
    # a push-off, not an obstacle.
    f_B = np.zeros((4, 3))
    f_B[0] = [300.0, 0.0, 200.0]
    swing = np.array([True, False, False, False])
    a = _Analysis(f_B=f_B, in_swing=swing,
                  phase=np.array([0.7, 0.1, 0.1, 0.1]))
    module, context, port, simulator = _StumbleSimulator(config, a)
    simulator.AdvanceTo(0.05)
    out = module.GetOutputPort("foot_offsets")
    np.testing.assert_allclose(out.Eval(context)[:12], 0.0)
    # Free, then a bar's face: blocked.
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=np.zeros((4, 3)))))
    simulator.AdvanceTo(0.06)
    blocked = np.zeros((4, 3))
    blocked[0] = [-300.0, 0.0, 50.0]
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=blocked)))
    simulator.AdvanceTo(0.12)
    d = out.Eval(context)[:12].reshape(4, 3)
    np.testing.assert_allclose(d[0], [-config.pull_back_m, 0.0,
                                      config.lift_m])
    # The next swing starts loaded again: not blocked until free.
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=np.zeros((4, 3)), in_swing=np.zeros(4, bool))))
    simulator.AdvanceTo(0.5)
    port.FixValue(context, AbstractValue.Make(a))
    simulator.AdvanceTo(0.55)
    assert np.all(np.abs(out.Eval(context)[:12]) < 1e-3)


def test_offsets_become_the_neurons_reflex_input_exactly():
    """r = J⁻¹ (ḋ + λ d): with the CPG's first-order neuron response
    Δθ̇ = -λ Δθ + r, the joint offset follows J⁻¹ d."""
    a = _Analysis()
    system = FootOffsetReflex(2, reflex_rate=50.0)
    context = system.CreateDefaultContext()
    system.GetInputPort("state_analysis").FixValue(context,
                                                   AbstractValue.Make(a))
    d1 = np.zeros(24)
    d1[:12] = np.tile([0.01, 0.0, -0.02], 4)
    d1[12:] = np.tile([0.0, 0.1, 0.0], 4)
    d2 = np.zeros(24)
    d2[2] = 0.005
    system.GetInputPort("foot_offsets_0").FixValue(context, d1)
    system.GetInputPort("foot_offsets_1").FixValue(context, d2)
    r = system.GetOutputPort("reflex").Eval(context).reshape(4, 4)
    d = (d1 + d2)[:12].reshape(4, 3)
    d_dot = (d1 + d2)[12:].reshape(4, 3)
    for leg in range(4):
        np.testing.assert_allclose(
            r[:, leg], a.J_inv[leg] @ (d_dot[leg] + 50.0 * d[leg]),
            rtol=1e-12)


def test_yaw_strokes_rotate_the_stance_feet_about_the_body_center():
    from cpg_drake.control.reflex_config import YawStrokeConfig
    from cpg_drake.control.yaw_stroke import YawStroke
    config = YawStrokeConfig(enabled=True, gain=1.0)
    module = YawStroke(config, 200.0, {"trot": 0.5})
    # Δv = 0.22 m/s over w = 0.44 m: 0.5 rad/s to the left.
    k = np.array([1.0, 1.0, 1.0, 0.22])
    assert module.TurnRate(k) == pytest.approx(0.5)
    # Mid-stance (fraction 0.5): no offset; at touchdown (0): pre-rotated
    # by +ω T_s / 2.
    for phase, share in ((0.3, 0.0), (0.0, 0.5)):
        a = _Analysis(phase=np.full(4, phase))
        d, _ = _Run(module, a, k_vector=k)
        T_s = a.duty_factor * 0.5
        p = a.p_BF
        tangent = np.column_stack([-p[:, 1], p[:, 0], np.zeros(4)])
        np.testing.assert_allclose(d, 0.5 * T_s * share * tangent,
                                   atol=1e-12)


def test_contact_phase_ends_early_swings_holds_late_ones_and_couples():
    from cpg_drake.control.contact_phase import ContactPhaseFeedback
    from cpg_drake.control.reflex_config import ContactPhaseConfig
    config = ContactPhaseConfig(enabled=True, coupling_per_s=0.0)
    feedback = ContactPhaseFeedback(config, 200.0)
    omega = 4 * math.pi
    trot = np.array([0.0, 0.5, 0.5, 0.0])
    # LF late in its swing and loaded: it lands early; RF just into its
    # stance and not loaded: it holds; LH, RH as planned.
    phase = np.array([0.9, 0.05, 0.55, 0.4])
    a = _Analysis(phase=phase, in_swing=phase >= 0.6,
                  loaded=np.array([True, False, True, True]))
    u, landed, held = feedback.Feedback(a, trot, omega, np.zeros(4),
                                        np.zeros(4))
    np.testing.assert_allclose(u, [config.advance_factor * omega,
                                   -config.hold_factor * omega, 0.0, 0.0])
    assert held[1] == pytest.approx(1 / 200.0)
    # The coupling pulls a leg that lags the gait's phase relations ahead.
    coupled = ContactPhaseFeedback(ContactPhaseConfig(enabled=True), 200.0)
    lagging = np.array([0.0, 0.5, 0.5, 0.95])      # RH 0.05 behind
    a = _Analysis(phase=lagging, in_swing=np.zeros(4, bool))
    u, _, _ = coupled.Feedback(a, trot, omega, np.ones(4), np.zeros(4))
    assert u[3] > 0 and np.all(u[:3] < 0)
    # About the common phase: the others give up a third as much each.
    np.testing.assert_allclose(u[:3], -u[3] / 3, rtol=0.05)


def test_a_body_pushed_sideways_steps_sooner():
    from cpg_drake.control.contact_phase import ContactPhaseFeedback
    from cpg_drake.control.reflex_config import ContactPhaseConfig
    config = ContactPhaseConfig(enabled=True, coupling_per_s=0.0,
                                push_cadence_factor=1.0,
                                push_speed_start_mps=0.6,
                                push_speed_full_mps=1.5)
    feedback = ContactPhaseFeedback(config, 200.0)
    omega = 4 * math.pi
    trot = np.array([0.0, 0.5, 0.5, 0.0])
    # Mid-stance and mid-swing legs, none early or late: only the cadence.
    phase = np.array([0.3, 0.8, 0.8, 0.3])
    for v_y, share in ((0.5, 0.0), (-1.05, 0.5), (2.0, 1.0)):
        a = _Analysis(phase=phase, in_swing=phase >= 0.6,
                      loaded=phase < 0.6, v_H=np.array([1.0, v_y, 0.0]))
        u, _, _ = feedback.Feedback(a, trot, omega, np.ones(4), np.zeros(4))
        np.testing.assert_allclose(u, share * omega, atol=1e-12)
    # Swinging legs only, at least at the cadence: RF lands early (2 ω,
    # not 3), LH swings at the cadence, the stance legs keep their rate.
    swing_only = ContactPhaseFeedback(dataclasses.replace(
        config, push_cadence_legs="swing"), 200.0)
    phase = np.array([0.3, 0.9, 0.8, 0.3])
    a = _Analysis(phase=phase, in_swing=phase >= 0.6,
                  loaded=np.array([True, True, False, True]),
                  v_H=np.array([1.0, 2.0, 0.0]))
    u, _, _ = swing_only.Feedback(a, trot, omega, np.ones(4), np.zeros(4))
    np.testing.assert_allclose(
        u, [0.0, config.advance_factor * omega, omega, 0.0], atol=1e-12)


def test_planted_feet_yield_sideways_under_a_hard_push_only():
    config = FootPlacementConfig(enabled=True, max_rate_mps=100.0,
                                 lateral_deadband_mps=0.0,
                                 stance_yield_m=0.15)
    # The planted feet LF, RH are 5 cm right of their pattern (the body
    # slid left over them); the swinging ones step left.
    p_BF = _Analysis().p_BF.copy()
    p_BF[[0, 3], 1] -= 0.05
    k = np.array([1.0, 0.0, 0.0, 0.0])
    for v_y, yields in ((0.9, True), (0.4, False)):
        a = _Analysis(v_H=np.array([0.0, v_y, 0.0]), p_BF=p_BF,
                      in_swing=np.array([False, True, True, False]),
                      phase=np.array([0.1, 0.7, 0.7, 0.1]))
        d, _ = _Run(FootPlacementReflex(config, 200.0), a, k_vector=k)
        step = v_y * math.sqrt(config.com_height_m / 9.81)
        np.testing.assert_allclose(d[[1, 2], 1], step, rtol=1e-9)
        follow = p_BF[[0, 3], 1] - a.p_BH[[0, 3], 1]
        np.testing.assert_allclose(d[[0, 3], 1],
                                   follow if yields else 0.0, atol=1e-12)


def test_the_supervisor_slows_down_and_stops_boosting_off_heading():
    from cpg_drake.control.supervisor import (HeadingConfig,
                                              SpeedControlConfig, SlowDown,
                                              WalkingSupervisor)
    heading = HeadingConfig(max_slow_fraction=0.6, slow_start_deg=10,
                            slow_full_deg=30)
    assert SlowDown(heading, math.radians(5), 1.0) == 0.0
    assert SlowDown(heading, math.radians(20), 1.0) == pytest.approx(0.3)
    assert SlowDown(heading, math.radians(50), 1.0) == pytest.approx(0.6)
    sup = WalkingSupervisor(heading, SpeedControlConfig(
        max_heading_error_deg=15), {"trot": (0.0, 1.5)})
    # Slow (0.5 of 1.0 m/s) and 40 deg off heading: no boost, a slow-down.
    adjustment, _ = sup.Adjustment(
        1.0, [0, 0, 0.6, 0, 0, math.radians(40)], [0.5, 0, 0, 0, 0, 0],
        [1, 1.0], [0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    assert adjustment[0] == pytest.approx(-0.6)


def test_force_excess_is_the_force_above_the_limits_along_the_force():
    f = np.array([[300.0, 400.0, 2500.0],     # 500 N sideways, 2.5 kN up
                  [0.0, 0.0, 900.0],          # under both limits
                  [0.0, 0.0, -50.0],          # pulled down: never yields
                  [-1200.0, 0.0, 0.0]])
    e = ForceExcess(f, vertical_limit=2000.0, horizontal_limit=200.0)
    np.testing.assert_allclose(e[0], [300 * 0.6, 400 * 0.6, 500.0])
    np.testing.assert_allclose(e[1:3], 0.0)
    np.testing.assert_allclose(e[3], [-1000.0, 0.0, 0.0])


def test_compliance_yields_at_the_admittance_rate_and_returns_under_the_limit():
    config = ComplianceConfig(enabled=True, vertical_limit_N=1500.0,
                              damping_Ns_per_m=5000.0, max_rate_mps=10.0,
                              max_offset_m=0.05, release_s=0.05)
    f_B = np.tile([0.0, 0.0, 370.0], (4, 1))
    f_B[1, 2] = 2000.0                   # RF 500 N over its limit
    a = _Analysis(f_B=f_B)
    module = FootCompliance(config, 200.0)
    d, rate = _Run(module, a, seconds=0.1 - 1e-9)
    # ḋ = e / b = 0.1 m/s for 20 ticks of 5 ms.
    np.testing.assert_allclose(d[1], [0.0, 0.0, 0.1 * 0.1], atol=1e-12)
    np.testing.assert_allclose(rate[1], [0.0, 0.0, 0.1], atol=1e-9)
    np.testing.assert_allclose(np.delete(d, 1, axis=0), 0.0)
    # Held on: capped at max_offset_m.
    d, _ = _Run(module, a, seconds=1.0)
    assert d[1, 2] == pytest.approx(0.05)
    # Under the limit again: back to the pattern with time constant
    # release_s.
    context = module.CreateDefaultContext()
    port = module.GetInputPort("state_analysis")
    port.FixValue(context, AbstractValue.Make(a))
    simulator = Simulator(module, context)
    simulator.AdvanceTo(1.0)
    port.FixValue(context, AbstractValue.Make(dataclasses.replace(
        a, f_B=np.tile([0.0, 0.0, 370.0], (4, 1)))))
    simulator.AdvanceTo(1.1 - 1e-9)
    d = module.GetOutputPort("foot_offsets").Eval(context)[:12]
    assert d[5] == pytest.approx(0.05 * math.exp(-20 * 0.005 / 0.05))


def test_compliance_swing_only_keeps_mid_stance_feet_stiff():
    config = ComplianceConfig(enabled=True, swing_only=True,
                              touchdown_fraction=0.25)
    f_B = np.tile([0.0, 0.0, 3000.0], (4, 1))
    # LF swinging, RF just landed, LH and RH in mid-stance.
    a = _Analysis(f_B=f_B, in_swing=np.array([True, False, False, False]),
                  phase=np.array([0.8, 0.05, 0.3, 0.4]))
    d, _ = _Run(FootCompliance(config, 200.0), a, seconds=0.05)
    assert d[0, 2] > 0 and d[1, 2] > 0
    np.testing.assert_allclose(d[2:], 0.0)


def test_compliance_keeps_every_foot_stiff_while_the_body_is_pushed():
    config = ComplianceConfig(enabled=True, stiff_above_side_speed_mps=0.6)
    f_B = np.tile([0.0, 0.0, 3000.0], (4, 1))
    module = FootCompliance(config, 200.0)
    pushed = _Analysis(f_B=f_B, v_H=np.array([1.0, -0.7, 0.0]))
    d, _ = _Run(module, pushed, seconds=0.05)
    np.testing.assert_allclose(d, 0.0)
    walking = _Analysis(f_B=f_B, v_H=np.array([1.0, -0.3, 0.0]))
    d, _ = _Run(module, walking, seconds=0.05)
    assert np.all(d[:, 2] > 0)
