import numpy as np
import pytest

from cpg_drake.cpg.fourier import FourierSeries


def _Known(t, T):
    w = 2 * np.pi / T
    return 1.5 + 0.3 * np.cos(w * t) - 0.2 * np.sin(w * t) + 0.05 * np.cos(
        3 * w * t + 0.4) + 0.01 * np.sin(6 * w * t)


def test_exact_on_band_limited_signal():
    T = 0.8
    t = np.arange(64) * T / 64
    fs = FourierSeries.FromSamples(_Known(t, T), T)
    assert fs.num_harmonics == 6
    # a_0 is the mean (Eq. 4's offset), not twice the mean.
    assert fs.a[0] == pytest.approx(1.5)
    assert fs.a[1] == pytest.approx(0.3)
    assert fs.b[1] == pytest.approx(-0.2)
    assert fs.a[3] == pytest.approx(0.05 * np.cos(0.4))
    assert fs.b[3] == pytest.approx(-0.05 * np.sin(0.4))
    tt = np.linspace(0, 3 * T, 777)
    np.testing.assert_allclose(fs.Evaluate(tt), _Known(tt, T), atol=1e-12)


def test_derivative_and_phase_offset():
    T = 1.0
    fs = FourierSeries.FromFunction(lambda t: _Known(t, T), T)
    t = np.linspace(0, 1, 101)
    h = 1e-6
    fd = (fs.Evaluate(t + h) - fs.Evaluate(t - h)) / (2 * h)
    np.testing.assert_allclose(fs.EvaluateDerivative(t), fd, atol=1e-6)
    np.testing.assert_allclose(fs.Evaluate(t, 0.25), _Known(t + 0.25, T),
                               atol=1e-12)


def test_reconstruction_error_of_non_band_limited_pattern():
    # A smooth but not band-limited pattern: six harmonics approximate it.
    T = 1.0
    q = lambda t: np.exp(np.sin(2 * np.pi * t))  # noqa: E731
    fs = FourierSeries.FromFunction(q, T)
    t = np.linspace(0, 1, 1000)
    err = np.max(np.abs(fs.Evaluate(t) - q(t)))
    assert 1e-6 < err < 1e-3


def test_least_squares_matches_uniform():
    T = 1.0
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2, 200))
    fs = FourierSeries.FromSamples(_Known(t, T), T, times=t)
    ref = FourierSeries.FromFunction(lambda t: _Known(t, T), T)
    np.testing.assert_allclose(fs.a, ref.a, atol=1e-10)
    np.testing.assert_allclose(fs.b, ref.b, atol=1e-10)


def test_repeated_endpoint_is_dropped():
    T = 1.0
    t = np.linspace(0, T, 65)  # includes t = T
    fs = FourierSeries.FromSamples(_Known(t, T), T)
    assert fs.a[1] == pytest.approx(0.3)


def test_bad_input():
    with pytest.raises(ValueError, match="non-finite"):
        FourierSeries.FromSamples([0.0, np.nan] + [0.0] * 20, 1.0)
    with pytest.raises(ValueError, match="at least 13 samples"):
        FourierSeries.FromSamples(np.zeros(10), 1.0)
    for T in (0.0, -1.0, np.inf, "x"):
        with pytest.raises(ValueError, match="period"):
            FourierSeries.FromSamples(np.zeros(50), T)
    with pytest.raises(ValueError, match="not periodic"):
        FourierSeries.FromSamples(np.linspace(0, 1, 50), 1.0)
    with pytest.raises(ValueError, match="distinct phases"):
        FourierSeries.FromSamples(np.zeros(20), 1.0, times=np.zeros(20))
