"""The walking supervisor (beyond the paper): holds the walking line and the
commanded speed by adjusting the CPG's k vector.

A Drake system with a periodic update, as a high-level planner runs at its
own rate: every ``update_period_s`` it reads the body pose and velocity
from the sensor group and the commanded speed, and outputs a stride
adjustment for the ``CpgCommander``:

* a speed difference between the sides (heading): ψ_d = clip(-k_y (y - y0),
  ±ψ_max), ω = k_ψ (ψ_d - ψ), Δv = ω w; optionally k_y grows as v_ref / v
  below ``line_speed_ref_mps`` (the heading moves the body sideways at
  v sin ψ, so a slow gait otherwise returns to its line slowly);
* a stroke speed above the commanded one (speed): on rough ground the feet
  slip and the body walks slower than its stride; a PI loop on the measured
  forward speed adds up to ``max_boost_mps``.

The commander chooses the coefficients from the k-library (the paper's k
vector, per leg) and the CpgUnits blend to them, so the joint commands stay
continuous. The supervisor's state (the adjustment it last asked for, the
speed filter and the integrator, the last gait commanded and when it
changed) is discrete state, changed only by its update.
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.control.commands import GaitName
from cpg_drake.config_fields import Field, ValidateFields


@dataclasses.dataclass
class HeadingConfig:
    """Heading control: holds the walking line y = y0 (see the module).

    Differential strides alone turn the robot at only about a fifth of the
    kinematic rate Δv / w (measured, trot and walk: 9 deg/s for Δv = 0.3
    m/s, against 39 deg/s; the feet skid, since they all stride along the
    body's x axis); the yaw strokes of the stance feet
    (``reflexes.yaw_stroke``) make up the rest, so the heading gain is
    moderate (5/s with differential strides alone made a ±7° heading
    oscillation once the yaw strokes turned the body). The line is held gently
    (0.2 rad per m, at most 10 deg): after a push the robot is metres off
    the line, and steering back hard costs forward progress (measured over
    the 8 push cases: 3/8 trials passed with 0.5 rad/m and 20 deg, 5/8 with
    these values).
    """

    enabled: bool = Field(True, "switch the heading loop on")
    heading_gain_per_s: float = Field(2.0, "k_ψ: turn rate asked per rad "
                                      "of heading error", gt=0)
    line_gain_per_m: float = Field(0.2, "k_y: heading asked per m off the "
                                   "walking line", gt=0)
    max_heading_deg: float = Field(10.0, "largest heading asked to return "
                                   "to the line", gt=0)
    line_speed_ref_mps: float = Field(
        0.0, "below this commanded speed the line gain grows as "
        "ref / v, so that the heading's sideways speed v sin ψ takes the "
        "body back to its line as fast as at ref (0: the gain is the same "
        "at every speed)", ge=0)
    max_speed_difference_mps: float = Field(0.4, "largest right-minus-left "
                                            "stride speed difference", gt=0)
    foot_spacing_m: float = Field(0.44, "w: lateral distance between the "
                                  "feet of the two sides", gt=0)
    update_period_s: float = Field(0.1, "period of the supervisor (and of "
                                   "the commander's look at it)", gt=0)
    transition_s: float = Field(0.2, "blend time of a stride change",
                                ge=0)
    yaw_rate_gain_s: float = Field(0.1, "damping: turn rate asked less "
                                   "per rad/s of measured yaw rate", ge=0)
    slow_start_deg: float = Field(15.0, "heading error from which the "
                                  "stride slows down", ge=0)
    slow_full_deg: float = Field(45.0, "heading error at which the "
                                 "slow-down is full", gt=0)
    max_slow_fraction: float = Field(0.5, "largest share of the commanded "
                                     "speed taken away when off heading "
                                     "(0: never slow down)", unit="", ge=0,
                                     le=1)

    def Validate(self, prefix: str = "heading") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class SpeedControlConfig:
    """Speed control: boost = kp e + ki ∫e, e = v_cmd - v_measured (forward,
    along the heading, low-pass filtered), clipped to [-max_slowdown_mps,
    max_boost_mps] and to the k-library's range. The supervisor (both
    loops) starts once the start-up speed ramp is over."""

    enabled: bool = Field(True, "switch the speed loop on")
    kp: float = Field(0.3, "proportional gain of the boost", unit="", ge=0)
    ki_per_s: float = Field(0.5, "integral gain of the boost", ge=0)
    max_boost_mps: float = Field(0.3, "largest stride speed added to the "
                                 "command", ge=0)
    filter_s: float = Field(0.5, "time constant of the measured-speed "
                            "filter", ge=0)
    # The default controller trots about 16% faster than its stride (its
    # offset modules and the contact-driven phase lengthen the stroke and
    # shorten the swing); a slow-down lets the loop take that off. Off by
    # default until it is measured on the robustness suites; the gaits of
    # next.yaml take it off with a measured stride instead
    # (``cpg.speed_calibration``), which a gait command changes with it.
    max_slowdown_mps: float = Field(0.0, "largest stride speed taken off "
                                    "the command while the robot runs "
                                    "faster than commanded (0: the loop "
                                    "only adds speed)", ge=0)
    gait_change_integral: str = Field(
        "zero", "the integral from a gait command to the end of its "
        "blend: zero (held at zero: a loop that only adds speed has run "
        "its integral down while the old gait ran fast) or hold (kept at "
        "its value: with a slow-down it is the stride correction the "
        "gaits share)", choices=("zero", "hold"))
    max_heading_error_deg: float = Field(15.0, "no boost while the "
                                         "heading error is larger (the "
                                         "robot is not facing where it "
                                         "goes)", gt=0)
    gait_change_kp: typing.Optional[float] = Field(
        None, "kp from a gait command until gait_change_recovery_s after "
        "the end of its last blend: the new gait comes out of the blend's "
        "dip at its own stride, which the loop's integral, held through "
        "the blend, has not learnt yet (null: kp)", unit="", ge=0)
    gait_change_recovery_s: float = Field(2.0, "how long after a gait "
                                          "change's last blend "
                                          "gait_change_kp stays in force",
                                          ge=0)

    def Validate(self, prefix: str = "speed_control") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


# A new adjustment is sent only when it moves by more than these (m/s):
# each one retargets the CPG units.
DIFFERENCE_CHANGE_MPS = 1e-3
BOOST_CHANGE_MPS = 5e-3


def LineGain(config: HeadingConfig, speed: float) -> float:
    """k_y at the commanded speed (rad per m off the line): grown as
    ref / v below ``line_speed_ref_mps``."""
    c = config
    if c.line_speed_ref_mps <= 0.0:
        return c.line_gain_per_m
    return c.line_gain_per_m * max(1.0, c.line_speed_ref_mps /
                                   max(abs(speed), 1e-3))


def HeadingError(config: HeadingConfig, y0: float, y: float,
                 yaw: float, speed: float) -> float:
    """The heading asked for (toward the line y = y0, at the commanded
    ``speed``) less the yaw (rad, wrapped)."""
    c = config
    limit = math.radians(c.max_heading_deg)
    desired = float(np.clip(-LineGain(c, speed) * (y - y0), -limit, limit))
    return (desired - yaw + math.pi) % (2 * math.pi) - math.pi


def SpeedDifference(config: HeadingConfig, y0: float, y: float,
                    yaw: float, yaw_rate: float, speed: float) -> float:
    """Right-minus-left leg speed (m/s) for the lateral offset y from the
    line y = y0, the heading yaw (rad), the yaw rate (rad/s) and the
    commanded speed (m/s)."""
    c = config
    error = HeadingError(c, y0, y, yaw, speed)
    omega = c.heading_gain_per_s * error - c.yaw_rate_gain_s * \
        c.heading_gain_per_s * yaw_rate
    return float(np.clip(omega * c.foot_spacing_m,
                         -c.max_speed_difference_mps,
                         c.max_speed_difference_mps))


def SlowDown(config: HeadingConfig, error: float, commanded: float) -> float:
    """The stride speed taken away (m/s) for a heading error (rad)."""
    c = config
    e = abs(math.degrees(error))
    span = max(c.slow_full_deg - c.slow_start_deg, 1e-9)
    share = float(np.clip((e - c.slow_start_deg) / span, 0.0, 1.0))
    return c.max_slow_fraction * share * commanded


def SpeedBoost(config: SpeedControlConfig, filters: np.ndarray, t: float,
               forward_speed: float, commanded: float,
               kp: typing.Optional[float] = None):
    """The PI speed boost (m/s) at time t, and the new filter state.

    ``filters`` is [integral, speed estimate, has estimate, last t];
    ``kp``: the proportional gain (None: ``config.kp``).
    """
    c = config
    integral, estimate, has_estimate, last_t = (float(v) for v in filters)
    dt = 0.0 if not has_estimate else t - last_t
    if not has_estimate:
        estimate = forward_speed
    else:
        a = dt / (dt + c.filter_s)
        estimate += a * (forward_speed - estimate)
    error = commanded - estimate
    integral += error * dt
    # Anti-windup: the integral alone never asks for more than the caps.
    # (A loop that only adds speed keeps its measured behaviour: its
    # integral may run down to -max_boost / ki while the robot runs fast.)
    ki = max(c.ki_per_s, 1e-9)
    floor = c.max_slowdown_mps if c.max_slowdown_mps > 0 else c.max_boost_mps
    integral = float(np.clip(integral, -floor / ki, c.max_boost_mps / ki))
    lowest = -min(c.max_slowdown_mps, max(commanded, 0.0))
    kp = c.kp if kp is None else kp
    boost = float(np.clip(kp * error + c.ki_per_s * integral, lowest,
                          c.max_boost_mps))
    return boost, np.array([integral, estimate, 1.0, t])


def GaitChange(gait_state, gait: float, t: float, blend_s: float):
    """(holding, new gait state) for one tick: holding is True from the
    tick that sees a new gait in the command until ``blend_s`` after it.
    ``gait_state`` is [gait index seen (-1: none yet), time of its
    change]."""
    seen, changed_at = (float(v) for v in gait_state)
    if seen < 0.0:
        changed_at = -math.inf
    elif int(round(gait)) != int(round(seen)):
        changed_at = t
    state = np.array([float(gait), changed_at])
    return bool(t < changed_at + blend_s + 1e-9), state


def SpeedGain(config: SpeedControlConfig, t: float, gait_state,
              blend_end: float, blend_s: float) -> float:
    """kp at time t: ``gait_change_kp`` from the last gait change (the
    gait state [gait seen, when it changed]) until
    ``gait_change_recovery_s`` after the later of its blend's end
    (``blend_s`` after it) and ``blend_end`` (the commander's, -inf:
    none); ``kp`` otherwise."""
    c = config
    if c.gait_change_kp is None:
        return c.kp
    seen, changed_at = (float(v) for v in gait_state)
    if seen < 0.0 or not np.isfinite(changed_at) or t < changed_at:
        return c.kp
    end = max(changed_at + blend_s, blend_end)
    return c.gait_change_kp if t < end + c.gait_change_recovery_s + 1e-9 \
        else c.kp


def HoldForGaitBlend(holding: bool, command, gait_blend, t: float):
    """(holding, command with the gait in force) given the commander's
    ``gait_blend`` [gait index in force, when its blend ends, gait it is
    heading for]: the integral is also held while the gait it heads for
    waits (for the legs' phases) and until the blend of the gait in force
    ends; not while a via gait dwells (it heads for the gait in force)."""
    in_force, blend_end, heading = (float(v) for v in gait_blend)
    waiting = int(round(heading)) != int(round(in_force))
    holding = bool(holding or waiting or t < blend_end + 1e-9)
    return holding, np.array([in_force, float(command[1])])


class WalkingSupervisor(LeafSystem):
    """Heading and speed loops on the CPG's k vector (see the module).

    .. pydrake_system::

        name: WalkingSupervisor
        input_ports:
        - body_pose_rpy
        - body_velocity
        - command
        - gait_blend
        output_ports:
        - stride_adjustment

    Ports:
        body_pose_rpy (6): p_WB and roll, pitch, yaw.
        body_velocity (6): v_WB and ω_WB in W.
        command (2): [gait index, commanded speed (m/s)]
            (``CommandSource``).
        gait_blend (3): [gait index in force, when its blend ends, gait
            index it heads for] (``CpgCommander``, with ``gait_switch:
            phase`` or a routed gait command, ``cpg.gait_routes``);
            unconnected: the command's gait is in force from its time.
        stride_adjustment (2): [speed boost (negative: a slow-down while
            off heading), right-minus-left speed difference] (m/s), what
            the ``CpgCommander`` adds to the commanded speed per side.

    It starts acting at ``start_s`` (after the start-up speed ramp). From
    a gait command to the end of its blend (``gait_transition_s``) the
    speed loop's integral is held at zero: the distance the old gait made
    or lost says nothing of the new gait's stride, and the blend's own
    slow-down is not one to make up. With ``gait_blend`` connected (a
    gait command may wait for the legs' phases, or go through a via gait)
    it is also held through each blend of the gait in force and while the
    gait the commander heads for is not yet in force, and the speed range
    is the gait in force's.
    """

    def __init__(self, heading: HeadingConfig, speed: SpeedControlConfig,
                 speed_ranges: dict, y0: float = 0.0, start_s: float = 0.0,
                 gait_transition_s: float = 0.0):
        """
        Args:
            speed_ranges: gait name -> the (lo, hi) speed range of its
                k-library: the boost stays inside it.
            y0: The walking line y = y0 (W).
            gait_transition_s: The CPG's blend time of a gait command.
        """
        super().__init__()
        self._heading = heading
        self._speed = speed
        self._ranges = {g: (float(lo), float(hi))
                        for g, (lo, hi) in speed_ranges.items()}
        self._y0 = float(y0)
        self._start_s = float(start_s)
        self._gait_transition_s = float(gait_transition_s)
        self._pose_port = self.DeclareVectorInputPort("body_pose_rpy", 6)
        self._velocity_port = self.DeclareVectorInputPort("body_velocity", 6)
        self._command_port = self.DeclareVectorInputPort("command", 2)
        self._gait_blend_port = self.DeclareVectorInputPort("gait_blend", 3)
        self._adjustment = self.DeclareDiscreteState(BasicVector([0.0, 0.0]))
        self._filters = self.DeclareDiscreteState(
            BasicVector([0.0, 0.0, 0.0, 0.0]))
        # [gait index seen (-1: none yet), time of its last change].
        self._gait_change = self.DeclareDiscreteState(
            BasicVector([-1.0, 0.0]))
        self._adjustment_port = self.DeclareStateOutputPort(
            "stride_adjustment", self._adjustment)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=heading.update_period_s,
            offset_sec=heading.update_period_s, update=self._Update)

    def get_stride_adjustment_output_port(self):
        return self._adjustment_port

    @property
    def period(self) -> float:
        return self._heading.update_period_s

    def Adjustment(self, t: float, pose, velocity, command, adjustment,
                   filters, kp: typing.Optional[float] = None):
        """One tick (pure): the new [boost, difference] and filter state,
        from the previous ones (``kp``: the speed loop's, None: the
        config's)."""
        adjustment = np.array(adjustment, dtype=float)
        filters = np.array(filters, dtype=float)
        if not (np.all(np.isfinite(pose)) and
                np.all(np.isfinite(velocity))) or t < self._start_s:
            return adjustment, filters
        gait, commanded = GaitName(command[0]), float(command[1])
        boost, difference = adjustment
        yaw, yaw_rate = float(pose[5]), float(velocity[5])
        error = HeadingError(self._heading, self._y0, float(pose[1]), yaw,
                             commanded)
        dv = (SpeedDifference(self._heading, self._y0, float(pose[1]), yaw,
                              yaw_rate, commanded)
              if self._heading.enabled else 0.0)
        # The stored adjustment includes the last tick's heading slow-down:
        # without the speed loop, keep only its boost part.
        new_boost = max(boost, 0.0)
        if self._speed.enabled:
            forward = velocity[0] * math.cos(yaw) + velocity[1] * math.sin(yaw)
            new_boost, filters = SpeedBoost(self._speed, filters, t,
                                            float(forward), commanded, kp)
            if abs(error) > math.radians(self._speed.max_heading_error_deg):
                new_boost = min(new_boost, 0.0)
        # Heading first: keep the boost within the library's range with
        # room for the side difference, or both sides would clip.
        _, top = self._ranges[gait]
        new_boost = min(new_boost, max(0.0, top - commanded - 0.5 * abs(dv)))
        if self._heading.enabled:
            new_boost -= SlowDown(self._heading, error, commanded)
        if abs(dv - difference) > DIFFERENCE_CHANGE_MPS or \
                abs(new_boost - boost) > BOOST_CHANGE_MPS:
            adjustment = np.array([new_boost, dv])
        return adjustment, filters

    def _Update(self, context, state):
        t = context.get_time()
        command = self._command_port.Eval(context)
        filters = context.get_discrete_state(self._filters).get_value()
        holding, gait_change = GaitChange(
            context.get_discrete_state(self._gait_change).get_value(),
            command[0], t, self._gait_transition_s)
        blend_end = -math.inf
        if self._gait_blend_port.HasValue(context):
            gait_blend = self._gait_blend_port.Eval(context)
            holding, command = HoldForGaitBlend(holding, command, gait_blend,
                                                t)
            blend_end = float(gait_blend[1])
        kp = SpeedGain(self._speed, t, gait_change, blend_end,
                       self._gait_transition_s)
        held = float(filters[0]) if self._speed.gait_change_integral == \
            "hold" else 0.0
        if holding:
            filters = np.array(filters)
            filters[0] = held
        adjustment, filters = self.Adjustment(
            t, self._pose_port.Eval(context),
            self._velocity_port.Eval(context), command,
            context.get_discrete_state(self._adjustment).get_value(),
            filters, kp)
        if holding:
            filters[0] = held
        state.get_mutable_discrete_state(self._gait_change).SetFromVector(
            gait_change)
        state.get_mutable_discrete_state(self._adjustment).SetFromVector(
            adjustment)
        state.get_mutable_discrete_state(self._filters).SetFromVector(
            filters)
