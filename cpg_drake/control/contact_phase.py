"""Contact-driven CPG phase (beyond the paper): the feet's touchdowns feed
the oscillators' phases, as in the sensory-feedback CPGs of Kimura
(Tekken), Righetti and Ijspeert (ICRA 2008) and Owaki's "tegotae" rule.

In the paper's CPG the linear oscillators are a clock: each leg's phase ψ_i
advances at ω whatever the feet meet, and the Eq. 5 regulation ties the
network to it. Here a feedback u_i (rad/s, the CpgUnits' ``phase_feedback``
input, the same for the four units of a leg) modulates ψ̇_i = Ω_i + u_i:

* early touchdown: a foot loaded after ``early_fraction`` of its swing ends
  the swing faster, u_i = ``advance_factor`` ω, so the leg's stance begins
  when it lands rather than when the clock says;
* late touchdown: a foot that has not been loaded when its stance begins
  (it steps into a hole, or the body has tipped away from it) holds its
  phase, u_i = -``hold_factor`` ω, until it lands, for at most
  ``max_hold_s``;
* coupling: u_i += k (ψ̄_i - ψ_i), with ψ̄_i the leg's phase that the gait's
  offsets give relative to the other legs (their circular mean), so the
  gait's phase relations return after a disturbance (the clock alone would
  keep any shift).
* push cadence: while the body moves sideways faster than
  ``push_speed_start_mps``, every leg's phase runs faster, up to
  ``push_cadence_factor`` ω from ``push_speed_full_mps``, so a pushed body
  takes its catching steps sooner (the gait's phase relations stay).

Everything it holds (each leg's hold timer and whether it has landed in
the current stance) is discrete state, changed at the controller rate.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.control.commands import GaitName
from cpg_drake.control.reflex_config import ContactPhaseConfig
from cpg_drake.control.state_analysis import InitialAnalysis
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.cpg.kernel import BlendAt, TargetsLayout, TargetsSize
from cpg_drake.cpg.phase_coupling import TWO_PI, PhaseCoupling


def PushShare(config: ContactPhaseConfig, v_y: float) -> float:
    """0 below ``push_speed_start_mps`` of sideways speed, 1 from
    ``push_speed_full_mps``, linear between."""
    lo, hi = config.push_speed_start_mps, config.push_speed_full_mps
    return float(np.clip((abs(v_y) - lo) / max(hi - lo, 1e-9), 0.0, 1.0))


class ContactPhaseFeedback(LeafSystem):
    """Touchdown-driven phase feedback for the CpgUnits (see the module).

    .. pydrake_system::

        name: ContactPhaseFeedback
        input_ports:
        - state_analysis
        - targets
        - k_vector
        output_ports:
        - phase_feedback

    Ports:
        state_analysis (abstract): the observer's ``StateAnalysis``.
        targets: a CpgUnit's targets vector (the current leg offsets and
            ω; ``CpgCommander.targets_hip_roll``).
        k_vector (4): the CpgCommander's k vector (its gait decides
            ``common_clock``); unconnected: per-leg rules unless the config
            says common.
        phase_feedback (4): u_i (rad/s) for every CpgUnit.
    """

    def __init__(self, config: ContactPhaseConfig, rate_hz: float,
                 num_harmonics: int = 6, libraries: dict | None = None):
        """
        Args:
            libraries: gait name -> its ``KLibrary`` (whether the gait runs
                on a common clock, ``KLibrary.common_clock``).
        """
        super().__init__()
        self._libraries = dict(libraries or {})
        self._config = config
        self._dt = 1.0 / float(rate_hz)
        self._analysis_port = self.DeclareAbstractInputPort(
            "state_analysis", AbstractValue.Make(InitialAnalysis()))
        self._targets_port = self.DeclareVectorInputPort(
            "targets", TargetsSize(num_harmonics))
        self._k_port = self.DeclareVectorInputPort("k_vector", 4)
        self._u = self.DeclareDiscreteState(BasicVector(np.zeros(NUM_LEGS)))
        # Per leg: landed in the current stance (0/1), time held (s).
        self._memory = self.DeclareDiscreteState(
            BasicVector(np.zeros(2 * NUM_LEGS)))
        self.DeclareStateOutputPort("phase_feedback", self._u)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._dt, offset_sec=0.0, update=self._Update)

    def _CommonClock(self, gait) -> bool:
        if self._config.common_clock is not None:
            return bool(self._config.common_clock)
        library = self._libraries.get(gait)
        return bool(library is not None and library.common_clock)

    def Feedback(self, analysis, offsets, omega, landed, held, gait=None):
        """(u (4,), landed (4,), held (4,)) for one tick (pure); ``gait``
        (a name) decides ``common_clock`` when the config leaves it to the
        gait."""
        c = self._config
        u = np.zeros(NUM_LEGS)
        swing = analysis.in_swing
        stance = ~swing
        loaded = analysis.loaded
        landed = np.where(swing, 0.0, np.maximum(landed, loaded))
        early = swing & loaded & (analysis.swing_fraction >= c.early_fraction)
        u[early] = c.advance_factor * omega
        waiting = stance & (landed < 0.5) & (
            analysis.stance_fraction < c.late_window) & (held < c.max_hold_s)
        u[waiting] = -c.hold_factor * omega
        held = np.where(swing, 0.0, held + waiting * self._dt)
        if self._CommonClock(gait):
            # The gait's clock, not the leg's, waits or hurries: every leg
            # takes the mean, so the legs' phase relations stay.
            u[:] = np.mean(u)
        if c.push_cadence_factor > 0.0:
            cadence = c.push_cadence_factor * omega * PushShare(
                c, float(analysis.v_H[1]))
            if c.push_cadence_legs == "all":
                # Every leg alike, so the gait's phase relations stay.
                u += cadence
            else:
                # Swinging feet land sooner; the coupling then restores
                # the phase relations.
                u = np.where(swing, np.maximum(u, cadence), u)
        # The gait's phase relations (cpg_drake.cpg.phase_coupling).
        u += PhaseCoupling(TWO_PI * analysis.phase, offsets,
                           c.coupling_per_s)
        return u, landed, held

    def _Update(self, context, discrete_state):
        analysis = self._analysis_port.Eval(context)
        targets = self._targets_port.Eval(context)
        layout = TargetsLayout(targets)
        t = context.get_time()
        offsets, _, _ = BlendAt(targets, layout.offsets, t)
        network, _, _ = BlendAt(targets, layout.network, t)
        memory = context.get_discrete_state(self._memory).get_value()
        gait = (GaitName(self._k_port.Eval(context)[0])
                if self._k_port.HasValue(context) else None)
        u, landed, held = self.Feedback(
            analysis, offsets, float(network[-1]), memory[:NUM_LEGS],
            memory[NUM_LEGS:], gait)
        discrete_state.get_mutable_vector(self._u).SetFromVector(u)
        discrete_state.get_mutable_vector(self._memory).SetFromVector(
            np.concatenate([landed, held]))
