"""Stumble correction (beyond the paper): the stumbling corrective
reaction of cats. A swinging foot that meets an obstacle (a contact force
that is mostly horizontal, as off a rock bar's face) is pulled back and
lifted for the rest of its swing, wherever in the swing it is, and carried
over; the offsets are released in the stance that follows.

The collision reflex of Eq. 7 lifts the foot along (or, by default, up at
the speed of) the contact force for ``hold_s`` and only in mid-swing; a foot
caught at the end of its swing is then held against the bar's face by the
stiff joint servos and brakes under the body. This module keeps the foot
up until it lands.

With ``max_accel_mps2`` the lift and the release change their rate
gradually: a rate held over a controller tick reaches the joint commands
through J⁻¹, which is large at a straight leg's lift-off.

With ``require_clearance`` a force counts only once the foot has been free
in its swing. A flight gait's foot lifts in its pattern while it still
pushes off (300-800 N, mostly horizontal under a pitched body), which
without it reads as an obstacle at every lift-off.
"""

import numpy as np
from pydrake.systems.framework import BasicVector

from cpg_drake.control.foot_offsets import (AccelerationLimited,
                                            FootOffsetModule, RateLimited)
from cpg_drake.control.reflex_config import StumbleConfig


class StumbleCorrection(FootOffsetModule):
    """Pull back and lift a blocked swinging foot (see the module).

    .. pydrake_system::

        name: StumbleCorrection
        input_ports:
        - state_analysis
        output_ports:
        - foot_offsets
    """

    def __init__(self, config: StumbleConfig, rate_hz: float):
        super().__init__(config, rate_hz)
        # 1 for a leg whose current swing has met an obstacle.
        self._latch = self.DeclareDiscreteState(BasicVector(np.zeros(4)))
        # 1 for a leg that has been free since its current swing began.
        self._free = self.DeclareDiscreteState(BasicVector(np.zeros(4)))

    def Free(self, analysis, free) -> np.ndarray:
        """Legs free since their swing began (4,) after one tick, from the
        last tick's ``free``."""
        free_now = (np.linalg.norm(analysis.f_B, axis=1) <=
                    self._config.force_threshold_N)
        return analysis.in_swing & ((free > 0) | free_now)

    def Blocked(self, analysis, free=None) -> np.ndarray:
        """Swinging feet that meet an obstacle now, (4,) bool (with
        ``require_clearance``, only feet ``free`` since their swing began,
        by the last tick)."""
        c = self._config
        f = analysis.f_B
        horizontal = np.hypot(f[:, 0], f[:, 1])
        vertical = np.abs(f[:, 2])
        blocked = (analysis.in_swing &
                   (analysis.swing_fraction >= c.ignore_first_fraction) &
                   (np.linalg.norm(f, axis=1) > c.force_threshold_N) &
                   (horizontal > c.min_horizontal_ratio * vertical))
        if c.require_clearance:
            blocked &= (np.zeros(4) if free is None else np.asarray(free)) > 0
        return blocked

    def Step(self, analysis, previous, latched, dt, free=None,
             previous_rate=None):
        """(offsets (4, 3), latched (4,)) after one tick (with
        ``max_accel_mps2``, from the offsets' rate over the last tick,
        ``previous_rate``, zero if not given)."""
        c = self._config
        active = analysis.in_swing & (self.Blocked(analysis, free) |
                                      (latched > 0))
        target = np.tile([-c.pull_back_m, 0.0, c.lift_m], (4, 1))
        moved = RateLimited(previous, target, c.max_rate_mps, dt)
        decay = np.exp(-dt / c.release_s)
        d = np.where(active[:, None], moved, previous * decay)
        if c.max_accel_mps2 is not None:
            d = AccelerationLimited(
                previous, np.zeros_like(previous) if previous_rate is None
                else previous_rate, d,
                np.where(active[:, None], target, 0.0), c.max_accel_mps2, dt)
        return d, active.astype(float)

    def Offsets(self, analysis, previous, dt, context):
        latched = context.get_discrete_state(self._latch).get_value()
        free = context.get_discrete_state(self._free).get_value()
        return self.Step(analysis, previous, latched, dt, free,
                         self._PreviousRate(context))[0]

    def _Update(self, context, discrete_state):
        # One step for the offsets and the latch (the base class would
        # take a second one for the offsets alone).
        analysis = self._analysis_port.Eval(context)
        latched = context.get_discrete_state(self._latch).get_value()
        free = context.get_discrete_state(self._free).get_value()
        d, latched = self.Step(analysis, self._Previous(context), latched,
                               self._dt, free, self._PreviousRate(context))
        self._WriteOffsets(context, discrete_state, d)
        discrete_state.get_mutable_vector(self._latch).SetFromVector(latched)
        discrete_state.get_mutable_vector(self._free).SetFromVector(
            self.Free(analysis, free).astype(float))
