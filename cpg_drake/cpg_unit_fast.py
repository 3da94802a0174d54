"""A fast CPG unit: the same unit as ``cpg_drake.cpg_unit.CpgUnit``, with
every per-step computation in Drake's C++ systems.

``MakeFastCpgUnit(params, name)`` returns a ``FastCpgUnit``: a small Diagram
of C++ primitives with the ports of ``CpgUnit`` (input ``reflex`` (4);
outputs ``position`` (4), ``velocity`` (4), ``neurons`` (8), ``phase`` (4))
and its run-time API (``SetFourierCoefficients``, ``SetGait``,
``SetPeriod``, ``SetParams``, ``SetInitialState``, ``get_params``,
``ReflexTimeConstant``, the port getters). Its continuous state is the same
12-vector [x (8); ψ (4)] as ``CpgUnit``'s, in the same order, so a context
can be set and read the same way. Python runs only when the API is called
(a few hundred µs per call); the simulator's steps run no Python.

Why a Diagram and not one LeafSystem
------------------------------------
The only C++ LeafSystem that evaluates an arbitrary formula is
``SymbolicVectorSystem``, and it is slow for this unit: it builds a
symbolic Environment of every declared variable at each evaluation and walks
expression trees without common-subexpression sharing. Measured here
(min of 5, 4 units, explicit Euler at 1 ms): ≈0.05 µs per declared variable
per evaluation and 0.1–0.25 µs per output expression (0.7 µs for one
``if_then_else`` clamp); the unit needs ~150 run-time-changeable numbers,
so one SymbolicVectorSystem costs 40–100 µs per evaluation, slower than the
Python ``CpgUnit``. A Diagram of primitives costs ≈0.4 µs per subsystem per
step plus the arithmetic, which is done by Eigen. ``MultilayerPerceptron``
would do the tanh and the sin/cos in one system, but its weights are context
parameters whose *default* is zero and cannot be changed, so every new
context (e.g. a parent diagram's ``CreateDefaultContext``) would silently
run a dead unit; every primitive used here instead keeps its run-time
values in context parameters whose defaults are given at construction
(``ConstantVectorSource``) or has no parameters at all, so a default context
is a working unit on its target cycle, exactly like ``CpgUnit``'s.

The formulation
---------------
Everything ``CpgUnit`` computes is a sum of (function of time only) ×
(function of the state and input that is linear in the run-time numbers):
the blends are C¹ smoothsteps s(t) of time, and the outputs are linear in
the blended coefficients. With the smoothstep of the coefficients s, of the
network s_n and of the offsets s_o (ṡ their rates),

    ẋ  = τ(t) E(x, ψ) + (τα)(t) h + r q(t),   h = tanh(W(t) x),
    ψ̇  = Ω(t) = ω(t) + 2π ṡ_o Δf,
    θ  = P0 + s P1,
    θ̇  = Ω(t) (Q0 + s Q1) + ṡ P1 + κ(t) (ẋ - r q(t)) + r,

with W(t) = W_s + s_n ΔW, τ(t) = τ_s + s_n Δτ, (τα)(t) quadratic in s_n,
κ(t) = κ_s + s Δκ, q(t) the reflex gain 1/κ, and P0, P1, Q0, Q1, E linear
in [1, x, sin nψ_i, cos nψ_i, h, r] with the start coefficients or their
changes as weights. Expanding the products gives the 20 outputs
[ẋ, ψ̇, θ, θ̇] as A(z) β(t): β is the 9-vector of time functions
[1, s, ṡ, s_n, s_n², ṡ_o, s s_n, s s_n², s ṡ_o] and A(z) holds 68 "banks",
each a linear functional of the features. The subsystems:

* ``integrator`` (Integrator, 12): the state [x; ψ].
* ``blend_clock`` (SymbolicVectorSystem, 7 outputs, 6 inputs + time): s, ṡ,
  s_n, s_n², ṡ_o from the blend start times and 1/durations, which come
  from the ``blend_timing`` ConstantVectorSource. This is the only symbolic
  system, with 5 small expressions.
* ``time_products`` (LinearTransformDensity used as y = A w, A and w both
  inputs): W(t) = W_s + s_n ΔW, s s_n, s s_n², s ṡ_o and ψ/2π.
* ``preactivation`` (LinearTransformDensity): W(t) x.
* ``tanh`` (SymbolicVectorSystem, 8 inputs): h.
* ``harmonics`` (Sine, input-driven): sin nψ_i and n cos nψ_i, n = 1..N.
* ``banks`` (LinearTransformDensity): the 68 banks, a context-parameter
  matrix (``bank_weights``) times the feature vector.
* ``combine`` (LinearTransformDensity): [ẋ, ψ̇, θ, θ̇] = A(banks) β.
* ``router`` (Selector): all the wiring (and zeros, from ``zeros``).
* ``phase_wrap`` (WrapToSystem): the phase output, only evaluated if pulled.
* ``storage`` (ConstantVectorSource, unconnected): the run-time
  bookkeeping (targets and blends, as numbers) that the Python API reads
  and writes, so that every value lives in the context.

``LinearTransformDensity`` is Drake's only primitive that multiplies two
signals (w_out = A w_in + b, A an input); it is used here as a plain
bilinear map (its ``w_in`` port is documented for random inputs, but any
vector source may feed it). Run-time changes rewrite the ConstantVectorSource
parameters ``blend_timing``, ``network_weights``, ``bank_weights``,
``phase_rates`` and ``storage`` in the given context.

Equivalence with ``CpgUnit`` and its limits
-------------------------------------------
Outside blends the two units compute the same numbers (agreement ~1e-13 at
random states, inputs and parameters; see tests/test_cpg_unit_fast.py).
During blends the smoothsteps, the blended network (W, α, τ inside and
outside the tanh), the offsets and the period are exact too. Two things are
approximated, both only while the Fourier coefficients are blending:

* The reflex gain q(t) = 1/κ(t) blends linearly in s between its end values
  instead of being the reciprocal of the blended κ; its relative error is
  at most (Δκ/κ)²/4 (6e-4 for a 5 % change of a_1) and it is zero when a_1
  does not change or stays under ``reflex_gain_floor`` (the floor then
  fixes κ, as in the walking k-library coefficients), and when r = 0.
* κ blends linearly between the clamped end values. ``CpgUnit`` clamps the
  blended a_1; the two differ only when a_1 crosses ±floor (``CpgUnit``'s
  κ has a kink) or changes sign inside the floor band (``CpgUnit``'s κ and
  θ jump by 2 floor (x_i - cos ψ_i); this unit stays continuous).

The joint commands are therefore continuous through every change, as
``CpgUnit``'s are. Other differences: the reflex input must be connected or
fixed (``CpgUnit`` reads an unconnected one as zero), and a non-finite
reflex propagates to the outputs instead of raising.

Measured cost (scripts/bench_cpg_unit.py, 4 units, explicit Euler at 1 ms,
outputs pulled every step by a discrete system, min of the repeats on this
2-core machine): see ``BENCHMARK_NOTE`` below, filled in from the script.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.symbolic import MakeVectorVariable, Variable
from pydrake.symbolic import max as sym_max
from pydrake.symbolic import min as sym_min
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, Integrator,
                                        LinearTransformDensity,
                                        MultilayerPerceptron,
                                        PerceptronActivationType, Selector,
                                        SelectorParams, SymbolicVectorSystem,
                                        WrapToSystem)

from cpg_drake.cpg_unit import CpgParams
from cpg_drake.gaits import NUM_LEGS, Gait
from cpg_drake.network import NUM_NEURONS, RecurrentNetwork

BENCHMARK_NOTE = """\
python scripts/bench_cpg_unit.py (this machine, 2 shared cores):
  see the script's output; the figures are reported in the module's
  design note in the issue and in the script's docstring."""

