"""Leg motions (§III-A): the desired foot trajectory of each leg in its hip
frame, its joint patterns by inverse kinematics, and their Fourier
coefficients, which is what a CpgUnit runs.

One period of a leg's motion, with phase u = t/T in [0, 1) and touchdown at
u = 0:

* stance, u in [0, β): the foot moves backward along the ground at the
  commanded speed v, from x_c + L/2 to x_c - L/2, L = v β T (the stroke);
* swing, u in [β, 1): a quintic in x that leaves and lands with the ground's
  velocity -v (no scuffing at lift-off, no slip at touchdown) and a
  sin^p(π s) bump of the step height in z (p = ``lift_power``; p < 2 keeps
  the foot higher for longer, which clears obstacles near touchdown).

The k vector of the paper is (speed, step height) here; the period T and the
duty factor β belong to the gait.

The dynamic gaits (bound, jump, pronk) need ground-reaction impulses, not
feet that only follow a path at a fixed body height: with all four feet, or
a pair, off the ground for much of the period, a body held at one height
falls onto feet that are still swinging. With ``body_dynamics`` the design
also plans the body's vertical motion: each leg pushes with a half-sine
force over its stance (``LegLoadShape``, a quarter of the weight on
average), the body's height follows m z̈ = Σ f_i - m g (ballistic, a flight,
while no foot pushes: ``BodyHeightOffset``), and every foot path is written
relative to that moving body. A stance leg is therefore compressed in
mid-stance and extends late in stance at the body's take-off speed (the
push-off); a swinging foot keeps its lift above the ground while the body
rises and falls. With ``load_compensation`` the joint patterns also carry
the deflection the designed load causes, of the joint servos (q_d = q -
K_p⁻¹ Jᵀ f) and of the sliders ((f - preload)/k), so the foot is where the
design says under the designed load.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cpg_drake.cpg.fourier import DEFAULT_NUM_HARMONICS, FourierSeries
from cpg_drake.cpg.gaits import LEGS, NUM_LEGS
from cpg_drake.robot.kinematics import (DEFAULT_LEG_GEOMETRY, InverseKinematics,
                                        Jacobian, LegGeometry)

NUM_JOINT_TYPES = 4  # hip_roll, hip_pitch, knee, ankle


@dataclasses.dataclass(frozen=True)
class LegMotionDesign:
    """The fixed part of the leg-motion design (everything but k).

    Attributes:
        hip_height_m: Height of the hip axes above the ground in stance.
        foot_x_offsets_m: Center x_c of the stroke relative to each hip
            (LF, RF, LH, RH); shifts where the feet work under the body.
        foot_y_offset_m: Foot distance outward from the hip (left legs +y,
            right legs -y); widens the support (5 cm keeps the open-loop
            trot from drifting into a roll oscillation).
        slider_preload_m: Slider compression assumed in stance for the IK
            (≈ the static compression under a quarter to half the weight).
        lift_power: p of the sin^p(π s) swing lift.
        body_dynamics: Plan the body's vertical motion from the stance
            legs' designed push (thrust, and flight when no foot pushes);
            False holds the body at ``hip_height_m`` (the walking gaits).
        attitude_dynamics: With ``body_dynamics``, also plan the pitch and
            roll the legs' loads give the body about its center of mass (a
            bound rocks nose-down on its hind legs and back on its front
            legs): the feet follow the rocking body.
        leg_momentum: With ``body_dynamics``, also the legs' own momentum:
            the swinging legs' masses move the body back, down and
            nose-down (``BodyMotionSeries``).
        load_compensation: Add the joint servos' and the sliders'
            deflection under the designed load to the patterns (with
            ``body_dynamics``; the slider then follows the load instead of
            ``slider_preload_m``).
        robot_mass_kg: The mass the designed loads carry.
        pitch_inertia_kg_m2, roll_inertia_kg_m2: The robot's inertia about
            its center of mass (standing, from the URDF).
        com_below_hips_m: How far the center of mass is below the hips'
            plane (standing, from the URDF).
        joint_stiffness: Servo kp of hip roll, hip pitch, knee, ankle
            (N·m/rad), for the load compensation.
        slider_stiffness_N_per_m, slider_preload_N: The slider spring, for
            the load compensation.
    """

    hip_height_m: float = 0.64
    foot_x_offsets_m: tuple = (0.0, 0.0, 0.0, 0.0)
    foot_y_offset_m: float = 0.05
    slider_preload_m: float = 0.01
    lift_power: float = 2.0
    body_dynamics: bool = False
    load_compensation: bool = False
    attitude_dynamics: bool = False
    leg_momentum: bool = False
    robot_mass_kg: float = 150.0
    com_below_hips_m: float = 0.06
    pitch_inertia_kg_m2: float = 12.5
    roll_inertia_kg_m2: float = 5.3
    joint_stiffness: tuple = (3000.0, 3000.0, 3000.0, 1000.0)
    slider_stiffness_N_per_m: float = 40000.0
    slider_preload_N: float = 100.0

    def __post_init__(self):
        if not (np.isfinite(self.hip_height_m) and self.hip_height_m > 0):
            raise ValueError(f"hip_height_m must be positive, got "
                             f"{self.hip_height_m!r}")
        if len(self.foot_x_offsets_m) != NUM_LEGS:
            raise ValueError("foot_x_offsets_m needs one value per leg")
        if not (np.isfinite(self.lift_power) and self.lift_power >= 1.0):
            raise ValueError(f"lift_power must be >= 1, got "
                             f"{self.lift_power!r}")
        if len(self.joint_stiffness) != NUM_JOINT_TYPES or not all(
                np.isfinite(k) and k > 0 for k in self.joint_stiffness):
            raise ValueError("joint_stiffness needs one positive kp per "
                             "joint type")


def FootTrajectory(u, speed: float, step_height: float, period: float,
                   duty_factor: float, x_center: float = 0.0,
                   lift_power: float = 2.0):
    """Foot position (x, z_lift) relative to the stance line, phase u.

    Returns:
        x (forward, relative to the hip + x_center) and lift (>= 0 above the
        ground), each shaped like u.
    """
    if not 0.0 < duty_factor < 1.0:
        raise ValueError(f"duty_factor must be in (0, 1), got {duty_factor}")
    u = np.mod(np.asarray(u, dtype=float), 1.0)
    L = speed * duty_factor * period
    x = np.empty_like(u)
    lift = np.zeros_like(u)
    stance = u < duty_factor
    x[stance] = x_center + L / 2 - L * u[stance] / duty_factor
    s = (u[~stance] - duty_factor) / (1.0 - duty_factor)
    # Quintic Hermite from -L/2 to +L/2 with end velocities equal to the
    # stance velocity (in s units) and zero end accelerations.
    v_s = -L * (1.0 - duty_factor) / duty_factor
    p0, p1 = -L / 2, L / 2
    h00 = 1 - 10 * s**3 + 15 * s**4 - 6 * s**5
    h10 = s - 6 * s**3 + 8 * s**4 - 3 * s**5
    h01 = 10 * s**3 - 15 * s**4 + 6 * s**5
    h11 = -4 * s**3 + 7 * s**4 - 3 * s**5
    x[~stance] = x_center + h00 * p0 + h10 * v_s + h01 * p1 + h11 * v_s
    lift[~stance] = step_height * np.sin(np.pi * s) ** lift_power
    return x, lift


GRAVITY = 9.81
# Harmonics of the body-height series (its terms fall off as 1/k^4).
BODY_HARMONICS = 64


def LegLoadShape(u, duty_factor: float):
    """A leg's designed vertical load over its own phase u, in units of its
    share m g / 4: a half-sine π/(2β) sin(π u/β) over the stance u < β, 0
    in swing, so that it averages 1 over the period."""
    u = np.mod(np.asarray(u, dtype=float), 1.0)
    stance = u < duty_factor
    return np.where(stance, 0.5 * np.pi / duty_factor *
                    np.sin(np.pi * np.minimum(u / duty_factor, 1.0)), 0.0)


def SeriesValues(Z, tau, period: float | None = None):
    """A one-sided Fourier series Re Σ_k Z_k e^{2πikτ} at the phases τ
    (the last axis of Z holds k); with ``period``, also its time
    derivative. Returns values (Z.shape[:-1] + τ.shape), or (values,
    rates)."""
    Z = np.asarray(Z)
    tau = np.asarray(tau, dtype=float)
    k = np.arange(Z.shape[-1])
    basis = np.exp(2j * np.pi * np.multiply.outer(tau.reshape(-1), k))
    shape = Z.shape[:-1] + tau.shape
    values = np.real(np.einsum("...k,tk->...t", Z, basis)).reshape(shape)
    if period is None:
        return values
    rates = np.real(np.einsum("...k,tk->...t", Z * (2j * np.pi * k / period),
                              basis)).reshape(shape)
    return values, rates


def _PeriodicDoubleIntegral(accel, period: float):
    """One-sided Fourier coefficients (k = 0..BODY_HARMONICS) of the
    zero-mean periodic x with ẍ = accel (samples over one period, last
    axis); the mean of accel (a drift no periodic motion has) is
    dropped."""
    n = accel.shape[-1]
    A = np.fft.rfft(accel, axis=-1) / n
    k = np.arange(A.shape[-1])
    Z = np.zeros_like(A)
    Z[..., 1:] = -A[..., 1:] / (2 * np.pi * k[1:] / period) ** 2
    return 2.0 * Z[..., :BODY_HARMONICS + 1]      # one-sided


def _PeriodicSecondDerivative(x, period: float):
    """ẍ of periodic samples x (last axis), spectrally."""
    n = x.shape[-1]
    X = np.fft.rfft(x, axis=-1)
    k = np.arange(X.shape[-1])
    return np.fft.irfft(-(2 * np.pi * k / period) ** 2 * X, n=n, axis=-1)


# The links of a leg below the hip-roll link (which does not move relative
# to the body but for the roll): (mass kg, segment, distance from the
# segment's upper joint), the URDF's masses and centers of mass.
_LEG_LINKS = ((4.0, "thigh", 0.16), (2.5, "shank", 0.16),
              (1.0, "foot", 0.04), (0.5, "tip", 0.0))
LEG_MOVING_MASS_KG = sum(m for m, _, _ in _LEG_LINKS)


def LegCenterOfMass(leg, q4, slider=0.0,
                    geometry: LegGeometry | None = None) -> np.ndarray:
    """Center of mass of a leg's moving links (thigh, shank, shock, foot;
    ``LEG_MOVING_MASS_KG``) in its hip frame, for joint angles q4 (M, 4)."""
    g = geometry or DEFAULT_LEG_GEOMETRY
    q = np.atleast_2d(np.asarray(q4, dtype=float))
    th1 = q[:, 1]
    th12 = th1 + q[:, 2]
    th123 = th12 + q[:, 3]
    knee = -g.thigh_length * np.stack([np.sin(th1), np.cos(th1)])
    ankle = knee - g.shank_length * np.stack([np.sin(th12), np.cos(th12)])
    foot_dir = np.stack([np.sin(th123), np.cos(th123)])
    tip = ankle - (g.foot_length - np.asarray(slider)) * foot_dir
    points = {"thigh": lambda d: -d * np.stack([np.sin(th1), np.cos(th1)]),
              "shank": lambda d: knee - d * np.stack([np.sin(th12),
                                                      np.cos(th12)]),
              "foot": lambda d: ankle - d * foot_dir,
              "tip": lambda d: tip}
    plane = sum(m * points[segment](d) for m, segment, d in _LEG_LINKS)
    plane = plane / LEG_MOVING_MASS_KG
    x_l, z_l = plane
    phi = q[:, 0]
    return np.stack([x_l, -np.sin(phi) * z_l, np.cos(phi) * z_l], axis=-1)


def BodyMotionSeries(speed: float, period: float, duty_factor: float,
                     phase_offsets, design: LegMotionDesign,
                     geometry: LegGeometry | None = None,
                     step_height: float = 0.08,
                     iterations: int = 3,
                     body_plan: np.ndarray | None = None) -> np.ndarray:
    """The body's designed motion about its mean pose, as one-sided Fourier
    series over the gait phase τ = t/T (``SeriesValues``), shape (4, K+1):
    height z_b (m), pitch (rad, + nose down), roll (rad, + left side up)
    and the fore-aft offset x_b (m) from the steady v t.

    Each foot pushes with its designed load f_i (``DesignedLoads``) at its
    lever arm about the center of mass (its hip plus its stroke along the
    ground), and the robot's momentum follows: with the legs' moving
    masses m_l at r_l (``LegCenterOfMass`` along their designed paths),

        m z̈_b = Σ f_i - m g - Σ m_l z̈_l,        m ẍ_b = -Σ m_l ẍ_l,
        I_y θ̈ = -Σ x_i f_i - Σ m_l (r_l × r̈_l)_y,
        I_x φ̈ = Σ y_i f_i - Σ m_l (r_l × r̈_l)_x:

    the body sinks while the legs push it and rises as they extend, flies
    (z̈ = -g) while no foot is loaded, pitches nose-down while the legs
    swing forward under it, and slows while they do. The legs' paths depend
    on the body's motion, so the two are iterated (``iterations``). Rows
    are zero where the design holds the body (``body_dynamics``, and
    ``attitude_dynamics`` for pitch and roll, off).

    ``body_plan`` (2, K+1), a height and pitch the robot was measured to
    follow (``cpg_drake.robot.body_plan``), replaces the first two rows:
    the feet are then planned under the body the robot has, not the one
    the loads' rigid-body model predicts.
    """
    geometry = geometry or DEFAULT_LEG_GEOMETRY
    Z = np.zeros((4, BODY_HARMONICS + 1), dtype=complex)
    if not design.body_dynamics:
        return Z
    if body_plan is not None:
        body_plan = np.asarray(body_plan)
        if body_plan.shape != (2, BODY_HARMONICS + 1):
            raise ValueError(f"body_plan must have shape (2, "
                             f"{BODY_HARMONICS + 1}), got {body_plan.shape}")
    n = 4 * BODY_HARMONICS
    tau = np.arange(n) / n
    force = np.zeros(n)
    pitch_moment = np.zeros(n)
    roll_moment = np.zeros(n)
    for leg, phi in enumerate(phase_offsets):
        u = tau + phi             # leg i is at its own phase τ + φ_i
        f = DesignedLoads(u, duty_factor, design)
        x, _ = FootTrajectory(u, speed, 0.0, period, duty_factor,
                              design.foot_x_offsets_m[leg],
                              design.lift_power)
        p_BH = geometry.p_BH(leg)
        side = 1.0 if LEGS[leg][0] == "L" else -1.0
        force += f
        pitch_moment -= (p_BH[0] + x) * f
        roll_moment += (p_BH[1] + side * design.foot_y_offset_m) * f
    m = design.robot_mass_kg
    grf = np.stack([force / m - GRAVITY,
                    pitch_moment / design.pitch_inertia_kg_m2,
                    roll_moment / design.roll_inertia_kg_m2,
                    np.zeros(n)])
    for iteration in range(iterations + 1):
        accel = grf
        if iteration > 0:
            legs = np.zeros((3, n))
            moments = np.zeros((2, n))
            for leg, phi in enumerate(phase_offsets):
                u = tau + phi
                p = FootPositions(leg, u, speed, step_height, period,
                                  duty_factor, design, geometry,
                                  phase_offsets, body_motion=Z)
                load = DesignedLoads(u, duty_factor, design)
                slider = _DesignedSlider(load, design, geometry)
                q = InverseKinematics(LEGS[leg], p, slider, geometry)
                # Relative to the center of mass, which is below the hips.
                r = (geometry.p_BH(leg) + LegCenterOfMass(
                    LEGS[leg], q, slider, geometry)).T
                r[2] -= design.com_below_hips_m
                a = _PeriodicSecondDerivative(r, period)
                legs += LEG_MOVING_MASS_KG * a
                moments[0] += LEG_MOVING_MASS_KG * (r[2] * a[0] -
                                                    r[0] * a[2])
                moments[1] += LEG_MOVING_MASS_KG * (r[1] * a[2] -
                                                    r[2] * a[1])
            accel = grf - np.stack([legs[2] / m,
                                    moments[0] / design.pitch_inertia_kg_m2,
                                    moments[1] / design.roll_inertia_kg_m2,
                                    legs[0] / m])
        Z = _PeriodicDoubleIntegral(accel, period)
        if not design.attitude_dynamics:
            Z[1:3] = 0.0
        if body_plan is not None:
            # Inside the iteration, so the legs' paths of the next one
            # (leg_momentum) are planned under the plan too.
            Z[:2] = body_plan
        if not design.leg_momentum:
            break
    return Z


def _DesignedSlider(load, design: LegMotionDesign, geometry: LegGeometry):
    """The slider compression the design assumes under ``load`` (N)."""
    if design.body_dynamics and design.load_compensation:
        return np.clip((load - design.slider_preload_N) /
                       design.slider_stiffness_N_per_m, 0.0,
                       geometry.slider_travel)
    return np.full_like(np.asarray(load, dtype=float),
                        design.slider_preload_m)


def BodyHeightOffset(tau, period: float, duty_factor: float,
                     phase_offsets, speed: float = 0.0,
                     design: LegMotionDesign | None = None) -> np.ndarray:
    """The designed body height z_b (m) about its mean at the gait phases
    τ (``BodyMotionSeries``; default: a design with ``body_dynamics``)."""
    design = design or LegMotionDesign(body_dynamics=True)
    Z = BodyMotionSeries(speed, period, duty_factor, tuple(phase_offsets),
                         design)
    return SeriesValues(Z[0], tau)


def _RotationPitchRoll(pitch, roll):
    """R_WB = Ry(pitch) Rx(roll) (Drake's roll-pitch-yaw with yaw 0), for
    arrays of angles: shape (..., 3, 3)."""
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    zero = np.zeros_like(cp)
    return np.stack([
        np.stack([cp, sp * sr, sp * cr], axis=-1),
        np.stack([zero, cr, -sr], axis=-1),
        np.stack([-sp, cp * sr, cp * cr], axis=-1)], axis=-2)


def FootPositions(leg: int, u, speed: float, step_height: float,
                  period: float, duty_factor: float,
                  design: LegMotionDesign, geometry: LegGeometry,
                  phase_offsets=None, body_motion=None):
    """p_HF of ``leg`` along its trajectory, shape (len(u), 3).

    With ``design.body_dynamics`` the foot path is the designed one in the
    world (on the ground in stance, the lift above it in swing) seen from
    the body in its designed motion (``BodyMotionSeries`` at the gait's
    ``phase_offsets``, or ``body_motion``, that series, if given): leg i at
    its own phase u is at gait phase u - φ_i.
    """
    x, lift = FootTrajectory(u, speed, step_height, period, duty_factor,
                             design.foot_x_offsets_m[leg], design.lift_power)
    side = 1.0 if LEGS[leg][0] == "L" else -1.0
    y = np.full_like(x, side * design.foot_y_offset_m)
    z = -design.hip_height_m + geometry.foot_radius + lift
    if not design.body_dynamics:
        return np.stack([x, y, z], axis=-1)
    if phase_offsets is None:
        raise ValueError("a design with body_dynamics needs the gait's "
                         "phase_offsets")
    if body_motion is None:
        body_motion = BodyMotionSeries(speed, period, duty_factor,
                                       phase_offsets, design, geometry,
                                       step_height)
    z_b, pitch, roll, x_b = SeriesValues(body_motion,
                                         np.asarray(u) - phase_offsets[leg])
    # The foot relative to the body center in world axes, then in B.
    p_BH = geometry.p_BH(leg)
    d = np.stack([p_BH[0] + x - x_b, p_BH[1] + y, z - z_b], axis=-1)
    R = _RotationPitchRoll(pitch, roll)
    p_BF = np.einsum("...ji,...j->...i", R, d)
    return p_BF - p_BH


def DesignedLoads(u, duty_factor: float, design: LegMotionDesign):
    """Each leg's designed vertical load (N) at its own phases u: the
    half-sine of ``LegLoadShape`` times m g / 4 with ``body_dynamics``;
    the standing share m g / 4 otherwise."""
    share = design.robot_mass_kg * GRAVITY / NUM_LEGS
    if design.body_dynamics:
        return share * LegLoadShape(u, duty_factor)
    return np.full_like(np.asarray(u, dtype=float), share)


def JointPatterns(speed: float, step_height: float, period: float,
                  duty_factor: float, design: LegMotionDesign | None = None,
                  geometry: LegGeometry | None = None,
                  num_samples: int = 256, phase_offsets=None,
                  body_plan=None):
    """Joint angles over one period for every leg, by IK (``body_plan``:
    see ``BodyMotionSeries``).

    Returns:
        (u, q) with u the phases (num_samples,) and q of shape
        (num_samples, 4 joint types, 4 legs).
    """
    design = design or LegMotionDesign()
    geometry = geometry or DEFAULT_LEG_GEOMETRY
    u = np.arange(num_samples) / num_samples
    q = np.empty((num_samples, NUM_JOINT_TYPES, NUM_LEGS))
    compensate = design.body_dynamics and design.load_compensation
    load = DesignedLoads(u, duty_factor, design)
    slider = (_DesignedSlider(load, design, geometry) if compensate
              else design.slider_preload_m)
    motion = (BodyMotionSeries(speed, period, duty_factor, phase_offsets,
                               design, geometry, step_height,
                               body_plan=body_plan)
              if design.body_dynamics else None)
    for leg in range(NUM_LEGS):
        p = FootPositions(leg, u, speed, step_height, period, duty_factor,
                          design, geometry, phase_offsets, motion)
        q_leg = InverseKinematics(LEGS[leg], p, slider, geometry)
        if compensate:
            # The servos give τ = K (q_d - q); under the ground's push f
            # (up) they must hold τ = -Jᵀ f, so q_d = q - K⁻¹ Jᵀ f.
            J = Jacobian(LEGS[leg], q_leg, slider, geometry)
            tau = J[:, 2, :] * load[:, None]
            q_leg = q_leg - tau / np.asarray(design.joint_stiffness)
        q[:, :, leg] = q_leg
    return u, q


def PatternCoefficients(speed: float, step_height: float, period: float,
                        duty_factor: float,
                        design: LegMotionDesign | None = None,
                        geometry: LegGeometry | None = None,
                        num_harmonics: int = DEFAULT_NUM_HARMONICS,
                        phase_offsets=None, body_plan=None):
    """Fourier coefficients of every joint pattern (``body_plan``: see
    ``BodyMotionSeries``).

    Returns:
        (a, b), each of shape (4 joint types, 4 legs, N+1), in the form
        ``CpgParams`` takes per joint type.
    """
    u, q = JointPatterns(speed, step_height, period, duty_factor, design,
                         geometry, phase_offsets=phase_offsets,
                         body_plan=body_plan)
    a = np.empty((NUM_JOINT_TYPES, NUM_LEGS, num_harmonics + 1))
    b = np.empty_like(a)
    for j in range(NUM_JOINT_TYPES):
        for leg in range(NUM_LEGS):
            fs = FourierSeries.FromSamples(q[:, j, leg], period,
                                           num_harmonics)
            a[j, leg], b[j, leg] = fs.a, fs.b
    return a, b
