"""``cpg-drake ablation``: the configurations of each module set, and a
short run that writes its table."""

import json

import pytest

from cpg_drake.studies.ablation import (MODULE_SETS, ConfigName,
                                        Configurations, RunAblation)


def test_default_modules_are_left_out_one_at_a_time():
    configs = Configurations("default")
    names = MODULE_SETS["default"]
    assert len(configs) == len(names) + 2
    assert all(configs[0].values()) and not any(configs[-1].values())
    for config, off in zip(configs[1:-1], names):
        assert [m for m, on in config.items() if not on] == [off]
    assert ConfigName(configs[2]) == "no posture"


def test_paper_reflexes_in_every_combination():
    configs = Configurations("paper")
    assert len({tuple(c.values()) for c in configs}) == 8
    assert [ConfigName(c) for c in configs][:1] == ["all on"]
    assert ConfigName(configs[-1]) == "all off"


def test_a_short_ablation_writes_its_table(tmp_path):
    result = RunAblation(tmp_path, trials=["flat_trot"], workers=0,
                         overrides={"duration_s": 0.2}, progress=False,
                         modules="paper")
    written = json.loads((tmp_path / "ablation_paper.json").read_text())
    assert written["configs"] == result["configs"]
    # The paper's preset is under the overrides: its supervisor is off.
    assert written["overrides"]["heading"]["enabled"] is False
    rows = written["table"]
    assert set(rows) == set(result["configs"])
    assert rows["no RPY"]["flat_trot"]["enabled"] == {
        "rpy": False, "collision": True, "body_balance": True}
    assert all(r["flat_trot"]["status"] == "ok" for r in rows.values())
    table = (tmp_path / "ablation_paper.md").read_text()
    assert table.startswith("| modules | flat_trot |")


def test_an_unknown_module_set_is_refused(tmp_path):
    with pytest.raises(ValueError, match="modules must be one of"):
        RunAblation(tmp_path, modules="mine")


def test_presets_load_and_an_unknown_one_is_named():
    from cpg_drake.resources import LoadPreset
    paper = LoadPreset("paper")
    assert paper["reflexes"]["rpy"]["enabled"] is True
    assert paper["heading"]["enabled"] is False
    with pytest.raises(ValueError, match=r"unknown preset 'nope'.*paper"):
        LoadPreset("nope")