# Columns of the time basis β (the ``combine`` system's w).
_B1, _BS, _BSD, _BN, _BN2, _BOD, _BSN, _BSN2, _BSOD = range(9)
_NUM_BASIS = 9
# Outputs of ``blend_clock``.
_T1, _TINV2PI, _TS, _TSD, _TN, _TN2, _TOD = range(7)
_NUM_CLOCK = 7
# Rows of ``combine``'s output.
_ROW_XDOT, _ROW_PSIDOT, _ROW_THETA, _ROW_THETADOT = 0, 8, 12, 16
_NUM_ROWS = 20
_NUM_PACKED_NETWORK = NUM_NEURONS * NUM_NEURONS + 2 * NUM_NEURONS + 1


# --- Blends: the same semantics as cpg_unit._Blend. ---

def _BlendAt(start, end, t0, duration, t):
    """(value, rate or None) of the C¹ smoothstep at time t."""
    if duration <= 0.0 or t >= t0 + duration:
        return end, None
    if t <= t0:
        return start, None
    u = (t - t0) / duration
    s = u * u * (3.0 - 2.0 * u)
    ds = 6.0 * u * (1.0 - u) / duration
    delta = end - start
    return start + s * delta, ds * delta


@dataclasses.dataclass
class _Blend:
    start: np.ndarray
    end: np.ndarray
    t0: float = 0.0
    duration: float = 0.0

    def At(self, t):
        return _BlendAt(self.start, self.end, self.t0, self.duration, t)

    def Retarget(self, end, t, duration) -> "_Blend":
        """A blend from the value at t to ``end``; an unchanged target keeps
        the running blend (cpg_unit._Retarget)."""
        end = np.asarray(end, dtype=float)
        if np.array_equal(self.end, end):
            return self
        current, _ = self.At(t)
        return _Blend(np.array(current, dtype=float, copy=True), end.copy(),
                      float(t), float(duration))


def _PackNetwork(network: RecurrentNetwork, period: float) -> np.ndarray:
    """W, α, τ scaled to the period, ω (as cpg_unit._PackNetwork)."""
    return np.concatenate([network.W.ravel(), network.alpha,
                           network.Rates(period), [2.0 * np.pi / period]])


