"""The reflex modules' configurations (§III-C..E) and the central
controller's (Fig. 5): every gain, threshold and T_reflex is a scenario
field under ``reflexes``, and each module can be switched off.
"""

import dataclasses
import typing

from cpg_drake.validation import Join, RequireChoice, RequireNumber


@dataclasses.dataclass
class RpyBalanceConfig:
    """Eq. 6: r = -k_rpy J⁻¹ Rᵀ (R_desired - R_real) p_i / T_reflex.

    Active while the attitude error is above the deadband and below
    ``max_error_deg`` (the paper: "changes of RPY angles in small range");
    larger roll is the body balance module's. ``correct_yaw`` includes the
    heading in R_desired (desired yaw 0); it is off by default because a
    position reflex can only turn the stance feet once (it undoes the turn
    as the error shrinks), so it adds large foot offsets without holding
    the heading. Leveling retracts the legs on the high side, and a
    retracted leg lands short, loses its support and lets the body tip
    further (a positive feedback seen on the rock bars); ``retract_gain``
    scales the retracting (foot-up) part of the reflex relative to the
    extending part. ``stance_legs_only`` leaves the swing legs alone
    (measured worse: the offsets then jump at every lift-off and
    touchdown).
    """

    enabled: bool = True
    k_rpy: float = 3.0
    correct_yaw: bool = False
    retract_gain: float = 1.0
    stance_legs_only: bool = False
    reflex_time_s: float = 0.02
    max_foot_speed_mps: float = 10.0
    deadband_deg: float = 0.3
    max_error_deg: float = 25.0


@dataclasses.dataclass
class CollisionConfig:
    """Eq. 7: r = J⁻¹ F_contact / (k_vs T_reflex), per leg.

    Triggered when a foot in mid-swing meets a contact force above
    ``force_threshold_N`` (a sudden collision, e.g. with a rock bar), and
    held for ``hold_s``. Mid-swing excludes the first ``liftoff_margin`` and
    the last ``touchdown_margin`` of the swing (fractions of the swing):
    real feet leave and land a little off the planned phase. The force must
    also be mostly sideways, |F_horizontal| > ``min_horizontal_ratio`` F_z
    (in W): on level ground the friction cone keeps that ratio under μ
    (0.7), so scuffing the ground or landing early is not a collision,
    while the face or edge of a bar pushes the foot back. With ``constant_speed_mps`` set, the paper's
    variant for noisy force readings is used: r = J⁻¹ v F̂ with the constant
    speed v along the force direction F̂. ``direction``: "force" (the paper:
    along the reaction force) or "lift" (default, beyond the paper: the
    same speed, straight up in W), which clears a bar without pulling the
    foot back (the force off a bar's face points backward, and the foot
    then lands short under a body that pitches over it).
    """

    enabled: bool = True
    k_vs: float = 3000.0
    reflex_time_s: float = 0.05
    force_threshold_N: float = 40.0
    hold_s: float = 0.08
    min_horizontal_ratio: float = 0.8
    liftoff_margin: float = 0.2
    touchdown_margin: float = 0.25
    direction: str = "lift"
    constant_speed_mps: typing.Optional[float] = None
    max_foot_speed_mps: float = 3.0


@dataclasses.dataclass
class BodyBalanceConfig:
    """Eq. 8: r_i = k_body J_i⁻¹ Δy_i / T_reflex, a lateral step.

    Triggered by a large roll (or pitch), a sudden lateral acceleration or
    a lateral speed above ``lateral_speed_threshold_mps``; the feet step the
    way the body moves (k_body = ±1, against the roll). "Lateral" is the
    robot's sideways direction: the y axis of its heading frame (level,
    turned by the yaw).

    ``mode``:
      * "fixed": the paper's step, Δy = ``delta_y_m`` (half the robot
        width), held for ``hold_s``.
      * "capture" (default): Δy = ``capture_gain`` v_y sqrt(h/g), the
        capture-point offset of the lateral speed v_y (capped at
        ``delta_y_m``), updated every tick while active, and released once
        |v_y| < ``release_speed_mps`` and the roll is back under its
        threshold (after at least ``hold_s``). The fixed step, held after
        the lateral motion has been stopped, tips the body the other way.

    A leg takes its step only while it swings and keeps it through its next
    stance (``swing_legs_only``): moving a planted foot sideways pushes the
    ground at foot level, below the center of mass, which rolls the body the
    same way as the push does. The step is released linearly over
    ``release_s``.
    """

    enabled: bool = True
    mode: str = "capture"
    delta_y_m: float = 0.20
    capture_gain: float = 1.0
    com_height_m: float = 0.62
    reflex_time_s: float = 0.02
    roll_threshold_deg: float = 15.0
    pitch_threshold_deg: float = 30.0
    lateral_accel_threshold_mps2: float = 7.0
    lateral_speed_threshold_mps: float = 0.8
    accel_filter_s: float = 0.04
    hold_s: float = 0.5
    release_speed_mps: float = 0.2
    max_active_s: float = 3.0
    release_s: float = 0.4
    swing_legs_only: bool = True


