"""The CPG unit of §II-B as a Drake LeafSystem: one unit per joint type,
driving that joint in all four legs.

State (continuous, integrated by Drake's Simulator):
  * x (8): the Eq. 3 neurons;
  * ψ (4): the phase of each leg's linear oscillators. The oscillator of
    harmonic n of leg i is (c_ni, s_ni) = (cos nψ_i, sin nψ_i), the solution
    of ċ = -nΩ_i s, ṡ = nΩ_i c; we integrate it in this phase form,
    ψ̇_i = Ω_i = ω + 2π ḟ_i (f_i the leg's phase offset as a fraction of T),
    which every explicit integrator integrates exactly. In Cartesian form
    the 6th harmonic would drift in amplitude (by e^2.8 per second under
    explicit Euler at 1 ms and T = 0.5 s), and the harmonics would lose
    their phase lock.

Neurons 1..4 get the phase regulation of Eq. 5, r_i = c (cos φ_1i - x_i), and
the reflex. The output is Eq. 4, written as

    θ_i = a_0 + Σ_{n=1..N} (a_n c_ni + b_n s_ni) + κ_i (x_i - c_1i),

with κ_i = s_i max(|a_1i|, floor), s_i = ±1 the sign of leg i's a_1 when
the unit is built. That *is* Eq. 4, θ_i = a_1 x_i + F_i, whenever |a_1i| is
above ``reflex_gain_floor`` and keeps its sign. The paper notes the method
cannot make a constant pattern (a_1 = 0 leaves the neuron no effect on θ);
the floor keeps a constant joint at a_0 and answering to reflexes. The sign
is fixed so that κ stays continuous when a run-time change takes a_1
through zero (a κ that flipped with a_1 would make θ jump by
2 floor (x_i - c_1i)).

Reflex scaling: the ``reflex`` input r_i (rad/s of joint angle) enters neuron
i as ẋ_i += r_i / κ_i (i.e. R_i = r_i / (τ_i κ_i) in Eq. 3), so at onset the
commanded angle moves at θ̇_i = r_i. The network and the regulation pull the
neuron back at about λ = τ(1 + c), so a sustained reflex holds the angle
about r_i / λ away from the pattern and the pattern returns within ~1/λ
after the reflex ends; ``ReflexTimeConstant()`` returns 1/λ.

Run-time changes (§II-A, requirement 2): the Fourier coefficients, the
gait's phase offsets, the network and the period live in a context
parameter. ``SetFourierCoefficients`` and ``SetGait`` blend from the current
values to the new ones with a C¹ smoothstep over ``transition_s``, so the
joint commands stay continuous through a speed or gait change.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.cpg.kernel import EvaluateCpgUnit, PackRuntime, WarmUp
from cpg_drake.cpg.fourier import FourierSeries
from cpg_drake.cpg.gaits import NUM_LEGS, Gait
from cpg_drake.cpg.network import NUM_NEURONS, RecurrentNetwork


@dataclasses.dataclass(frozen=True)
class CpgParams:
    """Parameters of one CPG unit.

    Attributes:
        network: The Eq. 3 network (W, τ, α at its design period).
        a, b: Fourier coefficients per leg, shape (4, N+1); a[:, 0] is the
            offset (mean) of each leg's pattern, b[:, 0] is ignored.
        period: T (s). τ is scaled by network.period / T.
        phase_offsets: Leg offsets as fractions of T; default: the
            network's gait.
        regulation_gain: c of Eq. 5.
        reflex_gain_floor: Smallest |κ_i| (rad), see the module docstring.
        transition_s: Default blending time of run-time changes.
    """

    network: RecurrentNetwork
    a: np.ndarray
    b: np.ndarray
    period: float
    phase_offsets: tuple | None = None
    regulation_gain: float = 2.0
    reflex_gain_floor: float = 0.2
    transition_s: float = 1.0

    def __post_init__(self):
        a = np.array(self.a, dtype=float)
        b = np.array(self.b, dtype=float)
        if a.ndim == 1:
            a = np.tile(a, (NUM_LEGS, 1))
        if b.ndim == 1:
            b = np.tile(b, (NUM_LEGS, 1))
        if a.shape != b.shape or a.ndim != 2 or a.shape[0] != NUM_LEGS \
                or a.shape[1] < 2:
            raise ValueError(
                f"CpgParams: a and b must have shape (4, N+1) with N >= 1, "
                f"got {a.shape} and {b.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ValueError("CpgParams: Fourier coefficients must be finite")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ValueError(f"CpgParams: period must be positive, got "
                             f"{self.period!r}")
        offsets = (self.network.phase_offsets if self.phase_offsets is None
                   else self.phase_offsets)
        offsets = tuple(float(o) for o in offsets)
        if len(offsets) != NUM_LEGS or not np.all(np.isfinite(offsets)):
            raise ValueError(f"CpgParams: phase_offsets must be 4 finite "
                             f"fractions, got {offsets!r}")
        for name in ("regulation_gain", "reflex_gain_floor", "transition_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"CpgParams: {name} must be >= 0, got "
                                 f"{value!r}")
        if self.reflex_gain_floor <= 0:
            raise ValueError("CpgParams: reflex_gain_floor must be > 0")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "period", float(self.period))
        object.__setattr__(self, "phase_offsets", offsets)

    @property
    def num_harmonics(self) -> int:
        return self.a.shape[1] - 1

    @classmethod
    def FromSeries(cls, network: RecurrentNetwork,
                   series: list[FourierSeries], **kwargs) -> "CpgParams":
        """Builds the parameters from one FourierSeries per leg."""
        if len(series) != NUM_LEGS:
            raise ValueError("need one FourierSeries per leg")
        periods = {s.period for s in series}
        if len(periods) != 1:
            raise ValueError(f"legs' patterns have different periods "
                             f"{sorted(periods)}")
        return cls(network=network, a=np.stack([s.a for s in series]),
                   b=np.stack([s.b for s in series]),
                   period=periods.pop(), **kwargs)


def SameValues(a, b, atol: float = 1e-12) -> bool:
    """np.allclose(a, b, rtol=0, atol=atol) for same-shape arrays, in a
    few microseconds instead of ~50 (run-time changes come at 10 Hz)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and float(np.max(np.abs(a - b))) <= atol


