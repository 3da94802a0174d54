"""The CpgUnit's per-step arithmetic, compiled with numba: the library's one
implementation of Eqs. 3-5 and of the C¹ blend of run-time changes.

A unit's evaluation is a few hundred floating-point operations on arrays of
4 to 64 numbers. Written with numpy it costs about 40 numpy calls, ~1 µs
each whatever the array size, which made the four units most of the
controller's cost at 1 kHz. Compiled, the same arithmetic takes well under
a microsecond, and what remains is Drake's own cost of calling a Python
LeafSystem. The tests hold it to an independent numpy oracle at 1e-12.

Everything the kernel reads is one flat float64 vector, the unit's
*targets* (``PackTargets``; built from ``CpgParams`` by
``cpg_drake.cpg.params``), so that a call unboxes one array, not twenty:

    [N, c, floor, s_1..s_4,
     blend(coefficients: a then b, (2, 4, N+1) flattened),
     blend(leg offsets, 4),
     blend(network: W (64), α (8), τ-rates (8), ω)]

with blend(v) = [t0, duration, has_start_rate, start, end, start_rate]: the
cubic Hermite that leaves ``start`` at ``start_rate`` at t0 and arrives at
``end`` at rest at t0 + duration (``_BlendAt``).
"""

import collections
import math

import numba
import numpy as np

NUM_LEGS = 4
NUM_NEURONS = 8
NETWORK_SIZE = NUM_NEURONS * NUM_NEURONS + 2 * NUM_NEURONS + 1
HEADER_SIZE = 3 + NUM_LEGS


def CoefficientSize(num_harmonics: int) -> int:
    """Numbers in the stacked (a, b) coefficients of a unit."""
    return 2 * NUM_LEGS * (num_harmonics + 1)


def PackBlend(t0, duration, start, end, start_rate) -> np.ndarray:
    """One blend in the kernel's layout."""
    start = np.ravel(start)
    return np.concatenate([
        [float(t0), float(duration), 0.0 if start_rate is None else 1.0],
        start, np.ravel(end),
        np.zeros_like(start) if start_rate is None else np.ravel(start_rate)])


def PackTargets(num_harmonics, regulation_gain, reflex_gain_floor, signs,
                coefficients, offsets, network) -> np.ndarray:
    """The kernel's targets vector; each blend is (t0, duration, start,
    end, start_rate or None)."""
    packed = np.concatenate([
        [float(num_harmonics), float(regulation_gain),
         float(reflex_gain_floor)], np.asarray(signs, dtype=float),
        PackBlend(*coefficients), PackBlend(*offsets), PackBlend(*network)])
    expected = TargetsSize(num_harmonics)
    if packed.size != expected:
        raise ValueError(f"CPG targets vector has {packed.size} numbers, "
                         f"expected {expected}")
    return packed


def TargetsSize(num_harmonics: int) -> int:
    """Length of a unit's targets vector."""
    return (HEADER_SIZE + 3 + 3 * CoefficientSize(num_harmonics) +
            3 + 3 * NUM_LEGS + 3 + 3 * NETWORK_SIZE)


BlendBlock = collections.namedtuple("BlendBlock", "name offset size")
Layout = collections.namedtuple("Layout", "coefficients offsets network")


def TargetsLayout(targets) -> Layout:
    """Where the three blends sit in a targets vector."""
    n = int(targets[0])
    nc = CoefficientSize(n)
    o_c = HEADER_SIZE
    o_f = o_c + 3 + 3 * nc
    o_n = o_f + 3 + 3 * NUM_LEGS
    if len(targets) != TargetsSize(n):
        raise ValueError(f"CPG targets vector has {len(targets)} numbers, "
                         f"expected {TargetsSize(n)} for N = {n}")
    return Layout(BlendBlock("coefficients", o_c, nc),
                  BlendBlock("phase_offsets", o_f, NUM_LEGS),
                  BlendBlock("network", o_n, NETWORK_SIZE))


