"""The CPG unit as Drake C++ primitives: the same unit as
``cpg_drake.cpg.unit.CpgUnit``, with every per-step computation in Drake's
C++ systems (``cpg.implementation: primitives``). Since ``CpgUnit``'s
arithmetic is compiled (``cpg_kernel``), this form is no faster in the
closed loop (``cpg-drake bench``); it stays as a cross-check of the
equations and as an example of building a system from primitives.

``MakePrimitivesCpgUnit(params, name)`` returns a ``PrimitivesCpgUnit``: a
small Diagram of C++ primitives with the ports of ``CpgUnit`` (input
``reflex`` (4); outputs ``position`` (4), ``velocity`` (4), ``neurons`` (8),
``phase`` (4), ``desired_state`` (8))
and its run-time API (``SetFourierCoefficients``, ``SetGait``, ``SetPeriod``,
``SetParams``, ``SetInitialState``, ``get_params``, ``ReflexTimeConstant``,
``OscillatorPhases``, the port getters). Its continuous state is
``CpgUnit``'s 12-vector [x (8); ψ (4)], in the same order. Python runs only
when the API is called; the simulator's steps run no Python.

Why a Diagram and not one LeafSystem
------------------------------------
The only C++ LeafSystem that evaluates a formula is ``SymbolicVectorSystem``;
it copies a symbolic Environment of *every* declared variable at each
evaluation and walks expression trees without sharing subexpressions.
Measured here (explicit Euler at 1 ms, min of 5): ≈0.05 µs per declared
variable per evaluation, 0.1-0.25 µs per output expression, 0.7 µs for one
``if_then_else`` clamp. The unit has ~150 run-time-changeable numbers, so one
SymbolicVectorSystem costs tens of µs per evaluation, no faster than the
Python unit. A primitive costs ≈0.27 µs per step even when idle (time
propagation, cache invalidation, event collection) and its arithmetic runs
in Eigen, so the fastest form found is 8 primitives:

* ``clock`` (SymbolicVectorSystem; 5 small expressions of the time and 7
  parameters): the blend functions s = h01(u), ṡ, σ = d h10(u), σ̇ of the
  coefficients (cpg_unit's cubic Hermite blends), s_n, s_n² of the network
  and ṡ_o of the offsets, u = clamp((t - t0)/d). A SymbolicVectorSystem in a
  continuous diagram must have a continuous state (Drake evaluates every
  subsystem's derivatives), so it carries x_0; ``integrator`` (Integrator)
  carries [x_1..x_7; ψ], and the clock comes first so the diagram's state
  vector is in CpgUnit's order.
* ``products`` (LinearTransformDensity, used as the bilinear map y = A w):
  nψ_i (harmonic phases), s_n x, the products of the coefficient and the
  network/offset blend functions, and ψ/2π.
* ``mlp`` (MultilayerPerceptron, sin/cos input features): layer 1 is
  h = tanh(W_s x + ΔW (s_n x)) = tanh(W(t) x) plus ε-scaled linear units
  (tanh(ε v)/ε = v to 1e-16) for the Fourier patterns and their ψ-slopes
  at the start values, changes and start rates of the coefficients; layer 2
  gives the 112 nonzero entries of the matrix A(z) below. All the run-time
  numbers (coefficients, W, α, τ, ω, offsets' rates, gains) are its weights.
* ``combine`` (LinearTransformDensity): [ẋ; ψ̇; θ; θ̇] = A(z) β(t), β the
  14 products of the blend functions.
* ``router`` (Selector): all the wiring, ``storage`` (ConstantVectorSource):
  zeros for the router and the run-time bookkeeping (targets and blends, as
  numbers, so everything lives in the context), ``phase_wrap``
  (WrapToSystem): the phase output, evaluated only when pulled.

The formulation: with the blend functions above, everything ``CpgUnit``
computes is a sum of (function of time) × (function of the state and input
that is linear in the run-time numbers):

    ẋ = τ(t) E + (τα)(t) h + r q(t),        ψ̇ = Ω(t) = ω(t) + 2π ḟ(t),
    θ = P0 + s P1 + σ P2,
    θ̇ = Ω(t) (Q0 + s Q1 + σ Q2) + ṡ P1 + σ̇ P2 + κ(t) (τ(t) E + (τα)(t) h) + r,

with E = -(1 + c) x + c cos ψ (the leak and Eq. 5), κ(t) = κ_s + s Δκ + σ κ̇_0,
τ(t) and (τα)(t) polynomials in s_n, and P, Q linear in [1, x, cos nψ,
sin nψ]. Expanding the products gives A(z) β(t).

Equivalence with ``CpgUnit`` and its limits
-------------------------------------------
Outside blends, and through coefficient, period, network and gait blends
(including the heading controller's mid-blend retargets), outputs and
derivatives agree with ``CpgUnit`` to ~1e-14 (tests/test_cpg_unit_primitives.py).
The approximations, each continuous (the commands stay C¹ where CpgUnit's
are):

* The reflex gain q(t) = 1/κ(t) is linear in (s, σ) with the end values and
  the start slope exact, instead of the reciprocal of the blended κ: this
  only matters while a coefficient blend changes |a_1| above
  ``reflex_gain_floor`` (relative error ≤ (Δκ/κ)²/4) and the reflex is
  nonzero. With the trot k-library up to about 0.65 m/s every |a_1| is under
  the default floor, so κ is fixed and the unit is exact (the closed loop
  at 0.5 m/s gives CpgUnit's commands to 3e-15); at 1 m/s the hip-pitch and
  ankle |a_1| (0.25-0.30) are above it, and the start-up ramp from 0.03
  crosses it (next item): on ``rock_bars`` the commands differ by 1e-2 rad
  after 0.4 s. Knee of App. B (floor 0.05),
  a_1 × 1.3 then a trot → walk change and 8 retargets, reflex 0.3 sin 7t:
  max |Δθ| = 9e-5 rad, |Δθ̇| = 5e-3 rad/s over 3 s; 2e-15 with r = 0.
* κ is affine between its end values along a blend (CpgUnit clamps the
  blended |a_1| at the floor): they differ only while a blend crosses
  |a_1| = floor.
* The network's and the offsets' blends use their start values but not their
  start rates: exact unless a gait/period change is made while another one
  is still blending (the value stays continuous; the rate of ψ and of W
  then restarts from zero, as CpgUnit's blends did before its retargets
  became C¹; the phase lost is zero at the blend's end).

Other differences: a context that Drake creates by itself (a parent
diagram's ``CreateDefaultContext``) holds the primitives' defaults (zero MLP
weights, NaN clock parameters), so its outputs are NaN until
``SetInitialState``, ``InitializeContext`` or a run-time change is called on
it (``PrimitivesCpgUnit.CreateDefaultContext`` is initialized; the walking diagram
calls ``SetInitialState``); the reflex input must be connected or fixed
(CpgUnit reads an unconnected one as zero); a non-finite reflex propagates
instead of raising; a run-time change costs ~0.5 ms of Python (CpgUnit's
~0.15 ms).

Measured cost (``python scripts/bench_cpg_unit.py --repeats 5``: 4 units,
k-library trot, explicit Euler at 1 ms, the desired states pulled every
step by a discrete system, medians of 5 × 2 s): ``CpgUnit`` 13.0 µs per
unit per step, PrimitivesCpgUnit 11.7 µs (before CpgUnit's arithmetic was
compiled: 49.9 and 11.3 µs). With ``--steer`` (SetFourierCoefficients every
0.1 s, 0.2 s transitions, as the heading controller) 15.7 and 17.6 µs. Next
to the plant the primitives cost more than CpgUnit (``python
scripts/bench_in_plant.py``: 206 against 138 µs per step for four units),
and in the closed loop the full diagram runs at 733 against 642 ms per
simulated second (``cpg-drake bench``).
"""