@dataclasses.dataclass(frozen=True)
class _Blend:
    """A C¹ blend from ``start`` to ``end`` over [t0, t0 + duration]: the
    cubic Hermite that leaves ``start`` at ``start_rate`` and arrives at
    ``end`` at rest (the smoothstep 3u² - 2u³ when ``start_rate`` is zero).
    Retargeting mid-blend starts from the current value and rate, so θ stays
    C¹ however often the targets change."""

    start: np.ndarray
    end: np.ndarray
    t0: float = 0.0
    duration: float = 0.0
    start_rate: np.ndarray | None = None

    def At(self, t):
        """(value, d value/dt) at time t; the rate is None at rest."""
        if self.duration <= 0.0 or t >= self.t0 + self.duration:
            return self.end, None
        if t <= self.t0:
            return self.start, self.start_rate
        d = self.duration
        u = (t - self.t0) / d
        h01 = u * u * (3.0 - 2.0 * u)
        dh01 = 6.0 * u * (1.0 - u) / d
        delta = self.end - self.start
        value = self.start + h01 * delta
        rate = dh01 * delta
        if self.start_rate is not None:
            h10 = u * (1.0 - u) ** 2
            dh10 = (1.0 - u) * (1.0 - 3.0 * u) / d
            value = value + (h10 * d) * self.start_rate
            rate = rate + (dh10 * d) * self.start_rate
        return value, rate

    def Rate0(self) -> np.ndarray:
        """The start rate (zeros for a blend that starts at rest)."""
        return (np.zeros_like(self.start) if self.start_rate is None
                else self.start_rate)

    def Retarget(self, end, t: float, duration: float) -> "_Blend":
        """A blend from the value and rate at t to ``end``; an unchanged
        target keeps the blend that is already running."""
        end = np.asarray(end, dtype=float)
        if SameValues(self.end, end):
            return self
        current, rate = self.At(t)
        return _Blend(np.array(current, dtype=float, copy=True), end.copy(),
                      float(t), float(duration),
                      None if rate is None else np.array(rate, copy=True))


