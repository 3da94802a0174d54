import pytest

from cpg_drake.simulation.scenarios import (DumpScenario, LoadScenario, Scenario,
                                 ScenarioNames)


def test_defaults_are_the_main_job():
    s = LoadScenario()
    assert s.cpg.gait == "trot" and s.speed_mps == 1.0
    assert s.duration_s == 10.0 and s.terrain.kind == "flat"
    assert s.plant_config.time_step == 0.001
    assert s.plant_config.discrete_contact_approximation == "sap"


def test_every_named_scenario_loads():
    names = ScenarioNames()
    assert {"flat_trot", "flat_walk", "speed_change", "gait_change"} <= \
        set(names)
    for name in names:
        s = LoadScenario(None, name)
        assert isinstance(s, Scenario) and s.description


def test_scenario_text_overrides_and_round_trips():
    s = LoadScenario(None, "flat_trot", "{speed_mps: 0.55, cpg: {gait: walk,"
                     " step_height_m: 0.06}}")
    assert s.speed_mps == 0.55 and s.cpg.gait == "walk"
    assert s.duration_s == 20.0            # from the named scenario
    text = DumpScenario(s)
    again = LoadScenario(scenario_text=text)
    assert DumpScenario(again) == text


@pytest.mark.parametrize("text, message", [
    ("{speed: 1}", "speed"),                          # unknown key
    ("{cpg: {gaitt: trot}}", "gaitt"),                # nested unknown key
    ("{duration_s: long}", "duration_s = .long.: expected a number"),
    ("{duration_s: -1}", "duration_s = -1.0 is out of range"),
    ("{duration_s: 0}", "duration_s"),
    ("{speed_mps: 3.0}", "speed_mps = 3.0 .*k-library range"),
    ("{cpg: {gait: gallop}}", "cpg.gait = 'gallop'"),
    ("{cpg: {step_height_m: 0.3}}", "step_height_m"),
    ("{terrain: {kind: lava}}", "kind"),
    ("{terrain: {friction: 0}}", "friction"),
    ("{robot: {friction: -1}}", "friction"),
    ("{pushes: [{duration_s: 0}]}", "a push needs a duration"),
    ("{commands: [{time_s: 99}]}", "commands\\[0\\].time_s"),
    ("{commands: [{time_s: 1, gait: skip}]}", "gait"),
    ("{speed_mps: .nan}", "speed_mps"),
    ("{cpg: {implementation: leaf_system}}", "implementation"),  # removed
    ("{seed: 3}", "seed"),                            # removed: it did nothing
    ("[1, 2", "not valid YAML"),
])
def test_bad_scenarios_are_rejected_with_the_field(text, message):
    with pytest.raises(ValueError, match=message):
        LoadScenario(scenario_text=text)


def test_unknown_scenario_name_lists_the_choices():
    with pytest.raises(ValueError, match="unknown scenario 'flat_trott'.*"
                                         "flat_trot"):
        LoadScenario(None, "flat_trott")