from __future__ import annotations

import dataclasses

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

from cpg_drake.cpg.unit import (BlendTargets, CpgParams, CpgRunTimeChanges,
                                NeuronGains, NeuronSigns, _Blend,
                                _PackNetwork, _UnpackNetwork)
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.cpg.network import NUM_NEURONS, RecurrentNetwork

# Rows of ``combine``'s output.
_ROW_XDOT, _ROW_PSIDOT, _ROW_THETA, _ROW_THETADOT = 0, 8, 12, 16
_NUM_ROWS = 20
_NUM_PACKED_NETWORK = NUM_NEURONS * NUM_NEURONS + 2 * NUM_NEURONS + 1


# The blends and the network packing are cpg_unit's: the same semantics.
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

    def Pack(self) -> np.ndarray:
        parts = [self.a.ravel(), self.b.ravel(), [self.period],
                 self.phase_offsets, [self.network_id, self.regulation_gain,
                                      self.reflex_gain_floor,
                                      self.transition_s]]
        for blend in (self.coefficients, self.offsets, self.network):
            parts += [blend.start.ravel(), blend.end.ravel(),
                      blend.Rate0().ravel(),
                      [blend.t0, blend.duration,
                       0.0 if blend.start_rate is None else 1.0]]
        return np.concatenate(parts)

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
        def Blend(size, shape):
            start, end, rate = (Take(size).reshape(shape) for _ in range(3))
            t0, d, has_rate = Take(3)
            return _Blend(start, end, float(t0), float(d),
                          rate if has_rate else None)

        coefficients = Blend(2 * nc, (2,) + shape)
        offsets_blend = Blend(NUM_LEGS, (NUM_LEGS,))
        network = Blend(_NUM_PACKED_NETWORK, (_NUM_PACKED_NETWORK,))
        return cls(a=a, b=b, period=period, phase_offsets=offsets,
                   network_id=int(round(nid)), regulation_gain=float(c),
                   reflex_gain_floor=float(floor), transition_s=float(ts),
                   coefficients=coefficients, offsets=offsets_blend,
                   network=network)


