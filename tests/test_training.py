import numpy as np
import pytest

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.cpg.training import (Pack, PaperRecursionStep,
                                RolloutWithSensitivities, TrainingConfig,
                                TrainNetwork, Unpack)


def _Problem(seed=1, B=2, H=25):
    rng = np.random.default_rng(seed)
    theta = Pack(rng.normal(0, 0.3, (8, 8)), rng.uniform(10, 20, 8),
                 rng.uniform(1, 3, 8))
    return theta, rng.normal(size=(B, 8)), rng.normal(size=(B, H, 8))


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_rtrl_gradient_matches_finite_differences(method):
    theta, x0, targets = _Problem()
    dt = 0.01
    _, grad, _ = RolloutWithSensitivities(theta, x0, targets, dt, method)
    fd = np.empty_like(theta)
    h = 1e-6
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = h
        fd[i] = (RolloutWithSensitivities(theta + e, x0, targets, dt,
                                          method)[0] -
                 RolloutWithSensitivities(theta - e, x0, targets, dt,
                                          method)[0]) / (2 * h)
    # W, tau and alpha blocks all checked.
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-9)


def test_vectorised_recursion_is_the_papers_p_q_r():
    theta, x0, _ = _Problem()
    W, tau, alpha = Unpack(theta)
    dt = 0.005
    x = x0[0]
    p, q, r = np.zeros((8, 8, 8)), np.zeros((8, 8)), np.zeros((8, 8))
    steps = 7
    for _ in range(steps):
        x, p, q, r = PaperRecursionStep(W, tau, alpha, x, p, q, r, dt)
    # Recover the sensitivities from the vectorised code by differentiating
    # a loss that picks out x_k at the last step.
    for k in range(8):
        theta_grad = _SensitivityOfLastState(theta, x0[:1], steps, dt, k)
        np.testing.assert_allclose(theta_grad[:64].reshape(8, 8), p[k],
                                   atol=1e-12)
        np.testing.assert_allclose(theta_grad[64:72], q[k], atol=1e-12)
        np.testing.assert_allclose(theta_grad[72:], r[k], atol=1e-12)


def _SensitivityOfLastState(theta, x0, steps, dt, k):
    # d x_k(steps)/d theta via the linearity of the gradient in the error.
    import cpg_drake.cpg.training as tr
    W, tau, alpha = Unpack(theta)
    x = x0.copy()
    S = np.zeros((1, 8, theta.size))
    for _ in range(steps):
        f, h = tr._Vector(W, tau, alpha, x, 0.0)
        dS = tr._StageSensitivity(W, tau, alpha, x, h, 0.0, S)
        x, S = x + dt * f, S + dt * dS
    return S[0, k]


def test_trains_from_random_initialisation():
    result = TrainNetwork("pronk", 1.0, TrainingConfig(seed=4))
    assert result.converged
    assert result.cycle.max_leg_phase_error_deg() <= 3.0
    assert result.cycle.max_leg_amplitude_error() <= 0.05
    assert result.loss_history[-1] < result.loss_history[0]


@pytest.mark.slow
@pytest.mark.parametrize("gait", sorted(GAITS))
def test_every_gait_trains_from_random_initialisation(gait):
    result = TrainNetwork(gait, 1.0, TrainingConfig(seed=7))
    assert result.converged, result.cycle.Summary()
    assert result.cycle.max_leg_phase_error_deg() <= 3.0
    assert result.cycle.max_leg_amplitude_error() <= 0.05


def test_bad_training_settings():
    with pytest.raises(ValueError, match="Unknown RTRL method"):
        TrainNetwork("trot", config=TrainingConfig(method="bptt"))
    with pytest.raises(ValueError, match="Unknown optimizer"):
        TrainNetwork("trot", config=TrainingConfig(optimizer="sgd2"))
