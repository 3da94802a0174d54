"""Bad input gets a clear error, failures are reported, runs reproduce."""

import json
import random

import numpy as np
import pytest
import yaml

from cpg_drake.cli import main
from cpg_drake.io import ReadJson, WriteJsonAtomic, WriteNpzAtomic
from cpg_drake.simulation.run import RunScenario
from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario

# --- Scenarios -------------------------------------------------------------


@pytest.mark.parametrize("text, field", [
    ("{terrain: {kind: rock_bars, bar_height_max_m: 0.15}}",
     "terrain.bar_height_max_m"),
    ("{terrain: {kind: rock_bars, bar_height_min_m: 0.08, "
     "bar_height_max_m: 0.05}}", "bar_height"),
    ("{reflexes: {rate_hz: 0}}", "reflexes.rate_hz"),
    ("{reflexes: {rpy: {k_rpy: -1}}}", "reflexes.rpy.k_rpy"),
    ("{reflexes: {body_balance: {mode: sideways}}}",
     "reflexes.body_balance.mode"),
    ("{reflexes: {collision: {direction: down}}}",
     "reflexes.collision.direction"),
    ("{heading: {update_period_s: 0}}", "heading.update_period_s"),
    ("{fall: {max_tilt_deg: 120}}", "fall.max_tilt_deg"),
    ("{plant_config: {time_step: -0.001}}", "plant_config.time_step"),
    ("{output: {log_period_s: 0}}", "output.log_period_s"),
])
def test_out_of_range_values_name_the_field(text, field):
    with pytest.raises(ValueError, match=field):
        LoadScenario(scenario_text=text)


def _Mutations(rng):
    """Malformed scenario texts: unknown keys, wrong types, bad values."""
    base = yaml.safe_load(DumpScenario(LoadScenario()))
    leaves = []

    def Walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                Walk(v, path + [k])
        else:
            leaves.append(path)
    Walk(base, [])
    junk = [-1e9, -1, 0, float("nan"), float("inf"), "text", [1, 2],
            {"x": 1}, None, True]
    for _ in range(80):
        data = yaml.safe_load(DumpScenario(LoadScenario()))
        kind = rng.choice(["value", "key", "nested_key"])
        path = rng.choice(leaves)
        node = data
        for k in path[:-1]:
            node = node[k]
        if kind == "value":
            node[path[-1]] = rng.choice(junk)
        elif kind == "key":
            node[path[-1] + "_typo"] = 1.0
        else:
            data[rng.choice(list(data))] = {"no_such_field": 3}
        yield yaml.safe_dump(data)


def test_fuzzed_scenarios_get_clear_errors_and_never_crash():
    rng = random.Random(0)
    rejected = 0
    for text in _Mutations(rng):
        try:
            LoadScenario(scenario_text=text)
        except ValueError as e:
            message = str(e)
            assert message and "\n" not in message.strip(), message
            rejected += 1
        # Anything but ValueError (a TypeError, KeyError, a crash) fails.
    assert rejected > 40


def test_cli_bad_input_is_one_line_and_non_zero(capsys):
    assert main(["run", "--scenario-text",
                 "{terrain: {kind: lava}}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "terrain" in err and "Traceback" \
        not in err


# --- Models and libraries --------------------------------------------------


def test_corrupt_network_and_library_files(tmp_path):
    from cpg_drake.robot.klibrary import KLibrary
    from cpg_drake.cpg.network import RecurrentNetwork
    bad = tmp_path / "x.json"
    bad.write_text("{\"W\": ")
    with pytest.raises(ValueError, match=str(bad)):
        RecurrentNetwork.Load(bad)
    npz = tmp_path / "x.npz"
    npz.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match=f"{npz}.*truncated or corrupt"):
        KLibrary.Load(npz)


def test_npz_refuses_object_arrays(tmp_path):
    with pytest.raises(TypeError, match="pickle"):
        WriteNpzAtomic(tmp_path / "a.npz", bad=np.array([{}], dtype=object))


# --- Simulation failures ---------------------------------------------------


def test_a_failing_simulation_still_writes_its_metrics(tmp_path,
                                                       monkeypatch):
    # A reflex that goes non-finite mid-run: the CpgUnit refuses it, the
    # run stops, and the metrics say why.
    from cpg_drake.control import reflexes

    original = reflexes.RpyBalanceReflex.FootVelocities

    def Poisoned(self, analysis):
        v = original(self, analysis)
        return v * np.nan if analysis.time >= 0.3 else v
    monkeypatch.setattr(reflexes.RpyBalanceReflex, "FootVelocities",
                        Poisoned)
    result = RunScenario(LoadScenario(scenario_text=(
        "{duration_s: 1.0, reflexes: {rpy: {enabled: true}}}")),
                         tmp_path, "poisoned")
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["success"] is False
    assert "non-finite reflex" in m["failure_reason"]
    assert 0.25 < m["sim_time_s"] < 0.4
    assert m["failure_reason"] == result.metrics["failure_reason"]
    assert m["scenario"] == "poisoned"


def test_cli_exits_non_zero_when_the_run_fails(tmp_path, monkeypatch):
    from pydrake.systems.analysis import Simulator

    from cpg_drake.simulation import run

    class FailingSimulator(Simulator):
        def AdvanceTo(self, t):
            raise RuntimeError("SAP solver failed to converge")
    monkeypatch.setattr(run, "Simulator", FailingSimulator)
    assert main(["run", "--duration", "0.2", "--out", str(tmp_path)]) == 1
    m = ReadJson(tmp_path / "metrics.json")
    assert m["success"] is False
    assert "SAP solver failed" in m["failure_reason"]


# --- Reproducibility -------------------------------------------------------


def test_same_scenario_gives_identical_metrics():
    text = "{duration_s: 1.0, terrain: {kind: rock_bars, seed: 3}}"
    a = RunScenario(LoadScenario(scenario_text=text)).metrics
    b = RunScenario(LoadScenario(scenario_text=text)).metrics
    timing = {"wall_time_s", "sim_wall_time_s", "realtime_factor",
              "build_time_s"}
    assert {k: v for k, v in a.items() if k not in timing} == \
        {k: v for k, v in b.items() if k not in timing}
    assert a["terrain_seed"] == 3


# --- Writes ----------------------------------------------------------------


def test_interrupted_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "metrics.json"
    WriteJsonAtomic(path, {"ok": 1})

    class Unserialisable:
        pass
    with pytest.raises(TypeError):
        WriteJsonAtomic(path, {"bad": Unserialisable()})
    assert ReadJson(path) == {"ok": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


# --- Network exposure ------------------------------------------------------


def test_meshcat_only_when_asked_and_on_localhost(tmp_path, monkeypatch):
    import pydrake.geometry as geometry

    from cpg_drake import cli
    created = []

    class FakeMeshcat:
        def __init__(self, params):
            created.append(params.host)

        def web_url(self):
            return "http://localhost:7000"

    monkeypatch.setattr(geometry, "Meshcat", FakeMeshcat)
    # A run without --meshcat/--html never opens one.
    assert main(["run", "--duration", "0.1", "--out", str(tmp_path)]) == 0
    assert created == []
    # When asked, it listens on localhost only.
    cli._MakeMeshcat()
    assert created == ["localhost"]
