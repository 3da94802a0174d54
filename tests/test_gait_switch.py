"""The phase-aware gait switch (``cpg.gait_switch: phase``): the rule in
closed form, and the commander holding a gait command back until it
(fixed input ports, events)."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from cpg_drake.control.commands import CommandEvent, CommandSource, GaitIndex
from cpg_drake.control.cpg_commander import (CpgCommander, CpgConfig,
                                             MakeCpgParams, PhaseChecksFrom)
from cpg_drake.control.gait_switch import (PhaseShifts, SwitchCost,
                                           SwitchNow, SwitchPhases,
                                           SwitchWait)
from cpg_drake.control.supervisor import HoldForGaitBlend
from cpg_drake.cpg.gaits import GAITS
from cpg_drake.cpg.kernel import BlendFields, TargetsLayout
from cpg_drake.cpg.phase_coupling import (GaitPhase, LeastShiftOffsets,
                                          WrapCycles)
from cpg_drake.robot.klibrary import LoadKLibrary

TROT = GAITS["trot"].phase_offsets
PRONK = GAITS["pronk"].phase_offsets


# The shifts the commander blends by default (``CpgConfig.gait_offsets``).
COMMANDER_LEAST_SHIFT = CpgConfig().least_shift


def _Pair(a, b, blend_s=0.4, least_shift=False):
    la, lb = LoadKLibrary(a), LoadKLibrary(b)
    return (GAITS[a].phase_offsets, GAITS[b].phase_offsets, la.duty_factor,
            lb.duty_factor, la.period, lb.period, blend_s, least_shift)


def test_shifts_are_the_shortest_way_round_the_cycle():
    np.testing.assert_allclose(WrapCycles([0.5, -0.5, 0.75, 1.25]),
                               [-0.5, -0.5, -0.25, 0.25])
    np.testing.assert_allclose(PhaseShifts(TROT, GAITS["pace"].phase_offsets),
                               [0.0, 0.0, -0.5, -0.5])
    np.testing.assert_allclose(PhaseShifts(TROT, GAITS["walk"].phase_offsets),
                               [0.0, 0.0, -0.25, -0.25])


def _LeastShiftByBruteForce(current, new, n=20001):
    """The oracle: the smallest largest move over a fine grid of common
    rotations (each leg the shortest way round)."""
    a = np.linspace(-0.5, 0.5, n)
    d = np.asarray(new, float) - np.asarray(current, float)
    moves = np.mod(d[None, :] + a[:, None] + 0.5, 1.0) - 0.5
    return float(np.abs(moves).max(axis=1).min())


def test_the_least_shift_rotation_is_the_minimax_one():
    rng = np.random.default_rng(3)
    names = list(GAITS)
    cases = [(GAITS[a].phase_offsets, GAITS[b].phase_offsets)
             for a in names for b in names if a != b]
    cases += [(rng.uniform(-2, 2, 4), rng.uniform(0, 1, 4))
              for _ in range(200)]
    for current, new in cases:
        turned = LeastShiftOffsets(current, new)
        moves = turned - np.asarray(current, float)
        assert np.abs(moves).max() <= _LeastShiftByBruteForce(
            current, new) + 1e-4
        # A common rotation: the new gait's phase relations are kept.
        relative = WrapCycles((turned - turned[0]) -
                              (np.asarray(new) - new[0]))
        np.testing.assert_allclose(relative, 0.0, atol=1e-9)
        # The same moves whatever common phase the legs are at now.
        np.testing.assert_allclose(
            LeastShiftOffsets(np.asarray(current) + 0.37, new) -
            (np.asarray(current) + 0.37), moves, atol=1e-9)


def test_least_shift_moves_every_leg_a_quarter_from_trot_to_bound():
    moves = PhaseShifts(TROT, GAITS["bound"].phase_offsets, least_shift=True)
    np.testing.assert_allclose(np.abs(moves), 0.25)
    np.testing.assert_allclose(
        np.abs(PhaseShifts(TROT, GAITS["bound"].phase_offsets)),
        [0.0, 0.5, 0.0, 0.5])
    # Jump (.25, .25, 0, 0) to bound: an eighth of a cycle, not half.
    moves = PhaseShifts(GAITS["jump"].phase_offsets,
                        GAITS["bound"].phase_offsets, least_shift=True)
    np.testing.assert_allclose(np.abs(moves), 0.125)


def test_the_common_phase_is_each_legs_phase_less_its_offset():
    assert GaitPhase(np.mod(np.add(TROT, 0.3), 1.0), TROT) == \
        pytest.approx(0.3)
    # Round the cycle: legs just either side of phase 0.
    phase = np.mod(np.add(TROT, [0.98, 0.02, 0.02, 0.98]), 1.0)
    assert abs(WrapCycles(GaitPhase(phase, TROT))) < 1e-12


def test_trot_to_pronk_starts_with_both_shifting_legs_mid_swing_mid_blend():
    """Trot (0, .5, .5, 0) to pronk (0, 0, 0, 0): RF and LH retard by half
    a cycle. Closed form: the common phase advances A = D/2 (13/16 / T_trot
    + 3/16 / T_pronk) by mid-blend, the swing's middle of the half-blended
    pattern is m = (1 + (0.6 + 0.6)/2)/2 = 0.8, so the blend starts at
    m - 0.5 - A + 0.25, where both are at m (J = 0)."""
    pair = _Pair("trot", "pronk")
    advance = 0.2 * ((13 / 16) / 0.5 + (3 / 16) / 0.4)
    expected = np.mod(0.8 - 0.5 - advance + 0.25, 1.0)
    np.testing.assert_allclose(SwitchPhases(*pair), [expected])
    assert SwitchCost(expected, *pair) == pytest.approx(0.0, abs=1e-12)
    # Half a cycle later both shifting legs are mid-stance instead.
    assert SwitchCost(expected + 0.5, *pair) == pytest.approx(0.5)


@pytest.mark.parametrize("least_shift", [False, True])
@pytest.mark.parametrize("a", list(GAITS))
def test_the_candidates_are_the_least_cost_phases(a, least_shift):
    """J is piecewise linear: its least value on a fine grid is never
    below the candidates' (which are on its breakpoints); no candidates
    only where J is the same at every phase."""
    for b in GAITS:
        if a == b:
            continue
        pair = _Pair(a, b, least_shift=least_shift)
        phases = SwitchPhases(*pair)
        grid = [SwitchCost(p, *pair) for p in np.linspace(0, 1, 2001)]
        if phases.size == 0:
            assert max(grid) - min(grid) < 1e-9, (a, b)
            continue
        best = min(SwitchCost(p, *pair) for p in phases)
        assert best <= min(grid) + 1e-12, (a, b)
        assert best < max(grid) - 1e-9, (a, b)
        assert np.all((phases >= 0) & (phases < 1))


def test_no_shift_or_no_better_moment_no_wait():
    pair = list(_Pair("trot", "pace"))
    assert SwitchPhases(*pair).size == 0
    # Trot to pace: LH and RH both retard by half a cycle, half a cycle
    # apart: one is mid-swing when the other is mid-stance, J is the same
    # (0.25) at every moment.
    for p in np.linspace(0, 1, 11):
        assert SwitchCost(p, *pair) == pytest.approx(0.25)
    pair[1] = pair[0]
    assert SwitchPhases(*pair).size == 0
    assert SwitchWait(0.3, [], 0.5) == 0.0
    assert SwitchNow(1.0, 1.0, 0.3, np.nan, [], 0.5, 0.01)


def test_the_wait_is_to_the_next_candidate_and_at_most_one_period():
    nan = np.nan
    assert SwitchWait(0.1, [0.25, 0.75], 0.5) == pytest.approx(0.075)
    assert SwitchWait(0.8, [0.25, 0.75], 0.5) == pytest.approx(0.225)
    # First look: within half a check (0.01 of a 0.5 s cycle) either side.
    assert SwitchNow(4.0, 4.0, 0.245, nan, [0.25], 0.5, 0.01)
    assert SwitchNow(4.0, 4.0, 0.255, nan, [0.25], 0.5, 0.01)
    assert not SwitchNow(4.0, 4.0, 0.262, nan, [0.25], 0.5, 0.01)
    # Later: the span since the last check, shifted by half a check.
    assert not SwitchNow(4.01, 4.0, 0.235, 0.215, [0.25], 0.5, 0.01)
    assert SwitchNow(4.02, 4.0, 0.242, 0.235, [0.25], 0.5, 0.01)
    # A phase that ran on by more than a check (contact feedback) is
    # still caught.
    assert SwitchNow(4.02, 4.0, 0.30, 0.235, [0.25], 0.5, 0.01)
    assert not SwitchNow(4.02, 4.0, 0.30, 0.262, [0.25], 0.5, 0.01)
    # Round the cycle.
    assert SwitchNow(4.02, 4.0, 0.01, 0.97, [0.995], 0.5, 0.01)
    # One old period after the command at the latest.
    assert not SwitchNow(4.49, 4.0, 0.6, 0.58, [0.25], 0.5, 0.01)
    assert SwitchNow(4.5, 4.0, 0.6, 0.58, [0.25], 0.5, 0.01)


def test_the_supervisor_holds_while_a_gait_waits_and_through_its_blend():
    trot, pronk = GaitIndex("trot"), GaitIndex("pronk")
    holding, command = HoldForGaitBlend(False, [pronk, 0.6],
                                        [trot, -1.0, pronk], 4.1)
    assert holding and list(command) == [trot, 0.6]
    assert HoldForGaitBlend(False, [pronk, 0.6], [pronk, 4.6, pronk], 4.5)[0]
    assert not HoldForGaitBlend(False, [pronk, 0.6], [pronk, 4.6, pronk],
                                4.7)[0]
    assert HoldForGaitBlend(True, [pronk, 0.6], [pronk, 4.6, pronk], 4.7)[0]
    # A via gait (the trot, on the way to the pronk) dwelling after its
    # blend: the commander heads for the trot, nothing waits.
    holding, command = HoldForGaitBlend(False, [pronk, 0.6],
                                        [trot, 4.6, trot], 4.7)
    assert not holding and list(command) == [trot, 0.6]


# --- The commander -----------------------------------------------------------

def _PhaseCommander(phase, commands, config=None):
    """A commander with gait_switch: phase, its gait_phase input fixed."""
    config = config or CpgConfig(gait_switch="phase")
    builder = DiagramBuilder()
    source = builder.AddSystem(CommandSource(config.gait, 0.5, commands))
    commander = builder.AddSystem(CpgCommander(
        config, MakeCpgParams(config, 0.5), 0.5,
        gaits=[c.gait for c in commands if c.gait], update_period_s=0.1,
        command_times=source.command_times,
        checks_from_s=PhaseChecksFrom(config, commands)))
    builder.Connect(source.get_command_output_port(),
                    commander.get_command_input_port())
    phases = builder.AddSystem(ConstantVectorSource(np.asarray(phase, float)))
    builder.Connect(phases.get_output_port(),
                    commander.get_gait_phase_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = commander.GetMyContextFromRoot(simulator.get_context())
    return simulator, commander, context


def _OffsetBlendStart(commander, context):
    P = commander.get_targets_output_port(1).Eval(context)
    return BlendFields(P, TargetsLayout(P).offsets)[:2]


def test_a_gait_command_at_its_switch_phase_is_taken_in_at_once():
    start = SwitchPhases(*_Pair("trot", "pronk",
                                least_shift=COMMANDER_LEAST_SHIFT))[0]
    simulator, commander, context = _PhaseCommander(
        np.mod(np.add(TROT, start), 1.0),
        [CommandEvent(time_s=0.5, gait="pronk")])
    simulator.AdvanceTo(0.505)
    assert commander.Gait(context) == "pronk"
    assert _OffsetBlendStart(commander, context) == (0.5, 0.4)
    blend = commander.get_gait_blend_output_port().Eval(context)
    np.testing.assert_allclose(blend, [GaitIndex("pronk"), 0.9,
                                       GaitIndex("pronk")])


def test_a_gait_command_waits_at_most_one_old_period():
    """The phases held away from the switch phase: the trot and its speed
    run on until one trot period (0.5 s) after the command, then the pronk
    and the command's speed blend in from that check."""
    start = SwitchPhases(*_Pair("trot", "pronk",
                                least_shift=COMMANDER_LEAST_SHIFT))[0]
    simulator, commander, context = _PhaseCommander(
        np.mod(np.add(TROT, start + 0.5), 1.0),
        [CommandEvent(time_s=0.5, gait="pronk", speed_mps=0.6)])
    simulator.AdvanceTo(0.99)
    k = commander.KVector(context)
    assert k["gait"] == "trot" and k["command_mps"] == 0.5
    blend = commander.get_gait_blend_output_port().Eval(context)
    np.testing.assert_allclose(blend, [GaitIndex("trot"), -1.0,
                                       GaitIndex("pronk")])
    simulator.AdvanceTo(1.005)
    k = commander.KVector(context)
    assert k["gait"] == "pronk" and k["command_mps"] == 0.6
    t0, d = _OffsetBlendStart(commander, context)
    assert t0 == pytest.approx(1.0) and d == 0.4


