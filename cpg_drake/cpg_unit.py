"""The CPG unit of §II-B as a Drake LeafSystem: one unit per joint type,
driving that joint in all four legs.

State (continuous, integrated by Drake's Simulator):
  * x (8): the Eq. 3 neurons;
  * the linear oscillators (c_ni, s_ni) = (cos φ_ni, sin φ_ni) for each
    leg i and harmonic n = 1..N, with ċ = -Ω_ni s, ṡ = Ω_ni c and
    Ω_ni = n (ω + 2π ḟ_i), f_i the leg's phase offset (fraction of T).

Neurons 1..4 get the phase regulation of Eq. 5, r_i = c (cos φ_1i - x_i), and
the reflex. The output is Eq. 4, written as

    θ_i = a_0 + Σ_{n=1..N} (a_n c_ni + b_n s_ni) + κ_i (x_i - c_1i),

which *is* Eq. 4, θ_i = a_1 x_i + F_i, when κ_i = a_1i. The paper notes the
method cannot make a constant pattern (a_1 = 0 leaves the neuron no effect on
θ); for |a_1i| < ``reflex_gain_floor`` we use κ_i = ±floor instead, so a
constant joint outputs a_0 and still answers to reflexes.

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

from cpg_drake.fourier import FourierSeries
from cpg_drake.gaits import NUM_LEGS, Gait
from cpg_drake.network import NUM_NEURONS, RecurrentNetwork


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
    reflex_gain_floor: float = 0.05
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


@dataclasses.dataclass(frozen=True)
class _Blend:
    """A C¹ smoothstep from ``start`` to ``end`` over [t0, t0 + duration]."""

    start: np.ndarray
    end: np.ndarray
    t0: float = 0.0
    duration: float = 0.0

    def At(self, t):
        """(value, d value/dt) at time t."""
        if self.duration <= 0.0 or t >= self.t0 + self.duration:
            return self.end, None
        if t <= self.t0:
            return self.start, None
        u = (t - self.t0) / self.duration
        s = u * u * (3.0 - 2.0 * u)
        ds = 6.0 * u * (1.0 - u) / self.duration
        delta = self.end - self.start
        return self.start + s * delta, ds * delta


@dataclasses.dataclass(frozen=True)
class _Runtime:
    """What the callbacks need, precomputed; stored as a context parameter."""

    W: np.ndarray
    alpha: np.ndarray
    rates: np.ndarray          # τ scaled to the running period
    omega: float
    regulation_gain: float
    reflex_gain_floor: float
    harmonics: np.ndarray      # [1..N]
    coefficients: _Blend       # values: stacked (2, 4, N+1) a and b
    offsets: _Blend            # values: (4,) fractions of T
    params: CpgParams


def _MakeRuntime(params: CpgParams, coefficients: _Blend | None = None,
                 offsets: _Blend | None = None) -> _Runtime:
    net = params.network
    coef = np.stack([params.a, params.b])
    off = np.asarray(params.phase_offsets, dtype=float)
    return _Runtime(
        W=net.W, alpha=net.alpha, rates=net.Rates(params.period),
        omega=2.0 * np.pi / params.period,
        regulation_gain=params.regulation_gain,
        reflex_gain_floor=params.reflex_gain_floor,
        harmonics=np.arange(1, params.num_harmonics + 1, dtype=float),
        coefficients=coefficients or _Blend(coef, coef),
        offsets=offsets or _Blend(off, off),
        params=params)


class CpgUnit(LeafSystem):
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

    Ports:
        reflex (4): reflex joint velocity per leg LF, RF, LH, RH (rad/s);
            unconnected means zero. Non-finite values raise.
        position (4): commanded joint angle θ_i (rad) per leg.
        velocity (4): its time derivative θ̇_i (rad/s).
        neurons (8): the RNN state x, for logging.
    """

    def __init__(self, params: CpgParams, name: str = "cpg_unit"):
        super().__init__()
        self.set_name(name)
        self._num_harmonics = params.num_harmonics
        N = self._num_harmonics
        self._num_osc = NUM_LEGS * N
        self._params_index = self.DeclareAbstractParameter(
            AbstractValue.Make(_MakeRuntime(params)))
        x0 = self._InitialState(params, 0.0)
        self.DeclareContinuousState(BasicVector(x0))
        self._reflex_port = self.DeclareVectorInputPort("reflex", NUM_LEGS)
        self._position_port = self.DeclareVectorOutputPort(
            "position", NUM_LEGS, self._CalcPosition)
        self._velocity_port = self.DeclareVectorOutputPort(
            "velocity", NUM_LEGS, self._CalcVelocity)
        self._neurons_port = self.DeclareVectorOutputPort(
            "neurons", NUM_NEURONS, self._CalcNeurons,
            prerequisites_of_calc={self.xc_ticket()})

    # --- Port accessors (Drake style). ---

    def get_reflex_input_port(self):
        return self._reflex_port

    def get_position_output_port(self):
        return self._position_port

    def get_velocity_output_port(self):
        return self._velocity_port

    def get_neurons_output_port(self):
        return self._neurons_port

    # --- State layout. ---

    @property
    def num_harmonics(self) -> int:
        return self._num_harmonics

    def _Split(self, z):
        N, M = self._num_harmonics, self._num_osc
        x = z[:NUM_NEURONS]
        c = z[NUM_NEURONS:NUM_NEURONS + M].reshape(NUM_LEGS, N)
        s = z[NUM_NEURONS + M:NUM_NEURONS + 2 * M].reshape(NUM_LEGS, N)
        return x, c, s

    def _InitialState(self, params: CpgParams, t: float) -> np.ndarray:
        """On the target cycle at time t: x = [cos φ_1; sin φ_1], (c, s)."""
        N = params.num_harmonics
        phi1 = 2.0 * np.pi * (t / params.period +
                              np.asarray(params.phase_offsets))
        phases = np.outer(phi1, np.arange(1, N + 1))
        return np.concatenate([np.cos(phi1), np.sin(phi1),
                               np.cos(phases).ravel(), np.sin(phases).ravel()])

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
            _MakeRuntime(params))

    def SetFourierCoefficients(self, context, a, b,
                               transition_s: float | None = None) -> None:
        """Blends to new coefficients (4, N+1) from the context's time on.

        This is how a speed or stride change is made without a rebuild.
        """
        rt = self._Runtime(context)
        params = dataclasses.replace(rt.params, a=a, b=b)
        if params.num_harmonics != self._num_harmonics:
            raise ValueError(f"expected {self._num_harmonics} harmonics")
        t = context.get_time()
        current, _ = rt.coefficients.At(t)
        duration = (params.transition_s if transition_s is None
                    else transition_s)
        blend = _Blend(current, np.stack([params.a, params.b]), t, duration)
        context.get_mutable_abstract_parameter(self._params_index).set_value(
            _MakeRuntime(params, coefficients=blend, offsets=rt.offsets))

    def SetGait(self, context, gait: Gait | tuple,
                network: RecurrentNetwork | None = None,
                transition_s: float | None = None) -> None:
        """Changes the leg phase offsets (and optionally the network).

        The offsets blend along the shortest way round the cycle; the
        network is swapped at once (its state x is continuous, and the
        regulation pulls it onto the new cycle).
        """
        rt = self._Runtime(context)
        offsets = gait.phase_offsets if isinstance(gait, Gait) else gait
        params = dataclasses.replace(
            rt.params, phase_offsets=tuple(offsets),
            network=network or rt.params.network)
        t = context.get_time()
        current, _ = rt.offsets.At(t)
        target = np.asarray(params.phase_offsets, dtype=float)
        target = current + (np.mod(target - current + 0.5, 1.0) - 0.5)
        duration = (params.transition_s if transition_s is None
                    else transition_s)
        blend = _Blend(current, target, t, duration)
        context.get_mutable_abstract_parameter(self._params_index).set_value(
            _MakeRuntime(params, coefficients=rt.coefficients, offsets=blend))

    def SetPeriod(self, context, period: float) -> None:
        """Changes T: ω and τ scale at once, without retraining."""
        rt = self._Runtime(context)
        params = dataclasses.replace(rt.params, period=period)
        context.get_mutable_abstract_parameter(self._params_index).set_value(
            _MakeRuntime(params, coefficients=rt.coefficients,
                         offsets=rt.offsets))

    def ReflexTimeConstant(self, context=None) -> float:
        """1/λ with λ = τ(1 + c): how fast a reflex offset builds and fades."""
        rt = (self._Runtime(context) if context is not None else
              self._Runtime(self.CreateDefaultContext()))
        return float(1.0 / (np.mean(rt.rates) * (1.0 + rt.regulation_gain)))

    # --- Dynamics. ---

    def _Evaluate(self, context):
        """Everything the callbacks share: derivatives and the output."""
        rt = self._Runtime(context)
        t = context.get_time()
        z = context.get_continuous_state_vector().CopyToVector()
        x, c, s = self._Split(z)
        if self._reflex_port.HasValue(context):
            r = self._reflex_port.Eval(context)
            if not np.all(np.isfinite(r)):
                raise RuntimeError(
                    f"CpgUnit '{self.get_name()}': non-finite reflex input "
                    f"{np.asarray(r).tolist()} at t = {t:.4f} s")
        else:
            r = np.zeros(NUM_LEGS)
        coef, dcoef = rt.coefficients.At(t)
        _, doff = rt.offsets.At(t)
        a, b = coef[0], coef[1]
        a1 = a[:, 1]
        floor = rt.reflex_gain_floor
        kappa = np.where(np.abs(a1) >= floor, a1,
                         np.where(a1 < 0.0, -floor, floor))
        # Eq. 3 with the Eq. 5 regulation and the reflex on neurons 1..4.
        R = np.zeros(NUM_NEURONS)
        R[:NUM_LEGS] = rt.regulation_gain * (c[:, 0] - x[:NUM_LEGS])
        xdot = rt.rates * (-x + rt.alpha * np.tanh(rt.W @ x) + R)
        xdot[:NUM_LEGS] += r / kappa
        # Linear oscillators.
        leg_rate = rt.omega + (0.0 if doff is None else 2.0 * np.pi * doff)
        Omega = np.outer(leg_rate, rt.harmonics)
        cdot = -Omega * s
        sdot = Omega * c
        # Output, Eq. 4.
        xi = x[:NUM_LEGS]
        dev = xi - c[:, 0]
        theta = a[:, 0] + np.sum(a[:, 1:] * c + b[:, 1:] * s, axis=1) \
            + kappa * dev
        theta_dot = np.sum(a[:, 1:] * cdot + b[:, 1:] * sdot, axis=1) \
            + kappa * (xdot[:NUM_LEGS] - cdot[:, 0])
        if dcoef is not None:
            da, db = dcoef[0], dcoef[1]
            theta_dot = theta_dot + da[:, 0] + np.sum(
                da[:, 1:] * c + db[:, 1:] * s, axis=1)
            moving = np.abs(a1) >= floor
            theta_dot = theta_dot + np.where(moving, da[:, 1], 0.0) * dev
        zdot = np.concatenate([xdot, cdot.ravel(), sdot.ravel()])
        return zdot, theta, theta_dot, x

    def DoCalcTimeDerivatives(self, context, derivatives):
        zdot, *_ = self._Evaluate(context)
        derivatives.get_mutable_vector().SetFromVector(zdot)

    def _CalcPosition(self, context, output):
        output.SetFromVector(self._Evaluate(context)[1])

    def _CalcVelocity(self, context, output):
        output.SetFromVector(self._Evaluate(context)[2])

    def _CalcNeurons(self, context, output):
        output.SetFromVector(
            context.get_continuous_state_vector().CopyToVector()[
                :NUM_NEURONS])