def TargetsHeader(targets) -> tuple:
    """(N, c, floor, signs) of a targets vector."""
    return (int(targets[0]), float(targets[1]), float(targets[2]),
            np.array(targets[3:HEADER_SIZE], dtype=float))


def BlendAt(targets, block: BlendBlock, t: float):
    """(value, rate, moving) of one blend of ``targets`` at time t; moving
    is False once the blend rests at its end."""
    value = np.empty(block.size)
    rate = np.empty(block.size)
    moving = _BlendAt(np.asarray(targets, dtype=float), block.offset,
                      block.size, float(t), value, rate)
    return value, rate, bool(moving)


def BlendEnd(targets, block: BlendBlock) -> np.ndarray:
    """The end value a blend is heading to."""
    s = block.offset + 3
    return np.array(targets[s + block.size:s + 2 * block.size], dtype=float)


def BlendFields(targets, block: BlendBlock) -> tuple:
    """(t0, duration, start, end, start_rate or None) of one blend."""
    o, n = block.offset, block.size
    s = o + 3
    return (float(targets[o]), float(targets[o + 1]),
            np.array(targets[s:s + n]), np.array(targets[s + n:s + 2 * n]),
            np.array(targets[s + 2 * n:s + 3 * n]) if targets[o + 2] != 0.0
            else None)


@numba.njit(cache=True, nogil=True)
def _BlendAt(P, o, n, t, value, rate):
    """Writes the blend at P[o:] at time t into value and rate (n each);
    returns False when it is at rest at its end (rate zero)."""
    t0 = P[o]
    d = P[o + 1]
    has_rate = P[o + 2] != 0.0
    s = o + 3
    e = s + n
    r0 = e + n
    if d <= 0.0 or t >= t0 + d:
        for k in range(n):
            value[k] = P[e + k]
            rate[k] = 0.0
        return False
    if t <= t0:
        for k in range(n):
            value[k] = P[s + k]
            rate[k] = P[r0 + k] if has_rate else 0.0
        return True
    u = (t - t0) / d
    h01 = u * u * (3.0 - 2.0 * u)
    dh01 = 6.0 * u * (1.0 - u) / d
    h10d = u * (1.0 - u) ** 2 * d
    dh10d = (1.0 - u) * (1.0 - 3.0 * u) / d * d
    for k in range(n):
        delta = P[e + k] - P[s + k]
        v = P[s + k] + h01 * delta
        dv = dh01 * delta
        if has_rate:
            v = v + h10d * P[r0 + k]
            dv = dv + dh10d * P[r0 + k]
        value[k] = v
        rate[k] = dv
    return True


