"""The 8-neuron recurrent network of Eq. 3 and the App. B preset.

    (1/τ_k) ẋ_k = -x_k + α_k tanh(Σ_l w_kl x_l) + R_k(t),   k = 1..8

τ is a *rate* (1/s): the discrete form of App. A, x(n+1) = (1 - τΔt) x(n) +
..., multiplies the right-hand side by τΔt. A network trained at period T_0
runs at period T by scaling every τ by T_0/T, without retraining.

Neurons 1..4 (indices 0..3) are the input-output neurons, one per leg in the
order LF, RF, LH, RH; their targets are cos φ_1i. Neurons 5..8 are hidden,
with targets sin φ_1i.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cpg_drake.cpg.gaits import NUM_LEGS

NUM_NEURONS = 8


@dataclasses.dataclass(frozen=True)
class RecurrentNetwork:
    """Parameters of the Eq. 3 network.

    Attributes:
        W: Connection weights w_kl from neuron l to neuron k, shape (8, 8).
        tau: Rates τ_k (1/s) at the design period, shape (8,).
        alpha: Output scalings α_k, shape (8,).
        period: The period T_0 (s) the network was trained or built for.
        phase_offsets: The gait's leg offsets (fractions of T) it generates.
        gait: Name of that gait, or "" for none.
        floquet_multipliers: Moduli of the free-running limit cycle's Floquet
            multipliers, largest first, when they have been computed.
    """

    W: np.ndarray
    tau: np.ndarray
    alpha: np.ndarray
    period: float
    phase_offsets: tuple = (0.0, 0.0, 0.0, 0.0)
    gait: str = ""
    floquet_multipliers: tuple = ()

    def __post_init__(self):
        W = np.array(self.W, dtype=float)
        tau = np.broadcast_to(np.array(self.tau, dtype=float),
                              (NUM_NEURONS,)).copy()
        alpha = np.broadcast_to(np.array(self.alpha, dtype=float),
                                (NUM_NEURONS,)).copy()
        if W.shape != (NUM_NEURONS, NUM_NEURONS):
            raise ValueError(f"W must be {NUM_NEURONS}x{NUM_NEURONS}, got "
                             f"shape {W.shape}")
        for name, value in (("W", W), ("tau", tau), ("alpha", alpha)):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"RecurrentNetwork.{name} must be finite")
        if np.any(tau <= 0):
            raise ValueError(f"RecurrentNetwork.tau must be positive rates "
                             f"(1/s), got {tau}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ValueError(f"RecurrentNetwork.period must be positive, got "
                             f"{self.period!r}")
        offsets = tuple(float(p) for p in self.phase_offsets)
        if len(offsets) != NUM_LEGS:
            raise ValueError(f"phase_offsets must have {NUM_LEGS} entries")
        object.__setattr__(self, "W", W)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "period", float(self.period))
        object.__setattr__(self, "phase_offsets", offsets)
        object.__setattr__(self, "floquet_multipliers",
                           tuple(float(m) for m in self.floquet_multipliers))

    def Rates(self, period: float | None = None) -> np.ndarray:
        """τ_k for running at ``period`` (default: the design period)."""
        if period is None:
            return self.tau
        return self.tau * (self.period / float(period))

    def Derivatives(self, x, R=0.0, period: float | None = None):
        """ẋ = τ (-x + α tanh(W x) + R). Batched over leading axes of x."""
        x = np.asarray(x, dtype=float)
        net = x @ self.W.T
        return self.Rates(period) * (-x + self.alpha * np.tanh(net) + R)

    def StateJacobian(self, x, period: float | None = None):
        """∂ẋ/∂x = diag(τ) (-I + diag(α (1 - tanh²(Wx))) W)."""
        x = np.asarray(x, dtype=float)
        dtanh = 1.0 - np.tanh(self.W @ x) ** 2
        J = (self.alpha * dtanh)[:, None] * self.W - np.eye(NUM_NEURONS)
        return self.Rates(period)[:, None] * J

    def TargetState(self, t, period: float | None = None) -> np.ndarray:
        """[cos φ_1i; sin φ_1i](t), the training target, shape (..., 8)."""
        T = self.period if period is None else period
        return TargetTrajectory(np.asarray(t), self.phase_offsets, T)

    def WithFloquet(self, multipliers) -> "RecurrentNetwork":
        """A copy that records the moduli of ``multipliers``."""
        return dataclasses.replace(
            self, floquet_multipliers=tuple(
                sorted((float(abs(m)) for m in multipliers), reverse=True)))

    # --- Plain-text (JSON) storage; never pickle. ---

    def ToDict(self, **extra) -> dict:
        """Plain data; ``extra`` fields (e.g. training records) are kept in
        the file and ignored by ``FromDict``."""
        return {
            "gait": self.gait,
            "period_s": self.period,
            "phase_offsets": list(self.phase_offsets),
            "W": self.W.tolist(),
            "tau": self.tau.tolist(),
            "alpha": self.alpha.tolist(),
            "floquet_multipliers_abs": list(self.floquet_multipliers),
            **extra,
        }

    @classmethod
    def FromDict(cls, d: dict, source: str = "network") -> "RecurrentNetwork":
        required = ("period_s", "W", "tau", "alpha")
        missing = [k for k in required if k not in d]
        if missing:
            raise ValueError(f"{source}: missing fields {missing}")
        try:
            return cls(W=d["W"], tau=d["tau"], alpha=d["alpha"],
                       period=d["period_s"],
                       phase_offsets=tuple(d.get("phase_offsets",
                                                 (0.0,) * NUM_LEGS)),
                       gait=d.get("gait", ""),
                       floquet_multipliers=tuple(
                           d.get("floquet_multipliers_abs", ())))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{source}: invalid network: {e}") from None

    def Save(self, path, **extra) -> None:
        """Writes the network as JSON (with ``extra`` fields), atomically."""
        from cpg_drake.io import WriteJsonAtomic
        WriteJsonAtomic(path, self.ToDict(**extra))

    @classmethod
    def Load(cls, path) -> "RecurrentNetwork":
        from cpg_drake.io import ReadJson
        return cls.FromDict(ReadJson(path, what="network file"),
                            source=str(path))


def TargetTrajectory(t, phase_offsets, period) -> np.ndarray:
    """Targets d(t) = [cos φ_11..cos φ_14, sin φ_11..sin φ_14], (..., 8)."""
    psi = 2.0 * np.pi * np.asarray(phase_offsets, dtype=float)
    phi = 2.0 * np.pi / period * np.asarray(t, dtype=float)[..., None] + psi
    return np.concatenate([np.cos(phi), np.sin(phi)], axis=-1)


def SimulateNetwork(network: RecurrentNetwork, x0, duration: float,
                    dt: float = 1e-3, period: float | None = None,
                    input_fn=None):
    """Integrates Eq. 3 with classical RK4 at a fixed step.

    Args:
        input_fn: Optional R(t, x) -> (8,), e.g. the phase regulation.

    Returns:
        (t, X) with X of shape (num_steps + 1, 8).
    """
    num_steps = int(round(duration / dt))
    x = np.array(x0, dtype=float)
    X = np.empty((num_steps + 1, NUM_NEURONS))
    X[0] = x

    def f(t, x):
        R = 0.0 if input_fn is None else input_fn(t, x)
        return network.Derivatives(x, R, period)

    t = 0.0
    for k in range(num_steps):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
        X[k + 1] = x
    return np.arange(num_steps + 1) * dt, X


@dataclasses.dataclass(frozen=True)
class AppendixBPreset:
    """The paper's published CPG of App. B (Figs. 2 and 3).

    The network is W = [[S, S], [S, S]], τ = 17.7938, α = 4.2255, T = 1 s.
    The knee coefficients are given for q1, q2 (front) and q3, q4 (hind);
    we read a_0 as Eq. 4's offset (see ``cpg_drake.cpg.fourier``).

    Note: run free, the published W does not produce the trot of Fig. 2:
    its cycle has neurons 1..4 at 0°, 270°, 180°, 90° (a four-beat rhythm)
    and neurons 5..8 copy neurons 1..4 (its eigenvector is [v; v]). The
    phase regulation of Eq. 5 is what imposes the gait's phases on it; see
    ``Network()`` and ``cpg_drake.cpg.shipped_networks`` for trot networks.
    """

    S = np.array([[0.0602, -0.0213, -0.0602, 0.0213],
                  [0.0213, 0.0602, -0.0213, -0.0602],
                  [-0.0602, 0.0213, 0.0602, -0.0213],
                  [-0.0213, -0.0602, 0.0213, 0.0602]])
    tau: float = 17.7938
    alpha: float = 4.2255
    period: float = 1.0
    a_front = (2.2941, -0.0982, -0.0916, 0.0073, 0.0039, -0.0026, -0.0032)
    b_front = (0.0, -0.1366, 0.0275, 0.0332, -0.0030, -0.0003, 0.0017)
    a_hind = (2.2941, 0.0982, -0.0916, -0.0073, 0.0039, 0.0026, -0.0032)
    b_hind = (0.0, -0.1366, -0.0275, 0.0332, 0.0030, -0.0003, -0.0017)
    gait: str = "trot"

    def Network(self) -> RecurrentNetwork:
        """The published network, labelled with the phases it runs free."""
        W = np.block([[self.S, self.S], [self.S, self.S]])
        return RecurrentNetwork(W=W, tau=self.tau, alpha=self.alpha,
                                period=self.period,
                                phase_offsets=(0.0, 0.75, 0.5, 0.25),
                                gait="appendix_b")

    def KneeCoefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """(a, b), each (4, 7): rows LF, RF (q1, q2), LH, RH (q3, q4)."""
        a = np.array([self.a_front, self.a_front, self.a_hind, self.a_hind])
        b = np.array([self.b_front, self.b_front, self.b_hind, self.b_hind])
        return a, b
