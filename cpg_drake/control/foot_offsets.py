"""Reflexes as foot offsets (beyond the paper): modules that say where each
foot should be relative to its pattern, and the one system that turns their
offsets into the CPG neurons' reflex input.

The paper's reflexes (Eqs. 6-8) output a foot *velocity* over T_reflex,
which a CpgUnit turns into a joint-angle offset: its neuron i obeys, near
the cycle, Δθ̇ = -λ Δθ + r for a reflex rate r (λ = τ(1 + c),
``CpgUnit.ReflexTimeConstant`` = 1/λ). A sustained r therefore holds the
offset r/λ; that is why Eq. 8 uses Δy/T_reflex with T_reflex ≈ 1/λ.

The modules here say the offset itself: d_i(t), the displacement of foot i
from its pattern position in the body frame B, and its rate ḋ_i. The
``FootOffsetReflex`` inverts the neuron's first-order response exactly,

    r_i = J_i⁻¹ (ḋ_i + λ d_i),

so the commanded foot follows d_i(t), and the modules can hold an offset,
ramp it or release it without knowing the CPG's time constant. Each module
keeps its offsets in its own discrete state (updated at the controller
rate, after the state analysis of the same tick), so the offsets are
continuous through lift-offs and touchdowns.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.control.state_analysis import InitialAnalysis, StateAnalysis
from cpg_drake.cpg.gaits import NUM_LEGS

OFFSET_SIZE = 3 * NUM_LEGS


class FootOffsetModule(LeafSystem):
    """Base of the offset modules: ``state_analysis`` in, ``foot_offsets``
    out (d, 12 numbers, then ḋ, 12: per leg x, y, z in B, m and m/s), kept
    in discrete state and updated every 1/``rate_hz`` by ``Offsets``.

    A subclass implements ``Offsets(analysis, previous, dt, context)`` ->
    (4, 3) offsets. A disabled module holds zero.

    .. pydrake_system::

        name: FootOffsetModule
        input_ports:
        - state_analysis
        output_ports:
        - foot_offsets
    """

    def __init__(self, config, rate_hz: float):
        super().__init__()
        self._config = config
        self._dt = 1.0 / float(rate_hz)
        self._analysis_port = self.DeclareAbstractInputPort(
            "state_analysis", AbstractValue.Make(InitialAnalysis()))
        self._state = self.DeclareDiscreteState(
            BasicVector(np.zeros(2 * OFFSET_SIZE)))
        self.DeclareStateOutputPort("foot_offsets", self._state)
        if config.enabled:
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=self._dt, offset_sec=0.0, update=self._Update)

    @property
    def config(self):
        return self._config

    def Offsets(self, analysis: StateAnalysis, previous: np.ndarray,
                dt: float, context) -> np.ndarray:
        """The offsets (4, 3) after one tick, from the ``previous`` ones."""
        raise NotImplementedError

    def _Previous(self, context) -> np.ndarray:
        """The offsets (4, 3) in the state."""
        old = context.get_discrete_state(self._state).get_value()
        return old[:OFFSET_SIZE].reshape(NUM_LEGS, 3)

    def _PreviousRate(self, context) -> np.ndarray:
        """The offsets' rate (4, 3) over the last tick, in the state."""
        old = context.get_discrete_state(self._state).get_value()
        return old[OFFSET_SIZE:].reshape(NUM_LEGS, 3)

    def _WriteOffsets(self, context, discrete_state, d) -> None:
        """Stores the offsets ``d`` (4, 3) and their rate over the tick."""
        d = np.asarray(d, dtype=float).reshape(OFFSET_SIZE)
        rate = (d - self._Previous(context).reshape(OFFSET_SIZE)) / self._dt
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate([d, rate]))

    def _Update(self, context, discrete_state):
        analysis = self._analysis_port.Eval(context)
        self._WriteOffsets(context, discrete_state, self.Offsets(
            analysis, self._Previous(context), self._dt, context))


