"""An independent numpy copy of the CPG unit's equations (Eqs. 3-5 and the
C¹ blends of run-time changes): the oracle that the library's compiled
kernel (``cpg_drake.cpg.kernel.EvaluateCpgUnit``) is held to.

It reads the same targets vector but decodes it itself, from the layout
documented in ``cpg_drake.cpg.kernel``.
"""

import numpy as np

NUM_LEGS = 4
NUM_NEURONS = 8
NETWORK_SIZE = NUM_NEURONS * NUM_NEURONS + 2 * NUM_NEURONS + 1


def _Blend(P, o, n, t):
    """(value, rate or None) of the blend at P[o:] at time t: the cubic
    Hermite leaving ``start`` at ``start_rate`` at t0 and reaching ``end``
    at rest at t0 + d."""
    t0, d, has_rate = P[o], P[o + 1], P[o + 2] != 0.0
    start = P[o + 3:o + 3 + n]
    end = P[o + 3 + n:o + 3 + 2 * n]
    rate0 = P[o + 3 + 2 * n:o + 3 + 3 * n] if has_rate else np.zeros(n)
    if d <= 0.0 or t >= t0 + d:
        return end.copy(), None
    if t <= t0:
        return start.copy(), rate0.copy()
    u = (t - t0) / d
    h01, dh01 = 3 * u ** 2 - 2 * u ** 3, (6 * u - 6 * u ** 2) / d
    h10, dh10 = u - 2 * u ** 2 + u ** 3, (1 - 4 * u + 3 * u ** 2) / d
    value = start + h01 * (end - start) + h10 * d * rate0
    rate = dh01 * (end - start) + dh10 * d * rate0
    return value, rate


def Decode(P, t):
    """The unit's quantities at time t from a targets vector."""
    P = np.asarray(P, dtype=float)
    N = int(P[0])
    reg, floor, signs = P[1], P[2], P[3:7]
    nc = 2 * NUM_LEGS * (N + 1)
    o_c = 7
    o_f = o_c + 3 + 3 * nc
    o_n = o_f + 3 + 3 * NUM_LEGS
    coef, dcoef = _Blend(P, o_c, nc, t)
    off, doff = _Blend(P, o_f, NUM_LEGS, t)
    net, _ = _Blend(P, o_n, NETWORK_SIZE, t)
    coef = coef.reshape(2, NUM_LEGS, N + 1)
    if dcoef is not None:
        dcoef = dcoef.reshape(2, NUM_LEGS, N + 1)
    W = net[:64].reshape(8, 8)
    alpha, rates, omega = net[64:72], net[72:80], net[80]
    return dict(N=N, reg=reg, floor=floor, signs=signs, a=coef[0],
                b=coef[1], dcoef=dcoef, offsets=off, doffsets=doff, W=W,
                alpha=alpha, rates=rates, omega=omega)


def EvaluateReference(P, t, z, reflex, phase_rate=None):
    """[ẋ (8), ψ̇ (4), θ (4), θ̇ (4)] of a unit with targets P at (t, z),
    with the reflex and the phase feedback (rad/s on ψ̇) per leg."""
    q = Decode(P, t)
    z = np.asarray(z, dtype=float)
    x, psi = z[:NUM_NEURONS], z[NUM_NEURONS:]
    n = np.arange(1, q["N"] + 1)
    C, S = np.cos(np.outer(psi, n)), np.sin(np.outer(psi, n))
    a, b = q["a"], q["b"]
    a1 = a[:, 1]
    kappa = q["signs"] * np.maximum(np.abs(a1), q["floor"])
    # Eq. 3 with the Eq. 5 regulation and the reflex on neurons 1..4.
    R = np.zeros(NUM_NEURONS)
    R[:NUM_LEGS] = q["reg"] * (C[:, 0] - x[:NUM_LEGS])
    xdot = q["rates"] * (-x + q["alpha"] * np.tanh(q["W"] @ x) + R)
    xdot[:NUM_LEGS] += np.asarray(reflex) / kappa
    Omega = q["omega"] + (0.0 if q["doffsets"] is None
                          else 2 * np.pi * q["doffsets"])
    Omega = np.broadcast_to(Omega, (NUM_LEGS,)).astype(float)
    if phase_rate is not None:
        Omega = Omega + np.asarray(phase_rate, dtype=float)
    # Eq. 4 (θ = a_1 x + F with κ for a_1) and its derivative.
    dev = x[:NUM_LEGS] - C[:, 0]
    theta = a[:, 0] + np.sum(a[:, 1:] * C + b[:, 1:] * S, axis=1) + \
        kappa * dev
    nO = Omega[:, None] * n
    theta_dot = np.sum(b[:, 1:] * nO * C - a[:, 1:] * nO * S, axis=1) + \
        kappa * (xdot[:NUM_LEGS] + Omega * S[:, 0])
    if q["dcoef"] is not None:
        da, db = q["dcoef"]
        theta_dot = theta_dot + da[:, 0] + np.sum(
            da[:, 1:] * C + db[:, 1:] * S, axis=1)
        moving = np.abs(a1) >= q["floor"]
        dkappa = np.where(moving, q["signs"] * np.sign(a1) * da[:, 1], 0.0)
        theta_dot = theta_dot + dkappa * dev
    return np.concatenate([xdot, Omega, theta, theta_dot])
