"""The reflex modules' configurations (§III-C..E) and the central
controller's (Fig. 5): every gain, threshold and T_reflex is a scenario
field under ``reflexes``, and each module can be switched off.
"""

import dataclasses
import typing

from cpg_drake.config_fields import Field, Join, RequireNumber, ValidateFields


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

    enabled: bool = Field(False, "switch the RPY balance module of Eq. 6 "
                          "on (off by default: the posture module "
                          "replaces it)")
    k_rpy: float = Field(3.0, "k_rpy of Eq. 6", unit="", gt=0)
    correct_yaw: bool = Field(False, "include the heading (yaw 0) in "
                              "R_desired")
    retract_gain: float = Field(1.0, "scale of the foot-up (retracting) "
                                "part of the reflex", unit="", ge=0, le=1)
    stance_legs_only: bool = Field(False, "leave the swinging legs alone")
    swing_gain: float = Field(1.0, "scale of the reflex on the swinging "
                              "legs (1: Eq. 6; 0: as stance_legs_only; "
                              "-1: the swinging feet are held level in W "
                              "instead, so that they land together)",
                              unit="", ge=-1, le=1)
    reflex_time_s: float = Field(0.02, "T_reflex of Eq. 6", gt=0)
    rate_gain_s: float = Field(0.0, "τ_d: each shoulder's error is "
                               "(R_desired - R_real) p_i - τ_d ω × p_i, "
                               "damping the body's turning (0: Eq. 6)",
                               ge=0)
    max_foot_speed_mps: float = Field(10.0, "cap on each foot's reflex "
                                      "speed", gt=0)
    deadband_deg: float = Field(0.3, "attitude error below which the "
                                "module is off", ge=0)
    max_error_deg: float = Field(25.0, "attitude error above which the "
                                 "module is off (the body balance "
                                 "module's range)", gt=0)

    def Validate(self, prefix: str = "reflexes.rpy") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)
        RequireNumber(self.deadband_deg, Join(prefix, "deadband_deg"), ge=0,
                      lt=self.max_error_deg)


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
    while the face or edge of a bar pushes the foot back. With
    ``constant_speed_mps`` set, the paper's variant for noisy force readings
    is used: r = J⁻¹ v F̂ with the constant speed v along the force
    direction F̂. ``direction``: "force" (the paper: along the reaction
    force) or "lift" (default, beyond the paper: the same speed, straight up
    in W), which clears a bar without pulling the foot back (the force off a
    bar's face points backward, and the foot then lands short under a body
    that pitches over it).
    """

    enabled: bool = Field(True, "switch the collision module on")
    k_vs: float = Field(3000.0, "virtual-spring stiffness k_vs of Eq. 7",
                        unit="N/m", gt=0)
    reflex_time_s: float = Field(0.05, "T_reflex of Eq. 7", gt=0)
    force_threshold_N: float = Field(40.0, "contact force on a swinging "
                                     "foot that counts as a collision",
                                     gt=0)
    hold_s: float = Field(0.08, "how long a collision reflex lasts", gt=0)
    min_horizontal_ratio: float = Field(
        0.8, "|F_horizontal| / F_z above which the force counts as "
        "sideways (a bar's face, not the ground)", unit="", ge=0)
    liftoff_margin: float = Field(0.2, "first fraction of the swing not "
                                  "checked", unit="", ge=0, lt=1)
    touchdown_margin: float = Field(0.25, "last fraction of the swing not "
                                    "checked", unit="", ge=0, lt=1)
    direction: str = Field("lift", "move the foot along the force (the "
                           "paper) or straight up", choices=("force", "lift"))
    constant_speed_mps: typing.Optional[float] = Field(
        None, "the paper's constant reflex speed instead of F/(k_vs "
        "T_reflex)", gt=0)
    max_foot_speed_mps: float = Field(3.0, "cap on each foot's reflex "
                                      "speed", gt=0)

    def Validate(self, prefix: str = "reflexes.collision") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)
        RequireNumber(self.touchdown_margin, Join(prefix, "touchdown_margin"),
                      ge=0, lt=1 - self.liftoff_margin)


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

    enabled: bool = Field(False, "switch the body balance module of Eq. 8 "
                          "on (off by default: foot placement replaces it)")
    mode: str = Field("capture", "the paper's fixed half-width step or the "
                      "capture-point step", choices=("capture", "fixed"))
    delta_y_m: float = Field(0.20, "Δy of Eq. 8 (fixed mode), the cap of "
                             "the capture step", gt=0)
    capture_gain: float = Field(1.0, "scale of the capture-point step",
                                unit="", gt=0)
    com_height_m: float = Field(0.62, "h of the capture point v √(h/g)",
                                gt=0)
    reflex_time_s: float = Field(0.02, "T_reflex of Eq. 8", gt=0)
    roll_threshold_deg: float = Field(15.0, "roll that triggers the module",
                                      gt=0)
    pitch_threshold_deg: float = Field(30.0, "pitch that triggers the "
                                       "module", gt=0)
    lateral_accel_threshold_mps2: float = Field(
        7.0, "lateral body acceleration that triggers the module", gt=0)
    lateral_speed_threshold_mps: float = Field(
        0.8, "lateral body speed that triggers the module", gt=0)
    accel_filter_s: float = Field(0.04, "time constant of the acceleration "
                                  "filter", gt=0)
    hold_s: float = Field(0.5, "shortest activation", gt=0)
    release_speed_mps: float = Field(0.2, "lateral speed under which the "
                                     "capture step is released", gt=0)
    max_active_s: float = Field(3.0, "longest activation", gt=0)
    release_s: float = Field(0.4, "time over which a step is released",
                             ge=0)
    swing_legs_only: bool = Field(True, "only swinging legs take the step")

    def Validate(self, prefix: str = "reflexes.body_balance") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class PostureConfig:
    """Force-aware posture (beyond the paper; replaces the RPY module of
    Eq. 6 by default): body attitude and height corrected through the
    *stance* legs only, toward the attitude of the ground plane through the
    feet's contact points (scaled by ``ground_following``; 0 is level with
    gravity, as Eq. 6), with rate damping, a rate limit and an offset limit.
    A stance foot bearing less than ``min_load_N`` is not retracted
    further; a swinging leg's offset decays over ``swing_release_s``.

    The body's target is the gait's designed motion (``follow_design``):
    the dynamic gaits plan the body's height, pitch and roll over the gait
    phase (a pronk rises and falls, a bound rocks; the k-library's
    ``body_motion``), and the module corrects the error from that plan, not
    from a still body (which would cancel the push-off). ``horizontal``
    also moves the stance feet along the body's x and y by the rotation
    (the hip torque of a legged robot's attitude servo): with only one
    pair of feet down, lengthening the legs alone cannot pitch the body.
    """

    enabled: bool = Field(True, "switch the posture module on")
    ground_following: float = Field(1.0, "share of the ground plane's "
                                    "attitude the body takes (0: level)",
                                    unit="", ge=0, le=1)
    max_ground_deg: float = Field(20.0, "largest ground attitude followed",
                                  gt=0)
    attitude_gain: float = Field(1.0, "foot displacement per rad of "
                                 "attitude error, as a rotation about the "
                                 "body center", unit="", ge=0)
    rate_gain_s: float = Field(0.08, "damping: rotation per rad/s of body "
                               "angular velocity", ge=0)
    height_gain: float = Field(0.5, "foot displacement per m of body "
                               "height error", unit="", ge=0)
    height_rate_gain_s: float = Field(0.03, "damping of the height", ge=0)
    hip_height_m: typing.Optional[float] = Field(
        None, "body height the legs hold above the ground plane (null: the "
        "gait's designed hip height, from its k-library)", gt=0)
    follow_design: bool = Field(True, "hold the body to the gait's designed "
                                "motion (height, pitch, roll over the gait "
                                "phase) rather than still")
    horizontal: bool = Field(False, "also move the stance feet along the "
                             "body's x and y by the rotation (hip torque)")
    min_load_N: float = Field(150.0, "a stance foot under this load is not "
                              "retracted further", ge=0)
    search_rate_mps: float = Field(0.0, "a stance foot under min_load_N "
                                   "extends at this speed to find the "
                                   "ground (0: it only holds)", ge=0)
    max_offset_m: float = Field(0.08, "largest foot offset along each "
                                "axis", gt=0)
    max_rate_mps: float = Field(0.6, "fastest change of a foot's offset",
                                gt=0)
    swing_release_s: float = Field(0.06, "time constant of a swinging "
                                   "leg's offset decay", gt=0)

    def Validate(self, prefix: str = "reflexes.posture") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class FootPlacementConfig:
    """Foot placement (beyond the paper; generalises Eq. 8): every swinging
    leg lands offset by the capture point of the body's velocity error,
    gain × (v - v_stride) √(h/g) forward and gain × v_y √(h/g) sideways
    (in the heading frame), capped at ``max_step_m``; the offset is held
    through the stance that follows. Velocity errors under the deadbands
    are ignored (the stride already places the feet for the commanded
    speed).
    """

    enabled: bool = Field(True, "switch the foot placement module on")
    gain: float = Field(1.0, "scale of the capture-point offset", unit="",
                        ge=0)
    # 0.5 reacts to the body's speed swing within a stride while the speed
    # ramps up: the start of a 1 m/s trot yawed 8 deg and drifted 0.22 m
    # sideways; 0.25 did neither (dev sets: pushes 47/48, was 48/48).
    forward_gain: float = Field(0.25, "scale of the fore-aft offset",
                                unit="", ge=0)
    com_height_m: float = Field(0.62, "h of √(h/g)", gt=0)
    lateral_deadband_mps: float = Field(0.1, "lateral speed ignored", ge=0)
    forward_deadband_mps: float = Field(0.2, "forward speed error ignored",
                                        ge=0)
    # 0.5 m and 5 m/s with the ground-frame targets and the push cadence:
    # 13/16 3000 N pushes of the tuning split (0.25 m, 2.5 m/s: 0/8).
    max_step_m: float = Field(0.5, "largest placement offset", gt=0)
    max_rate_mps: float = Field(5.0, "fastest change of a swinging foot's "
                                "offset", gt=0)
    freeze_fraction: float = Field(0.85, "share of the swing after which "
                                   "the target is no longer changed",
                                   unit="", gt=0, le=1)
    release_s: float = Field(0.3, "time constant of the decay of a stance "
                             "foot's offset once the error is gone", gt=0)
    attitude_compensation: float = Field(
        1.0, "share of the body's roll and pitch from the ground plane that "
        "a swinging foot is corrected for, so that it lands where a body "
        "level with the ground would put it (0: targets in B)", unit="",
        ge=0, le=1)
    attitude_deadband_deg: float = Field(
        3.0, "roll and pitch from the ground plane left uncorrected",
        unit="deg", ge=0)
    hip_height_m: float = Field(0.64, "the hips' height over the feet of "
                                "the level body the correction aims at",
                                gt=0)
    line_gain: float = Field(
        0.0, "sideways step per m the body is off its walking line y = y0 "
        "(toward the side it is on, so it is pushed back; 0: off)",
        unit="", ge=0)
    max_line_step_m: float = Field(0.05, "largest line-holding step",
                                   ge=0)
    line_fade_speed_mps: float = Field(
        0.6, "stride speed from which the heading loop holds the line "
        "alone: the line gain fades linearly from full at 0 to none here",
        gt=0)
    stance_yield_m: float = Field(
        0.0, "sideways capture offset beyond which the planted feet "
        "yield sideways (their offset follows the foot), so that a pushed "
        "body is not rolled over them (0: never)", ge=0)
    hip_velocity: bool = Field(
        False, "place each foot at the capture point of its own hip's "
        "sideways velocity, v_y + ω_z x_hip, rather than the body's: a "
        "yawing body's front and hind feet step apart and take the yaw "
        "out (a bound's pairs catch a push one after the other)")

    def Validate(self, prefix: str = "reflexes.foot_placement") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class StumbleConfig:
    """Stumble correction (beyond the paper; the stumbling corrective
    reaction of cats): a swinging foot blocked by an obstacle (a contact
    force mostly against its forward motion) is pulled back by
    ``pull_back_m`` and lifted by ``lift_m`` for the rest of its swing, at
    any point of the swing, then lands; the offsets are released in the
    stance after.
    """

    enabled: bool = Field(True, "switch the stumble correction on")
    force_threshold_N: float = Field(40.0, "contact force on a swinging "
                                     "foot that counts as an obstacle",
                                     gt=0)
    min_horizontal_ratio: float = Field(0.8, "|F_horizontal| / F_z above "
                                        "which the force counts as "
                                        "blocking", unit="", ge=0)
    lift_m: float = Field(0.07, "extra lift of a blocked foot", ge=0)
    pull_back_m: float = Field(0.03, "pull-back of a blocked foot", ge=0)
    max_rate_mps: float = Field(3.0, "fastest change of the offset", gt=0)
    max_accel_mps2: typing.Optional[float] = Field(
        None, "fastest change of the offset's rate (null: none, the rate "
        "steps at a trigger); a rate step is a step of the joint commands' "
        "velocity through J⁻¹", gt=0)
    release_s: float = Field(0.05, "time constant of the release in "
                             "stance", gt=0)
    ignore_first_fraction: float = Field(0.05, "first share of the swing "
                                         "not checked (lift-off)", unit="",
                                         ge=0, lt=1)
    require_clearance: bool = Field(
        False, "count a force as an obstacle only once the foot has been "
        "free (under force_threshold_N) in this swing: a foot still "
        "pushing off from its stance is not blocked")

    def Validate(self, prefix: str = "reflexes.stumble") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class ComplianceConfig:
    """Compliance where the foot meets the world (beyond the paper): an
    admittance on each foot's commanded position. Under its force limits a
    foot follows its pattern through the stiff joint servos; the part of
    the measured contact force f above them moves the commanded foot along
    that force, ḋ = (f - f_limit) / ``damping_Ns_per_m`` (a damper in series
    with the servo), so a foot that lands hard or is blocked yields instead
    of meeting kilonewtons. Under the limits the offset returns to zero
    with time constant ``release_s``. The limits are in the body frame B:
    vertical (along B's z, push-up only) and horizontal (in B's x-y).
    """

    enabled: bool = Field(False, "switch the foot compliance on")
    vertical_limit_N: float = Field(1800.0, "vertical foot force borne "
                                    "without yielding", gt=0)
    horizontal_limit_N: float = Field(1000.0, "horizontal foot force borne "
                                      "without yielding", gt=0)
    damping_Ns_per_m: float = Field(3000.0, "force excess per unit "
                                    "yielding speed", unit="N·s/m", gt=0)
    max_offset_m: float = Field(0.08, "largest yield of a foot", gt=0)
    max_rate_mps: float = Field(1.5, "fastest yield", gt=0)
    release_s: float = Field(0.1, "time constant of the return under the "
                             "limits", gt=0)
    swing_only: bool = Field(False, "yield only in the swing phase and "
                             "the touchdown after it")
    touchdown_fraction: float = Field(0.25, "share of the stance that "
                                      "counts as touchdown", unit="", ge=0,
                                      le=1)
    stiff_above_side_speed_mps: float = Field(
        0.0, "sideways body speed from which every foot stays stiff, so a "
        "pushed body's catching legs bear the catch (0: never)", ge=0)

    def Validate(self, prefix: str = "reflexes.compliance") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class YawStrokeConfig:
    """Turning by foot placement (beyond the paper): the stance feet rotate
    about the body center at the turn rate the supervisor asks for (the
    heading loop's side speed difference Δv over the foot spacing w, times
    ``gain``), landing pre-rotated by half a stance's turn, so the body
    turns on its planted feet instead of skidding them (differential
    strides alone turn it at about a fifth of the kinematic rate).
    """

    enabled: bool = Field(True, "switch the yaw strokes on")
    gain: float = Field(0.5, "share of the asked turn rate made by yaw "
                        "strokes", unit="", ge=0)
    foot_spacing_m: float = Field(0.44, "w, to turn Δv into a turn rate "
                                  "Δv / w", gt=0)
    max_turn_rate_deg_s: float = Field(60.0, "largest turn rate", gt=0)
    max_rate_mps: float = Field(1.5, "fastest change of a swinging foot's "
                                "offset", gt=0)

    def Validate(self, prefix: str = "reflexes.yaw_stroke") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class ContactPhaseConfig:
    """Contact-driven CPG phase (beyond the paper; as the sensory feedback
    of Tekken's CPG, of Righetti and Ijspeert's, and Owaki's "tegotae"):
    touchdown and lift-off events modulate each leg's oscillator phase
    through the CpgUnits' ``phase_feedback`` input. A foot that lands early
    (loaded after ``early_fraction`` of its swing) ends the swing faster; a
    foot that has not landed when its stance begins holds the phase (for at
    most ``max_hold_s``) until it does; and a coupling pulls the legs'
    relative phases back to the gait's. With ``common_clock`` the rules
    move the gait's clock (every leg by the legs' mean) instead of each
    leg's: the flight gaits' touchdowns are set by the flight, and one pair
    that waits or hurries alone breaks the body's rocking.
    """

    enabled: bool = Field(True, "switch the contact-driven phase on")
    early_fraction: float = Field(0.6, "share of the swing after which a "
                                  "loaded foot ends its swing early",
                                  unit="", gt=0, lt=1)
    advance_factor: float = Field(2.0, "extra phase rate, in units of ω, "
                                  "while a swing ends early", unit="",
                                  ge=0)
    late_window: float = Field(0.3, "share of the stance within which a "
                               "foot that has not landed holds the phase",
                               unit="", ge=0, lt=1)
    hold_factor: float = Field(0.8, "phase rate taken away, in units of "
                               "ω, while a late foot holds", unit="", ge=0,
                               le=1)
    max_hold_s: float = Field(0.15, "longest hold of one leg per stance",
                              ge=0)
    coupling_per_s: float = Field(4.0, "rate at which the legs' relative "
                                  "phases return to the gait's", ge=0)
    common_clock: typing.Optional[bool] = Field(
        None, "apply the touchdown rules to the gait's common phase (every "
        "leg alike) instead of each leg's (null: the gait's design, common "
        "for the flight gaits)")
    push_cadence_factor: float = Field(
        1.0, "extra phase rate of every leg, in units of ω, while the body "
        "moves sideways at push_speed_full_mps or more (a pushed body steps "
        "sooner; 0: off)", unit="", ge=0)
    push_cadence_legs: str = Field(
        "all", "the legs whose phase runs faster: all (added to every "
        "leg's rate: the whole gait) or swing (swinging legs at least at "
        "this rate: their feet land sooner and no stance stroke speeds up)",
        choices=("all", "swing"))
    push_speed_start_mps: float = Field(
        0.6, "sideways speed at which the push cadence starts", ge=0)
    push_speed_full_mps: float = Field(
        1.5, "sideways speed of the full push cadence", gt=0)

    def Validate(self, prefix: str = "reflexes.contact_phase") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class ReflexConfig:
    """The central controller of Figs. 4-5: observer rate and the three
    reflex modules (each can be switched off).

    ``max_joint_rate_rad_s`` caps every module's joint rates: near the
    straight-knee singularity the damped J⁻¹ still amplifies a foot speed
    about tenfold, and a CpgUnit turns a rate r into a jump of about
    r/λ ≈ r × 20 ms in the commanded angle.
    """

    rate_hz: float = Field(200.0, "rate of the state analysis and the "
                           "reflexes", ge=10, le=5000)
    jacobian_damping: float = Field(0.05, "damping of the leg Jacobians' "
                                    "inverse", unit="m", ge=0)
    max_joint_rate_rad_s: float = Field(200.0, "cap on every module's joint "
                                        "rates", gt=0)
    load_threshold_N: float = Field(50.0, "vertical foot force above which "
                                    "a foot counts as loaded (in contact)",
                                    gt=0)
    rpy: RpyBalanceConfig = Field(factory=RpyBalanceConfig,
                                  doc="RPY balance (Eq. 6)")
    collision: CollisionConfig = Field(factory=CollisionConfig,
                                       doc="collision (Eq. 7)")
    body_balance: BodyBalanceConfig = Field(factory=BodyBalanceConfig,
                                            doc="body balance (Eq. 8)")
    posture: PostureConfig = Field(factory=PostureConfig,
                                   doc="force-aware posture (beyond the "
                                       "paper)")
    foot_placement: FootPlacementConfig = Field(
        factory=FootPlacementConfig, doc="capture-point foot placement "
                                         "(beyond the paper)")
    stumble: StumbleConfig = Field(factory=StumbleConfig,
                                   doc="stumble correction (beyond the "
                                       "paper)")
    yaw_stroke: YawStrokeConfig = Field(factory=YawStrokeConfig,
                                        doc="turning by stance-foot yaw "
                                            "strokes (beyond the paper)")
    contact_phase: ContactPhaseConfig = Field(
        factory=ContactPhaseConfig, doc="contact-driven CPG phase (beyond "
                                        "the paper)")
    compliance: ComplianceConfig = Field(
        factory=ComplianceConfig, doc="foot compliance: admittance on the "
                                      "commanded foot (beyond the paper)")

    def Validate(self, prefix: str = "reflexes") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)