def RateLimited(previous, target, max_rate, dt):
    """``target`` approached from ``previous`` at most ``max_rate`` per s
    (per foot, on the whole 3-vector)."""
    step = np.asarray(target) - previous
    norm = np.linalg.norm(step, axis=-1, keepdims=True)
    limit = max_rate * dt
    return previous + step * np.minimum(1.0, limit / np.maximum(norm, 1e-12))


def AccelerationLimited(previous, previous_rate, wanted, goal, max_accel,
                        dt):
    """The offsets after one tick when their rate may change by at most
    ``max_accel`` per s (per foot, on the whole 3-vector): toward
    ``wanted`` (where a rate limit alone would take them this tick) from
    ``previous``, whose rate over the last tick was ``previous_rate``, and
    no faster than a uniform braking at ``max_accel`` that stops on
    ``goal`` (where the motion ends).

    A module's rate is held over its tick and enters the neurons' reflex
    input through J⁻¹, so a step of ḋ is a step of J⁻¹ ḋ in the joint
    commands' velocity, and near a straight leg J⁻¹ is large (a 3 m/s
    lift at a bound's lift-off: 16-24 rad/s at the knee)."""
    previous = np.asarray(previous, dtype=float)
    previous_rate = np.asarray(previous_rate, dtype=float)
    rate = (np.asarray(wanted) - previous) / dt
    speed = np.linalg.norm(rate, axis=-1, keepdims=True)
    braking = np.sqrt(2.0 * max_accel * np.linalg.norm(
        np.asarray(goal) - previous, axis=-1, keepdims=True))
    rate = rate * np.minimum(1.0, braking / np.maximum(speed, 1e-12))
    change = rate - previous_rate
    norm = np.linalg.norm(change, axis=-1, keepdims=True)
    rate = previous_rate + change * np.minimum(
        1.0, max_accel * dt / np.maximum(norm, 1e-12))
    return previous + rate * dt


class FootOffsetReflex(LeafSystem):
    """The offset modules' offsets, summed, as the CPG neurons' reflex input
    r_i = J_i⁻¹ (ḋ_i + λ d_i) (see the module), capped.

    .. pydrake_system::

        name: FootOffsetReflex
        input_ports:
        - state_analysis
        - foot_offsets_0
        - ...
        - foot_offsets_{n-1}
        output_ports:
        - reflex

    Ports:
        state_analysis (abstract): the observer's ``StateAnalysis`` (its
            J⁻¹).
        foot_offsets_k (24): module k's offsets then their rates, per leg
            x, y, z in B.
        reflex (16): joint rates, [joint type, leg] layout.
    """

    def __init__(self, num_modules: int, reflex_rate: float,
                 max_joint_rate_rad_s: float = np.inf):
        """
        Args:
            reflex_rate: λ of the CPG units (1 / ``ReflexTimeConstant``).
        """
        super().__init__()
        self._lambda = float(reflex_rate)
        self._max_rate = float(max_joint_rate_rad_s)
        self._analysis_port = self.DeclareAbstractInputPort(
            "state_analysis", AbstractValue.Make(InitialAnalysis()))
        self._inputs = [self.DeclareVectorInputPort(f"foot_offsets_{k}",
                                                    2 * OFFSET_SIZE)
                        for k in range(num_modules)]
        self.DeclareVectorOutputPort(
            "reflex", 4 * NUM_LEGS, self._CalcReflex,
            prerequisites_of_calc={self._analysis_port.ticket()} |
            {port.ticket() for port in self._inputs})

    def TotalOffsets(self, context) -> np.ndarray:
        """(d, ḋ) summed over the modules, each (4, 3)."""
        total = np.zeros(2 * OFFSET_SIZE)
        for port in self._inputs:
            total += port.Eval(context)
        return (total[:OFFSET_SIZE].reshape(NUM_LEGS, 3),
                total[OFFSET_SIZE:].reshape(NUM_LEGS, 3))

    def _CalcReflex(self, context, output):
        d, d_dot = self.TotalOffsets(context)
        analysis = self._analysis_port.Eval(context)
        v = d_dot + self._lambda * d
        rates = np.einsum("ijk,ik->ji", analysis.J_inv, v).reshape(-1)
        output.SetFromVector(np.minimum(np.maximum(rates, -self._max_rate),
                                        self._max_rate))