@dataclasses.dataclass(frozen=True)
class _Runtime:
    """What the callbacks need, precomputed; stored as a context parameter.

    Three quantities blend at run time, each with its own C¹ smoothstep:
    the Fourier coefficients, the leg offsets, and the network dynamics
    (W, α, τ at the running period, ω) packed in one vector, so that a gait
    change (new network and period) keeps θ and θ̇ continuous. Outside a
    blend, ``steady_*`` hold the end values already unpacked, so a callback
    does a handful of numpy operations.
    """

    regulation_gain: float
    reflex_gain_floor: float
    harmonics: np.ndarray      # [1..N]
    coefficients: _Blend       # values: stacked (2, 4, N+1) a and b
    offsets: _Blend            # values: (4,) fractions of T
    network: _Blend            # values: _PackNetwork
    params: CpgParams          # the targets
    signs: np.ndarray          # s_i of κ_i, fixed when the unit is built
    steady_coefficients: tuple  # (a0, A, B, κ, 1/κ) of coefficients.end
    steady_network: tuple      # (W, α, rates, ω) of network.end
    packed: np.ndarray         # all of it for the compiled kernel

    def Coefficients(self, t):
        """(a0, A, B, κ, 1/κ, d(a, b)/dt or None) at time t."""
        coef, dcoef = self.coefficients.At(t)
        if dcoef is None and coef is self.coefficients.end:
            return (*self.steady_coefficients, None)
        return (*_SplitCoefficients(coef, self.reflex_gain_floor,
                                    self.signs), dcoef)

    def Network(self, t):
        """(W, α, τ, ω) at time t."""
        packed, dpacked = self.network.At(t)
        if dpacked is None and packed is self.network.end:
            return self.steady_network
        return _UnpackNetwork(packed)


def NeuronGains(a1, floor, signs=None) -> np.ndarray:
    """κ_i = s_i max(|a_1i|, floor), with s_i the sign of a_1 (or given)."""
    a1 = np.asarray(a1, dtype=float)
    if signs is None:
        signs = NeuronSigns(a1)
    return signs * np.maximum(np.abs(a1), floor)


def NeuronSigns(a1) -> np.ndarray:
    """The sign of each a_1 (+1 for zero)."""
    return np.where(np.asarray(a1) < 0.0, -1.0, 1.0)


def _SplitCoefficients(coef, floor, signs):
    a, b = coef[0], coef[1]
    kappa = NeuronGains(a[:, 1], floor, signs)
    return a[:, 0].copy(), a[:, 1:].copy(), b[:, 1:].copy(), kappa, \
        1.0 / kappa


def _PackNetwork(network: RecurrentNetwork, period: float) -> np.ndarray:
    """The dynamics a unit runs: W, α, τ scaled to the period, and ω."""
    return np.concatenate([network.W.ravel(), network.alpha,
                           network.Rates(period), [2.0 * np.pi / period]])


def _UnpackNetwork(packed):
    n = NUM_NEURONS
    return (packed[:n * n].reshape(n, n), packed[n * n:n * n + n],
            packed[n * n + n:n * n + 2 * n], float(packed[-1]))


def _MakeRuntime(params: CpgParams, signs, coefficients: _Blend | None = None,
                 offsets: _Blend | None = None,
                 network: _Blend | None = None) -> _Runtime:
    coef = np.stack([params.a, params.b])
    off = np.asarray(params.phase_offsets, dtype=float)
    packed = _PackNetwork(params.network, params.period)
    coefficients = coefficients or _Blend(coef, coef)
    offsets = offsets or _Blend(off, off)
    network = network or _Blend(packed, packed)
    return _Runtime(
        regulation_gain=params.regulation_gain,
        reflex_gain_floor=params.reflex_gain_floor,
        harmonics=np.arange(1, params.num_harmonics + 1, dtype=float),
        coefficients=coefficients,
        offsets=offsets,
        network=network,
        params=params,
        signs=signs,
        steady_coefficients=_SplitCoefficients(coefficients.end,
                                               params.reflex_gain_floor,
                                               signs),
        steady_network=_UnpackNetwork(network.end),
        packed=PackRuntime(
            params.num_harmonics, params.regulation_gain,
            params.reflex_gain_floor, signs,
            *((b.t0, b.duration, b.start, b.end, b.start_rate)
              for b in (coefficients, offsets, network))))