# --- The index layout of the primitives, fixed by N. ---

_EPSILON = 1e-8   # tanh(ε v)/ε = v (1 - (ε v)²/3 + ...): exact to ~1e-16

# The time basis β, ``combine``'s w: products of a coefficient factor
# (1, s, σ) and a network/offset factor (1, s_n, s_n², ṡ_o), plus ṡ and σ̇.
_COEF_FACTORS = ("1", "s", "sig")
_NET_FACTORS = ("1", "sn", "sn2", "od")
_BASIS = [(c, n) for n in _NET_FACTORS for c in _COEF_FACTORS] + \
    [("sd", "1"), ("sigd", "1")]
_COL = {key: k for k, key in enumerate(_BASIS)}
_NUM_BASIS = len(_BASIS)


class _Layout:
    """Feature, unit, output and routing indices for N harmonics."""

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
        # Hidden (tanh) units: h = tanh(W(t) x), then ε-scaled linear units:
        # E (the leak and regulation), the pattern P and its ψ-slope Q for
        # the start, change and start rate of the coefficients, and r.
        names = [("h", NUM_NEURONS), ("E", NUM_NEURONS), ("P0", L),
                 ("P1", L), ("P2", L), ("Q0", L), ("Q1", L), ("Q2", L),
                 ("r", L)]
        self.unit = {}
        k = 0
        for name, size in names:
            self.unit[name] = np.arange(k, k + size)
            k += size
        self.num_hidden = k
        self.linear_units = np.arange(NUM_NEURONS, k)
        # MLP outputs: one per nonzero entry (row, column) of ``combine``'s
        # A, in this order.
        self.entries = []
        for j in range(NUM_NEURONS):
            self.entries += [(_ROW_XDOT + j, _COL["1", n])
                             for n in ("1", "sn", "sn2")]
            if j < L:
                self.entries += [(_ROW_XDOT + j, _COL[c, "1"])
                                 for c in ("s", "sig")]
        for i in range(L):
            self.entries += [(_ROW_PSIDOT + i, _COL["1", n])
                             for n in ("1", "sn", "od")]
            self.entries += [(_ROW_THETA + i, _COL[c, "1"])
                             for c in _COEF_FACTORS]
            self.entries += [(_ROW_THETADOT + i, k) for k in range(_NUM_BASIS)]
        self.output = {e: k for k, e in enumerate(self.entries)}
        self.num_outputs = len(self.entries)
        self.out_table = np.full((_NUM_ROWS, _NUM_BASIS), -1, dtype=int)
        for (row, col), k in self.output.items():
            self.out_table[row, col] = k
        # ``products``: w = [1, 2, .., N, 1/2π, s_n, s, σ]; rows: nψ (4N),
        # s_n x (8), s and σ times (s_n, s_n², ṡ_o), ψ/2π (4).
        self.PW_INV2PI = N
        self.PW_SN = N + 1
        self.PW_S = N + 2
        self.PW_SIG = N + 3
        self.num_pcols = N + 4
        self.PR_HARM = 0
        self.PR_SNX = L * N
        self.PR_PROD = self.PR_SNX + NUM_NEURONS    # (c, n) for c in s, σ
        self.prod_rows = {}
        k = self.PR_PROD
        for c in ("s", "sig"):
            for nf in ("sn", "sn2", "od"):
                self.prod_rows[c, nf] = k
                k += 1
        self.PR_PHASE = k
        self.num_prows = k + L
        # ``clock`` outputs: x_0, 1, 2, .., N, 1/2π, then the time functions.
        self.C_X0 = 0
        self.C_N = 1                # constant n at C_N + n - 1
        self.C_INV2PI = 1 + N
        names = ("s", "sd", "sig", "sigd", "sn", "sn2", "od")
        self.C = {name: self.C_INV2PI + 1 + k for k, name in enumerate(names)}
        self.num_clock = self.C_INV2PI + 1 + len(names)


