"""Truncated Fourier series of a periodic joint pattern (Eq. 2 of the paper).

Convention for the constant term. Eq. 2 writes a_0 with the factor 2/T, as
for the other terms, while Eq. 4 adds a_0 as the offset of the output. We
follow Eq. 4, which is what the CPG computes: ``a[0]`` is the *mean* of the
pattern, (1/T)∫q dt, so that

    θ(t) = a_0 + Σ_{n=1..N} a_n cos(ω_n t) + b_n sin(ω_n t),  ω_n = 2πn/T.

The published Appendix B coefficients are read the same way (a_0 = 2.2941 rad
is the knee offset), see ``cpg_drake.cpg.network.AppendixBPreset``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

DEFAULT_NUM_HARMONICS = 6


@dataclasses.dataclass(frozen=True)
class FourierSeries:
    """θ(t) = a_0 + Σ a_n cos(2πn t/T) + b_n sin(2πn t/T), n = 1..N.

    Attributes:
        a: Cosine coefficients a_0..a_N (a_0 is the mean), shape (N+1,).
        b: Sine coefficients b_0..b_N (b_0 is always 0), shape (N+1,).
        period: T in seconds.
    """

    a: np.ndarray
    b: np.ndarray
    period: float

    def __post_init__(self):
        a = np.array(self.a, dtype=float).reshape(-1)
        b = np.array(self.b, dtype=float).reshape(-1)
        if a.shape != b.shape or a.size < 1:
            raise ValueError(
                f"FourierSeries: a and b must have the same length N+1 >= 1, "
                f"got {a.size} and {b.size}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ValueError("FourierSeries: coefficients must be finite")
        _CheckPeriod(self.period)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "period", float(self.period))

    @property
    def num_harmonics(self) -> int:
        return self.a.size - 1

    @classmethod
    def FromSamples(cls, q, period: float,
                    num_harmonics: int = DEFAULT_NUM_HARMONICS,
                    times=None, check_periodic: bool = True) -> "FourierSeries":
        """Decomposes samples of one period of a pattern into N harmonics.

        Args:
            q: Pattern samples. Without ``times`` they are taken as uniformly
                spaced over [0, T) (endpoint excluded; a repeated endpoint
                q(T) = q(0) is detected and dropped), and the coefficients
                are the exact discrete Fourier integrals.
            period: T > 0, seconds.
            num_harmonics: N >= 0.
            times: Optional sample times; then the coefficients are the least
                squares fit, which needs at least 2N+1 distinct phases.
            check_periodic: Reject uniform samples whose wrap-around step
                (last sample back to the first) is much larger than every
                step between samples, which means the samples do not cover
                one period of a periodic function.

        Raises:
            ValueError: non-finite samples, non-positive period, too few
                samples for N harmonics, or (with ``check_periodic``) a
                pattern that is not periodic over ``period``.
        """
        _CheckPeriod(period)
        if int(num_harmonics) != num_harmonics or num_harmonics < 0:
            raise ValueError(
                f"num_harmonics must be a non-negative integer, got "
                f"{num_harmonics!r}")
        num_harmonics = int(num_harmonics)
        q = np.asarray(q, dtype=float).reshape(-1)
        if not np.all(np.isfinite(q)):
            bad = int(np.flatnonzero(~np.isfinite(q))[0])
            raise ValueError(
                f"Pattern has non-finite samples (first at index {bad}: "
                f"{q[bad]})")
        need = 2 * num_harmonics + 1
        omega = 2.0 * np.pi / period
        n = np.arange(num_harmonics + 1)
        if times is None:
            if q.size >= 2 and q.size - 1 >= need and _IsRepeatedEndpoint(q):
                q = q[:-1]
            if q.size < need:
                raise ValueError(
                    f"{num_harmonics} harmonics need at least {need} samples "
                    f"per period, got {q.size}")
            if check_periodic:
                _CheckPeriodicSamples(q)
            M = q.size
            t = np.arange(M) * period / M
            C = np.cos(np.outer(n, omega * t))
            S = np.sin(np.outer(n, omega * t))
            a = 2.0 / M * C @ q
            b = 2.0 / M * S @ q
            a[0] *= 0.5
            if num_harmonics > 0 and 2 * num_harmonics == M:
                a[-1] *= 0.5  # the Nyquist term appears once, not twice
            b[0] = 0.0
            return cls(a=a, b=b, period=period)
        t = np.asarray(times, dtype=float).reshape(-1)
        if t.shape != q.shape:
            raise ValueError(
                f"times and q must have the same length, got {t.size} and "
                f"{q.size}")
        if not np.all(np.isfinite(t)):
            raise ValueError("Sample times must be finite")
        distinct = np.unique(np.round(np.mod(t, period) / period, 12) % 1.0)
        if distinct.size < need:
            raise ValueError(
                f"{num_harmonics} harmonics need samples at at least {need} "
                f"distinct phases, got {distinct.size}")
        A = np.hstack([np.cos(np.outer(omega * t, n)),
                       np.sin(np.outer(omega * t, n[1:]))])
        coef, *_ = np.linalg.lstsq(A, q, rcond=None)
        a = coef[:num_harmonics + 1]
        b = np.concatenate([[0.0], coef[num_harmonics + 1:]])
        return cls(a=a, b=b, period=period)

    @classmethod
    def FromFunction(cls, q_of_t, period: float,
                     num_harmonics: int = DEFAULT_NUM_HARMONICS,
                     num_samples: int = 512) -> "FourierSeries":
        """Samples a callable q(t) uniformly over one period and decomposes it."""
        t = np.arange(num_samples) * period / num_samples
        return cls.FromSamples(np.asarray(q_of_t(t), dtype=float), period,
                               num_harmonics)

    def Evaluate(self, t, phase_offset: float = 0.0) -> np.ndarray:
        """θ(t + φ), with the offset φ in seconds."""
        phi = self._Phases(t, phase_offset)
        return np.cos(phi) @ self.a + np.sin(phi) @ self.b

    def EvaluateDerivative(self, t, phase_offset: float = 0.0) -> np.ndarray:
        """dθ/dt at t + φ."""
        phi = self._Phases(t, phase_offset)
        w = 2.0 * np.pi * np.arange(self.a.size) / self.period
        return -np.sin(phi) @ (w * self.a) + np.cos(phi) @ (w * self.b)

    def Amplitudes(self) -> np.ndarray:
        """Magnitude sqrt(a_n² + b_n²) of each harmonic; [0] is |mean|."""
        return np.hypot(self.a, self.b)

    def PeakToPeak(self, num_samples: int = 1024) -> float:
        """max θ - min θ over one period (sampled)."""
        t = np.arange(num_samples) * self.period / num_samples
        y = self.Evaluate(t)
        return float(y.max() - y.min())

    def _Phases(self, t, phase_offset):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = np.arange(self.a.size)
        return np.outer(t + phase_offset, 2.0 * np.pi * n / self.period)


def _CheckPeriod(period):
    try:
        ok = np.isfinite(period) and float(period) > 0.0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"period must be a positive finite number of "
                         f"seconds, got {period!r}")


def _IsRepeatedEndpoint(q):
    scale = max(float(np.ptp(q)), 1e-12)
    return abs(q[-1] - q[0]) <= 1e-9 * scale + 1e-15


def _CheckPeriodicSamples(q):
    steps = np.abs(np.diff(q))
    wrap = abs(q[0] - q[-1])
    ptp = float(np.ptp(q))
    if ptp == 0.0:
        return
    largest = float(steps.max()) if steps.size else 0.0
    if wrap > 4.0 * largest + 1e-9 * ptp and wrap > 0.05 * ptp:
        raise ValueError(
            f"Pattern is not periodic over the given period: the step from "
            f"the last sample back to the first ({wrap:.4g}) is more than 4x "
            f"the largest step between samples ({largest:.4g}). Pass exactly "
            f"one period of samples (check_periodic=False to override)")
