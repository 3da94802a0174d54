"""The run-time command systems on their own: the command source, the
walking supervisor and the CPG commander (fixed input ports, events)."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from cpg_drake.control.commands import (GAIT_NAMES, CommandEvent,
                                        CommandSource, GaitIndex, GaitName)
from cpg_drake.control.cpg_commander import (CpgCommander, CpgConfig,
                                             LibraryCoefficients,
                                             MakeCpgParams)
from cpg_drake.control.supervisor import (GaitChange, HeadingConfig,
                                          HeadingError, SpeedBoost,
                                          SpeedGain,
                                          SpeedControlConfig,
                                          WalkingSupervisor)
from cpg_drake.cpg.kernel import BlendEnd, BlendFields, TargetsLayout
from cpg_drake.cpg.params import TargetEnds
from cpg_drake.robot.klibrary import LoadKLibrary

TROT = LoadKLibrary("trot")
TROT_OFFSETS = (0.0, 0.5, 0.5, 0.0)


# --- CommandSource -----------------------------------------------------------

def test_command_source_holds_each_command_from_its_time():
    source = CommandSource("trot", 0.5, [
        CommandEvent(time_s=3.0, gait="walk"),
        CommandEvent(time_s=1.0, speed_mps=0.8)])   # out of order on purpose
    assert source.command_times == [1.0, 3.0]
    context = source.CreateDefaultContext()
    port = source.get_command_output_port()
    for t, expected in ((0.0, ("trot", 0.5)), (0.999, ("trot", 0.5)),
                        (1.0, ("trot", 0.8)), (2.9, ("trot", 0.8)),
                        (3.0, ("walk", 0.8)), (99.0, ("walk", 0.8))):
        context.SetTime(t)
        gait, speed = port.Eval(context)
        assert (GaitName(gait), speed) == expected, t


def test_gait_indices_round_trip_and_bad_ones_are_named():
    for name in GAIT_NAMES:
        assert GaitName(GaitIndex(name)) == name
    with pytest.raises(ValueError, match="gallop"):
        GaitIndex("gallop")
    with pytest.raises(ValueError, match="not one of"):
        GaitName(17)


# --- WalkingSupervisor ---------------------------------------------------------

def _Supervisor(pose, velocity=(0, 0, 0, 0, 0, 0), command=(1.0, 1.0),
                heading=None, speed=None, start_s=0.0, until=0.15):
    """The supervisor alone with fixed inputs, run past its first tick."""
    sup = WalkingSupervisor(heading or HeadingConfig(),
                            speed or SpeedControlConfig(enabled=False),
                            {"trot": TROT.speed_range}, y0=0.0,
                            start_s=start_s)
    context = sup.CreateDefaultContext()
    sup.GetInputPort("body_pose_rpy").FixValue(context, np.array(pose, float))
    sup.GetInputPort("body_velocity").FixValue(context,
                                               np.array(velocity, float))
    sup.GetInputPort("command").FixValue(
        context, np.array([GaitIndex("trot"), command[1]]))
    simulator = Simulator(sup, context)
    simulator.AdvanceTo(until)
    return sup.get_stride_adjustment_output_port().Eval(context)


def test_a_heading_error_turns_the_strides_the_right_way():
    c = HeadingConfig()
    # Facing 5 deg to the left (yaw > 0): turn right, i.e. the left legs
    # stride faster: right-minus-left difference < 0.
    boost, dv = _Supervisor([0, 0, 0.6, 0, 0, math.radians(5.0)])
    assert boost == 0.0
    assert dv == pytest.approx(-c.heading_gain_per_s * math.radians(5.0)
                               * c.foot_spacing_m)
    # Facing right: turn left.
    assert _Supervisor([0, 0, 0.6, 0, 0, math.radians(-3.0)])[1] > 0
    # 1 m to the left of the line, facing along it: steer back to the right.
    assert _Supervisor([0, 1.0, 0.6, 0, 0, 0.0])[1] < 0
    # Saturated at max_speed_difference_mps.
    assert _Supervisor([0, 0, 0.6, 0, 0, 1.0])[1] == \
        pytest.approx(-c.max_speed_difference_mps)


def test_below_its_reference_speed_the_line_gain_grows_as_ref_over_v():
    c = HeadingConfig(line_speed_ref_mps=0.6)
    y = 0.1      # 0.1 m left of the line, facing along it
    for v, scale in ((0.2, 3.0), (0.3, 2.0), (0.6, 1.0), (1.0, 1.0)):
        assert HeadingError(c, 0.0, y, 0.0, v) == pytest.approx(
            -scale * c.line_gain_per_m * y)
    # Off: the same at every speed; and never past max_heading_deg.
    assert HeadingError(HeadingConfig(), 0.0, y, 0.0, 0.2) == \
        pytest.approx(-HeadingConfig().line_gain_per_m * y)
    assert HeadingError(c, 0.0, 5.0, 0.0, 0.2) == \
        pytest.approx(-math.radians(c.max_heading_deg))


def test_the_supervisor_waits_for_the_start_up_ramp():
    assert np.all(_Supervisor([0, 0, 0.6, 0, 0, 0.1], start_s=0.5,
                              until=0.45) == 0.0)
    assert _Supervisor([0, 0, 0.6, 0, 0, 0.1], start_s=0.5,
                       until=0.55)[1] < 0


def test_speed_control_boosts_a_slow_robot_up_to_its_cap():
    speed = SpeedControlConfig()
    # Commanded 1.0 m/s, walking 0.6 m/s: a boost, capped.
    boost, _ = _Supervisor([0, 0, 0.6, 0, 0, 0], velocity=[0.6, 0, 0, 0, 0, 0],
                           speed=speed, heading=HeadingConfig(enabled=False),
                           until=3.0)
    assert 0 < boost <= speed.max_boost_mps
    # Faster than commanded: no negative boost.
    boost, _ = _Supervisor([0, 0, 0.6, 0, 0, 0], velocity=[1.4, 0, 0, 0, 0, 0],
                           speed=speed, heading=HeadingConfig(enabled=False),
                           until=3.0)
    assert boost == 0.0
    # With a slow-down allowed, the loop takes speed off, up to its cap.
    slow = dataclasses.replace(speed, max_slowdown_mps=0.2)
    boost, _ = _Supervisor([0, 0, 0.6, 0, 0, 0], velocity=[1.4, 0, 0, 0, 0, 0],
                           speed=slow, heading=HeadingConfig(enabled=False),
                           until=3.0)
    assert -0.2 <= boost < -0.1
    boost, _ = _Supervisor([0, 0, 0.6, 0, 0, 0], velocity=[1.05, 0, 0, 0, 0, 0],
                           speed=slow, heading=HeadingConfig(enabled=False),
                           until=3.0)
    assert -0.2 < boost < 0
    # Its integral winds down no further than the slow-down cap asks
    # (a loop that only adds speed may run it down to -max_boost / ki).
    filters = np.zeros(4)
    for k in range(100):
        _, filters = SpeedBoost(slow, filters, 0.1 * k, 1.4, 1.0)
    assert filters[0] == pytest.approx(-0.2 / slow.ki_per_s)
    filters = np.zeros(4)
    for k in range(100):
        _, filters = SpeedBoost(speed, filters, 0.1 * k, 1.4, 1.0)
    assert filters[0] == pytest.approx(-speed.max_boost_mps / speed.ki_per_s)


def test_gait_change_holds_from_the_command_to_the_end_of_its_blend():
    trot, walk = GaitIndex("trot"), GaitIndex("walk")
    # The first tick only records the gait.
    holding, state = GaitChange([-1.0, 0.0], trot, 0.1, 0.4)
    assert not holding and list(state) == [trot, -math.inf]
    assert not GaitChange(state, trot, 0.2, 0.4)[0]
    holding, state = GaitChange(state, walk, 2.0, 0.4)
    assert holding and list(state) == [walk, 2.0]
    assert GaitChange(state, walk, 2.4, 0.4)[0]
    assert not GaitChange(state, walk, 2.5, 0.4)[0]
    # No blend time: the integral is reset at the change only.
    holding, state = GaitChange([trot, 0.0], walk, 2.0, 0.0)
    assert holding and not GaitChange(state, walk, 2.1, 0.0)[0]


@pytest.mark.parametrize("mode", ["zero", "hold"])
def test_the_speed_integral_is_zero_or_held_through_a_gait_blend(mode):
    """The supervisor alone, walking 0.3 m/s slow; the gait changes at
    t = 1 s (a tick), blend 0.35 s: the integral is zero (``zero``) or
    its value before the command (``hold``) at the ticks 1.0-1.3 s, and
    after them the PI update of SpeedBoost from there (the closed form,
    tick by tick)."""
    speed = SpeedControlConfig(filter_s=0.0, gait_change_integral=mode)
    sup = WalkingSupervisor(HeadingConfig(enabled=False), speed,
                            {"trot": TROT.speed_range,
                             "walk": LoadKLibrary("walk").speed_range},
                            gait_transition_s=0.35)
    context = sup.CreateDefaultContext()
    sup.GetInputPort("body_pose_rpy").FixValue(context, np.zeros(6))
    sup.GetInputPort("body_velocity").FixValue(
        context, np.array([0.2, 0, 0, 0, 0, 0]))
    command = sup.GetInputPort("command")
    command.FixValue(context, np.array([GaitIndex("trot"), 0.5]))
    simulator = Simulator(sup, context)
    filters = context.get_discrete_state(1)
    simulator.AdvanceTo(0.95)
    # Nine ticks of 0.3 m/s error (the first has no dt).
    assert filters.GetAtIndex(0) == pytest.approx(0.3 * 0.8)
    command.FixValue(context, np.array([GaitIndex("walk"), 0.5]))
    held = 0.0 if mode == "zero" else 0.3 * 0.8
    for t in (1.0, 1.1, 1.2, 1.3):
        simulator.AdvanceTo(t + 0.05)
        assert filters.GetAtIndex(0) == pytest.approx(held), t
    expected = np.array(filters.get_value())
    for t in (1.4, 1.5):
        simulator.AdvanceTo(t + 0.05)
        _, expected = SpeedBoost(speed, expected, t, 0.2, 0.5)
    np.testing.assert_allclose(filters.get_value(), expected)
    assert filters.GetAtIndex(0) == pytest.approx(held + 0.3 * 0.2)


def test_the_gait_change_gain_holds_until_the_recovery_after_the_blend():
    speed = SpeedControlConfig(gait_change_kp=0.8,
                               gait_change_recovery_s=2.0)
    walk = GaitIndex("walk")
    # No change yet, or none set: kp.
    assert SpeedGain(speed, 5.0, [walk, -math.inf], -1.0, 0.4) == speed.kp
    assert SpeedGain(SpeedControlConfig(), 5.0, [walk, 4.0], -1.0,
                     0.4) == SpeedControlConfig().kp
    # From the change until 2 s after its blend (0.4 s) ...
    for t, kp in ((3.9, speed.kp), (4.0, 0.8), (6.4, 0.8), (6.5, speed.kp)):
        assert SpeedGain(speed, t, [walk, 4.0], -1.0, 0.4) == kp, t
    # ... or after the commander's later blend end (a via gait's route).
    assert SpeedGain(speed, 6.5, [walk, 4.0], 5.2, 0.4) == 0.8
    assert SpeedGain(speed, 7.3, [walk, 4.0], 5.2, 0.4) == speed.kp
    # The gain enters the PI boost in place of kp.
    filters = np.array([0.0, 0.3, 1.0, 0.0])
    boost, _ = SpeedBoost(speed, filters, 0.1, 0.3, 0.5, kp=0.8)
    integral = 0.2 * 0.1
    assert boost == pytest.approx(0.8 * 0.2 + speed.ki_per_s * integral)
    assert SpeedBoost(speed, filters, 0.1, 0.3, 0.5)[0] == pytest.approx(
        speed.kp * 0.2 + speed.ki_per_s * integral)


# --- CpgCommander ------------------------------------------------------------

def _CommanderDiagram(config, speed, commands=(), adjustment=None,
                      update_period_s=0.1):
    builder = DiagramBuilder()
    source = builder.AddSystem(CommandSource(config.gait, speed, commands))
    commander = builder.AddSystem(CpgCommander(
        config, MakeCpgParams(config, speed), speed,
        gaits=[c.gait for c in commands if c.gait],
        update_period_s=update_period_s,
        command_times=source.command_times))
    builder.Connect(source.get_command_output_port(),
                    commander.get_command_input_port())
    if adjustment is not None:
        adj = builder.AddSystem(ConstantVectorSource(np.array(adjustment)))
        builder.Connect(adj.get_output_port(),
                        commander.get_stride_adjustment_input_port())
    diagram = builder.Build()
    return diagram, commander


def _Targets(diagram, commander, t):
    simulator = Simulator(diagram)
    simulator.AdvanceTo(t)
    context = commander.GetMyContextFromRoot(simulator.get_context())
    return ([commander.get_targets_output_port(k).Eval(context)
             for k in range(4)], commander.KVector(context))


def test_default_state_steps_in_place_then_ramps_to_the_speed():
    config = CpgConfig(startup_s=1.5)
    diagram, commander = _CommanderDiagram(config, 0.8)
    targets, k = _Targets(diagram, commander, 0.0)
    a0, b0 = LibraryCoefficients(TROT, 0.0, config.step_height_m)
    a1, b1 = LibraryCoefficients(TROT, 0.8, config.step_height_m)
    for j, P in enumerate(targets):
        t0, d, start, end, rate = BlendFields(P, TargetsLayout(P).coefficients)
        np.testing.assert_allclose(end, np.stack([a1[j], b1[j]]).ravel())
        if j == 0:   # the hip roll's pattern is the same at every speed
            np.testing.assert_allclose(a0[j], a1[j])
            continue
        assert (t0, d, rate) == (0.0, 1.5, None)
        np.testing.assert_allclose(start, np.stack([a0[j], b0[j]]).ravel())
    assert k == {"gait": "trot", "command_mps": 0.8, "stride_mps": 0.8,
                 "speed_difference_mps": 0.0}


def test_a_command_switches_the_targets_at_its_time():
    config = CpgConfig(transition_s=0.7)
    # 0.35 s is between the commander's 0.1 s ticks: its own event.
    diagram, commander = _CommanderDiagram(
        config, 0.5, [CommandEvent(time_s=0.35, speed_mps=1.0)])
    before, k = _Targets(diagram, commander, 0.34)
    assert k["command_mps"] == 0.5
    after, k = _Targets(diagram, commander, 0.36)
    assert k["command_mps"] == 1.0 and k["stride_mps"] == 1.0
    a, b = LibraryCoefficients(TROT, 1.0, config.step_height_m)
    for j, P in enumerate(after[1:], start=1):   # (hip roll: no change)
        t0, d, _, end, _ = BlendFields(P, TargetsLayout(P).coefficients)
        assert t0 == pytest.approx(0.35) and d == 0.7
        np.testing.assert_allclose(end, np.stack([a[j], b[j]]).ravel())
    for j, P in enumerate(before[1:], start=1):
        t0, d, _, _, _ = BlendFields(P, TargetsLayout(P).coefficients)
        assert (t0, d) == (0.0, config.startup_s)


def test_a_gait_command_retargets_network_offsets_and_period():
    config = CpgConfig(step_height_m=0.06)
    diagram, commander = _CommanderDiagram(
        config, 0.5, [CommandEvent(time_s=0.5, gait="walk")])
    targets, k = _Targets(diagram, commander, 0.55)
    assert k["gait"] == "walk" and k["command_mps"] == 0.5
    walk = LoadKLibrary("walk")
    for P in targets:
        offsets = BlendEnd(P, TargetsLayout(P).offsets)
        # The walk's phase relations, reached with the least moves from the
        # trot's offsets: an eighth of a cycle per leg.
        np.testing.assert_allclose(np.mod(offsets - offsets[0], 1.0),
                                   [0.0, 0.5, 0.25, 0.75], atol=1e-12)
        np.testing.assert_allclose(np.abs(offsets - TROT_OFFSETS), 0.125)
        omega = BlendEnd(P, TargetsLayout(P).network)[-1]
        assert omega == pytest.approx(2 * math.pi / walk.period)


@pytest.mark.parametrize("rule", ["table", "least_shift"])
def test_trot_to_bound_offsets_by_the_table_or_the_least_shift(rule):
    """Trot (0, .5, .5, 0) to bound (0, 0, .5, .5): by the table the right
    legs move half a cycle and the left ones not at all; turned by the
    least-shift rotation every leg moves a quarter cycle, with the bound's
    phase relations (front pair together, hind pair half a cycle after)."""
    config = CpgConfig(gait_offsets=rule)
    diagram, commander = _CommanderDiagram(
        config, 0.5, [CommandEvent(time_s=0.5, gait="bound")])
    targets, _ = _Targets(diagram, commander, 0.55)
    for P in targets:
        _, _, start, end, _ = BlendFields(P, TargetsLayout(P).offsets)
        np.testing.assert_allclose(start, TROT_OFFSETS, atol=1e-12)
        moves = end - start
        if rule == "table":
            np.testing.assert_allclose(np.abs(moves), [0.0, 0.5, 0.0, 0.5])
        else:
            np.testing.assert_allclose(np.abs(moves), 0.25)
        relative = np.mod(end - end[0], 1.0)
        np.testing.assert_allclose(relative, [0.0, 0.0, 0.5, 0.5],
                                   atol=1e-12)


def test_a_stride_adjustment_in_a_gait_blend_ends_with_it():
    """Step alone: the trot-to-walk command at 0.5 s blends everything
    over gait_transition_s; a stride adjustment at 0.6 s retargets the
    coefficients to arrive at 0.5 + 0.4 s too, one after the blend over
    the stride's own 0.2 s."""
    config = CpgConfig(gait_transition_s=0.4)
    commander = CpgCommander(config, MakeCpgParams(config, 0.5), 0.5,
                             gaits=["walk"], update_period_s=0.1)
    context = commander.CreateDefaultContext()
    k = context.get_discrete_state(0).get_value()
    seen = context.get_discrete_state(1).get_value()
    targets = [context.get_discrete_state(i).get_value()
               for i in range(2, 6)]
    walk = [GaitIndex("walk"), 0.5]
    k, seen, targets = commander.Step(0.5, walk, [0.0, 0.0], k, seen,
                                      targets)
    for P in targets:
        layout = TargetsLayout(P)
        for block in (layout.coefficients, layout.offsets, layout.network):
            t0, d, _, _, _ = BlendFields(P, block)
            assert (t0, d) == (0.5, 0.4)
    k, seen, targets = commander.Step(0.6, walk, [0.05, 0.0], k, seen,
                                      targets, gait_blend_end=0.9)
    assert k[2] == pytest.approx(0.55)
    for P in targets[1:]:   # (the hip roll's pattern: the same at 0.55)
        t0, d, _, _, _ = BlendFields(P, TargetsLayout(P).coefficients)
        assert t0 == 0.6 and d == pytest.approx(0.3)
        assert BlendFields(P, TargetsLayout(P).offsets)[:2] == (0.5, 0.4)
    _, _, targets = commander.Step(1.0, walk, [0.1, 0.0], k, seen, targets,
                                   gait_blend_end=0.9)
    for P in targets[1:]:
        assert BlendFields(P, TargetsLayout(P).coefficients)[:2] == \
            (1.0, commander._stride_transition_s)