def _Compile(book: _Book, layout: _Layout, signs):
    """The run-time parameters of the primitives for ``book``.

    Returns (clock parameters (7,), MLP parameters).
    """
    L = NUM_LEGS
    c = book.regulation_gain
    floor = book.reflex_gain_floor
    timing = np.zeros(7)

    def Parts(blend: _Blend):
        """(start, change, start rate, t0, duration) of a blend."""
        if blend.duration > 0.0:
            return (blend.start, blend.end - blend.start, blend.Rate0(),
                    blend.t0, blend.duration)
        # An instant change: the end value holds from the start.
        zero = np.zeros_like(blend.end)
        return blend.end, zero, zero, 0.0, 0.0

    coef_s, coef_d, coef_r, t0, d = Parts(book.coefficients)
    timing[0:3] = t0, (1.0 / d if d > 0 else 0.0), d
    # The network's and the offsets' start rates (nonzero only when they
    # are retargeted mid-blend) are left out: see the module docstring.
    net_s, net_d, _, t0, d = Parts(book.network)
    timing[3:5] = t0, (1.0 / d if d > 0 else 0.0)
    _, off_d, _, t0, d = Parts(book.offsets)
    timing[5:7] = t0, (1.0 / d if d > 0 else 0.0)

    a_s, b_s = coef_s[0], coef_s[1]
    da, db = coef_d[0], coef_d[1]
    ra, rb = coef_r[0], coef_r[1]
    a1 = a_s[:, 1]
    kappa_s = NeuronGains(a1, floor, signs)
    kappa_e = NeuronGains(a1 + da[:, 1], floor, signs)
    dkappa = kappa_e - kappa_s
    rkappa = np.where(np.abs(a1) >= floor, signs * np.sign(a1) * ra[:, 1],
                      0.0)
    kappa = {"1": kappa_s, "s": dkappa, "sig": rkappa}
    # The reflex gain 1/κ, linear in (s, σ) with the end values and the
    # start slope exact.
    gain = {"1": 1.0 / kappa_s, "s": 1.0 / kappa_e - 1.0 / kappa_s,
            "sig": -rkappa / kappa_s ** 2}
    W_s, alpha_s, tau_s, omega_s = _UnpackNetwork(net_s)
    dW, dalpha, dtau, domega = _UnpackNetwork(net_d)
    tau = {"1": tau_s, "sn": dtau}
    ta = {"1": tau_s * alpha_s, "sn": tau_s * dalpha + dtau * alpha_s,
          "sn2": dtau * dalpha}
    omega = {"1": np.full(L, omega_s), "sn": np.full(L, domega),
             "od": 2.0 * np.pi * off_d}

    lay = layout
    U = lay.unit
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

    def Pattern(rows, a, b, k):
        """a0 + Σ (a_n cos nψ + b_n sin nψ) + κ (x - cos ψ), per leg."""
        b1[rows] = a[:, 0]
        W1[rows[:, None], lay.cos_idx] = a[:, 1:]
        W1[rows[:, None], lay.sin_idx] = b[:, 1:]
        W1[rows, lay.FX + legs] += k
        W1[rows, cos1] -= k

    def Slope(rows, a, b, k):
        """Σ n (b_n cos nψ - a_n sin nψ) + κ sin ψ, per leg."""
        W1[rows[:, None], lay.cos_idx] = n * b[:, 1:]
        W1[rows[:, None], lay.sin_idx] = -n * a[:, 1:]
        W1[rows, sin1] += k

    for tag, (a, b) in zip("012", ((a_s, b_s), (da, db), (ra, rb))):
        k = kappa[_COEF_FACTORS[int(tag)]]
        Pattern(U["P" + tag], a, b, k)
        Slope(U["Q" + tag], a, b, k)
    W1[U["r"], lay.FR + legs] = 1.0
    lin = lay.linear_units
    W1[lin] *= _EPSILON
    b1[lin] *= _EPSILON

    # Layer 2: each entry of A is linear in h and the linear units.
    W2 = np.zeros((lay.num_outputs, lay.num_hidden))
    b2 = np.zeros(lay.num_outputs)
    table = lay.out_table

    def Add(rows, col, units, weights):
        W2[table[rows, col], units] += weights

    iE, ih, ir = U["E"], U["h"], U["r"]
    xr = _ROW_XDOT + neurons
    for nf, v in tau.items():                        # ẋ: τ(t) E
        Add(xr, _COL["1", nf], iE, v)
    for nf, v in ta.items():                         # (τα)(t) h
        Add(xr, _COL["1", nf], ih, v)
    for cf, v in gain.items():                       # r q(t)
        Add(xr[:L], _COL[cf, "1"], ir, v)
    for nf in ("1", "sn", "od"):                     # ψ̇ = Ω(t)
        b2[table[_ROW_PSIDOT + legs, _COL["1", nf]]] = omega[nf]
    tr = _ROW_THETADOT + legs
    for k, cf in enumerate(_COEF_FACTORS):
        Add(_ROW_THETA + legs, _COL[cf, "1"], U[f"P{k}"], 1.0)  # θ
        for nf, w in omega.items():                  # θ̇: Ω (Q0 + s Q1 + σ Q2)
            Add(tr, _COL[cf, nf], U[f"Q{k}"], w)
        for nf, v in tau.items():                    # κ τ E
            Add(tr, _COL[cf, nf], iE[:L], kappa[cf] * v[:L])
        for nf, v in ta.items():                     # κ (τα) h
            Add(tr, _COL[cf, nf], ih[:L], kappa[cf] * v[:L])
    Add(tr, _COL["sd", "1"], U["P1"], 1.0)           # ṡ P1 + σ̇ P2
    Add(tr, _COL["sigd", "1"], U["P2"], 1.0)
    Add(tr, _COL["1", "1"], ir, 1.0)                 # + r
    W2[:, lin] /= _EPSILON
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


