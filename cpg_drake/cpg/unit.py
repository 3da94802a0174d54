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
is fixed so that κ stays continuous when a speed change takes a_1 through
zero (a κ that flipped with a_1 would make θ jump by 2 floor (x_i - c_1i)).
A gait command brings the new gait's signs in the targets' header (a
gait's near-zero a_1 of the other sign runs another motion); the unit
takes them in at its next event, flipping the neuron's deviation from
c_1i with them, so that θ is continuous and a reflex offset is kept.

Reflex scaling: the ``reflex`` input r_i (rad/s of joint angle) enters neuron
i as ẋ_i += r_i / κ_i (i.e. R_i = r_i / (τ_i κ_i) in Eq. 3), so at onset the
commanded angle moves at θ̇_i = r_i. The network and the regulation pull the
neuron back at about λ = τ(1 + c), so a sustained reflex holds the angle
about r_i / λ away from the pattern and the pattern returns within ~1/λ
after the reflex ends; ``ReflexTimeConstant()`` returns 1/λ.

Run-time changes (§II-A, requirement 2): the Fourier coefficients, the
gait's phase offsets, the network and the period arrive on the ``targets``
input port as one vector (``cpg_drake.cpg.params``), each with the C¹ blend
that takes it from its value and rate at the change to its new value, so the
joint commands stay continuous through a speed or gait change. The system
that chooses them (``cpg_drake.control.cpg_commander.CpgCommander``) holds
them in its discrete state and changes them only in its events. Unconnected,
the port counts as the unit's own ``CpgParams``, fixed.

The arithmetic is ``cpg_drake.cpg.kernel.EvaluateCpgUnit`` (compiled).
"""

from __future__ import annotations

import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.cpg.kernel import (HEADER_SIZE, EvaluateCpgUnit,
                                  TargetsSize, WarmUp)
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.cpg.network import NUM_NEURONS
from cpg_drake.cpg.params import CpgParams, MakeTargets

_NO_REFLEX = np.zeros(NUM_LEGS)

# Far beyond any run: a periodic event with this period fires once.
_ONCE = 1e9


def InitialCpgState(params: CpgParams, t: float = 0.0) -> np.ndarray:
    """A unit's state on its target cycle at time t: x = [cos ψ; sin ψ],
    ψ = φ_1 = 2π (t / T + offsets)."""
    psi = 2.0 * np.pi * (t / params.period +
                         np.asarray(params.phase_offsets))
    return np.concatenate([np.cos(psi), np.sin(psi), psi])


class CpgUnit(LeafSystem):
    """One CPG unit (Fig. 1): Fourier series + 8-neuron RNN + linear
    oscillators + phase regulation, for one joint type in four legs.

    .. pydrake_system::

        name: CpgUnit
        input_ports:
        - reflex
        - targets
        - phase_feedback
        output_ports:
        - position
        - velocity
        - neurons
        - phase
        - desired_state

    Ports:
        reflex (4): reflex joint velocity per leg LF, RF, LH, RH (rad/s);
            unconnected means zero. Non-finite values raise.
        targets: the coefficients, leg offsets and network with their
            run-time blends (``cpg_drake.cpg.params``; size
            ``kernel.TargetsSize(N)``); unconnected means the unit's own
            ``CpgParams``, fixed.
        phase_feedback (4): sensory feedback on each leg's phase (rad/s,
            added to ψ̇_i; beyond the paper: contact-driven phase, see
            ``cpg_drake.control.contact_phase``); unconnected means zero.
            Every unit of a leg must get the same, so the leg's joints stay
            in phase.
        position (4): commanded joint angle θ_i (rad) per leg.
        velocity (4): its time derivative θ̇_i (rad/s).
        neurons (8): the RNN state x, for logging.
        phase (4): each leg's gait phase φ_1i / 2π in [0, 1); a leg is in
            stance for phase < duty factor (touchdown at 0).
        desired_state (8): θ (4) then θ̇ (4), what the plant's PD tracks.

    Its default state is on the target cycle at t = 0.
    """

    def __init__(self, params: CpgParams, name: str = "cpg_unit",
                 sign_change_times: typing.Sequence[float] = (),
                 sign_checks: typing.Optional[
                     typing.Tuple[float, float]] = None):
        """
        Args:
            sign_change_times: When the targets' neuron-gain signs may
                change (after a gait command): the unit takes them in then
                (``_ApplySigns``); at no other time.
            sign_checks: (first time, period): the unit also looks for
                new signs at these times (a gait command that waits for
                the legs' phases changes them at a time not known when
                building).
        """
        super().__init__()
        self.set_name(name)
        WarmUp()
        self._params = params
        self._num_harmonics = params.num_harmonics
        self._default_targets = MakeTargets(params)
        self._default_targets.setflags(write=False)
        x0 = InitialCpgState(params, 0.0)
        self.DeclareContinuousState(BasicVector(x0))
        # The signs s_i of κ_i in force (the targets' own until a change).
        self._signs = self.DeclareDiscreteState(BasicVector(params.signs))
        self._sign_changes = bool(len(sign_change_times)) or \
            sign_checks is not None
        for t in sorted(set(sign_change_times)):
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                period_sec=_ONCE, offset_sec=float(t),
                update=self._ApplySigns)
        if sign_checks is not None:
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                period_sec=float(sign_checks[1]),
                offset_sec=float(sign_checks[0]),
                update=self._ApplySigns)
        self._reflex_port = self.DeclareVectorInputPort("reflex", NUM_LEGS)
        self._targets_port = self.DeclareVectorInputPort(
            "targets", TargetsSize(params.num_harmonics))
        self._phase_feedback_port = self.DeclareVectorInputPort(
            "phase_feedback", NUM_LEGS)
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

    def get_targets_input_port(self):
        return self._targets_port

    def get_phase_feedback_input_port(self):
        return self._phase_feedback_port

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

    # --- Parameters. ---

    @property
    def params(self) -> CpgParams:
        """The parameters the unit was built with (its default targets)."""
        return self._params

    @property
    def num_harmonics(self) -> int:
        return self._num_harmonics

    def OscillatorPhases(self, context) -> np.ndarray:
        """ψ_i = φ_1i of each leg (rad, unwrapped)."""
        return context.get_continuous_state_vector().CopyToVector()[
            NUM_NEURONS:]

    def ReflexTimeConstant(self) -> float:
        """1/λ with λ = τ(1 + c): how fast a reflex offset builds and fades."""
        p = self._params
        rates = p.network.Rates(p.period)
        return float(1.0 / (np.mean(rates) * (1.0 + p.regulation_gain)))

    # --- Dynamics. ---

    def _Evaluate(self, context, rates, command) -> None:
        """Runs the compiled ``kernel.EvaluateCpgUnit`` into rates and
        command."""
        t = context.get_time()
        reflex = (self._reflex_port.Eval(context)
                  if self._reflex_port.HasValue(context) else _NO_REFLEX)
        targets = (self._targets_port.Eval(context)
                   if self._targets_port.HasValue(context)
                   else self._default_targets)
        if self._sign_changes:
            signs = context.get_discrete_state(self._signs).get_value()
            if np.any(targets[3:HEADER_SIZE] != signs):
                # Between a gait command and the event that applies it.
                targets = np.array(targets)
                targets[3:HEADER_SIZE] = signs
        phase = (self._phase_feedback_port.Eval(context)
                 if self._phase_feedback_port.HasValue(context)
                 else _NO_REFLEX)
        if not EvaluateCpgUnit(
                t, context.get_continuous_state_vector().get_value(), reflex,
                phase, targets, rates, command):
            raise RuntimeError(
                f"CpgUnit '{self.get_name()}': non-finite reflex or phase "
                f"input {np.asarray(reflex).tolist()}, "
                f"{np.asarray(phase).tolist()} at t = {t:.4f} s")

    def _ApplySigns(self, context, state):
        """Takes in the targets' signs: where s_i flips, the neuron's
        deviation flips too, x_i <- 2 cos ψ_i - x_i, so that θ_i and the
        reflex offset it holds stay as they were (κ_i (x_i - c_1i) is
        unchanged)."""
        if not self._targets_port.HasValue(context):
            return
        new = np.array(self._targets_port.Eval(context)[3:HEADER_SIZE])
        old = context.get_discrete_state(self._signs).get_value()
        z = context.get_continuous_state_vector().CopyToVector()
        flip = new != old
        c1 = np.cos(z[NUM_NEURONS:])
        z[:NUM_LEGS] = np.where(flip, 2.0 * c1 - z[:NUM_LEGS],
                                z[:NUM_LEGS])
        state.get_mutable_continuous_state().SetFromVector(z)
        state.get_mutable_discrete_state(self._signs).SetFromVector(new)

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
