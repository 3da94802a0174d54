"""Force-aware posture (beyond the paper): the body's attitude and height
corrected through the stance legs only, toward the ground plane and the
gait's designed body motion.

The RPY balance module of Eq. 6 levels the body with gravity by moving
every foot, swinging or planted, loaded or not. Measured on rock bars,
pushes and slopes, that unloads stance feet (one foot or none loaded for
most of a second), throws the body up, cancels catching steps, and holds
the body level on a slope so the stance stroke cannot climb. This module
instead:

* takes the target attitude from the plane through the feet's last
  contact points (``StateAnalysis.ground_rp``), so on a slope the body
  stays parallel to the ground (``ground_following`` = 0 is Eq. 6's level
  body), plus the gait's designed motion (``follow_design``): the dynamic
  gaits plan the body's height, pitch and roll over the gait phase (the
  k-library's ``body_motion``: a pronk rises and falls, a bound rocks), and
  the module corrects the error from that plan, with the rate damping
  acting on the rate error from the plan's rates;
* moves only stance feet, along the body's z axis: the displacement that
  rotates the body about its center by δ = k_att e - k_ω (ω - ω_d)
  (attitude error e, body rate ω) and raises it by k_h e_h - k_v (v_z -
  ż_d); with ``horizontal`` also along x and y by the same rotation (the
  hip torque of an attitude servo, which pitches a body on one pair of
  feet);
* never retracts a stance foot that bears less than ``min_load_N`` (it
  would lose its support), limits each offset and its rate, and lets a
  swinging leg's offset decay, so that offsets are continuous through
  lift-off and touchdown.
"""

import numpy as np

from cpg_drake.control.commands import GaitName
from cpg_drake.control.foot_offsets import FootOffsetModule
from cpg_drake.control.reflex_config import PostureConfig
from cpg_drake.cpg.gaits import GetGait
from cpg_drake.cpg.phase_coupling import GaitPhase
from cpg_drake.robot.leg_motion import LegMotionDesign

_DEFAULT_HIP_HEIGHT = LegMotionDesign().hip_height_m


class StancePostureController(FootOffsetModule):
    """Attitude and height through the stance legs (see the module).

    .. pydrake_system::

        name: StancePostureController
        input_ports:
        - state_analysis
        - k_vector
        output_ports:
        - foot_offsets

    Ports:
        k_vector (4): the CpgCommander's [gait, command, stride speed,
            speed difference]: the gait whose designed motion is the
            target, at the stride speed.
    """

    def __init__(self, config: PostureConfig, rate_hz: float,
                 libraries: dict | None = None, step_height_m: float = 0.08):
        """
        Args:
            libraries: gait name -> its ``KLibrary`` (the designed hip
                height and body motion); a gait not in it is held still at
                ``config.hip_height_m`` (or 0.64 m).
            step_height_m: The step height the CPG runs (the k vector's).
        """
        super().__init__(config, rate_hz)
        self._libraries = dict(libraries or {})
        self._step_height = float(step_height_m)
        self._k_port = self.DeclareVectorInputPort("k_vector", 4)

    def DesignedMotion(self, analysis, k_vector):
        """(hip height (m), [z_b, pitch, roll], their rates) the gait's
        design asks for now; zeros for a gait held still."""
        c = self._config
        zero = np.zeros(3)
        if k_vector is None:
            return c.hip_height_m or _DEFAULT_HIP_HEIGHT, zero, zero
        gait = GaitName(k_vector[0])
        library = self._libraries.get(gait)
        if library is None:
            return c.hip_height_m or _DEFAULT_HIP_HEIGHT, zero, zero
        height = (c.hip_height_m if c.hip_height_m is not None
                  else library.hip_height_m)
        if not c.follow_design:
            return height, zero, zero
        tau = GaitPhase(analysis.phase, GetGait(gait).phase_offsets)
        motion, rates = library.BodyMotion(float(k_vector[2]),
                                           self._step_height, tau, rates=True)
        return height, np.asarray(motion)[:3], np.asarray(rates)[:3]

    def Targets(self, analysis, k_vector=None) -> np.ndarray:
        """The offset (B, + foot up in z) each stance foot is asked for,
        (4, 3); x and y are zero unless ``horizontal``."""
        c = self._config
        height, motion, rates = self.DesignedMotion(analysis, k_vector)
        limit = np.radians(c.max_ground_deg)
        desired = c.ground_following * np.clip(analysis.ground_rp, -limit,
                                               limit)
        # The plan's (roll, pitch) and their rates.
        desired = desired + motion[[2, 1]]
        error = desired - analysis.rpy[:2]
        roll, pitch = (c.attitude_gain * error -
                       c.rate_gain_s * (analysis.omega_B[:2] - rates[[2, 1]]))
        height_error = height + motion[0] - (analysis.p_WB[2] -
                                             analysis.ground_height)
        rise = c.height_gain * height_error - \
            c.height_rate_gain_s * (analysis.v_H[2] - rates[0])
        # Rotating the body by δ = (roll, pitch, 0) with the feet planted
        # moves each foot by -(δ × p) relative to it; raising it by δh
        # moves them all down by δh.
        targets = np.zeros((4, 3))
        x, y = analysis.p_BH[:, 0], analysis.p_BH[:, 1]
        targets[:, 2] = -roll * y + pitch * x - rise
        if c.horizontal:
            z = analysis.p_BF[:, 2]
            targets[:, 0] = -pitch * z
            targets[:, 1] = roll * z
        return targets

    def Offsets(self, analysis, previous, dt, context):
        c = self._config
        k = (self._k_port.Eval(context) if self._k_port.HasValue(context)
             else None)
        target = np.clip(self.Targets(analysis, k), -c.max_offset_m,
                         c.max_offset_m)
        d = previous.copy()
        # An underloaded stance foot is not retracted further; with a
        # search rate it reaches down for the ground.
        weak = analysis.foot_load < c.min_load_N
        reach = np.maximum(d[:, 2] - c.search_rate_mps * dt, -c.max_offset_m)
        target[:, 2] = np.where(weak, np.minimum(target[:, 2], reach),
                                target[:, 2])
        step = np.clip(target - d, -c.max_rate_mps * dt, c.max_rate_mps * dt)
        stance = ~analysis.in_swing
        decay = np.exp(-dt / c.swing_release_s)
        d = np.where(stance[:, None], d + step, d * decay)
        if not c.horizontal:
            d[:, :2] = 0.0
        return d
