"""Foot placement (beyond the paper; generalises the body balance step of
Eq. 8): each swinging leg lands where the body's velocity error asks.

A push or a trip leaves the body moving sideways, or faster or slower than
the stride. The capture point of a body of height h moving at v is
v √(h/g) ahead of it: a foot placed there stops it. Each swinging foot is
moved, while it swings (and before ``freeze_fraction`` of the swing), to

    gain × v_y √(h/g)                      sideways, and
    forward_gain × (v_x - v_stride) √(h/g) fore-aft,

(heading frame, converted to B; deadbands ignore the small errors of normal
walking), capped at ``max_step_m``. A line-holding step (``line_gain``)
adds line_gain × (1 - v_stride / ``line_fade_speed_mps``)⁺ × (y - y0)
sideways in W, capped at ``max_line_step_m``: a steady sideways crab too
slow for the deadband (a slow pace's) then meets feet placed on its side,
which push the body back to its line. It fades out with speed because the
heading loop's yaw moves the body sideways at v sin ψ, which holds the
line well at speed and hardly at all at 0.2 m/s. The offset is held through the stance
that follows, where the foot is planted, and decays there once the error is
gone. Any leg, at any phase of the gait, steps when it next swings; in a
trot a diagonal pair steps together.

The targets are where a body level with the ground plane would put the
feet (``attitude_compensation``): a body rolled 20° by a push carries
offsets given in B with it, and a foot stepped 0.2 m out in B lands only
3 cm out in the world, under the body it should catch. So each swinging
foot also gets R_GB^T p0 - p0 (p0 the foot under its hip, R_GB the body's
roll and pitch from the ground plane beyond a deadband): out and up on the
low side, in and down on the high side. Optionally (``stance_yield_m``)
the planted feet of a body pushed hard sideways yield: their offsets
follow them, so their servos do not stop the body over them.
"""

import math

import numpy as np

from cpg_drake.control.foot_offsets import FootOffsetModule, RateLimited
from cpg_drake.control.reflex_config import FootPlacementConfig
from cpg_drake.control.state_analysis import RotationRpy

GRAVITY = 9.81


class FootPlacementReflex(FootOffsetModule):
    """Capture-point foot placement (see the module).

    .. pydrake_system::

        name: FootPlacementReflex
        input_ports:
        - state_analysis
        - k_vector
        output_ports:
        - foot_offsets

    Ports:
        k_vector (4): the CpgCommander's [gait, command, stride speed,
            speed difference]; the stride speed is the speed the pattern
            already places the feet for.
    """

    def __init__(self, config: FootPlacementConfig, rate_hz: float,
                 y0: float = 0.0):
        """``y0``: the walking line y = y0 (W) of the line-holding step."""
        super().__init__(config, rate_hz)
        self._y0 = float(y0)
        self._k_port = self.DeclareVectorInputPort("k_vector", 4)

    def Target(self, analysis, stride_mps: float) -> np.ndarray:
        """The placement offset in B (x, y, 0) of every foot, (4, 3), for
        the current velocity (with ``hip_velocity``, its hip's), plus the
        line-holding step."""
        vy = analysis.v_H[1]
        if not self._config.hip_velocity:
            return np.tile(self._Target(analysis, stride_mps, vy), (4, 1))
        # A hip at x moves sideways at v_y + ω_z x.
        return np.stack([self._Target(analysis, stride_mps, vy + v)
                         for v in analysis.omega_B[2] * analysis.p_BH[:, 0]])

    def _Target(self, analysis, stride_mps: float, vy: float) -> np.ndarray:
        c = self._config
        scale = math.sqrt(c.com_height_m / GRAVITY)
        vx = analysis.v_H[0] - stride_mps
        vx = math.copysign(max(abs(vx) - c.forward_deadband_mps, 0.0), vx)
        vy = math.copysign(max(abs(vy) - c.lateral_deadband_mps, 0.0), vy)
        offset_H = scale * np.array([c.forward_gain * c.gain * vx,
                                     c.gain * vy, 0.0])
        norm = np.linalg.norm(offset_H)
        if norm > c.max_step_m:
            offset_H *= c.max_step_m / norm
        # H -> B: the heading frame's axes seen in B (small roll and pitch
        # drop out of a horizontal offset).
        yaw = analysis.rpy[2]
        R_WH = np.array([[math.cos(yaw), -math.sin(yaw), 0.0],
                         [math.sin(yaw), math.cos(yaw), 0.0],
                         [0.0, 0.0, 1.0]])
        offset_W = R_WH @ offset_H
        gain = c.line_gain * max(0.0, 1.0 - stride_mps /
                                 c.line_fade_speed_mps)
        if gain > 0.0:
            offset_W[1] += np.clip(gain * (analysis.p_WB[1] - self._y0),
                                   -c.max_line_step_m, c.max_line_step_m)
        offset_B = analysis.R_WB.T @ offset_W
        offset_B[2] = 0.0
        return offset_B

    def AttitudeCorrection(self, analysis) -> np.ndarray:
        """The offsets in B, (4, 3), that put each foot where it would be
        under a body level with the ground plane: R_GB^T p0 - p0 for the
        nominal foot p0 (under its hip, ``hip_height_m`` down), with the
        body's roll and pitch from the plane beyond the deadband."""
        c = self._config
        if c.attitude_compensation == 0.0:
            return np.zeros((4, 3))
        error = analysis.rpy[:2] - analysis.ground_rp
        band = math.radians(c.attitude_deadband_deg)
        roll, pitch = c.attitude_compensation * np.sign(error) * np.maximum(
            np.abs(error) - band, 0.0)
        R_GB = RotationRpy(np.array([roll, pitch, 0.0]))
        p0 = np.column_stack([analysis.p_BH[:, 0], analysis.p_BH[:, 1],
                              analysis.p_BH[:, 2] - c.hip_height_m])
        return p0 @ R_GB - p0

    def Offsets(self, analysis, previous, dt, context):
        c = self._config
        k = (self._k_port.Eval(context) if self._k_port.HasValue(context)
             else np.zeros(4))
        target = self.Target(analysis, float(k[2]))
        d = previous.copy()
        swinging = analysis.in_swing & (analysis.swing_fraction <
                                        c.freeze_fraction)
        moved = RateLimited(previous, target + self.AttitudeCorrection(
            analysis), c.max_rate_mps, dt)
        decay = np.exp(-dt / c.release_s)
        calm = not np.any(target)
        # A planted foot under a body pushed hard sideways yields: its
        # offset follows it, so its servo does not stop the body over it.
        yielding = 0.0 < c.stance_yield_m < np.max(np.abs(target[:, 1]))
        if yielding:
            follow = RateLimited(previous, np.column_stack(
                [previous[:, 0], analysis.p_BF[:, 1] - analysis.p_BH[:, 1],
                 previous[:, 2]]), c.max_rate_mps, dt)
        for i in range(4):
            if swinging[i]:
                d[i] = moved[i]
            elif yielding and not analysis.in_swing[i]:
                d[i] = follow[i]
            elif calm and not analysis.in_swing[i]:
                d[i] = previous[i] * decay
        # z moves only with the attitude correction (Target's z is zero).
        return d