@dataclasses.dataclass
class ReflexConfig:
    """The central controller of Figs. 4-5: observer rate and the three
    reflex modules (each can be switched off).

    ``max_joint_rate_rad_s`` caps every module's joint rates: near the
    straight-knee singularity the damped J⁻¹ still amplifies a foot speed
    about tenfold, and a CpgUnit turns a rate r into a jump of about
    r/λ ≈ r × 20 ms in the commanded angle.
    """

    rate_hz: float = 200.0
    jacobian_damping: float = 0.05
    max_joint_rate_rad_s: float = 200.0
    rpy: RpyBalanceConfig = dataclasses.field(
        default_factory=RpyBalanceConfig)
    collision: CollisionConfig = dataclasses.field(
        default_factory=CollisionConfig)
    body_balance: BodyBalanceConfig = dataclasses.field(
        default_factory=BodyBalanceConfig)

    def Validate(self, prefix: str = "reflexes") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        def Field(name):
            return Join(prefix, name)

        RequireNumber(self.rate_hz, Field("rate_hz"), ge=10, le=5000)
        RequireNumber(self.max_joint_rate_rad_s,
                      Field("max_joint_rate_rad_s"), gt=0)
        RequireNumber(self.jacobian_damping, Field("jacobian_damping"), ge=0)
        r = self.rpy
        for name in ("k_rpy", "reflex_time_s", "max_error_deg",
                     "max_foot_speed_mps"):
            RequireNumber(getattr(r, name), Field(f"rpy.{name}"), gt=0)
        RequireNumber(r.retract_gain, Field("rpy.retract_gain"), ge=0, le=1)
        RequireNumber(r.deadband_deg, Field("rpy.deadband_deg"), ge=0,
                      lt=r.max_error_deg)
        c = self.collision
        RequireChoice(c.direction, Field("collision.direction"),
                      ("force", "lift"))
        for name in ("k_vs", "reflex_time_s", "force_threshold_N", "hold_s",
                     "max_foot_speed_mps"):
            RequireNumber(getattr(c, name), Field(f"collision.{name}"), gt=0)
        RequireNumber(c.min_horizontal_ratio,
                      Field("collision.min_horizontal_ratio"), ge=0)
        RequireNumber(c.liftoff_margin, Field("collision.liftoff_margin"),
                      ge=0)
        RequireNumber(c.touchdown_margin, Field("collision.touchdown_margin"),
                      ge=0, lt=1 - c.liftoff_margin)
        if c.constant_speed_mps is not None:
            RequireNumber(c.constant_speed_mps,
                          Field("collision.constant_speed_mps"), gt=0)
        b = self.body_balance
        RequireChoice(b.mode, Field("body_balance.mode"),
                      ("capture", "fixed"))
        for name in ("delta_y_m", "capture_gain", "com_height_m",
                     "reflex_time_s", "roll_threshold_deg",
                     "pitch_threshold_deg", "lateral_accel_threshold_mps2",
                     "lateral_speed_threshold_mps", "accel_filter_s",
                     "hold_s", "release_speed_mps", "max_active_s"):
            RequireNumber(getattr(b, name), Field(f"body_balance.{name}"),
                          gt=0)
        RequireNumber(b.release_s, Field("body_balance.release_s"), ge=0)
