"""The constructed initialiser of the Eq. 3 network: W built directly from a
gait's leg phases (a rank-2 scaled rotation on the plane of the target
orbit), training-free or as RTRL's starting point.
"""

from __future__ import annotations

import numpy as np

from cpg_drake.cpg.gaits import Gait, GetGait
from cpg_drake.cpg.network import RecurrentNetwork
from cpg_drake.cpg.stability import MeasureLimitCycle


def PlaneBasis(phase_offsets):
    """Orthonormal Û, V̂ spanning the target orbit's plane, each shape (8,).

    The target orbit is d(t) = 2 (cos ωt Û + sin ωt V̂), with
    Û = [cos ψ; sin ψ]/2 and V̂ = [-sin ψ; cos ψ]/2, ψ the leg phases.
    """
    psi = 2.0 * np.pi * np.asarray(phase_offsets, dtype=float)
    U = np.concatenate([np.cos(psi), np.sin(psi)]) / 2.0
    V = np.concatenate([-np.sin(psi), np.cos(psi)]) / 2.0
    return U, V


def _DescribingGain(G: float) -> float:
    """First-harmonic gain N(G) of tanh(G cos θ): (1/πG)∫tanh(G cos θ)cos θ."""
    theta = np.linspace(0.0, 2.0 * np.pi, 512, endpoint=False)
    if G < 1e-9:
        return 1.0
    return float(2.0 * np.mean(np.tanh(G * np.cos(theta)) * np.cos(theta)) / G)


def ConstructNetwork(gait: Gait | str, period: float = 1.0,
                     tau_period_product: float = 17.7938,
                     alpha: float = 2.5, calibrate: bool = True,
                     ) -> RecurrentNetwork:
    """Builds W directly from a gait's phases (no training).

    W = σ (ÛÛᵀ + V̂V̂ᵀ) + ρ (V̂Ûᵀ - ÛV̂ᵀ) is rank 2 and acts on the plane of
    the target orbit as the scaled rotation σI + ρJ: its eigenvalues σ ± iρ
    make the linearised network τ(-1 + ασ) ± iτaρ, so ρ sets the frequency
    and ασ slightly above 1 (σ slightly above the decay rate 1/α) gives a
    growing spiral that the tanh saturation turns into a stable limit
    cycle. σ and ρ are first chosen by the describing function of tanh so
    that the cycle has unit amplitude and period T, then (``calibrate``)
    corrected on the simulated 8-neuron cycle.

    Args:
        gait: A Table I gait or its name.
        period: T (s).
        tau_period_product: τ·T; the paper's App. B has τ = 17.79 at T = 1 s.
        alpha: α for every neuron. Smaller α means more saturation and a
            more strongly attracting cycle; 2.5 gives ασ ≈ 1.07.
    """
    if isinstance(gait, str):
        gait = GetGait(gait)
    if not (np.isfinite(period) and period > 0):
        raise ValueError(f"period must be positive, got {period!r}")
    tau = tau_period_product / period
    omega = 2.0 * np.pi / period
    k = np.hypot(1.0, omega / tau)
    if alpha <= np.pi * k / 4.0:
        raise ValueError(f"alpha={alpha} is too small for a limit cycle "
                         f"(need alpha > {np.pi * k / 4:.3f})")
    # Describing-function balance for unit neuron amplitude: α σ N(σ k) = 1
    # and ρ = σ ω / τ (the first harmonic of Eq. 3 on the orbit's plane).
    sigma = _SigmaForAmplitude(1.0, alpha, k)
    rho = sigma * omega / tau
    net = _RotationNetwork(gait, period, tau, alpha, sigma, rho)
    if not calibrate:
        return net
    # The 8-neuron cycle is not exactly planar (tanh acts per neuron), so
    # correct σ and ρ on the simulated cycle: the amplitude error is mapped
    # through the describing function, the period error through ω ∝ ρ/σ.
    target_amp = 1.0
    for _ in range(8):
        cycle = MeasureLimitCycle(net, transient_periods=10,
                                  measure_periods=3, steps_per_period=300)
        if not cycle.oscillating:
            raise RuntimeError("constructed network does not oscillate")
        amp = float(np.mean(cycle.amplitudes[:4]))
        if abs(amp - 1.0) < 1e-3 and abs(cycle.period / period - 1) < 1e-3:
            break
        target_amp /= amp
        new_sigma = _SigmaForAmplitude(target_amp, alpha, k)
        rho *= (new_sigma / sigma) * (cycle.period / period)
        sigma = new_sigma
        net = _RotationNetwork(gait, period, tau, alpha, sigma, rho)
    return net


def _SigmaForAmplitude(amplitude, alpha, k):
    """σ whose describing-function cycle has neuron amplitude ``amplitude``.

    Solves α σ N(σ k A) = 1 by bisection; α σ N(σ k A) increases with σ.
    """
    lo, hi = 1.0 / alpha, 1.0 / alpha
    while alpha * hi * _DescribingGain(hi * k * amplitude) <= 1.0:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if alpha * mid * _DescribingGain(mid * k * amplitude) > 1.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def _RotationNetwork(gait, period, tau, alpha, sigma, rho):
    U, V = PlaneBasis(gait.phase_offsets)
    W = sigma * (np.outer(U, U) + np.outer(V, V)) + rho * (
        np.outer(V, U) - np.outer(U, V))
    return RecurrentNetwork(W=W, tau=tau, alpha=alpha, period=period,
                            phase_offsets=gait.phase_offsets, gait=gait.name)