def _UnpackNetwork(packed):
    n = NUM_NEURONS
    return (packed[:n * n].reshape(n, n), packed[n * n:n * n + n],
            packed[n * n + n:n * n + 2 * n], float(packed[-1]))


def _Kappa(a1, floor):
    return np.where(np.abs(a1) >= floor, a1,
                    np.where(a1 < 0.0, -floor, floor))


@dataclasses.dataclass
class _Book:
    """Everything a context holds, as numbers (the ``storage`` parameter)."""

    a: np.ndarray               # target coefficients (4, N+1)
    b: np.ndarray
    period: float
    phase_offsets: np.ndarray   # target offsets as given (4,)
    network_id: int
    regulation_gain: float
    reflex_gain_floor: float
    transition_s: float
    coefficients: _Blend        # values (2, 4, N+1)
    offsets: _Blend             # values (4,)
    network: _Blend             # values: _PackNetwork

    @staticmethod
    def Size(num_harmonics: int) -> int:
        nc = NUM_LEGS * (num_harmonics + 1)
        return (2 * nc + 1 + NUM_LEGS + 4 + (4 * nc + 2) +
                (2 * NUM_LEGS + 2) + (2 * _NUM_PACKED_NETWORK + 2))

    def Pack(self) -> np.ndarray:
        c, o, n = self.coefficients, self.offsets, self.network
        return np.concatenate([
            self.a.ravel(), self.b.ravel(), [self.period],
            self.phase_offsets, [self.network_id, self.regulation_gain,
                                 self.reflex_gain_floor, self.transition_s],
            c.start.ravel(), c.end.ravel(), [c.t0, c.duration],
            o.start, o.end, [o.t0, o.duration],
            n.start, n.end, [n.t0, n.duration]])

    @classmethod
    def Unpack(cls, v: np.ndarray, num_harmonics: int) -> "_Book":
        nc = NUM_LEGS * (num_harmonics + 1)
        shape = (NUM_LEGS, num_harmonics + 1)
        pos = 0

        def Take(k):
            nonlocal pos
            out = v[pos:pos + k]
            pos += k
            return np.array(out, dtype=float)

        a = Take(nc).reshape(shape)
        b = Take(nc).reshape(shape)
        period = float(Take(1)[0])
        offsets = Take(NUM_LEGS)
        nid, c, floor, ts = Take(4)
        cs = Take(2 * nc).reshape((2,) + shape)
        ce = Take(2 * nc).reshape((2,) + shape)
        ct0, cd = Take(2)
        fs, fe = Take(NUM_LEGS), Take(NUM_LEGS)
        ot0, od = Take(2)
        ps, pe = Take(_NUM_PACKED_NETWORK), Take(_NUM_PACKED_NETWORK)
        nt0, nd = Take(2)
        return cls(a=a, b=b, period=period, phase_offsets=offsets,
                   network_id=int(round(nid)), regulation_gain=float(c),
                   reflex_gain_floor=float(floor), transition_s=float(ts),
                   coefficients=_Blend(cs, ce, float(ct0), float(cd)),
                   offsets=_Blend(fs, fe, float(ot0), float(od)),
                   network=_Blend(ps, pe, float(nt0), float(nd)))


# --- The index layout of the primitives, fixed by N. ---

_EPSILON = 1e-8   # tanh(ε v)/ε = v (1 - (ε v)²/3 + ...): exact to ~1e-16


