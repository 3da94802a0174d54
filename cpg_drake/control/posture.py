"""Force-aware posture (beyond the paper): the body's attitude and height
corrected through the stance legs only, toward the ground plane.

The RPY balance module of Eq. 6 levels the body with gravity by moving
every foot, swinging or planted, loaded or not. Measured on rock bars,
pushes and slopes, that unloads stance feet (one foot or none loaded for
most of a second), throws the body up, cancels catching steps, and holds
the body level on a slope so the stance stroke cannot climb. This module
instead:

* takes the target attitude from the plane through the feet's last
  contact points (``StateAnalysis.ground_rp``), so on a slope the body
  stays parallel to the ground (``ground_following`` = 0 is Eq. 6's level
  body);
* moves only stance feet, along the body's z axis: the displacement that
  rotates the body about its center by δ = k_att e - k_ω ω (attitude
  error e, body rate ω) and raises it by k_h e_h - k_v v_z;
* never retracts a stance foot that bears less than ``min_load_N`` (it
  would lose its support), limits each offset and its rate, and lets a
  swinging leg's offset decay, so that offsets are continuous through
  lift-off and touchdown.
"""

import numpy as np

from cpg_drake.control.foot_offsets import FootOffsetModule
from cpg_drake.control.reflex_config import PostureConfig


class StancePostureController(FootOffsetModule):
    """Attitude and height through the stance legs (see the module).

    .. pydrake_system::

        name: StancePostureController
        input_ports:
        - state_analysis
        output_ports:
        - foot_offsets
    """

    def __init__(self, config: PostureConfig, rate_hz: float):
        super().__init__(config, rate_hz)

    def Targets(self, analysis) -> np.ndarray:
        """The vertical offset (B z, + foot up) each stance foot is asked
        for, (4,)."""
        c = self._config
        limit = np.radians(c.max_ground_deg)
        desired = c.ground_following * np.clip(analysis.ground_rp, -limit,
                                               limit)
        error = desired - analysis.rpy[:2]
        roll, pitch = (c.attitude_gain * error -
                       c.rate_gain_s * analysis.omega_B[:2])
        x, y = analysis.p_BH[:, 0], analysis.p_BH[:, 1]
        # Rotating the body by (roll, pitch) with the feet planted moves
        # each foot by -(δ × p) relative to it; raising it by δh moves them
        # all down by δh.
        height_error = c.hip_height_m - (analysis.p_WB[2] -
                                         analysis.ground_height)
        rise = c.height_gain * height_error - \
            c.height_rate_gain_s * analysis.v_H[2]
        return -roll * y + pitch * x - rise

    def Offsets(self, analysis, previous, dt, context):
        c = self._config
        d = previous.copy()
        target = np.clip(self.Targets(analysis), -c.max_offset_m,
                         c.max_offset_m)
        # An underloaded stance foot is not retracted further; with a
        # search rate it reaches down for the ground.
        weak = analysis.foot_load < c.min_load_N
        reach = np.maximum(d[:, 2] - c.search_rate_mps * dt, -c.max_offset_m)
        target = np.where(weak, np.minimum(target, reach), target)
        step = np.clip(target - d[:, 2], -c.max_rate_mps * dt,
                       c.max_rate_mps * dt)
        stance = ~analysis.in_swing
        decay = np.exp(-dt / c.swing_release_s)
        d[:, 2] = np.where(stance, d[:, 2] + step, d[:, 2] * decay)
        d[:, :2] = 0.0
        return d
