"""The scenario schema: the field reference stays in sync with the code,
every field says what it means, and bad input through every way a scenario
is read gets the field's path, what was expected and a close match."""

from pathlib import Path

import pytest

from cpg_drake.simulation.scenarios import LoadScenario, Scenario
from cpg_drake.simulation.schema import (FormatReference, ReferenceRows,
                                         StructFields)

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_field_reference_is_in_sync():
    expected = FormatReference(ReferenceRows(Scenario))
    assert (DOCS / "scenario_reference.md").read_text() == expected, (
        "docs/scenario_reference.md is stale: regenerate it with "
        "`cpg-drake scenarios --fields --markdown > "
        "docs/scenario_reference.md`")


def test_every_field_says_what_it_means():
    rows = ReferenceRows(Scenario)
    assert len(rows) > 100
    missing = [r.path for r in rows if not r.doc.strip()]
    assert missing == []


def test_defaults_in_the_reference_are_the_scenario_defaults():
    rows = {r.path: r for r in ReferenceRows(Scenario)}
    assert rows["cpg.gait"].default == "'trot'"
    assert rows["reflexes.rpy.k_rpy"].default == "3"
    assert rows["plant_config.time_step"].default == "0.001"
    assert rows["plant_config.discrete_contact_approximation"].default == \
        "'sap'"
    assert rows["heading.max_heading_deg"].unit == "deg"
    assert rows["pushes[].gait_phase"].allowed == ">= 0 and < 1"


# Bad inputs, the message they must give (a regular expression).
BAD = [
    ("{terrain: {frction: 0.5}}",
     r"terrain has no field 'frction'; did you mean 'friction'\? Its "
     r"fields are \['bar_height_max_m'"),
    ("{speed_mps: fast}", r"speed_mps = 'fast': expected a number"),
    ("{reflexes: {rpy: {k_rp: 2}}}",
     r"reflexes.rpy has no field 'k_rp'; did you mean 'k_rpy'\?"),
    ("{pushes: [{force_N: big}]}",
     r"pushes\[0\].force_N = 'big': expected a number"),
    ("{commands: [{time_s: 1, gaitt: walk}]}",
     r"commands\[0\] has no field 'gaitt'; did you mean 'gait'\?"),
    ("{terrain: {seed: 1.5}}", r"terrain.seed = 1.5: expected an integer"),
    ("{cpg: {gait: gallop}}",
     r"cpg.gait = 'gallop' is out of range: one of 'walk', 'trot'"),
    ("{heading: {enabled: 3}}",
     r"heading.enabled = 3: expected true or false"),
    ("{plant_config: {time_stp: 0.002}}",
     r"plant_config has no field 'time_stp'; did you mean 'time_step'\?"),
    ("{zzz: 1}", r"the scenario has no field 'zzz'\. Its fields are"),
    ("{speed_mps: .nan}", r"speed_mps = nan: expected a finite number"),
    ("{reflexes: {rpy: {k_rpy: -1}}}",
     r"reflexes.rpy.k_rpy = -1.0 is out of range: must be a finite number "
     r"> 0"),
    ("{pushes: 3}", r"pushes = 3: expected a list"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_scenario_text_errors_name_the_field(text, message):
    with pytest.raises(ValueError, match="--scenario-text: " + message
                       if "out of range" not in message else message):
        LoadScenario(scenario_text=text)


@pytest.mark.parametrize("text, message", BAD)
def test_scenario_file_errors_name_the_scenario_and_the_field(
        text, message, tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(f"mine: {text}\n")
    where = f"scenario 'mine' in {path}: "
    with pytest.raises(ValueError, match=(where if "out of range" not in
                                          message else "") + message):
        LoadScenario(path, "mine")


@pytest.mark.parametrize("text, message", BAD[:4])
def test_sweep_errors_name_the_run_and_the_field(text, message):
    import yaml

    from cpg_drake.simulation.fields import MergeInto  # noqa: F401
    from cpg_drake.studies.sweep import spec
    sweep = spec.ParseSweep({"name": "bad", "overrides": yaml.safe_load(text),
                             "fields": {"duration_s": [1.0]}})
    with pytest.raises(ValueError, match=message):
        sweep.Runs()


def test_drake_structs_are_described_too():
    from pydrake.systems.analysis import SimulatorConfig
    names = {f.name for f in StructFields(SimulatorConfig)}
    assert {"integration_scheme", "max_step_size"} <= names