class _Layout:
    """Feature, unit, bank and routing indices for N harmonics."""

    def __init__(self, num_harmonics: int):
        N = self.N = num_harmonics
        L = NUM_LEGS
        n = np.arange(1, N + 1)
        self.n = n.astype(float)
        legs = np.arange(L)[:, None]
        # The MLP's input: [x (8), nψ (4N, sin/cos), r (4), s_n x (8)], the
        # harmonics leg-major (leg i, harmonic n at i N + n - 1). Its
        # features: x, then sin and cos of each nψ, then r, then s_n x.
        self.num_inputs = NUM_NEURONS + L * N + L + NUM_NEURONS
        self.sin_cos = ([False] * NUM_NEURONS + [True] * (L * N) +
                        [False] * (L + NUM_NEURONS))
        self.FX = 0
        j = legs * N + (n - 1)                          # (4, N)
        self.sin_idx = NUM_NEURONS + 2 * j
        self.cos_idx = NUM_NEURONS + 2 * j + 1
        self.FR = NUM_NEURONS + 2 * L * N
        self.FSX = self.FR + L
        self.num_features = self.FSX + NUM_NEURONS
        # Hidden (tanh) units: h = tanh(W(t) x), then ε-scaled linear units.
        names = [("h", NUM_NEURONS), ("E", NUM_NEURONS), ("P0", L),
                 ("P1", L), ("Q0", L), ("Q1", L), ("r", L)]
        self.unit = {}
        k = 0
        for name, size in names:
            self.unit[name] = np.arange(k, k + size)
            k += size
        self.num_hidden = k
        # MLP outputs: the banks, then the phase rates [ω, Δω, 2π Δf].
        names = [("xdot_1", 8), ("xdot_n", 8), ("xdot_n2", 8), ("xdot_s", 4),
                 ("P0", 4), ("P1", 4), ("td_1", 4), ("td_s", 4),
                 ("td_n", 4), ("td_n2", 4), ("td_od", 4), ("td_sn", 4),
                 ("td_sn2", 4), ("td_sod", 4), ("rates", 2 + L)]
        self.bank = {}
        k = 0
        for name, size in names:
            self.bank[name] = np.arange(k, k + size)
            k += size
        self.num_outputs = k
        # ``combine``'s A (20 x 9, column-major): entry -> MLP output.
        self.main_entries = []   # (row, col, mlp output index)
        b = self.bank
        for j in range(NUM_NEURONS):
            r = _ROW_XDOT + j
            self.main_entries += [(r, _B1, b["xdot_1"][j]),
                                  (r, _BN, b["xdot_n"][j]),
                                  (r, _BN2, b["xdot_n2"][j])]
            if j < L:
                self.main_entries.append((r, _BS, b["xdot_s"][j]))
        for i in range(L):
            r = _ROW_PSIDOT + i
            self.main_entries += [(r, _B1, b["rates"][0]),
                                  (r, _BN, b["rates"][1]),
                                  (r, _BOD, b["rates"][2 + i])]
            r = _ROW_THETA + i
            self.main_entries += [(r, _B1, b["P0"][i]), (r, _BS, b["P1"][i])]
            r = _ROW_THETADOT + i
            for col, name in ((_B1, "td_1"), (_BS, "td_s"), (_BSD, "P1"),
                              (_BN, "td_n"), (_BN2, "td_n2"),
                              (_BOD, "td_od"), (_BSN, "td_sn"),
                              (_BSN2, "td_sn2"), (_BSOD, "td_sod")):
                self.main_entries.append((r, col, b[name][i]))
        # ``products``: w = [1, 2, .., N, 1/2π, s_n, s]; rows: nψ (4N),
        # s_n x (8), s s_n, s s_n², s ṡ_o, ψ/2π (4).
        self.PW_N = 0               # column of harmonic n is n - 1
        self.PW_INV2PI = N
        self.PW_SN = N + 1
        self.PW_S = N + 2
        self.num_pcols = N + 3
        self.PR_HARM = 0
        self.PR_SNX = L * N
        self.PR_SSN = self.PR_SNX + NUM_NEURONS
        self.PR_SSN2 = self.PR_SSN + 1
        self.PR_SSOD = self.PR_SSN + 2
        self.PR_PHASE = self.PR_SSN + 3
        self.num_prows = self.PR_PHASE + L
        # ``clock`` outputs: x_0, 1, 2, .., N, 1/2π, s, ṡ, s_n, s_n², ṡ_o.
        self.C_X0 = 0
        self.C_N = 1                # constant n at C_N + n - 1
        self.C_INV2PI = 1 + N
        self.C_S = self.C_INV2PI + 1
        self.C_SD = self.C_S + 1
        self.C_SN = self.C_S + 2
        self.C_SN2 = self.C_S + 3
        self.C_OD = self.C_S + 4
        self.num_clock = self.C_OD + 1
        self.num_params = (self.num_hidden * (self.num_features + 1) +
                           self.num_outputs * (self.num_hidden + 1))


