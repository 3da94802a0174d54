"""When a gait command is taken in: at once, or at a moment chosen from the
legs' phases (``CpgConfig.gait_switch``, issue 14).

A gait change blends each leg's phase offset f_i from the old gait's to the
new one's, the shortest way round the cycle (``Retarget``), by
Δ_i = wrap(f_new,i - f_old,i) in [-1/2, 1/2), over the blend time D with
the smoothstep 3u² - 2u³ (with ``CpgConfig.gait_offsets: least_shift``
the new offsets are first turned by the common rotation that makes the
largest |Δ_i| least, ``LeastShiftOffsets``): leg i's phase rate is
ω + 2π ḟ_i, so a shifting leg runs up to 1.5 Δ_i / D cycles per second
faster or slower than the others, fastest at the middle of the blend. A
leg that shifts in stance drags its foot on the ground at another speed
than the body's (a retarded stance leg brakes, an advanced one shoves); a
leg that shifts in swing or flight only swings for longer or shorter. With ``gait_switch: phase`` the
blend starts when the legs that must shift are as near to the middle of
their swing at the middle of the blend as the gait's phase relations
allow, weighted by how far each must shift:

    J(φ) = Σ_i |Δ_i| · dist(φ + f_old,i + A + Δ_i / 2, m),

with φ the gait's common phase at the start of the blend (each leg's phase
minus its old offset, ``GaitPhase``), A the common phase's advance over
the first half of the blend (the period blends with the same smoothstep:
A = D/2 · ((1 - 3/16) / T_old + (3/16) / T_new)), Δ_i / 2 the offset each
leg has taken on by then, m = (1 + β_mid) / 2 the middle of the swing of
the half-blended pattern (β_mid the mean of the two gaits' duty factors;
touchdown at phase 0 in every gait) and dist the distance round the
cycle. J is piecewise linear in φ, so it is least where some shifting
leg is exactly at m: those (at most four) phases are the candidates
(``SwitchPhases``). The switch is at the first candidate of least J that
the common phase reaches after the command; the wait is less than one
old-gait period (the common phase runs through every value in one), and
a command is taken in at the latest one old period after it.

The rule is evaluated at the commander's events (the run-time check
every ``gait_switch_check_s``, ``CpgCommander``): the switch is at the
first check within half a check interval of a candidate.
"""

import typing

import numpy as np

from cpg_drake.cpg.phase_coupling import LeastShiftOffsets, WrapCycles

# ∫ smoothstep over the first half of a blend, as a fraction of it: the
# share of the new period in the common phase's advance until mid-blend.
_HALF_BLEND_NEW_SHARE = 3.0 / 16.0

# J values this close count as equal (the earlier candidate is taken).
_COST_TOLERANCE = 1e-9


def PhaseShifts(old_offsets, new_offsets,
                least_shift: bool = False) -> np.ndarray:
    """Δ_i: the offset change each leg makes in a gait blend, the shortest
    way round the cycle (as ``Retarget``), fractions of a cycle; with
    ``least_shift``, to the new offsets turned by the common rotation the
    commander takes (``CpgConfig.gait_offsets``, ``LeastShiftOffsets``)."""
    old = np.asarray(old_offsets, float)
    if least_shift:
        return LeastShiftOffsets(old, new_offsets) - old
    return WrapCycles(np.asarray(new_offsets, float) - old)


def _MidBlendOffsets(old_offsets, new_offsets, old_duty, new_duty,
                     old_period, new_period, blend_s, least_shift=False):
    """(Δ_i, f_old,i + A + Δ_i / 2 - m): each leg's shift and its phase at
    mid-blend, less the middle of the swing, for a common phase 0."""
    old = np.asarray(old_offsets, float)
    shifts = PhaseShifts(old, new_offsets, least_shift)
    advance = 0.5 * blend_s * ((1.0 - _HALF_BLEND_NEW_SHARE) / old_period +
                               _HALF_BLEND_NEW_SHARE / new_period)
    middle = 0.5 * (1.0 + 0.5 * (old_duty + new_duty))
    return shifts, old + advance + 0.5 * shifts - middle


