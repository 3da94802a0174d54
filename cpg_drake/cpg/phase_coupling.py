"""The coupling that holds the legs' oscillator phases to the gait's phase
relations (beyond the paper).

In the paper's CPG the legs' linear oscillators are independent clocks:
the Eq. 5 regulation ties the network to them, but nothing ties them to
each other, so a shift of one leg's phase (which sensory feedback makes,
``cpg_drake.control.contact_phase``) would stay. This coupling pulls each
leg's phase ψ_i toward the phase the gait's offsets give it relative to the
others,

    u_i = k · wrap(ψ̄ - (ψ_i - 2π f_i)),   ψ̄ = circmean_j (ψ_j - 2π f_j),

a Kuramoto-style term on the legs' relative phases that leaves their
common phase (the gait's clock) free.
"""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

TWO_PI = 2.0 * math.pi


def WrapPi(a):
    """Angles wrapped to [-π, π)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi


def WrapCycles(x):
    """Phases in cycles wrapped to [-1/2, 1/2): the shortest way round."""
    return np.mod(np.asarray(x, dtype=float) + 0.5, 1.0) - 0.5


def LeastShiftOffsets(current, new) -> np.ndarray:
    """The new gait's leg offsets (cycles) turned by the common rotation a
    that makes the legs' largest move from ``current`` least, each leg
    going the shortest way round: min over a of max_i |wrap(new_i + a -
    current_i)|, ties broken by the smaller sum of squares, then by the
    smaller net move |Σ_i m_i| (the gait's clock moved least), then by
    the moves in leg order (LF retarded first), so that the moves do not
    depend on the legs' common phase. A common rotation leaves the gait's
    phase relations as they are: it only moves its clock.

    Trot to bound by the table's offsets moves two legs half a cycle and
    two not at all; turned by a quarter cycle, every leg moves a quarter.
    The returned offsets are ``current`` plus the moves, so a blend from
    ``current`` to them takes those moves."""
    current = np.asarray(current, dtype=float)
    d = np.asarray(new, dtype=float) - current
    # The minimax rotation puts -a at the centre of the shortest arc that
    # holds every point d_i: the complement of the widest gap between
    # them round the circle (several gaps may be widest).
    points = np.sort(np.mod(d, 1.0))
    gaps = np.diff(np.concatenate([points, points[:1] + 1.0]))
    best = None
    for k in np.flatnonzero(gaps >= gaps.max() - 1e-12):
        start = points[(k + 1) % points.size]
        a = float(WrapCycles(-(start + 0.5 * (1.0 - gaps[k]))))
        moves = WrapCycles(d + a)
        key = (round(float(np.max(np.abs(moves))), 9),
               round(float(np.sum(moves ** 2)), 9),
               round(abs(float(np.sum(moves))), 9),
               tuple(np.round(moves, 9)))
        if best is None or key < best[0]:
            best = (key, moves)
    return current + best[1]


def CommonPhase(relative_rad):
    """The gait's common phase (rad): the circular mean over the legs
    (axis 0) of their phases relative to the gait, ψ_i - 2π f_i; (4,) or
    (4, n) in, a scalar or (n,) out."""
    r = np.asarray(relative_rad, dtype=float)
    if r.ndim == 1:     # math.atan2: numpy's differs in the last bit
        return math.atan2(float(np.mean(np.sin(r))),
                          float(np.mean(np.cos(r))))
    return np.arctan2(np.mean(np.sin(r), axis=0), np.mean(np.cos(r), axis=0))


def GaitPhase(leg_phases, phase_offsets) -> float:
    """The gait's phase τ in [0, 1) from the legs' phases in cycles (leg i
    is at its own phase τ + φ_i): ``CommonPhase`` in cycles."""
    relative = TWO_PI * (np.asarray(leg_phases, dtype=float) -
                         np.asarray(phase_offsets, dtype=float))
    return (float(CommonPhase(relative)) / TWO_PI) % 1.0


def PhaseCoupling(phases_rad, offsets, gain: float) -> np.ndarray:
    """u_i (rad/s) for leg phases ψ_i (rad) and the gait's offsets f_i
    (fractions of the period)."""
    relative = np.asarray(phases_rad, dtype=float) - TWO_PI * np.asarray(
        offsets, dtype=float)
    return gain * WrapPi(float(CommonPhase(relative)) - relative)


class LegPhaseCoupling(LeafSystem):
    """``PhaseCoupling`` as a system, for a CpgUnit alone (e.g. the Fig. 3
    experiment with the coupling on): the unit's ``phase`` in, its
    ``phase_feedback`` out. (In the walking diagram the contact-driven
    phase adds the same coupling to its contact rules.)

    .. pydrake_system::

        name: LegPhaseCoupling
        input_ports:
        - phase
        output_ports:
        - phase_feedback

    Ports:
        phase (4): the legs' phases in [0, 1) (a CpgUnit's ``phase``).
        phase_feedback (4): u_i (rad/s).
    """

    def __init__(self, phase_offsets, gain: float):
        super().__init__()
        self._offsets = np.asarray(phase_offsets, dtype=float)
        self._gain = float(gain)
        self._phase_port = self.DeclareVectorInputPort("phase", 4)
        self.DeclareVectorOutputPort("phase_feedback", 4, self._CalcFeedback)

    def _CalcFeedback(self, context, output):
        phase = self._phase_port.Eval(context)
        output.SetFromVector(PhaseCoupling(TWO_PI * phase, self._offsets,
                                           self._gain))