class PrimitivesCpgUnit(CpgRunTimeChanges, Diagram):
    """``CpgUnit`` with its per-step work in C++ (see the module docstring).

    .. pydrake_system::

        name: PrimitivesCpgUnit
        input_ports:
        - reflex
        output_ports:
        - position
        - velocity
        - neurons
        - phase
        - desired_state
    """

    def __init__(self, params: CpgParams, name: str = "cpg_unit"):
        super().__init__()
        N = self._num_harmonics = params.num_harmonics
        self._layout = lay = _Layout(N)
        # κ's signs are fixed when the unit is built, as in CpgUnit.
        self._signs = NeuronSigns(params.a[:, 1])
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
        p = MakeVectorVariable(7, "blend")   # t0, 1/d, d; t0, 1/d; t0, 1/d

        def Ramp(t0, inv_d):
            # Written so that the default (NaN) parameters give NaN.
            return sym_min(sym_max((t - t0) * inv_d, 0.0), 1.0)

        uc, un, uo = Ramp(p[0], p[1]), Ramp(p[3], p[4]), Ramp(p[5], p[6])
        s_n = un * un * (3.0 - 2.0 * un)
        C = lay.C
        out = [None] * lay.num_clock
        out[lay.C_X0] = x0[0] + 0.0
        for k in range(N):
            out[lay.C_N + k] = 0.0 * t + float(k + 1)
        out[lay.C_INV2PI] = 0.0 * t + 1.0 / (2.0 * np.pi)
        # The coefficients' Hermite blend: s = h01(u), σ = d h10(u).
        out[C["s"]] = uc * uc * (3.0 - 2.0 * uc)
        out[C["sd"]] = 6.0 * uc * (1.0 - uc) * p[1]
        out[C["sig"]] = uc * (1.0 - uc) * (1.0 - uc) * p[2]
        out[C["sigd"]] = (1.0 - uc) * (1.0 - 3.0 * uc)
        out[C["sn"]] = s_n
        out[C["sn2"]] = s_n * s_n
        out[C["od"]] = 6.0 * uo * (1.0 - uo) * p[6]
        clock = self._clock = Add("clock", SymbolicVectorSystem(
            time=t, state=x0, input=x0dot, parameter=p,
            dynamics=x0dot, output=out))
        integrator = self._integrator = Add("integrator", Integrator(11))
        z0 = self._default_state = _InitialState(
            params.period, params.phase_offsets, 0.0)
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
                A_p[k * rows + lay.PR_HARM + i * N + k] = PSI[i]
            A_p[lay.PW_INV2PI * rows + lay.PR_PHASE + i] = PSI[i]
        for k in range(NUM_NEURONS):
            A_p[lay.PW_SN * rows + lay.PR_SNX + k] = X[k]
        for (cf, nf), row in lay.prod_rows.items():
            col = lay.PW_S if cf == "s" else lay.PW_SIG
            A_p[col * rows + row] = (IC, lay.C[nf])
        w_p = ([(IC, lay.C_N + k) for k in range(N)] +
               [(IC, lay.C_INV2PI), (IC, lay.C["sn"]), (IC, lay.C["s"]),
                (IC, lay.C["sig"])])
        mlp_in = (X +
                  [(IP, lay.PR_HARM + j) for j in range(L * N)] +
                  [(IR, i) for i in range(L)] +
                  [(IP, lay.PR_SNX + k) for k in range(NUM_NEURONS)])
        A_main = [None] * (_NUM_ROWS * _NUM_BASIS)
        for (row, col), k in lay.output.items():
            A_main[col * _NUM_ROWS + row] = (IM, k)
        w_main = [None] * _NUM_BASIS
        for (cf, nf), col in _COL.items():
            if (cf, nf) == ("1", "1"):
                w_main[col] = (IC, lay.C_N)          # the constant 1
            elif nf == "1":
                w_main[col] = (IC, lay.C[cf])
            elif cf == "1":
                w_main[col] = (IC, lay.C[nf])
            else:
                w_main[col] = (IP, lay.prod_rows[cf, nf])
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
            ("desired_state", [(IY, _ROW_THETA + i) for i in range(L)] +
             [(IY, _ROW_THETADOT + i) for i in range(L)]),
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
        builder.ExportOutput(port("desired_state"), "desired_state")
        builder.BuildInto(self)
        self.set_name(name)

    # --- Contexts. ---

    def CreateDefaultContext(self):
        """A default context, initialized (see ``InitializeContext``)."""
        context = super().CreateDefaultContext()
        self.InitializeContext(context)
        # The clock's x_0 defaults to 0: start on the cycle, as CpgUnit does.
        context.SetContinuousState(self._default_state)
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
        """Whether ``context`` holds this unit's parameters (see the module
        docstring: contexts made by a parent diagram start without them)."""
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

    def get_desired_state_output_port(self):
        return self.get_output_port(4)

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
        timing, mlp = _Compile(book, self._layout, self._signs)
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
        d, offsets = BlendTargets(book.offsets, params, t, transition_s)
        new = self._BookFromParams(params)
        new.coefficients = book.coefficients.Retarget(
            np.stack([params.a, params.b]), t, d)
        new.offsets = book.offsets.Retarget(offsets, t, d)
        new.network = book.network.Retarget(
            _PackNetwork(params.network, params.period), t, d)
        self._Write(context, new)

    def ReflexTimeConstant(self, context=None) -> float:
        """1/λ with λ = τ(1 + c): how fast a reflex offset builds and fades."""
        book = self._Book(context if context is not None
                          else self.CreateDefaultContext())
        rates = _UnpackNetwork(book.network.end)[2]
        return float(1.0 / (np.mean(rates) * (1.0 + book.regulation_gain)))


def MakePrimitivesCpgUnit(params: CpgParams, name: str = "cpg_unit") -> PrimitivesCpgUnit:
    """The primitives equivalent of ``CpgUnit(params, name)``."""
    return PrimitivesCpgUnit(params, name)