def _Compile(book: _Book, layout: _Layout):
    """The run-time parameters of the primitives for ``book``.

    Returns (clock parameters (6,), MLP parameters).
    """
    L = NUM_LEGS
    c = book.regulation_gain
    floor = book.reflex_gain_floor
    timing = np.zeros(6)

    def Parts(blend: _Blend, k):
        if blend.duration > 0.0:
            timing[2 * k] = blend.t0
            timing[2 * k + 1] = 1.0 / blend.duration
            return blend.start, blend.end - blend.start
        # An instant change: the end value holds from the start.
        return blend.end, np.zeros_like(blend.end)

    coef_s, coef_d = Parts(book.coefficients, 0)
    net_s, net_d = Parts(book.network, 1)
    _, off_d = Parts(book.offsets, 2)

    a_s, b_s = coef_s[0], coef_s[1]
    da, db = coef_d[0], coef_d[1]
    kappa_s = _Kappa(a_s[:, 1], floor)
    kappa_e = _Kappa(a_s[:, 1] + da[:, 1], floor)
    dkappa = kappa_e - kappa_s
    rho = 1.0 / kappa_e - 1.0 / kappa_s
    W_s, alpha_s, tau_s, omega_s = _UnpackNetwork(net_s)
    dW, dalpha, dtau, domega = _UnpackNetwork(net_d)
    ta0 = tau_s * alpha_s
    ta1 = tau_s * dalpha + dtau * alpha_s
    ta2 = dtau * dalpha

    lay = layout
    U = lay.unit
    eps = _EPSILON
    legs = np.arange(L)
    neurons = np.arange(NUM_NEURONS)
    n = lay.n
    cos1 = lay.cos_idx[:, 0]
    sin1 = lay.sin_idx[:, 0]

    # Layer 1: h = tanh(W_s x + ΔW (s_n x)); the rest are ε-scaled linear
    # units, tanh(ε v)/ε = v.
    W1 = np.zeros((lay.num_hidden, lay.num_features))
    b1 = np.zeros(lay.num_hidden)
    W1[np.ix_(U["h"], lay.FX + neurons)] = W_s
    W1[np.ix_(U["h"], lay.FSX + neurons)] = dW
    creg = np.where(neurons < L, c, 0.0)
    W1[U["E"], lay.FX + neurons] = -(1.0 + creg)
    W1[U["E"][:L], cos1] = c

    def Pattern(rows, a, b, kappa):
        """a0 + Σ (a_n cos nψ + b_n sin nψ) + κ (x - cos ψ), per leg."""
        b1[rows] = a[:, 0]
        W1[rows[:, None], lay.cos_idx] = a[:, 1:]
        W1[rows[:, None], lay.sin_idx] = b[:, 1:]
        W1[rows, lay.FX + legs] += kappa
        W1[rows, cos1] -= kappa

    def Slope(rows, a, b, kappa):
        """Σ n (b_n cos nψ - a_n sin nψ) + κ sin ψ, per leg."""
        W1[rows[:, None], lay.cos_idx] = n * b[:, 1:]
        W1[rows[:, None], lay.sin_idx] = -n * a[:, 1:]
        W1[rows, sin1] += kappa

    Pattern(U["P0"], a_s, b_s, kappa_s)
    Pattern(U["P1"], da, db, dkappa)
    Slope(U["Q0"], a_s, b_s, kappa_s)
    Slope(U["Q1"], da, db, dkappa)
    W1[U["r"], lay.FR + legs] = 1.0
    lin = np.concatenate([U[k] for k in ("E", "P0", "P1", "Q0", "Q1", "r")])
    W1[lin] *= eps
    b1[lin] *= eps

    # Layer 2: the banks, linear in h and the (unscaled) linear units.
    W2 = np.zeros((lay.num_outputs, lay.num_hidden))
    b2 = np.zeros(lay.num_outputs)
    B = lay.bank
    iE, ih, ir = U["E"], U["h"], U["r"]
    iEl, ihl = iE[:L], ih[:L]

    W2[B["xdot_1"], iE] = tau_s
    W2[B["xdot_1"], ih] = ta0
    W2[B["xdot_1"][:L], ir] = 1.0 / kappa_s
    W2[B["xdot_n"], iE] = dtau
    W2[B["xdot_n"], ih] = ta1
    W2[B["xdot_n2"], ih] = ta2
    W2[B["xdot_s"], ir] = rho
    W2[B["P0"], U["P0"]] = 1.0
    W2[B["P1"], U["P1"]] = 1.0
    two_pi_df = 2.0 * np.pi * off_d

    def Td(name, q_unit, q_scale, e_scale=None, h_scale=None):
        rows = B[name]
        W2[rows, q_unit] = q_scale
        if e_scale is not None:
            W2[rows, iEl] = e_scale
        if h_scale is not None:
            W2[rows, ihl] = h_scale

    Td("td_1", U["Q0"], omega_s, kappa_s * tau_s[:L], kappa_s * ta0[:L])
    W2[B["td_1"], ir] = 1.0
    Td("td_s", U["Q1"], omega_s, dkappa * tau_s[:L], dkappa * ta0[:L])
    Td("td_n", U["Q0"], domega, kappa_s * dtau[:L], kappa_s * ta1[:L])
    Td("td_n2", U["Q0"], 0.0, None, kappa_s * ta2[:L])
    Td("td_od", U["Q0"], two_pi_df)
    Td("td_sn", U["Q1"], domega, dkappa * dtau[:L], dkappa * ta1[:L])
    Td("td_sn2", U["Q1"], 0.0, None, dkappa * ta2[:L])
    Td("td_sod", U["Q1"], two_pi_df)
    b2[B["rates"]] = np.concatenate([[omega_s, domega], two_pi_df])
    W2[:, lin] /= eps
    mlp = np.concatenate([W1.ravel(order="F"), b1, W2.ravel(order="F"), b2])
    return timing, mlp


def _InitialState(period, offsets, t):
    psi = 2.0 * np.pi * (t / period + np.asarray(offsets, dtype=float))
    return np.concatenate([np.cos(psi), np.sin(psi), psi])


def _MakeSelector(inputs, outputs, zero_port):
    """Selector from ``inputs`` [(name, size)] and ``outputs``
    [(name, [(port, offset) | None])]; None entries read zeros."""
    p = SelectorParams()
    p.inputs = [SelectorParams.InputPortParams(name=name, size=size)
                for name, size in inputs]
    outs = []
    for name, picks in outputs:
        sel = []
        for k, pick in enumerate(picks):
            port, offset = (zero_port, k) if pick is None else pick
            sel.append(SelectorParams.OutputSelection(
                input_port_index=port, input_offset=offset))
        outs.append(SelectorParams.OutputPortParams(name=name,
                                                    selections=sel))
    p.outputs = outs
    return Selector(p)