def EvaluateReference(rt: _Runtime, t: float, z, reflex) -> np.ndarray:
    """The unit's evaluation [ẋ (8), ψ̇ (4), θ (4), θ̇ (4)] in numpy: the
    reference the compiled kernel is tested against."""
    z = np.asarray(z, dtype=float)
    reflex = np.asarray(reflex, dtype=float)
    a0, A, B, kappa, inv_kappa, dcoef = rt.Coefficients(t)
    W, alpha, rates, omega = rt.Network(t)
    x = z[:NUM_NEURONS]
    psi = z[NUM_NEURONS:]
    phases = np.outer(psi, rt.harmonics)                 # (4, N): nψ_i
    C, S = np.cos(phases), np.sin(phases)
    # Eq. 3 with the Eq. 5 regulation and the reflex on neurons 1..4.
    R = np.zeros(NUM_NEURONS)
    R[:NUM_LEGS] = rt.regulation_gain * (C[:, 0] - x[:NUM_LEGS])
    xdot = rates * (-x + alpha * np.tanh(W @ x) + R)
    xdot[:NUM_LEGS] += reflex * inv_kappa
    # The oscillators' phase rate Ω = ω + 2π ḟ.
    _, doff = rt.offsets.At(t)
    Omega = (np.full(NUM_LEGS, omega) if doff is None
             else omega + 2.0 * np.pi * doff)
    # Eq. 4 and its time derivative.
    dev = x[:NUM_LEGS] - C[:, 0]
    theta = a0 + np.einsum("ij,ij->i", A, C) + \
        np.einsum("ij,ij->i", B, S) + kappa * dev
    nOmega = Omega[:, None] * rt.harmonics               # dφ_ni/dt
    theta_dot = np.einsum("ij,ij->i", B * nOmega, C) - \
        np.einsum("ij,ij->i", A * nOmega, S) + \
        kappa * (xdot[:NUM_LEGS] + Omega * S[:, 0])
    if dcoef is not None:
        da, db = dcoef[0], dcoef[1]
        theta_dot = theta_dot + da[:, 0] + \
            np.einsum("ij,ij->i", da[:, 1:], C) + \
            np.einsum("ij,ij->i", db[:, 1:], S)
        # dκ/dt = s d|a_1|/dt above the floor, 0 below it.
        a1 = A[:, 0]
        moving = np.abs(a1) >= rt.reflex_gain_floor
        dkappa = np.where(moving, rt.signs * np.sign(a1) * da[:, 1], 0.0)
        theta_dot = theta_dot + dkappa * dev
    return np.concatenate([xdot, Omega, theta, theta_dot])


_NO_REFLEX = np.zeros(NUM_LEGS)


def BlendTargets(offsets: _Blend, params: CpgParams, t: float,
                 transition_s: float | None):
    """(duration, offset target) of a run-time change at time t: the
    duration checked, and new leg offsets reached the shortest way round
    the cycle from where the running offset blend is."""
    d = params.transition_s if transition_s is None else transition_s
    if not (np.isfinite(d) and d >= 0):
        raise ValueError(f"transition_s must be >= 0, got {d!r}")
    target = np.asarray(params.phase_offsets, dtype=float)
    if not SameValues(target, offsets.end):
        current, _ = offsets.At(t)
        target = current + (np.mod(target - current + 0.5, 1.0) - 0.5)
    return d, target


