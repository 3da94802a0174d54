"""Analytic kinematics of one leg of the quadruped (numpy, vectorized; the
observer's per-tick call, `LegKinematics`, compiled with numba).

Frames (Drake monogram notation):
  * B: the body frame, at the body box center, x forward, y left, z up.
  * H: the hip frame of a leg, origin on the hip-roll axis at the hip, axes
    parallel to B (so p_BF = p_BH + p_HF and velocities in H and B agree).
  * F: the foot-sphere center (the origin of the ``{leg}_foot`` link).

Joint vector q4 = (hip_roll, hip_pitch, knee, ankle), the order of
``cpg_drake.robot.model.JOINT_TYPES``. The roll axis is +x of B; the three pitch
axes are +y of the rolled hip. A positive pitch swings the link below the
joint backward (toward -x). With all angles zero the leg points straight
down. The slider is the shock absorber along the foot segment; its position
s >= 0 is the compression, which shortens ankle->foot from ``foot_length``
to ``foot_length - s``.

In the leg plane (after the roll φ), with θ1 = hip pitch, θ12 = θ1 + knee,
θ123 = θ12 + ankle and L3' = foot_length - s:

    x_l = -(L1 sin θ1 + L2 sin θ12 + L3' sin θ123)
    z_l = -(L1 cos θ1 + L2 cos θ12 + L3' cos θ123)
    p_HF = (x_l, -sin φ z_l, cos φ z_l)

The leg has 4 joints for a 3-D foot position; `InverseKinematics` and
`InverseJacobian` resolve the redundancy by keeping the foot segment (where
the shock absorber is) perpendicular to the body x-y plane within the leg
plane: θ123 = 0, i.e. ankle = -(hip_pitch + knee).

`LegGeometry` holds the numbers of models/quadruped.urdf;
tests/test_kinematics.py checks that the URDF agrees.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from cpg_drake.cpg.gaits import LEGS, NUM_LEGS


@dataclasses.dataclass(frozen=True)
class LegGeometry:
    """Leg dimensions of models/quadruped.urdf (meters).

    Attributes:
        hip_positions: p_BH for LF, RF, LH, RH (the order of ``LEGS``).
        thigh_length: L1, hip-pitch axis to knee axis.
        shank_length: L2, knee axis to ankle axis.
        foot_length: L3, ankle axis to foot-sphere center at zero slider
            compression.
        foot_radius: Radius of the foot sphere.
        knee_bend_signs: Sign of the knee angle when bent, per leg: front
            knees bend backward (knee < 0), hind knees forward (knee > 0),
            the "><" configuration.
        slider_travel: Maximum slider compression.
    """

    hip_positions: tuple = ((0.32, 0.17, 0.0), (0.32, -0.17, 0.0),
                            (-0.32, 0.17, 0.0), (-0.32, -0.17, 0.0))
    thigh_length: float = 0.32
    shank_length: float = 0.32
    foot_length: float = 0.13
    foot_radius: float = 0.03
    knee_bend_signs: tuple = (-1, -1, 1, 1)
    slider_travel: float = 0.05

    def __post_init__(self):
        hips = np.asarray(self.hip_positions, dtype=float)
        if hips.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(hips)):
            raise ValueError(
                f"LegGeometry.hip_positions must be {NUM_LEGS} finite "
                f"(x, y, z) points, got {self.hip_positions!r}")
        for name in ("thigh_length", "shank_length", "foot_length",
                     "foot_radius", "slider_travel"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(
                    f"LegGeometry.{name} must be positive, got {value!r}")
        if (len(self.knee_bend_signs) != NUM_LEGS
                or any(s not in (-1, 1) for s in self.knee_bend_signs)):
            raise ValueError(
                "LegGeometry.knee_bend_signs must be 4 values of -1 or +1, "
                f"got {self.knee_bend_signs!r}")
        if self.slider_travel >= self.foot_length:
            raise ValueError(
                f"LegGeometry.slider_travel ({self.slider_travel}) must be "
                f"shorter than foot_length ({self.foot_length})")

    def p_BH(self, leg) -> np.ndarray:
        """Hip position of ``leg`` in the body frame, shape (3,)."""
        return np.array(self.hip_positions[LegIndex(leg)], dtype=float)

    def knee_sign(self, leg) -> int:
        """Sign of the bent knee angle of ``leg`` (-1 front, +1 hind)."""
        return int(self.knee_bend_signs[LegIndex(leg)])

    @property
    def reach(self) -> float:
        """Longest hip-pitch-to-ankle distance, L1 + L2."""
        return self.thigh_length + self.shank_length


DEFAULT_LEG_GEOMETRY = LegGeometry()


def LegIndex(leg) -> int:
    """Index 0..3 of ``leg``, given as a name in LEGS or as an index."""
    if isinstance(leg, str):
        if leg not in LEGS:
            raise ValueError(f"Unknown leg {leg!r}; expected one of {LEGS}")
        return LEGS.index(leg)
    if isinstance(leg, (int, np.integer)) and 0 <= leg < NUM_LEGS:
        return int(leg)
    raise ValueError(f"Unknown leg {leg!r}; expected one of {LEGS} or an "
                     f"index in 0..{NUM_LEGS - 1}")


def _Geometry(geometry):
    return DEFAULT_LEG_GEOMETRY if geometry is None else geometry


def _Stack(values, n, what):
    """values as an (n,) or (M, n) float array, or a ValueError."""
    v = np.asarray(values, dtype=float)
    if v.shape[-1:] != (n,) or v.ndim > 2:
        raise ValueError(f"{what} must have shape ({n},) or (M, {n}), got "
                         f"{v.shape}")
    return v


def _Joints(q4, what="q4"):
    return _Stack(q4, 4, what)


def _Points(p, what="p_HF"):
    return _Stack(p, 3, what)


def _Slider(slider, geometry):
    s = np.asarray(slider, dtype=float)
    if np.any(s < -1e-9) or np.any(s > geometry.slider_travel + 1e-9):
        raise ValueError(
            f"slider compression must be in [0, {geometry.slider_travel}] m, "
            f"got {slider!r}")
    return s


def _LegPlane(q, s, g):
    """In-plane foot coordinates and their partials w.r.t. the pitches."""
    th1 = q[..., 1]
    th12 = th1 + q[..., 2]
    th123 = th12 + q[..., 3]
    L1, L2, L3 = g.thigh_length, g.shank_length, g.foot_length - s
    x_l = -(L1 * np.sin(th1) + L2 * np.sin(th12) + L3 * np.sin(th123))
    z_l = -(L1 * np.cos(th1) + L2 * np.cos(th12) + L3 * np.cos(th123))
    # Columns: ∂/∂(hip_pitch, knee, ankle); joint j moves all links below it.
    dx = np.stack([
        -(L1 * np.cos(th1) + L2 * np.cos(th12) + L3 * np.cos(th123)),
        -(L2 * np.cos(th12) + L3 * np.cos(th123)),
        -(L3 * np.cos(th123))], axis=-1)
    dz = np.stack([
        L1 * np.sin(th1) + L2 * np.sin(th12) + L3 * np.sin(th123),
        L2 * np.sin(th12) + L3 * np.sin(th123),
        L3 * np.sin(th123)], axis=-1)
    return x_l, z_l, dx, dz


def FootPosition(leg, q4, slider=0.0, geometry: LegGeometry | None = None
                 ) -> np.ndarray:
    """Foot-sphere center in the hip frame, p_HF.

    Args:
        leg: Leg name in LEGS (or index).
        q4: Joint angles (hip_roll, hip_pitch, knee, ankle), shape (4,) or
            (M, 4).
        slider: Slider compression (m), scalar or shape (M,).
        geometry: Leg dimensions; default the shipped model's.

    Returns:
        p_HF, shape (3,) or (M, 3).
    """
    g = _Geometry(geometry)
    LegIndex(leg)
    q = _Joints(q4)
    s = _Slider(slider, g)
    x_l, z_l, _, _ = _LegPlane(q, s, g)
    phi = q[..., 0]
    return np.stack([x_l, -np.sin(phi) * z_l, np.cos(phi) * z_l], axis=-1)


def FootPositionInBody(leg, q4, slider=0.0,
                       geometry: LegGeometry | None = None) -> np.ndarray:
    """Foot-sphere center in the body frame, p_BF = p_BH + p_HF."""
    g = _Geometry(geometry)
    return g.p_BH(leg) + FootPosition(leg, q4, slider, g)


def Jacobian(leg, q4, slider=0.0, geometry: LegGeometry | None = None
             ) -> np.ndarray:
    """∂p_BF/∂q4, the foot-position Jacobian in B (= in H), shape (3, 4) or
    (M, 3, 4); columns hip_roll, hip_pitch, knee, ankle."""
    g = _Geometry(geometry)
    LegIndex(leg)
    q = _Joints(q4)
    s = _Slider(slider, g)
    x_l, z_l, dx, dz = _LegPlane(q, s, g)
    phi = q[..., 0]
    c, sn = np.cos(phi), np.sin(phi)
    d_roll = np.stack([np.zeros_like(z_l), -c * z_l, -sn * z_l], axis=-1)
    d_pitch = np.stack([dx, -sn[..., None] * dz, c[..., None] * dz], axis=-2)
    return np.concatenate([d_roll[..., :, None], d_pitch], axis=-1)


def InverseKinematics(leg, p_HF, slider=0.0,
                      geometry: LegGeometry | None = None) -> np.ndarray:
    """Joint angles that put the foot-sphere center at p_HF.

    The redundancy is resolved with ankle = -(hip_pitch + knee): the foot
    segment stays perpendicular to the body x-y plane (in the leg plane), so
    the shock absorber acts vertically when the body is level. The knee bends
    with the leg's ``knee_bend_signs`` sign. Joint limits are not checked.

    Args:
        leg: Leg name in LEGS (or index).
        p_HF: Target(s), shape (3,) or (M, 3), off the hip-roll axis. The
            roll puts the leg plane through the target, so a target above
            the hip gives |hip_roll| > π/2.
        slider: Slider compression (m) assumed at the target(s).

    Returns:
        q4, shape (4,) or (M, 4).

    Raises:
        ValueError: if a target is out of reach (the message gives the
            hip-to-ankle distance and the reach).
    """
    g = _Geometry(geometry)
    i = LegIndex(leg)
    p = _Points(p_HF)
    s = _Slider(slider, g)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    # Roll: the foot's distance from the roll axis lies in the leg plane.
    phi = np.arctan2(y, -z)
    z_l = -np.hypot(y, z)
    # Ankle sits straight above the foot in the leg plane.
    x_a = x
    z_a = z_l + (g.foot_length - s)
    L1, L2 = g.thigh_length, g.shank_length
    d = np.hypot(x_a, z_a)
    lo, hi = abs(L1 - L2), L1 + L2
    tol = 1e-9
    bad = (d > hi + tol) | (d < lo - tol) | (-z_l < tol)
    if np.any(bad):
        k = int(np.flatnonzero(np.atleast_1d(bad))[0])
        pk = np.atleast_2d(p)[k]
        dk = float(np.atleast_1d(d)[k])
        raise ValueError(
            f"InverseKinematics({LEGS[i]}): target p_HF={np.round(pk, 4)} is "
            f"unreachable: hip-to-ankle distance {dk:.4f} m is outside the "
            f"reach [{lo:.4f}, {hi:.4f}] m (thigh {L1} + shank {L2}), or the "
            f"foot is on the hip-roll axis")
    cos_knee = np.clip((d * d - L1 * L1 - L2 * L2) / (2 * L1 * L2), -1, 1)
    knee = g.knee_sign(i) * np.arccos(cos_knee)
    # Pitch angles are measured from -z toward -x (see module docstring).
    hip_pitch = (np.arctan2(-x_a, -z_a)
                 - np.arctan2(L2 * np.sin(knee), L1 + L2 * np.cos(knee)))
    ankle = -(hip_pitch + knee)
    return np.stack([phi, hip_pitch, knee, ankle], axis=-1)


def InverseKinematicsInBody(leg, p_BF, slider=0.0,
                            geometry: LegGeometry | None = None
                            ) -> np.ndarray:
    """`InverseKinematics` for a foot target in the body frame, p_BF."""
    g = _Geometry(geometry)
    return InverseKinematics(leg, _Points(p_BF, "p_BF") - g.p_BH(leg),
                             slider, g)


# Maps the free rates (roll, hip pitch, knee) to all four with the ankle
# constraint ankle = -(hip_pitch + knee).
_CONSTRAINED_RATES = np.array([[1.0, 0.0, 0.0],
                               [0.0, 1.0, 0.0],
                               [0.0, 0.0, 1.0],
                               [0.0, -1.0, -1.0]])


def InverseJacobian(leg, q4, slider=0.0, geometry: LegGeometry | None = None,
                    damping: float = 0.0) -> np.ndarray:
    """J⁻¹ of the paper's reflex equations (6)-(8): joint rates q̇4 for a
    desired foot velocity v_BF (in B), with the ankle constraint
    q̇_ankle = -(q̇_hip_pitch + q̇_knee) of `InverseKinematics`.

    q̇4 = InverseJacobian(leg, q4) @ v_BF, and then
    Jacobian(leg, q4) @ q̇4 = v_BF.

    Args:
        damping: λ ≥ 0 for damped least squares, (JᵀJ + λ²I)⁻¹Jᵀ, which
            stays bounded near the straight-knee singularity. λ = 0 is the
            exact inverse.

    Returns:
        Shape (4, 3) or (M, 4, 3).

    Raises:
        ValueError: at a singular configuration (straight knee or foot on
            the roll axis) when damping is 0.
    """
    if not (np.isfinite(damping) and damping >= 0):
        raise ValueError(f"damping must be >= 0, got {damping!r}")
    J = Jacobian(leg, q4, slider, geometry)
    Jc = J @ _CONSTRAINED_RATES  # (..., 3, 3)
    if damping > 0:
        JcT = np.swapaxes(Jc, -1, -2)
        inv = np.linalg.solve(JcT @ Jc + damping ** 2 * np.eye(3), JcT)
    else:
        det = np.linalg.det(Jc)
        if np.any(np.abs(det) < 1e-10):
            raise ValueError(
                f"InverseJacobian({leg}): singular configuration (|det| = "
                f"{np.min(np.abs(det)):.2e}; straight knee?); pass "
                f"damping > 0")
        inv = np.linalg.inv(Jc)
    return _CONSTRAINED_RATES @ inv


@numba.njit(cache=True, nogil=True)
def _LegKinematicsKernel(q, L1, L2, L3, damping, p_HF, J_inv):
    """FootPosition and InverseJacobian of the four legs at zero slider
    compression, compiled: q is (4 joints, 4 legs); writes p_HF (4, 3) and
    J_inv (4, 4, 3). Returns False at a singular configuration (only
    possible with damping 0)."""
    for i in range(4):
        phi = q[0, i]
        th1 = q[1, i]
        th12 = th1 + q[2, i]
        th123 = th12 + q[3, i]
        s1, c1 = math.sin(th1), math.cos(th1)
        s12, c12 = math.sin(th12), math.cos(th12)
        s123, c123 = math.sin(th123), math.cos(th123)
        x_l = -(L1 * s1 + L2 * s12 + L3 * s123)
        z_l = -(L1 * c1 + L2 * c12 + L3 * c123)
        sp, cp = math.sin(phi), math.cos(phi)
        p_HF[i, 0] = x_l
        p_HF[i, 1] = -sp * z_l
        p_HF[i, 2] = cp * z_l
        dx = (-(L1 * c1 + L2 * c12 + L3 * c123), -(L2 * c12 + L3 * c123),
              -(L3 * c123))
        dz = (L1 * s1 + L2 * s12 + L3 * s123, L2 * s12 + L3 * s123,
              L3 * s123)
        # Jc = J @ _CONSTRAINED_RATES: columns roll, pitch - ankle,
        # knee - ankle.
        Jc = np.empty((3, 3))
        Jc[0, 0] = 0.0
        Jc[1, 0] = -cp * z_l
        Jc[2, 0] = -sp * z_l
        for col in range(2):
            ddx = dx[col] - dx[2]
            ddz = dz[col] - dz[2]
            Jc[0, col + 1] = ddx
            Jc[1, col + 1] = -sp * ddz
            Jc[2, col + 1] = cp * ddz
        if damping > 0.0:
            M = Jc.T @ Jc
            for k in range(3):
                M[k, k] += damping * damping
            rhs = Jc.T.copy()
        else:
            M = Jc
            rhs = np.eye(3)
        det = (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
               - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
               + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
        if damping <= 0.0 and abs(det) < 1e-10:
            return False
        adj = np.empty((3, 3))
        adj[0, 0] = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
        adj[0, 1] = M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]
        adj[0, 2] = M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]
        adj[1, 0] = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
        adj[1, 1] = M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]
        adj[1, 2] = M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]
        adj[2, 0] = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
        adj[2, 1] = M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]
        adj[2, 2] = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        inv = (adj @ rhs) / det
        for c in range(3):
            J_inv[i, 0, c] = inv[0, c]
            J_inv[i, 1, c] = inv[1, c]
            J_inv[i, 2, c] = inv[2, c]
            J_inv[i, 3, c] = -(inv[1, c] + inv[2, c])
    return True


def LegKinematics(q, geometry: LegGeometry | None = None,
                  damping: float = 0.0):
    """(p_HF (4, 3), J_inv (4, 4, 3)) of the four legs at zero slider
    compression, for q of shape (4 joints, 4 legs): `FootPosition` and
    `InverseJacobian` of every leg in one compiled call (the observer's
    per-tick kinematics)."""
    g = _Geometry(geometry)
    q = np.ascontiguousarray(q, dtype=float)
    if q.shape != (4, NUM_LEGS):
        raise ValueError(f"q must have shape (4, {NUM_LEGS}), got {q.shape}")
    p_HF = np.empty((NUM_LEGS, 3))
    J_inv = np.empty((NUM_LEGS, 4, 3))
    if not _LegKinematicsKernel(q, g.thigh_length, g.shank_length,
                                g.foot_length, float(damping), p_HF, J_inv):
        raise ValueError("LegKinematics: singular configuration (straight "
                         "knee?); pass damping > 0")
    return p_HF, J_inv