class FastCpgUnit(Diagram):
    """``CpgUnit`` with its per-step work in C++ (see the module docstring).

    .. pydrake_system::

        name: FastCpgUnit
        input_ports:
        - reflex
        output_ports:
        - position
        - velocity
        - neurons
        - phase
    """

    def __init__(self, params: CpgParams, name: str = "cpg_unit"):
        super().__init__()
        N = self._num_harmonics = params.num_harmonics
        self._layout = lay = _Layout(N)
        self._networks: list[RecurrentNetwork] = []
        book = self._BookFromParams(params)
        L = NUM_LEGS
        builder = DiagramBuilder()

        def Add(name, system):
            return builder.AddNamedSystem(name, system)

        # The unit's state [x; ψ] is split as x_0 in the clock (a
        # SymbolicVectorSystem in a continuous diagram needs a continuous
        # state of its own) and [x_1..x_7; ψ] in the integrator; the clock is
        # added first so the diagram's state vector is in CpgUnit's order.
        t = Variable("t")
        x0 = MakeVectorVariable(1, "x0")
        x0dot = MakeVectorVariable(1, "x0dot")
        p = MakeVectorVariable(6, "blend")

        def Ramp(k):
            # Written so that the default (NaN) parameters give NaN.
            return sym_min(sym_max((t - p[2 * k]) * p[2 * k + 1], 0.0), 1.0)

        uc, un, uo = Ramp(0), Ramp(1), Ramp(2)
        s_n = un * un * (3.0 - 2.0 * un)
        out = [None] * lay.num_clock
        out[lay.C_X0] = x0[0] + 0.0
        for k in range(N):
            out[lay.C_N + k] = 0.0 * t + float(k + 1)
        out[lay.C_INV2PI] = 0.0 * t + 1.0 / (2.0 * np.pi)
        out[lay.C_S] = uc * uc * (3.0 - 2.0 * uc)
        out[lay.C_SD] = 6.0 * uc * (1.0 - uc) * p[1]
        out[lay.C_SN] = s_n
        out[lay.C_SN2] = s_n * s_n
        out[lay.C_OD] = 6.0 * uo * (1.0 - uo) * p[5]
        clock = self._clock = Add("clock", SymbolicVectorSystem(
            time=t, state=x0, input=x0dot, parameter=p,
            dynamics=x0dot, output=out))
        integrator = self._integrator = Add("integrator", Integrator(11))
        z0 = _InitialState(params.period, params.phase_offsets, 0.0)
        integrator.set_default_integral_value(z0[1:])
        num_zeros = max(_NUM_ROWS * _NUM_BASIS,
                        lay.num_prows * lay.num_pcols)
        self._aux = Add("storage", ConstantVectorSource(
            np.concatenate([np.zeros(num_zeros), book.Pack()])))
        self._storage_offset = num_zeros
        products = Add("products", LinearTransformDensity(
            RandomDistribution.kUniform, lay.num_pcols, lay.num_prows))
        mlp = self._mlp = Add("mlp", MultilayerPerceptron(
            lay.sin_cos, [lay.num_hidden, lay.num_outputs],
            [PerceptronActivationType.kTanh,
             PerceptronActivationType.kIdentity]))
        combine = Add("combine", LinearTransformDensity(
            RandomDistribution.kUniform, _NUM_BASIS, _NUM_ROWS))
        phase_wrap = Add("phase_wrap", WrapToSystem(L))
        for i in range(L):
            phase_wrap.set_interval(i, 0.0, 1.0)

        # The router's inputs.
        IX, IR, IC, IZERO, IP, IM, IY = range(7)
        inputs = [("z", 11), ("reflex", L), ("clock", lay.num_clock),
                  ("storage", num_zeros + book.Pack().size),
                  ("products", lay.num_prows), ("mlp", lay.num_outputs),
                  ("combined", _NUM_ROWS)]
        rows, cols = lay.num_prows, lay.num_pcols
        # x_k and ψ_i as router picks.
        X = [(IC, lay.C_X0)] + [(IX, k) for k in range(NUM_NEURONS - 1)]
        PSI = [(IX, NUM_NEURONS - 1 + i) for i in range(L)]
        A_p = [None] * (rows * cols)
        for i in range(L):
            for k in range(N):
                A_p[(lay.PW_N + k) * rows + lay.PR_HARM + i * N + k] = PSI[i]
            A_p[lay.PW_INV2PI * rows + lay.PR_PHASE + i] = PSI[i]
        for k in range(NUM_NEURONS):
            A_p[lay.PW_SN * rows + lay.PR_SNX + k] = X[k]
        A_p[lay.PW_S * rows + lay.PR_SSN] = (IC, lay.C_SN)
        A_p[lay.PW_S * rows + lay.PR_SSN2] = (IC, lay.C_SN2)
        A_p[lay.PW_S * rows + lay.PR_SSOD] = (IC, lay.C_OD)
        w_p = ([(IC, lay.C_N + k) for k in range(N)] +
               [(IC, lay.C_INV2PI), (IC, lay.C_SN), (IC, lay.C_S)])
        mlp_in = (X +
                  [(IP, lay.PR_HARM + j) for j in range(L * N)] +
                  [(IR, i) for i in range(L)] +
                  [(IP, lay.PR_SNX + k) for k in range(NUM_NEURONS)])
        A_main = [None] * (_NUM_ROWS * _NUM_BASIS)
        for row, col, k in lay.main_entries:
            A_main[col * _NUM_ROWS + row] = (IM, k)
        w_main = [None] * _NUM_BASIS
        w_main[_B1] = (IC, lay.C_N)            # the constant 1
        w_main[_BS] = (IC, lay.C_S)
        w_main[_BSD] = (IC, lay.C_SD)
        w_main[_BN] = (IC, lay.C_SN)
        w_main[_BN2] = (IC, lay.C_SN2)
        w_main[_BOD] = (IC, lay.C_OD)
        w_main[_BSN] = (IP, lay.PR_SSN)
        w_main[_BSN2] = (IP, lay.PR_SSN2)
        w_main[_BSOD] = (IP, lay.PR_SSOD)
        outputs = [
            ("A_products", A_p),
            ("w_products", w_p),
            ("mlp_in", mlp_in),
            ("A_main", A_main),
            ("w_main", w_main),
            ("zdot", [(IY, _ROW_XDOT + k) for k in range(1, 12)]),
            ("x0dot", [(IY, _ROW_XDOT)]),
            ("neurons", X),
            ("position", [(IY, _ROW_THETA + i) for i in range(L)]),
            ("velocity", [(IY, _ROW_THETADOT + i) for i in range(L)]),
            ("phase_raw", [(IP, lay.PR_PHASE + i) for i in range(L)]),
        ]
        router = Add("router", _MakeSelector(inputs, outputs, IZERO))
        port = router.GetOutputPort
        Connect = builder.Connect
        for index, source in ((IX, integrator.get_output_port()),
                              (IC, clock.get_output_port()),
                              (IZERO, self._aux.get_output_port()),
                              (IP, products.get_output_port(0)),
                              (IM, mlp.get_output_port()),
                              (IY, combine.get_output_port(0))):
            Connect(source, router.get_input_port(index))
        Connect(port("A_products"), products.GetInputPort("A"))
        Connect(port("w_products"), products.GetInputPort("w_in"))
        Connect(port("mlp_in"), mlp.get_input_port())
        Connect(port("A_main"), combine.GetInputPort("A"))
        Connect(port("w_main"), combine.GetInputPort("w_in"))
        Connect(port("zdot"), integrator.get_input_port())
        Connect(port("x0dot"), clock.get_input_port())
        Connect(port("phase_raw"), phase_wrap.get_input_port())
        builder.ExportInput(router.get_input_port(IR), "reflex")
        builder.ExportOutput(port("position"), "position")
        builder.ExportOutput(port("velocity"), "velocity")
        builder.ExportOutput(port("neurons"), "neurons")
        builder.ExportOutput(phase_wrap.get_output_port(), "phase")
        builder.BuildInto(self)
        self.set_name(name)

    # --- Contexts. ---

    def CreateDefaultContext(self):
        """A default context, initialized (see ``InitializeContext``)."""
        context = super().CreateDefaultContext()
        self.InitializeContext(context)
        return context

    def InitializeContext(self, context) -> None:
        """Writes the primitives' parameters from the unit's bookkeeping.

        A context that Drake creates by itself (e.g. a parent diagram's)
        holds the MultilayerPerceptron's default (zero) weights and the
        clock's default (NaN) parameters, so its outputs are NaN until this,
        ``SetInitialState`` or any run-time change is called on it.
        """
        self._Write(context, self._Book(context))

    def IsInitialized(self, context) -> bool:
        params = self.GetSubsystemContext(self._clock, context) \
            .get_numeric_parameter(0).value()
        return bool(np.all(np.isfinite(params)))

    # --- Port accessors (Drake style). ---

    def get_reflex_input_port(self):
        return self.get_input_port(0)

    def get_position_output_port(self):
        return self.get_output_port(0)

    def get_velocity_output_port(self):
        return self.get_output_port(1)

    def get_neurons_output_port(self):
        return self.get_output_port(2)

    def get_phase_output_port(self):
        return self.get_output_port(3)

    @property
    def num_harmonics(self) -> int:
        return self._num_harmonics

    # --- Bookkeeping. ---

    def _NetworkId(self, network: RecurrentNetwork) -> int:
        for k, known in enumerate(self._networks):
            if known is network:
                return k
        self._networks.append(network)
        return len(self._networks) - 1

    def _BookFromParams(self, params: CpgParams) -> _Book:
        coef = np.stack([params.a, params.b])
        off = np.asarray(params.phase_offsets, dtype=float)
        packed = _PackNetwork(params.network, params.period)
        return _Book(
            a=params.a.copy(), b=params.b.copy(), period=params.period,
            phase_offsets=off.copy(),
            network_id=self._NetworkId(params.network),
            regulation_gain=params.regulation_gain,
            reflex_gain_floor=params.reflex_gain_floor,
            transition_s=params.transition_s,
            coefficients=_Blend(coef, coef.copy()),
            offsets=_Blend(off, off.copy()),
            network=_Blend(packed, packed.copy()))

    def _Sub(self, system, context):
        return self.GetMutableSubsystemContext(system, context)

    def _Book(self, context) -> _Book:
        v = self._aux.get_source_value(
            self.GetSubsystemContext(self._aux, context)).value()
        return _Book.Unpack(v[self._storage_offset:], self._num_harmonics)

    def _Write(self, context, book: _Book) -> None:
        timing, mlp = _Compile(book, self._layout)
        aux = self._aux.get_mutable_source_value(self._Sub(self._aux, context))
        aux.get_mutable_value()[self._storage_offset:] = book.Pack()
        self._Sub(self._clock, context).get_mutable_numeric_parameter(
            0).SetFromVector(timing)
        self._mlp.SetParameters(self._Sub(self._mlp, context), mlp)

    def _CheckHarmonics(self, params: CpgParams) -> None:
        if params.num_harmonics != self._num_harmonics:
            raise ValueError(f"this unit was built with "
                             f"{self._num_harmonics} harmonics, got "
                             f"{params.num_harmonics}")

    # --- State. ---

    def OscillatorPhases(self, context) -> np.ndarray:
        """ψ_i = φ_1i of each leg (rad, unwrapped)."""
        return context.get_continuous_state_vector().CopyToVector()[
            NUM_NEURONS:]

    def SetInitialState(self, context, t: float | None = None) -> None:
        """Puts the unit on its target cycle at the context's time (or t)."""
        book = self._Book(context)
        if not self.IsInitialized(context):
            self._Write(context, book)
        t = context.get_time() if t is None else t
        offsets, _ = book.offsets.At(t)
        context.SetContinuousState(_InitialState(book.period, offsets, t))

    # --- Parameters and run-time changes (the semantics of CpgUnit). ---

    def get_params(self, context) -> CpgParams:
        """The unit's parameters, with the *target* coefficients/offsets."""
        book = self._Book(context)
        return CpgParams(network=self._networks[book.network_id],
                         a=book.a, b=book.b, period=book.period,
                         phase_offsets=tuple(book.phase_offsets),
                         regulation_gain=book.regulation_gain,
                         reflex_gain_floor=book.reflex_gain_floor,
                         transition_s=book.transition_s)

    def SetParams(self, context, params: CpgParams) -> None:
        """Replaces every parameter at once, without blending."""
        self._CheckHarmonics(params)
        self._Write(context, self._BookFromParams(params))

    def _Blend(self, context, params: CpgParams,
               transition_s: float | None) -> None:
        self._CheckHarmonics(params)
        book = self._Book(context)
        t = context.get_time()
        d = params.transition_s if transition_s is None else transition_s
        if not (np.isfinite(d) and d >= 0):
            raise ValueError(f"transition_s must be >= 0, got {d!r}")
        current, _ = book.offsets.At(t)
        offsets = np.asarray(params.phase_offsets, dtype=float)
        if not np.array_equal(offsets, book.offsets.end):
            offsets = current + (np.mod(offsets - current + 0.5, 1.0) - 0.5)
        new = self._BookFromParams(params)
        new.coefficients = book.coefficients.Retarget(
            np.stack([params.a, params.b]), t, d)
        new.offsets = book.offsets.Retarget(offsets, t, d)
        new.network = book.network.Retarget(
            _PackNetwork(params.network, params.period), t, d)
        self._Write(context, new)

    def SetFourierCoefficients(self, context, a, b,
                               transition_s: float | None = None) -> None:
        """Blends to new coefficients (4, N+1) from the context's time on."""
        self._Blend(context, dataclasses.replace(self.get_params(context),
                                                 a=a, b=b), transition_s)

    def SetGait(self, context, gait: Gait | tuple,
                network: RecurrentNetwork | None = None,
                transition_s: float | None = None) -> None:
        """Changes the leg phase offsets and optionally the network."""
        offsets = gait.phase_offsets if isinstance(gait, Gait) else gait
        params = self.get_params(context)
        self._Blend(context, dataclasses.replace(
            params, phase_offsets=tuple(offsets),
            network=network or params.network), transition_s)

    def SetPeriod(self, context, period: float,
                  transition_s: float | None = None) -> None:
        """Changes T: ω and τ scale together, without retraining (blended)."""
        self._Blend(context, dataclasses.replace(self.get_params(context),
                                                 period=period),
                    transition_s)

    def ReflexTimeConstant(self, context=None) -> float:
        """1/λ with λ = τ(1 + c): how fast a reflex offset builds and fades."""
        book = self._Book(context if context is not None
                          else self.CreateDefaultContext())
        rates = _UnpackNetwork(book.network.end)[2]
        return float(1.0 / (np.mean(rates) * (1.0 + book.regulation_gain)))


def MakeFastCpgUnit(params: CpgParams, name: str = "cpg_unit") -> FastCpgUnit:
    """The fast equivalent of ``CpgUnit(params, name)``."""
    return FastCpgUnit(params, name)
