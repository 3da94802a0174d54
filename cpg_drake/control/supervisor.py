"""The walking supervisor (beyond the paper): holds the walking line and the
commanded speed by choosing the CPG's k vector.

It runs between simulator steps, as a high-level planner would: every
``update_period_s`` it reads the body pose and velocity from the sensor
group and asks the ``CpgController`` for

* a speed difference between the sides (heading): ψ_d = clip(-k_y (y - y0),
  ±ψ_max), ω = k_ψ (ψ_d - ψ), Δv = ω w;
* a stroke speed above the commanded one (speed): on rough ground the feet
  slip and the body walks slower than its stride; a PI loop on the measured
  forward speed adds up to ``max_boost_mps``.

Both choose coefficients from the k-library (the paper's k vector, per leg)
and the CpgUnits blend to them, so the joint commands stay continuous.
"""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class HeadingConfig:
    """Heading control: holds the walking line y = y0 (see the module).

    Differential strides turn the robot at only about a fifth of the
    kinematic rate Δv / w (measured, trot and walk: 9 deg/s for Δv = 0.3
    m/s, against 39 deg/s; the feet skid, since they all stride along the
    body's x axis), hence the high heading gain. The line is held gently
    (0.2 rad per m, at most 10 deg): after a push the robot is metres off
    the line, and steering back hard costs forward progress (measured over
    the 8 push cases: 3/8 trials passed with 0.5 rad/m and 20 deg, 5/8 with
    these values).
    """

    enabled: bool = True
    heading_gain_per_s: float = 5.0
    line_gain_per_m: float = 0.2
    max_heading_deg: float = 10.0
    max_speed_difference_mps: float = 0.4
    foot_spacing_m: float = 0.44
    update_period_s: float = 0.1
    transition_s: float = 0.2


@dataclasses.dataclass
class SpeedControlConfig:
    """Speed control: boost = kp e + ki ∫e, e = v_cmd - v_measured (forward,
    along the heading, low-pass filtered), clipped to [0, max_boost_mps]
    and to the k-library's range. The supervisor (both loops) starts once
    the start-up speed ramp is over."""

    enabled: bool = True
    kp: float = 0.3
    ki_per_s: float = 0.5
    max_boost_mps: float = 0.3
    filter_s: float = 0.5


class WalkingSupervisor:
    """Heading and speed loops on the CPG's k vector."""

    def __init__(self, heading: HeadingConfig, speed: SpeedControlConfig,
                 built, y0: float = 0.0, start_s: float = 0.0):
        self._heading = heading
        self._speed = speed
        self._built = built
        self._y0 = float(y0)
        self._start_s = float(start_s)
        sensor = built.diagram.GetSubsystemByName("body_state_sensor")
        self._sensor = sensor
        self._pose_port = sensor.GetOutputPort("body_pose_rpy")
        self._velocity_port = sensor.GetOutputPort("body_velocity")
        self.speed_difference = 0.0
        self.boost = 0.0
        self._integral = 0.0
        self._speed_estimate = None
        self._last_t = None

    @property
    def period(self) -> float:
        return self._heading.update_period_s

    @property
    def enabled(self) -> bool:
        return self._heading.enabled or self._speed.enabled

    def SpeedDifference(self, y: float, yaw: float) -> float:
        """Right-minus-left leg speed (m/s) for the lateral offset y and
        heading yaw (rad)."""
        c = self._heading
        limit = math.radians(c.max_heading_deg)
        desired = float(np.clip(-c.line_gain_per_m * (y - self._y0), -limit,
                                limit))
        error = (desired - yaw + math.pi) % (2 * math.pi) - math.pi
        omega = c.heading_gain_per_s * error
        return float(np.clip(omega * c.foot_spacing_m,
                             -c.max_speed_difference_mps,
                             c.max_speed_difference_mps))

    def Boost(self, t: float, forward_speed: float, commanded: float):
        """The PI speed boost (m/s) at time t."""
        c = self._speed
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        if self._speed_estimate is None:
            self._speed_estimate = forward_speed
        else:
            a = dt / (dt + c.filter_s)
            self._speed_estimate += a * (forward_speed - self._speed_estimate)
        error = commanded - self._speed_estimate
        self._integral += error * dt
        # Anti-windup: the integral alone never asks for more than the cap.
        cap = c.max_boost_mps / max(c.ki_per_s, 1e-9)
        self._integral = float(np.clip(self._integral, -cap, cap))
        return float(np.clip(c.kp * error + c.ki_per_s * self._integral,
                             0.0, c.max_boost_mps))

    def Update(self, root_context) -> None:
        """One tick: reads the body state and retargets the CPG's k."""
        context = self._sensor.GetMyContextFromRoot(root_context)
        pose = self._pose_port.Eval(context)
        velocity = self._velocity_port.Eval(context)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(velocity))):
            return
        controller = self._built.controller
        t = root_context.get_time()
        if t < self._start_s:
            return  # the start-up speed ramp is still blending
        dv = (self.SpeedDifference(float(pose[1]), float(pose[5]))
              if self._heading.enabled else 0.0)
        boost = self.boost
        if self._speed.enabled:
            yaw = float(pose[5])
            forward = velocity[0] * math.cos(yaw) + velocity[1] * math.sin(yaw)
            boost = self.Boost(t, float(forward), controller.command_mps)
        # Heading first: keep the boost within the library's range with
        # room for the side difference, or both sides would clip.
        _, top = controller.Library(controller.gait).speed_range
        boost = min(boost, max(0.0, top - controller.command_mps -
                               0.5 * abs(dv)))
        if abs(dv - self.speed_difference) > 1e-3 or \
                abs(boost - self.boost) > 5e-3:
            self.speed_difference, self.boost = dv, boost
            controller.SetStride(root_context, controller.command_mps + boost,
                                 dv, self._heading.transition_s)
