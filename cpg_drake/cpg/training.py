"""Real-Time Recurrent Learning of the Eq. 3 network (paper, App. A).

RTRL carries the sensitivities of the state with respect to every parameter
forward in time alongside the state:

    p_ij^k(n) = ∂x_k(n)/∂w_ij,   q_i^k(n) = ∂x_k(n)/∂τ_i,   r_i^k(n) = ∂x_k(n)/∂α_i,

all zero at n = 0, and descends the gradient of E = Σ_n Σ_k ½ (d_k - x_k)².
With ``method="euler"`` the map is App. A's Eq. 9 (with α and the input R
kept, which Eq. 9 drops),

    x(n+1) = x(n) + Δt τ (-x + α tanh(W x) + R),

and the recursions are the paper's, e.g.

    p_ij^k(n+1) = (1 - τ_k Δt) p_ij^k + α_k τ_k F_k Δt (Σ_l w_kl p_ij^l + δ_ki x_j),

with F_k = 1 - tanh²(net_k). (App. A prints ∂E/∂w = Σ (d - x) ∂x/∂w; the
correct gradient has a minus sign, which we use.) ``method="rk4"`` runs the
same forward recursion through the four stages of a classical Runge-Kutta
step: the trained map is then the continuous-time network that Drake
integrates, to O(Δt⁴), at a tenth of the Euler steps. Both are checked
against finite differences in the tests.

The gradient step is plain gradient descent (App. A) or Adam (default),
which is gradient descent with per-parameter step sizes; the γ_w, γ_τ, γ_α of
the paper are ``learning_rates``.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from cpg_drake.cpg.gaits import Gait, GetGait
from cpg_drake.cpg.network import (NUM_NEURONS, RecurrentNetwork,
                               TargetTrajectory)

_N = NUM_NEURONS
_NUM_W = _N * _N
_W_ROWS = np.repeat(np.arange(_N), _N)   # i of w_ij
_W_J = np.tile(np.arange(_N), _N)        # j of w_ij
_W_COLS = _W_ROWS * _N + _W_J


@dataclasses.dataclass
class TrainingConfig:
    """RTRL settings.

    Attributes:
        method: "rk4" (default) or "euler" (App. A's discrete map).
        steps_per_period: Δt = T / steps_per_period.
        batch: Number of training segments per iteration, each starting on
            the target orbit at a random phase, with a random state offset
            of size ``start_noise`` so that the network learns to return.
        horizon_periods: (first, last) segment length in periods; it grows
            linearly over ``curriculum_iterations``.
        max_iterations: Stop after this many gradient steps.
        optimizer: "adam" or "gd".
        learning_rates: Steps γ_w, γ_τ, γ_α.
        check_every: Measure the free-running cycle every this many steps
            and stop once it meets the tolerances.
        phase_tolerance_deg, amplitude_tolerance, period_tolerance: Stop
            criteria on the free-running cycle (the issue asks 3° and 5%).
        seed: Seed of the random initialisation and of the segments.
        init_weight_scale: Std of the random initial weights.
    """

    method: str = "rk4"
    steps_per_period: int = 80
    batch: int = 8
    horizon_periods: tuple = (0.25, 1.5)
    curriculum_iterations: int = 300
    max_iterations: int = 1500
    optimizer: str = "adam"
    learning_rates: tuple = (0.02, 0.1, 0.02)
    start_noise: float = 0.2
    check_every: int = 50
    phase_tolerance_deg: float = 1.0
    amplitude_tolerance: float = 0.02
    period_tolerance: float = 0.01
    seed: int = 0
    init_weight_scale: float = 0.3
    init_tau_period_product: float = 12.0
    init_alpha: float = 2.0


@dataclasses.dataclass
class TrainingResult:
    network: RecurrentNetwork
    iterations: int
    wall_time_s: float
    converged: bool
    loss_history: list
    cycle: object  # stability.LimitCycle of the final network


def Unpack(theta):
    """θ = [vec(W) (64), τ (8), α (8)] -> (W, τ, α)."""
    return (theta[:_NUM_W].reshape(_N, _N), theta[_NUM_W:_NUM_W + _N],
            theta[_NUM_W + _N:])


def Pack(W, tau, alpha):
    """(W, τ, α) -> θ = [vec(W) (64), τ (8), α (8)]."""
    return np.concatenate([np.ravel(W), tau, alpha])


def _Vector(W, tau, alpha, x, R):
    """f(x) and its pieces for a batch of states x (B, 8)."""
    h = np.tanh(x @ W.T)
    f = tau * (-x + alpha * h + R)
    return f, h


def _StageSensitivity(W, tau, alpha, x, h, R, S):
    """d f / dθ along a direction bundle: J_x S + ∂f/∂θ, shape (B, 8, 80).

    ∂f_k/∂w_ij = τ_k α_k F_k δ_ki x_j,  ∂f_k/∂τ_i = δ_ki (-x_k + α_k h_k + R_k),
    ∂f_k/∂α_i = δ_ki τ_k h_k, with F = 1 - h².
    """
    g = tau * alpha * (1.0 - h ** 2)  # (B, 8)
    # J_x S = diag(τ)(-S) + diag(g) W S
    WS = np.einsum("kl,bln->bkn", W, S)
    dS = -tau[None, :, None] * S + g[:, :, None] * WS
    # Parameter terms (diagonal in k = i); w_ij is column 8 i + j.
    dS[:, _W_ROWS, _W_COLS] += g[:, _W_ROWS] * x[:, _W_J]
    idx = np.arange(_N)
    dS[:, idx, _NUM_W + idx] += -x + alpha * h + R
    dS[:, idx, _NUM_W + _N + idx] += tau * h
    return dS


def RolloutWithSensitivities(theta, x0, targets, dt, method="rk4", R=0.0):
    """Runs the discrete map from x0 (B, 8) for targets.shape[1] steps.

    Args:
        targets: d(n) for n = 1..H, shape (B, H, 8).

    Returns:
        (loss, grad, X): E averaged over batch and steps, ∂E/∂θ (80,), and
        the states X (B, H, 8).
    """
    W, tau, alpha = Unpack(theta)
    B, H, _ = targets.shape
    x = np.array(x0, dtype=float)
    S = np.zeros((B, _N, theta.size))
    grad = np.zeros(theta.size)
    loss = 0.0
    X = np.empty((B, H, _N))
    for n in range(H):
        if method == "euler":
            f, h = _Vector(W, tau, alpha, x, R)
            dS = _StageSensitivity(W, tau, alpha, x, h, R, S)
            x = x + dt * f
            S = S + dt * dS
        elif method == "rk4":
            f1, h1 = _Vector(W, tau, alpha, x, R)
            d1 = _StageSensitivity(W, tau, alpha, x, h1, R, S)
            x2, S2 = x + 0.5 * dt * f1, S + 0.5 * dt * d1
            f2, h2 = _Vector(W, tau, alpha, x2, R)
            d2 = _StageSensitivity(W, tau, alpha, x2, h2, R, S2)
            x3, S3 = x + 0.5 * dt * f2, S + 0.5 * dt * d2
            f3, h3 = _Vector(W, tau, alpha, x3, R)
            d3 = _StageSensitivity(W, tau, alpha, x3, h3, R, S3)
            x4, S4 = x + dt * f3, S + dt * d3
            f4, h4 = _Vector(W, tau, alpha, x4, R)
            d4 = _StageSensitivity(W, tau, alpha, x4, h4, R, S4)
            x = x + dt / 6.0 * (f1 + 2 * f2 + 2 * f3 + f4)
            S = S + dt / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
        else:
            raise ValueError(f"Unknown RTRL method {method!r}; use 'rk4' or "
                             f"'euler'")
        err = targets[:, n, :] - x
        loss += 0.5 * float(np.sum(err ** 2))
        # ∂e(n)/∂θ = -Σ_k (d_k - x_k) ∂x_k/∂θ
        grad -= np.einsum("bk,bkn->n", err, S)
        X[:, n, :] = x
    scale = 1.0 / (B * H)
    return loss * scale, grad * scale, X


def PaperRecursionStep(W, tau, alpha, x, p, q, r, dt):
    """One step of App. A's recursions, written as in the paper (one sample).

    Kept to show that the vectorised ``RolloutWithSensitivities`` with
    ``method="euler"`` is exactly the paper's p, q, r recursion (tests).

    Returns (x', p', q', r') with p[k, i, j], q[k, i], r[k, i].
    """
    h = np.tanh(W @ x)
    F = 1.0 - h ** 2
    decay = 1.0 - tau * dt
    g = alpha * tau * F * dt
    eye = np.eye(_N)
    p_new = decay[:, None, None] * p + g[:, None, None] * (
        np.einsum("kl,lij->kij", W, p) + eye[:, :, None] * x[None, None, :])
    q_new = decay[:, None] * q + eye * (alpha * dt * h - x * dt)[:, None] + (
        g[:, None] * (W @ q))
    r_new = decay[:, None] * r + eye * (tau * dt * h)[:, None] + (
        g[:, None] * (W @ r))
    x_new = x + dt * tau * (-x + alpha * h)
    return x_new, p_new, q_new, r_new


def RandomNetwork(gait: Gait, period: float, config: TrainingConfig,
                  rng: np.random.Generator) -> RecurrentNetwork:
    """A random initialisation: W ~ N(0, s²/8), τ and α near their defaults."""
    W = rng.normal(0.0, config.init_weight_scale / np.sqrt(_N), (_N, _N))
    tau = (config.init_tau_period_product / period) * rng.uniform(
        0.8, 1.2, _N)
    alpha = config.init_alpha * rng.uniform(0.8, 1.2, _N)
    return RecurrentNetwork(W=W, tau=tau, alpha=alpha, period=period,
                            phase_offsets=gait.phase_offsets, gait=gait.name)


def TrainNetwork(gait: Gait | str, period: float = 1.0,
                 config: TrainingConfig | None = None,
                 initial: RecurrentNetwork | None = None,
                 progress=None) -> TrainingResult:
    """Trains the network for a gait with RTRL.

    Args:
        gait: Table I gait (or name) whose phases are the targets.
        period: T (s).
        config: Training settings.
        initial: Start from this network (e.g. ``ConstructNetwork``);
            default: a random initialisation from ``config.seed``.
        progress: Optional callable(iteration, loss) for reporting.
    """
    from cpg_drake.cpg.stability import MeasureLimitCycle

    if isinstance(gait, str):
        gait = GetGait(gait)
    config = config or TrainingConfig()
    if config.method not in ("rk4", "euler"):
        raise ValueError(f"Unknown RTRL method {config.method!r}")
    if config.optimizer not in ("adam", "gd"):
        raise ValueError(f"Unknown optimizer {config.optimizer!r}; use "
                         f"'adam' or 'gd'")
    rng = np.random.default_rng(config.seed)
    net = initial or RandomNetwork(gait, period, config, rng)
    theta = Pack(net.W, net.tau, net.alpha)
    dt = period / config.steps_per_period
    lr = np.concatenate([
        np.full(_NUM_W, config.learning_rates[0]),
        np.full(_N, config.learning_rates[1] / period),
        np.full(_N, config.learning_rates[2])])
    m = np.zeros_like(theta)
    v = np.zeros_like(theta)
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    tau_floor = 0.5 / period
    h0, h1 = config.horizon_periods
    history = []
    converged = False
    cycle = None
    start = time.perf_counter()

    def Make(theta):
        W, tau, alpha = Unpack(theta)
        return RecurrentNetwork(W=W, tau=tau, alpha=alpha, period=period,
                                phase_offsets=gait.phase_offsets,
                                gait=gait.name)

    it = 0
    for it in range(1, config.max_iterations + 1):
        frac = min(1.0, it / max(1, config.curriculum_iterations))
        H = max(2, int(round((h0 + (h1 - h0) * frac) *
                             config.steps_per_period)))
        t0 = rng.uniform(0.0, period, config.batch)
        x0 = TargetTrajectory(t0, gait.phase_offsets, period)
        x0 = x0 + config.start_noise * rng.normal(size=x0.shape)
        times = t0[:, None] + dt * np.arange(1, H + 1)[None, :]
        targets = TargetTrajectory(times, gait.phase_offsets, period)
        loss, grad, _ = RolloutWithSensitivities(theta, x0, targets, dt,
                                                 config.method)
        if not np.isfinite(loss):
            raise FloatingPointError("RTRL diverged (non-finite loss); "
                                     "lower the learning rates")
        history.append(loss)
        if progress is not None:
            progress(it, loss)
        if config.optimizer == "adam":
            m = beta1 * m + (1 - beta1) * grad
            v = beta2 * v + (1 - beta2) * grad ** 2
            mh = m / (1 - beta1 ** it)
            vh = v / (1 - beta2 ** it)
            theta = theta - lr * mh / (np.sqrt(vh) + eps)
        else:
            theta = theta - lr * grad
        theta[_NUM_W:_NUM_W + _N] = np.maximum(theta[_NUM_W:_NUM_W + _N],
                                               tau_floor)
        theta[_NUM_W + _N:] = np.maximum(theta[_NUM_W + _N:], 0.05)
        if frac >= 1.0 and it % config.check_every == 0:
            cycle = MeasureLimitCycle(Make(theta))
            if _MeetsTolerances(cycle, period, config):
                converged = True
                break
    net = Make(theta)
    if cycle is None or not converged:
        cycle = MeasureLimitCycle(net)
        converged = _MeetsTolerances(cycle, period, config)
    return TrainingResult(network=net, iterations=it,
                          wall_time_s=time.perf_counter() - start,
                          converged=converged, loss_history=history,
                          cycle=cycle)


def _MeetsTolerances(cycle, period, config) -> bool:
    return (cycle.oscillating
            and cycle.max_leg_phase_error_deg() <= config.phase_tolerance_deg
            and cycle.max_leg_amplitude_error() <= config.amplitude_tolerance
            and abs(cycle.period / period - 1.0) <= config.period_tolerance)


def TrainAndCertify(gait: str, period: float = 1.0,
                    config: TrainingConfig | None = None,
                    initial: str = "random",
                    regulation_gain: float = 2.0):
    """Trains a gait network and computes its stability evidence.

    Args:
        initial: "random" (RTRL from a random initialisation) or
            "constructed" (RTRL refining ``ConstructNetwork``).

    Returns:
        (network with its Floquet multipliers, record dict for the file).
    """
    from cpg_drake.cpg.construction import ConstructNetwork
    from cpg_drake.cpg.stability import (FloquetMultipliers,
                                     RegulatedFloquetMultipliers)

    if initial not in ("random", "constructed"):
        raise ValueError(f"initial must be 'random' or 'constructed', got "
                         f"{initial!r}")
    config = config or TrainingConfig()
    start = ConstructNetwork(gait, period) if initial == "constructed" \
        else None
    result = TrainNetwork(gait, period, config, initial=start)
    net = result.network
    free = FloquetMultipliers(net, result.cycle)
    forced = RegulatedFloquetMultipliers(net, regulation_gain)
    net = net.WithFloquet(free)
    record = {
        "training": {
            "method": config.method,
            "optimizer": config.optimizer,
            "initial": initial,
            "seed": config.seed,
            "iterations": result.iterations,
            "wall_time_s": round(result.wall_time_s, 2),
            "converged": result.converged,
            "final_loss": result.loss_history[-1] if result.loss_history
            else None,
        },
        "limit_cycle": result.cycle.Summary(),
        "floquet": {
            "free_running_abs": sorted((float(abs(m)) for m in free),
                                       reverse=True),
            "nontrivial_max_abs": float(sorted(abs(free))[-2]),
            "regulated_gain": regulation_gain,
            "regulated_abs": sorted((float(abs(m)) for m in forced),
                                    reverse=True),
        },
    }
    return net, record
