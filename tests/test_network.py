import numpy as np
import pytest

from cpg_drake.cpg.gaits import GAITS, GetGait
from cpg_drake.cpg.construction import ConstructNetwork
from cpg_drake.cpg.network import (AppendixBPreset, RecurrentNetwork,
                                   TargetTrajectory)
from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
from cpg_drake.cpg.stability import (FloquetMultipliers, MeasureLimitCycle,
                                     RegulatedFloquetMultipliers)


def test_derivatives_closed_form_and_tau_is_a_rate():
    rng = np.random.default_rng(0)
    W = rng.normal(size=(8, 8))
    net = RecurrentNetwork(W=W, tau=rng.uniform(5, 20, 8),
                           alpha=rng.uniform(1, 3, 8), period=1.0)
    x = rng.normal(size=8)
    R = rng.normal(size=8)
    expected = net.tau * (-x + net.alpha * np.tanh(W @ x) + R)
    np.testing.assert_allclose(net.Derivatives(x, R), expected)
    # Running at twice the period halves every rate.
    np.testing.assert_allclose(net.Derivatives(x, R, period=2.0),
                               expected / 2)
    h = 1e-7
    J = np.stack([(net.Derivatives(x + h * e) - net.Derivatives(x - h * e))
                  / (2 * h) for e in np.eye(8)], axis=1)
    np.testing.assert_allclose(net.StateJacobian(x), J, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_constructed_network_meets_gait(gait):
    net = ConstructNetwork(gait, period=0.8)
    cycle = MeasureLimitCycle(net)
    assert cycle.oscillating
    assert cycle.max_leg_phase_error_deg() < 0.5
    assert cycle.max_leg_amplitude_error() < 0.01
    assert cycle.period == pytest.approx(0.8, rel=1e-2)
    mult = np.abs(FloquetMultipliers(net, cycle))
    assert mult[0] == pytest.approx(1.0, abs=1e-3)   # trivial multiplier
    assert np.all(mult[1:] < 0.5)


def test_period_change_scales_without_retraining():
    net = ConstructNetwork("walk", period=1.0)
    slow = RecurrentNetwork(W=net.W, tau=net.Rates(1.6), alpha=net.alpha,
                            period=1.6, phase_offsets=net.phase_offsets)
    cycle = MeasureLimitCycle(slow)
    assert cycle.period == pytest.approx(1.6, rel=2e-3)
    assert cycle.max_leg_phase_error_deg() < 0.5


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_shipped_networks_meet_the_gait_and_are_stable(gait):
    net = LoadGaitNetwork(gait)
    assert net.gait == gait
    assert net.phase_offsets == GetGait(gait).phase_offsets
    cycle = MeasureLimitCycle(net)
    assert cycle.max_leg_phase_error_deg() <= 3.0
    assert cycle.max_leg_amplitude_error() <= 0.05
    assert cycle.period == pytest.approx(net.period, rel=0.02)
    mult = np.abs(FloquetMultipliers(net, cycle))
    assert mult[0] == pytest.approx(1.0, abs=5e-3)
    assert np.all(mult[1:] < 1.0)
    # The file's record agrees with what we measure now.
    np.testing.assert_allclose(net.floquet_multipliers[:2], mult[:2],
                               atol=5e-3)


def test_appendix_b_preset():
    preset = AppendixBPreset()
    net = preset.Network()
    assert net.W.shape == (8, 8)
    np.testing.assert_allclose(net.W[:4, 4:], preset.S)
    a, b = preset.KneeCoefficients()
    assert a.shape == (4, 7)
    # Our reading: a_0 = 2.2941 rad is Eq. 4's offset (the pattern's mean).
    assert np.all(a[:, 0] == 2.2941)
    cycle = MeasureLimitCycle(net)
    # Free-running, the published W runs 0/270/180/90 deg, not a trot.
    np.testing.assert_allclose(cycle.phases_deg[:4], [0, 270, 180, 90],
                               atol=0.5)
    assert cycle.period == pytest.approx(1.0, abs=0.01)
    mult = np.abs(FloquetMultipliers(net, cycle))
    assert 0.4 < mult[1] < 0.7      # weakly attracting
    forced = np.abs(RegulatedFloquetMultipliers(net, 2.0))
    assert np.all(forced < 0.1)


def test_json_round_trip_and_bad_files(tmp_path):
    net = ConstructNetwork("trot", calibrate=False)
    path = tmp_path / "net.json"
    net.Save(path, note="x")
    back = RecurrentNetwork.Load(path)
    np.testing.assert_array_equal(back.W, net.W)
    assert back.gait == "trot"
    path.write_text(path.read_text()[:50])
    with pytest.raises(ValueError, match="not valid JSON"):
        RecurrentNetwork.Load(path)
    with pytest.raises(ValueError, match="not found"):
        RecurrentNetwork.Load(tmp_path / "missing.json")
    path.write_text('{"W": [[1]]}')
    with pytest.raises(ValueError, match="missing fields"):
        RecurrentNetwork.Load(path)


def test_bad_network_parameters():
    with pytest.raises(ValueError, match="8x8"):
        RecurrentNetwork(W=np.zeros((4, 4)), tau=1, alpha=1, period=1)
    with pytest.raises(ValueError, match="positive rates"):
        RecurrentNetwork(W=np.zeros((8, 8)), tau=-1, alpha=1, period=1)
    with pytest.raises(ValueError, match="finite"):
        RecurrentNetwork(W=np.full((8, 8), np.nan), tau=1, alpha=1, period=1)
    with pytest.raises(ValueError, match="too small"):
        ConstructNetwork("trot", alpha=0.5)


def test_target_trajectory():
    d = TargetTrajectory(np.array([0.0, 0.25]), (0, 0.5, 0.5, 0), 1.0)
    np.testing.assert_allclose(d[0], [1, -1, -1, 1, 0, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(d[1], [0, 0, 0, 0, 1, -1, -1, 1], atol=1e-12)


def test_unit_multipliers_show_the_oscillator_phases_need_the_coupling():
    """The paper's oscillators are independent clocks: a leg's phase shift
    is neutral (multiplier 1). The inter-leg coupling of the contact-driven
    phase makes it decay as exp(-k T)."""
    from cpg_drake.cpg.stability import UnitFloquetMultipliers
    net = LoadGaitNetwork("trot", "trained", 0.5)
    free = np.abs(UnitFloquetMultipliers(net, 2.0, 0.0, period=0.5,
                                         transient_periods=6,
                                         steps_per_period=300))
    np.testing.assert_allclose(free[:4], 1.0, atol=1e-6)
    assert free[4] < 0.1                      # the regulated network
    coupled = np.abs(UnitFloquetMultipliers(net, 2.0, 4.0, period=0.5,
                                            transient_periods=6,
                                            steps_per_period=300))
    assert coupled[0] == pytest.approx(1.0, abs=1e-6)   # the common phase
    np.testing.assert_allclose(coupled[1:4], np.exp(-4.0 * 0.5), rtol=1e-3)
    assert np.all(coupled[4:] < 0.1)