def test_immediate_switch_takes_the_command_in_at_its_time():
    config = CpgConfig(gait_switch="immediate")
    start = SwitchPhases(*_Pair("trot", "pronk",
                                least_shift=COMMANDER_LEAST_SHIFT))[0]
    simulator, commander, context = _PhaseCommander(
        np.mod(np.add(TROT, start + 0.5), 1.0),
        [CommandEvent(time_s=0.5, gait="pronk")], config)
    simulator.AdvanceTo(0.505)
    assert commander.Gait(context) == "pronk"
    assert _OffsetBlendStart(commander, context) == (0.5, 0.4)


def test_phase_checks_leave_the_stride_adjustment_to_the_ticks():
    config = CpgConfig(gait_switch="phase")
    commander = CpgCommander(config, MakeCpgParams(config, 0.5), 0.5,
                             gaits=["pronk"], update_period_s=0.1,
                             command_times=[0.35],
                             checks_from_s=0.35)
    assert commander.LooksAtAdjustment(0.35)
    assert commander.LooksAtAdjustment(0.4)
    assert not commander.LooksAtAdjustment(0.36)
    immediate = CpgCommander(
        dataclasses.replace(config, gait_switch="immediate"),
        MakeCpgParams(config, 0.5), 0.5, gaits=["pronk"],
        update_period_s=0.1, command_times=[0.35],
        checks_from_s=None)
    assert immediate.LooksAtAdjustment(0.36)


