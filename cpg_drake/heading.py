"""Heading control (beyond the paper): a supervisor that holds the walking
line by choosing the k vector per side.

It runs between simulator steps, as a high-level planner would: every
``HeadingConfig.update_period_s`` it reads the body pose from the sensor
group and asks the ``CpgController`` to run the legs of one side faster
than the other. The CpgUnits blend to the new coefficients, so the joint
commands stay continuous.
"""

import math

import numpy as np


class HeadingController:
    """ψ_d = clip(-k_y (y - y0), ±ψ_max); ω = k_ψ (ψ_d - ψ); Δv = ω w."""

    def __init__(self, config, built, y0: float = 0.0):
        self._config = config
        self._built = built
        self._y0 = float(y0)
        self._sensor = built.diagram.GetSubsystemByName("body_state_sensor")
        self._pose_port = self._sensor.GetOutputPort("body_pose_rpy")
        self.last_speed_difference = 0.0

    @property
    def period(self) -> float:
        return self._config.update_period_s

    def SpeedDifference(self, y: float, yaw: float) -> float:
        """Right-minus-left leg speed (m/s) for the lateral offset y and
        heading yaw (rad)."""
        c = self._config
        limit = math.radians(c.max_heading_deg)
        desired = float(np.clip(-c.line_gain_per_m * (y - self._y0), -limit,
                                limit))
        error = (desired - yaw + math.pi) % (2 * math.pi) - math.pi
        omega = c.heading_gain_per_s * error
        return float(np.clip(omega * c.foot_spacing_m,
                             -c.max_speed_difference_mps,
                             c.max_speed_difference_mps))

    def Update(self, root_context) -> float:
        pose = self._pose_port.Eval(
            self._sensor.GetMyContextFromRoot(root_context))
        if not np.all(np.isfinite(pose)):
            return self.last_speed_difference
        dv = self.SpeedDifference(float(pose[1]), float(pose[5]))
        if abs(dv - self.last_speed_difference) > 1e-3:
            self._built.controller.Steer(root_context, dv,
                                         self._config.transition_s)
            self.last_speed_difference = dv
        return dv