class CpgRunTimeChanges:
    """The run-time change API of a CPG unit, for any unit that provides
    ``get_params(context)`` and ``_Blend(context, params, transition_s)``
    (``CpgUnit`` and ``cpg_unit_primitives.PrimitivesCpgUnit``)."""

    def SetFourierCoefficients(self, context, a, b,
                               transition_s: float | None = None) -> None:
        """Blends to new coefficients (4, N+1) from the context's time on.

        This is how a speed or stride change is made without a rebuild.
        """
        self._Blend(context, dataclasses.replace(self.get_params(context),
                                                 a=a, b=b), transition_s)

    def SetGait(self, context, gait: Gait | tuple,
                network: RecurrentNetwork | None = None,
                transition_s: float | None = None) -> None:
        """Changes the leg phase offsets and optionally the network.

        The offsets blend along the shortest way round the cycle and the
        network's W, α and τ blend to the new ones, so θ stays C¹; the
        regulation holds neurons 1..4 on the moving targets meanwhile.
        """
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


class CpgUnit(CpgRunTimeChanges, LeafSystem):
    """One CPG unit (Fig. 1): Fourier series + 8-neuron RNN + linear
    oscillators + phase regulation, for one joint type in four legs.

    .. pydrake_system::

        name: CpgUnit
        input_ports:
        - reflex
        output_ports:
        - position
        - velocity
        - neurons
        - phase
        - desired_state

    Ports:
        reflex (4): reflex joint velocity per leg LF, RF, LH, RH (rad/s);
            unconnected means zero. Non-finite values raise.
        position (4): commanded joint angle θ_i (rad) per leg.
        velocity (4): its time derivative θ̇_i (rad/s).
        neurons (8): the RNN state x, for logging.
        phase (4): each leg's gait phase φ_1i / 2π in [0, 1); a leg is in
            stance for phase < duty factor (touchdown at 0).
        desired_state (8): θ (4) then θ̇ (4), what the plant's PD tracks.
    """

    def __init__(self, params: CpgParams, name: str = "cpg_unit"):
        super().__init__()
        self.set_name(name)
        WarmUp()
        self._num_harmonics = params.num_harmonics
        self._signs = NeuronSigns(params.a[:, 1])
        self._params_index = self.DeclareAbstractParameter(
            AbstractValue.Make(_MakeRuntime(params, self._signs)))
        x0 = self._InitialState(params, 0.0)
        self.DeclareContinuousState(BasicVector(x0))
        self._reflex_port = self.DeclareVectorInputPort("reflex", NUM_LEGS)
        # The compiled evaluation costs about a microsecond, less than a
        # cache entry's bookkeeping, so the command port and the derivatives
        # each run it.
        self._rates = np.zeros(x0.size)
        self._command = np.zeros(2 * NUM_LEGS)
        self._position_port = self.DeclareVectorOutputPort(
            "position", NUM_LEGS, self._CalcPosition)
        self._velocity_port = self.DeclareVectorOutputPort(
            "velocity", NUM_LEGS, self._CalcVelocity)
        self._neurons_port = self.DeclareVectorOutputPort(
            "neurons", NUM_NEURONS, self._CalcNeurons,
            prerequisites_of_calc={self.xc_ticket()})
        self._phase_port = self.DeclareVectorOutputPort(
            "phase", NUM_LEGS, self._CalcPhase,
            prerequisites_of_calc={self.xc_ticket()})
        self._desired_state_port = self.DeclareVectorOutputPort(
            "desired_state", 2 * NUM_LEGS, self._CalcDesiredState)

    # --- Port accessors (Drake style). ---

    def get_reflex_input_port(self):
        return self._reflex_port

    def get_desired_state_output_port(self):
        return self._desired_state_port

    def get_position_output_port(self):
        return self._position_port

    def get_velocity_output_port(self):
        return self._velocity_port

    def get_neurons_output_port(self):
        return self._neurons_port

    def get_phase_output_port(self):
        return self._phase_port

    # --- State layout. ---

    @property
    def num_harmonics(self) -> int:
        return self._num_harmonics

    def _InitialState(self, params: CpgParams, t: float) -> np.ndarray:
        """On the target cycle at time t: x = [cos ψ; sin ψ], ψ = φ_1."""
        psi = 2.0 * np.pi * (t / params.period +
                             np.asarray(params.phase_offsets))
        return np.concatenate([np.cos(psi), np.sin(psi), psi])

    def OscillatorPhases(self, context) -> np.ndarray:
        """ψ_i = φ_1i of each leg (rad, unwrapped)."""
        return context.get_continuous_state_vector().CopyToVector()[
            NUM_NEURONS:]

    def SetInitialState(self, context, t: float | None = None) -> None:
        """Puts the unit on its target cycle at the context's time (or t)."""
        rt = self._Runtime(context)
        t = context.get_time() if t is None else t
        offsets, _ = rt.offsets.At(t)
        params = dataclasses.replace(rt.params,
                                     phase_offsets=tuple(offsets))
        context.SetContinuousState(self._InitialState(params, t))

    # --- Parameters and run-time changes. ---

    def _Runtime(self, context) -> _Runtime:
        return context.get_abstract_parameter(self._params_index).get_value()

    def get_params(self, context) -> CpgParams:
        """The unit's parameters, with the *target* coefficients/offsets."""
        return self._Runtime(context).params

    def SetParams(self, context, params: CpgParams) -> None:
        """Replaces every parameter at once, without blending."""
        if params.num_harmonics != self._num_harmonics:
            raise ValueError(f"this unit was built with "
                             f"{self._num_harmonics} harmonics, got "
                             f"{params.num_harmonics}")
        context.get_mutable_abstract_parameter(self._params_index).set_value(
            _MakeRuntime(params, self._signs))

    def _Blend(self, context, params: CpgParams,
               transition_s: float | None) -> None:
        """Blends every quantity whose target changed to ``params``."""
        if params.num_harmonics != self._num_harmonics:
            raise ValueError(f"this unit was built with "
                             f"{self._num_harmonics} harmonics, got "
                             f"{params.num_harmonics}")
        rt = self._Runtime(context)
        t = context.get_time()
        d, offsets = BlendTargets(rt.offsets, params, t, transition_s)
        context.get_mutable_abstract_parameter(self._params_index).set_value(
            _MakeRuntime(
                params, self._signs,
                coefficients=rt.coefficients.Retarget(
                    np.stack([params.a, params.b]), t, d),
                offsets=rt.offsets.Retarget(offsets, t, d),
                network=rt.network.Retarget(
                    _PackNetwork(params.network, params.period), t, d)))

    def ReflexTimeConstant(self, context=None) -> float:
        """1/λ with λ = τ(1 + c): how fast a reflex offset builds and fades."""
        rt = (self._Runtime(context) if context is not None else
              self._Runtime(self.CreateDefaultContext()))
        rates = rt.steady_network[2]
        return float(1.0 / (np.mean(rates) * (1.0 + rt.regulation_gain)))

    # --- Dynamics. ---

    def _Evaluate(self, context, rates, command) -> None:
        """Runs the compiled ``cpg_kernel.EvaluateCpgUnit`` (the same
        arithmetic as ``EvaluateReference``) into rates and command."""
        t = context.get_time()
        reflex = (self._reflex_port.Eval(context)
                  if self._reflex_port.HasValue(context) else _NO_REFLEX)
        if not EvaluateCpgUnit(
                t, context.get_continuous_state_vector().get_value(), reflex,
                context.get_abstract_parameter(
                    self._params_index).get_value().packed,
                rates, command):
            raise RuntimeError(
                f"CpgUnit '{self.get_name()}': non-finite reflex input "
                f"{np.asarray(reflex).tolist()} at t = {t:.4f} s")

    def DoCalcTimeDerivatives(self, context, derivatives):
        self._Evaluate(context, derivatives.get_mutable_vector()
                       .get_mutable_value(), self._command)

    def _CalcDesiredState(self, context, output):
        self._Evaluate(context, self._rates, output.get_mutable_value())

    def _CalcPosition(self, context, output):
        output.SetFromVector(
            self._desired_state_port.Eval(context)[:NUM_LEGS])

    def _CalcVelocity(self, context, output):
        output.SetFromVector(
            self._desired_state_port.Eval(context)[NUM_LEGS:])

    def _CalcPhase(self, context, output):
        psi = context.get_continuous_state_vector().CopyToVector()[
            NUM_NEURONS:]
        output.SetFromVector(np.mod(psi / (2.0 * np.pi), 1.0))

    def _CalcNeurons(self, context, output):
        output.SetFromVector(
            context.get_continuous_state_vector().CopyToVector()[
                :NUM_NEURONS])