def test_phase_checks_start_at_the_first_command_that_may_wait():
    phase = CpgConfig(gait_switch="phase")
    walk, bound = (CommandEvent(time_s=1.0, gait="walk"),
                   CommandEvent(time_s=3.0, gait="bound"))
    speed = CommandEvent(time_s=0.5, speed_mps=0.7)
    # Trot to walk: no moment is better (a flat J), taken in at once.
    assert PhaseChecksFrom(phase, [speed, walk]) is None
    # Then walk to bound waits.
    assert PhaseChecksFrom(phase, [bound, speed, walk]) == 3.0
    assert PhaseChecksFrom(CpgConfig(), [walk, bound]) is None


def test_the_cpg_alone_switches_at_the_closed_form_moment():
    """The CPG without a robot (no phase feedback): the trot's common
    phase is t / 0.5 s, 0 at the command at 1 s, so the pronk's blend
    starts at the check nearest to 1 + 0.5 s x (the switch phase), and
    the units take the pronk's signs in one step after it."""
    from cpg_drake.control.controller import AddCpgController
    config = CpgConfig(gait_switch="phase")
    start = SwitchPhases(*_Pair("trot", "pronk",
                                least_shift=COMMANDER_LEAST_SHIFT))[0]
    moment = 1.0 + 0.5 * start
    check = round(moment / 0.01) * 0.01
    builder = DiagramBuilder()
    cpg = AddCpgController(builder, None, None, config, 0.5,
                           [CommandEvent(time_s=1.0, gait="pronk")])
    simulator = Simulator(builder.Build())
    root = simulator.get_context()
    context = cpg.commander.GetMyContextFromRoot(root)
    simulator.AdvanceTo(check - 0.004)
    assert cpg.commander.Gait(context) == "trot"
    simulator.AdvanceTo(check + 0.004)
    assert cpg.commander.Gait(context) == "pronk"
    t0, d = _OffsetBlendStart(cpg.commander, context)
    assert t0 == pytest.approx(check) and d == 0.4
    pronk = MakeCpgParams(dataclasses.replace(config, gait="pronk"), 0.5)
    # (The hip roll's and the knee's signs differ from the trot's.)
    assert any(np.any(p.signs != q.signs)
               for p, q in zip(pronk, MakeCpgParams(config, 0.5)))
    for unit, p in zip(cpg.units, pronk):
        signs = unit.GetMyContextFromRoot(root).get_discrete_state(
            0).get_value()
        np.testing.assert_array_equal(signs, p.signs)
