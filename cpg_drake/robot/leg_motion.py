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
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cpg_drake.cpg.fourier import DEFAULT_NUM_HARMONICS, FourierSeries
from cpg_drake.cpg.gaits import LEGS, NUM_LEGS
from cpg_drake.robot.kinematics import (DEFAULT_LEG_GEOMETRY, InverseKinematics,
                                  LegGeometry)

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
    """

    hip_height_m: float = 0.64
    foot_x_offsets_m: tuple = (0.0, 0.0, 0.0, 0.0)
    foot_y_offset_m: float = 0.05
    slider_preload_m: float = 0.01
    lift_power: float = 2.0

    def __post_init__(self):
        if not (np.isfinite(self.hip_height_m) and self.hip_height_m > 0):
            raise ValueError(f"hip_height_m must be positive, got "
                             f"{self.hip_height_m!r}")
        if len(self.foot_x_offsets_m) != NUM_LEGS:
            raise ValueError("foot_x_offsets_m needs one value per leg")
        if not (np.isfinite(self.lift_power) and self.lift_power >= 1.0):
            raise ValueError(f"lift_power must be >= 1, got "
                             f"{self.lift_power!r}")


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


def FootPositions(leg: int, u, speed: float, step_height: float,
                  period: float, duty_factor: float,
                  design: LegMotionDesign, geometry: LegGeometry):
    """p_HF of ``leg`` along its trajectory, shape (len(u), 3)."""
    x, lift = FootTrajectory(u, speed, step_height, period, duty_factor,
                             design.foot_x_offsets_m[leg], design.lift_power)
    side = 1.0 if LEGS[leg][0] == "L" else -1.0
    y = np.full_like(x, side * design.foot_y_offset_m)
    z = -design.hip_height_m + geometry.foot_radius + lift
    return np.stack([x, y, z], axis=-1)


def JointPatterns(speed: float, step_height: float, period: float,
                  duty_factor: float, design: LegMotionDesign | None = None,
                  geometry: LegGeometry | None = None,
                  num_samples: int = 256):
    """Joint angles over one period for every leg, by IK.

    Returns:
        (u, q) with u the phases (num_samples,) and q of shape
        (num_samples, 4 joint types, 4 legs).
    """
    design = design or LegMotionDesign()
    geometry = geometry or DEFAULT_LEG_GEOMETRY
    u = np.arange(num_samples) / num_samples
    q = np.empty((num_samples, NUM_JOINT_TYPES, NUM_LEGS))
    for leg in range(NUM_LEGS):
        p = FootPositions(leg, u, speed, step_height, period, duty_factor,
                          design, geometry)
        q[:, :, leg] = InverseKinematics(LEGS[leg], p,
                                         design.slider_preload_m, geometry)
    return u, q


def PatternCoefficients(speed: float, step_height: float, period: float,
                        duty_factor: float,
                        design: LegMotionDesign | None = None,
                        geometry: LegGeometry | None = None,
                        num_harmonics: int = DEFAULT_NUM_HARMONICS):
    """Fourier coefficients of every joint pattern.

    Returns:
        (a, b), each of shape (4 joint types, 4 legs, N+1), in the form
        ``CpgParams`` takes per joint type.
    """
    u, q = JointPatterns(speed, step_height, period, duty_factor, design,
                         geometry)
    a = np.empty((NUM_JOINT_TYPES, NUM_LEGS, num_harmonics + 1))
    b = np.empty_like(a)
    for j in range(NUM_JOINT_TYPES):
        for leg in range(NUM_LEGS):
            fs = FourierSeries.FromSamples(q[:, j, leg], period,
                                           num_harmonics)
            a[j, leg], b[j, leg] = fs.a, fs.b
    return a, b
