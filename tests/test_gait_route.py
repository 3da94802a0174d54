"""Gait changes through a via gait (``cpg.gait_routes``): the rule on its own,
the config's checks, and the commander taking a bound-to-walk command
through the trot (fixed input ports, events)."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from cpg_drake.control.commands import CommandEvent, CommandSource, GaitIndex
from cpg_drake.control.cpg_commander import (CommanderChecksFrom,
                                             CpgCommander, CpgConfig,
                                             MakeCpgParams)
from cpg_drake.control.gait_route import (GaitRoute, GaitRoutesConfig,
                                          RouteChecksFrom,
                                          RouteCommand, RoutedGaits)
from cpg_drake.simulation.scenarios import LoadScenario

VIA = GaitRoutesConfig(bound=GaitRoute("trot"),
                       jump=GaitRoute("pace", ["bound"]))
DIRECT = GaitRoutesConfig(bound=GaitRoute(), jump=GaitRoute())
WALK, TROT, PACE, BOUND = (float(GaitIndex(g))
                           for g in ("walk", "trot", "pace", "bound"))


def _Route(t, gait, in_force, routed, blend_end, via=VIA, dwell=0.4):
    command, routed = RouteCommand(t, [GaitIndex(gait), 0.5], in_force,
                                   routed, blend_end, via, dwell)
    return float(command[0]), float(command[1]), routed


def test_a_change_out_of_the_bound_heads_for_its_via_gait_first():
    assert _Route(4.0, "walk", "bound", False, -np.inf) == (TROT, 0.5, True)
    # Still in the bound (a phase wait, say): still heading for the trot.
    assert _Route(4.05, "walk", "bound", True, -np.inf) == (TROT, 0.5, True)


def test_the_via_gait_dwells_after_its_blend_then_the_command_goes_on():
    # The trot's blend ends at 4.4; it runs 0.4 s more.
    assert _Route(4.2, "walk", "trot", True, 4.4) == (TROT, 0.5, True)
    assert _Route(4.79, "walk", "trot", True, 4.4) == (TROT, 0.5, True)
    assert _Route(4.8, "walk", "trot", True, 4.4) == (WALK, 0.5, False)


def test_changes_to_the_via_gait_and_out_of_direct_gaits_are_direct():
    assert _Route(4.0, "trot", "bound", False, -np.inf) == (TROT, 0.5, False)
    assert _Route(4.0, "bound", "walk", False, -np.inf) == (BOUND, 0.5,
                                                            False)
    # A trot the user commanded (not routed) changes at once.
    assert _Route(4.1, "walk", "trot", False, 4.4) == (WALK, 0.5, False)
    # No via configured: direct.
    assert _Route(4.0, "walk", "bound", False, -np.inf,
                  via=DIRECT) == (WALK, 0.5, False)
    # Out of the jump: through the pace, but to the bound directly.
    assert _Route(4.0, "walk", "jump", False, -np.inf) == (PACE, 0.5, True)
    assert _Route(4.0, "bound", "jump", False, -np.inf) == (BOUND, 0.5,
                                                            False)


def test_a_command_back_to_the_via_gait_ends_the_route():
    assert _Route(4.5, "trot", "trot", True, 4.4) == (TROT, 0.5, False)


def test_via_chains_and_unknown_gaits_are_rejected_by_name():
    with pytest.raises(ValueError,
                       match=r"cpg\.gait_routes\.bound\.via.*no chains"):
        GaitRoutesConfig(bound=GaitRoute("jump")).Validate()
    with pytest.raises(ValueError, match=r"cpg\.gait_routes\.walk\.via"):
        GaitRoutesConfig(walk=GaitRoute("gallop")).Validate()
    with pytest.raises(ValueError,
                       match=r"cpg\.gait_routes\.jump\.direct_to\[1\]"):
        GaitRoutesConfig(jump=GaitRoute("pace", ["bound", "gallop"])
                         ).Validate()
    GaitRoutesConfig().Validate()
    GaitRoutesConfig(bound=GaitRoute("bound")).Validate()   # itself: direct
    with pytest.raises(ValueError, match=r"cpg\.gait_routes\.bound\.via"):
        LoadScenario(scenario_text="{cpg: {gait_routes: {bound: {via: "
                     "gallop}}}}")
    # A scenario sets one field of a route; the rest keep their defaults.
    routes = LoadScenario(scenario_text="{cpg: {gait_routes: {jump: {via: "
                          "trot}}}}").cpg.gait_routes
    assert routes.jump == GaitRoute("trot", ["bound"])
    assert routes.bound == GaitRoute("trot")


def test_the_via_gaits_are_loaded_and_checked_from_the_first_route():
    commands = [CommandEvent(time_s=2.0, speed_mps=0.6),
                CommandEvent(time_s=5.0, gait="walk"),
                CommandEvent(time_s=3.0, gait="bound")]
    assert RoutedGaits(VIA, "trot", ["bound", "walk"]) == ["trot"]
    assert RoutedGaits(VIA, "trot", ["bound", "trot"]) == []
    assert RouteChecksFrom(VIA, "trot", commands) == 5.0
    assert RouteChecksFrom(VIA, "bound", [CommandEvent(
        time_s=3.0, gait="trot")]) is None
    config = CpgConfig(gait_routes=VIA)
    assert CommanderChecksFrom(config, commands) == 5.0
    assert CommanderChecksFrom(dataclasses.replace(
        config, gait_routes=DIRECT), commands) is None


def test_the_commander_takes_bound_to_walk_through_the_trot():
    """A walk commanded at 1 s in the bound: the trot blends in at once
    (0.4 s), runs 0.4 s, and the walk's blend starts at the first check
    at or after 1.8 s; the gait_blend output heads for the trot, then the
    walk."""
    config = CpgConfig(gait="bound", gait_routes=VIA)
    commands = [CommandEvent(time_s=1.0, gait="walk")]
    builder = DiagramBuilder()
    source = builder.AddSystem(CommandSource(config.gait, 0.5, commands))
    commander = builder.AddSystem(CpgCommander(
        config, MakeCpgParams(config, 0.5), 0.5, gaits=["walk", "trot"],
        update_period_s=0.1, command_times=source.command_times,
        checks_from_s=CommanderChecksFrom(config, commands)))
    builder.Connect(source.get_command_output_port(),
                    commander.get_command_input_port())
    simulator = Simulator(builder.Build())
    context = commander.GetMyContextFromRoot(simulator.get_context())
    blend = commander.get_gait_blend_output_port()
    simulator.AdvanceTo(0.99)
    np.testing.assert_allclose(blend.Eval(context), [BOUND, -1.0, BOUND])
    simulator.AdvanceTo(1.005)
    assert commander.Gait(context) == "trot"
    np.testing.assert_allclose(blend.Eval(context), [TROT, 1.4, TROT])
    simulator.AdvanceTo(1.795)
    assert commander.Gait(context) == "trot"
    simulator.AdvanceTo(1.805)
    assert commander.Gait(context) == "walk"
    np.testing.assert_allclose(blend.Eval(context), [WALK, 2.2, WALK])