@numba.njit(cache=True, nogil=True)
def EvaluateCpgUnit(t, z, reflex, phase_rate, P, rates, command):
    """A CpgUnit's state rates and commands at (t, z, reflex, phase_rate).

    Args:
        t: Time (s).
        z: State [x (8); ψ (4)].
        reflex: Reflex joint velocity per leg (4,).
        phase_rate: Sensory phase feedback per leg (4,), rad/s added to the
            oscillators' phase rate Ω_i.
        P: The targets vector (``PackTargets``).
        rates: Output, [ẋ (8); ψ̇ (4)].
        command: Output, [θ (4); θ̇ (4)].

    Returns:
        False if the reflex or phase input is not finite (outputs then
        unspecified).
    """
    total = 0.0
    for i in range(NUM_LEGS):
        total += reflex[i] + phase_rate[i]
    if not math.isfinite(total):
        return False
    N = int(P[0])
    reg = P[1]
    floor = P[2]
    m = N + 1
    nc = 2 * NUM_LEGS * m
    o_c = HEADER_SIZE
    o_f = o_c + 3 + 3 * nc
    o_n = o_f + 3 + 3 * NUM_LEGS
    coef = np.empty(nc)
    dcoef = np.empty(nc)
    coef_moving = _BlendAt(P, o_c, nc, t, coef, dcoef)
    off = np.empty(NUM_LEGS)
    doff = np.empty(NUM_LEGS)
    _BlendAt(P, o_f, NUM_LEGS, t, off, doff)
    net = np.empty(NETWORK_SIZE)
    dnet = np.empty(NETWORK_SIZE)
    _BlendAt(P, o_n, NETWORK_SIZE, t, net, dnet)
    nn = NUM_NEURONS * NUM_NEURONS
    omega = net[NETWORK_SIZE - 1]
    x = z[:NUM_NEURONS]
    # Eq. 3 with the Eq. 5 regulation r_i = c (cos φ_1i - x_i) and the
    # reflex on neurons 1..4.
    for j in range(NUM_NEURONS):
        s = 0.0
        for k in range(NUM_NEURONS):
            s += net[j * NUM_NEURONS + k] * x[k]
        drive = -x[j] + net[nn + j] * math.tanh(s)
        if j < NUM_LEGS:
            drive += reg * (math.cos(z[NUM_NEURONS + j]) - x[j])
        rates[j] = net[nn + NUM_NEURONS + j] * drive
    b0 = NUM_LEGS * m
    for i in range(NUM_LEGS):
        psi = z[NUM_NEURONS + i]
        a1 = coef[i * m + 1]
        sign = P[3 + i]
        kappa = sign * max(abs(a1), floor)
        rates[i] += reflex[i] * (1.0 / kappa)
        # The oscillators' phase rate Ω = ω + 2π ḟ.
        Omega = omega + 2.0 * math.pi * doff[i] + phase_rate[i]
        theta = coef[i * m]
        theta_dot = 0.0
        c1 = 0.0
        s1 = 0.0
        extra = dcoef[i * m] if coef_moving else 0.0
        for n in range(1, m):
            c = math.cos(n * psi)
            sn = math.sin(n * psi)
            if n == 1:
                c1 = c
                s1 = sn
            A = coef[i * m + n]
            B = coef[b0 + i * m + n]
            theta += A * c + B * sn
            nOmega = Omega * n
            theta_dot += B * nOmega * c - A * nOmega * sn
            if coef_moving:
                extra += dcoef[i * m + n] * c + dcoef[b0 + i * m + n] * sn
        # Eq. 4, θ_i = a_1 x_i + F_i, written θ_i = a_0 + Σ_n (a_n c_ni +
        # b_n s_ni) + κ_i (x_i - c_1i): equal for κ_i = a_1i.
        dev = x[i] - c1
        theta += kappa * dev
        theta_dot += kappa * (rates[i] + Omega * s1)
        if coef_moving:
            # dκ/dt = s d|a_1|/dt above the floor, 0 below it.
            dkappa = 0.0
            if abs(a1) >= floor:
                sa = 1.0 if a1 > 0.0 else (-1.0 if a1 < 0.0 else 0.0)
                dkappa = sign * sa * dcoef[i * m + 1]
            theta_dot += extra + dkappa * dev
        rates[NUM_NEURONS + i] = Omega
        command[i] = theta
        command[NUM_LEGS + i] = theta_dot
    return True


def WarmUp() -> None:
    """Compiles (or loads from numba's cache) the kernel now, so that its
    first call -- about 0.4 s, once per process -- is not paid inside a
    timed simulation."""
    global _WARM
    if _WARM:
        return
    n = 1
    packed = PackTargets(
        n, 1.0, 0.1, np.ones(NUM_LEGS),
        (0.0, 0.0, np.zeros(CoefficientSize(n)), np.zeros(CoefficientSize(n)),
         None), (0.0, 0.0, np.zeros(NUM_LEGS), np.zeros(NUM_LEGS), None),
        (0.0, 0.0, np.zeros(NETWORK_SIZE), np.zeros(NETWORK_SIZE), None))
    EvaluateCpgUnit(0.0, np.zeros(NUM_NEURONS + NUM_LEGS), np.zeros(NUM_LEGS),
                    np.zeros(NUM_LEGS),
                    packed, np.zeros(NUM_NEURONS + NUM_LEGS),
                    np.zeros(2 * NUM_LEGS))
    _WARM = True


_WARM = False