def test_a_gait_command_sets_the_new_gaits_signs():
    """The signs of a bound started at the commanded speed (its near-zero
    knee and ankle a_1 have the other sign than the trot's)."""
    config = CpgConfig()
    diagram, commander = _CommanderDiagram(
        config, 0.5, [CommandEvent(time_s=0.5, gait="bound")])
    before, _ = _Targets(diagram, commander, 0.45)
    after, _ = _Targets(diagram, commander, 0.55)
    bound = MakeCpgParams(dataclasses.replace(config, gait="bound"), 0.5)
    trot = MakeCpgParams(config, 0.5)
    for k in range(4):
        np.testing.assert_array_equal(before[k][3:7], trot[k].signs)
        np.testing.assert_array_equal(after[k][3:7], bound[k].signs)
    assert any(np.any(trot[k].signs != bound[k].signs) for k in range(4))


def test_a_stride_adjustment_steers_the_sides():
    config = CpgConfig()
    diagram, commander = _CommanderDiagram(config, 0.6, adjustment=[0.1, 0.2])
    targets, k = _Targets(diagram, commander, 0.15)
    assert k["stride_mps"] == pytest.approx(0.7)
    assert k["speed_difference_mps"] == pytest.approx(0.2)
    a, b = LibraryCoefficients(TROT, 0.7, config.step_height_m, 0.2)
    right, _ = LibraryCoefficients(TROT, 0.8, config.step_height_m)
    for j, P in enumerate(targets):
        end_a, end_b, _, _ = TargetEnds(P)
        np.testing.assert_allclose(end_a, a[j])
        np.testing.assert_allclose(end_a[[1, 3]], right[j][[1, 3]])


def test_interpolate_library_false_takes_the_nearest_entry_everywhere():
    config = CpgConfig(interpolate_library=False)
    # 0.63 m/s is between the 0.6 and 0.7 entries; 0.63 +- 0.07 per side.
    diagram, commander = _CommanderDiagram(config, 0.63,
                                           adjustment=[0.0, 0.14])
    targets, _ = _Targets(diagram, commander, 0.15)
    near_left, _ = TROT.Coefficients(0.6, config.step_height_m, False)
    near_right, _ = TROT.Coefficients(0.7, config.step_height_m, False)
    interpolated, _ = TROT.Coefficients(0.56, config.step_height_m, True)
    for j, P in enumerate(targets):
        end_a = TargetEnds(P)[0]
        np.testing.assert_array_equal(end_a[[0, 2]], near_left[j][[0, 2]])
        np.testing.assert_array_equal(end_a[[1, 3]], near_right[j][[1, 3]])
    knee = TargetEnds(targets[2])[0]
    assert not np.allclose(knee[[0, 2]], interpolated[2][[0, 2]])
    # And the units are built with the nearest entry too.
    params = MakeCpgParams(config, 0.63)
    np.testing.assert_array_equal(params[2].a, near_left[2])