def SwitchCost(common_phase: float, old_offsets, new_offsets,
               old_duty: float, new_duty: float, old_period: float,
               new_period: float, blend_s: float,
               least_shift: bool = False) -> float:
    """J of a blend started at ``common_phase`` (see the module)."""
    shifts, lag = _MidBlendOffsets(old_offsets, new_offsets, old_duty,
                                   new_duty, old_period, new_period, blend_s,
                                   least_shift)
    return float(np.sum(np.abs(shifts) * np.abs(WrapCycles(common_phase + lag))))


def SwitchPhases(old_offsets, new_offsets, old_duty: float,
                 new_duty: float, old_period: float, new_period: float,
                 blend_s: float, least_shift: bool = False) -> np.ndarray:
    """The common phases in [0, 1) at which a blend may start: those of
    least J (see the module), sorted; empty if no leg shifts."""
    shifts, lag = _MidBlendOffsets(old_offsets, new_offsets, old_duty,
                                   new_duty, old_period, new_period, blend_s,
                                   least_shift)
    moving = np.abs(shifts) > 0.0
    if not np.any(moving):
        return np.zeros(0)
    candidates = np.mod(-lag, 1.0)[moving]
    costs = np.sum(np.abs(shifts) * np.abs(WrapCycles(candidates[:, None] + lag)),
                   axis=1)
    # J's largest values are where some shifting leg is mid-stance.
    worst = np.mod(0.5 - lag, 1.0)[moving]
    highest = np.sum(np.abs(shifts) * np.abs(WrapCycles(worst[:, None] + lag)),
                     axis=1).max()
    if highest - costs.min() <= _COST_TOLERANCE:
        return np.zeros(0)   # every moment is as good: no wait
    best = candidates[costs <= costs.min() + _COST_TOLERANCE]
    return np.unique(np.round(best, 12))


def SwitchWait(common_phase: float, switch_phases: typing.Sequence[float],
               period: float) -> float:
    """Time (s) until the common phase, running at 1/``period`` cycles per
    second, next reaches one of ``switch_phases`` (0: none, switch now)."""
    if len(switch_phases) == 0:
        return 0.0
    ahead = np.mod(np.asarray(switch_phases, float) - common_phase, 1.0)
    return float(ahead.min() * period)


def SwitchNow(t: float, commanded_at: float, common_phase: float,
              previous_phase: float, switch_phases: typing.Sequence[float],
              period: float, check_s: float) -> bool:
    """Whether a gait commanded at ``commanded_at`` is taken in at a check
    at time t, the common phase at ``common_phase`` and at the previous
    check at ``previous_phase`` (NaN: this is the first look): a switch
    phase is in the span the common phase went through since the previous
    check, each span shifted by half a nominal check (h / 2 / period), so
    the switch is at the check nearest to it; at the first look, within
    half a nominal check either side. Or one old period has passed. (A
    span, not a window round the phase: the contact-driven phase feedback
    may advance the phase by more than a nominal check between two.)"""
    if len(switch_phases) == 0 or t - commanded_at >= period - 0.5 * check_s:
        return True
    half = 0.5 * check_s / period
    phases = np.asarray(switch_phases, float)
    advance = float(np.mod(common_phase - previous_phase, 1.0))
    if np.isnan(previous_phase) or advance > 0.5:   # first look, or back
        near = np.abs(WrapCycles(phases - common_phase))
        return bool(near.min() <= half + 1e-12)
    # (previous + half, phase + half], going forward round the cycle.
    ahead = np.mod(phases - (previous_phase + half), 1.0)
    return bool(np.any((ahead > 0.0) & (ahead <= advance + 1e-12)))
