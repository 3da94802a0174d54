import json

import numpy as np
import pytest

from cpg_drake.cli import main
from cpg_drake.cpg.perturbation import (CASES, InputEnd, NeuronInputs,
                                    PerturbationConfig)


def test_inputs_follow_the_paper():
    config = PerturbationConfig()
    t = np.arange(0, 3, 0.001)
    u = NeuronInputs("all", config, 1.0, t)
    assert u[0].max() == 2000.0
    assert np.sum(u[0] > 0) == 1                  # a 1 ms pulse at t = 2 s
    assert t[np.argmax(u[0])] == pytest.approx(2.0)
    inside = (t >= 1) & (t < 2)
    assert np.all(u[1, inside] == -20.0) and np.all(u[1, ~inside] == 0)
    np.testing.assert_allclose(u[2, inside], 40 * (t[inside] - 1))
    np.testing.assert_allclose(u[3, inside],
                               20 * np.exp(np.sin(2 * np.pi * t[inside])))
    assert InputEnd("impact", config) == pytest.approx(2.001)
    with pytest.raises(ValueError, match="Unknown perturbation case"):
        NeuronInputs("kick", config, 1.0, t)


def test_perturb_command_recovers_within_one_and_a_half_periods(tmp_path):
    assert main(["perturb", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "perturb.png").stat().st_size > 10_000
    assert metrics["period_s"] == 1.0
    assert [c["name"] for c in metrics["cases"]] == list(CASES)
    assert metrics["steady_state_rmse_rad"] < 5e-3
    assert metrics["max_recovery_periods"] <= 1.5
    assert metrics["success"] and metrics["failure_reason"] is None
    for case in metrics["cases"]:
        assert case["recovered"]
        assert case["max_deviation_rad"] > metrics["tolerance_rad"]
        # Continuity: the output is a state, never a jump. Even the 2000
        # rad/s impact moves the knee at a bounded rate (κ·2000 rad/s).
        assert case["max_output_rate_rad_s"] < 250.0


def test_perturb_command_bad_input(capsys):
    assert main(["perturb", "--network", "trained", "--regulation-gain",
                 "-1", "--out", "/tmp/never"]) == 2
    err = capsys.readouterr().err
    assert "regulation_gain" in err and "\n" == err[-1]


def test_a_phase_kick_is_undone_only_with_the_phase_coupling():
    """The paper's oscillators are independent clocks: a kick of one leg's
    phase stays. The contact-driven phase's coupling restores the gait's
    phase relations."""
    from cpg_drake.cpg.gaits import GetGait
    from cpg_drake.cpg.network import AppendixBPreset
    from cpg_drake.cpg.params import CpgParams
    from cpg_drake.cpg.perturbation import (PHASE_CASE,
                                            RunPerturbationExperiment)
    from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
    a, b = AppendixBPreset().KneeCoefficients()
    params = CpgParams(network=LoadGaitNetwork("trot"), a=a, b=b, period=1.0,
                       phase_offsets=GetGait("trot").phase_offsets,
                       reflex_gain_floor=0.05)
    cases = (PHASE_CASE,)
    free, _ = RunPerturbationExperiment(
        params, PerturbationConfig(), cases=cases)
    coupled, _ = RunPerturbationExperiment(
        params, PerturbationConfig(phase_coupling_per_s=4.0),
        cases=cases)
    assert not free["all_recovered"]
    assert coupled["all_recovered"]
    assert coupled["cases"][0]["recovery_periods"] < 1.0
