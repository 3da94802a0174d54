"""Turning by foot placement (beyond the paper): yaw strokes of the stance
feet.

The supervisor turns the robot by striding one side faster than the other
(the k vector per side). The feet all stroke along the body's x axis, so
they skid and the body turns at about a fifth of the kinematic rate
(measured): a trip, a push or a one-foot spin yaws it faster than that
corrects. Here the stance feet also rotate about the body center at the
asked turn rate ω = gain Δv / w (Δv the side difference of the k vector):
a foot at p_i moves by -ω ẑ × p_i relative to the body through its stance,
from +ω T_s/2 ẑ × p_i at touchdown to -ω T_s/2 ẑ × p_i at lift-off (T_s
the stance time), and swings back to the pre-rotated touchdown, so the
body turns on its planted feet.
"""

import math

import numpy as np

from cpg_drake.control.commands import GaitName
from cpg_drake.control.foot_offsets import FootOffsetModule, RateLimited
from cpg_drake.control.reflex_config import YawStrokeConfig


class YawStroke(FootOffsetModule):
    """Stance-foot yaw strokes at the supervisor's turn rate (see the
    module).

    .. pydrake_system::

        name: YawStroke
        input_ports:
        - state_analysis
        - k_vector
        output_ports:
        - foot_offsets
    """

    def __init__(self, config: YawStrokeConfig, rate_hz: float,
                 periods: dict):
        """
        Args:
            periods: gait name -> its stride period T (s).
        """
        super().__init__(config, rate_hz)
        self._periods = dict(periods)
        self._k_port = self.DeclareVectorInputPort("k_vector", 4)

    def TurnRate(self, k_vector) -> float:
        """ω (rad/s, + turns left) the k vector's side difference asks."""
        c = self._config
        omega = c.gain * float(k_vector[3]) / c.foot_spacing_m
        limit = math.radians(c.max_turn_rate_deg_s)
        return float(np.clip(omega, -limit, limit))

    def Offsets(self, analysis, previous, dt, context):
        c = self._config
        k = (self._k_port.Eval(context) if self._k_port.HasValue(context)
             else np.zeros(4))
        omega = self.TurnRate(k)
        period = self._periods.get(GaitName(k[0]), 0.5) \
            if self._k_port.HasValue(context) else 0.5
        stance_time = analysis.duty_factor * period
        p = analysis.p_BF
        # ẑ × p: the horizontal direction a rotation moves each foot.
        tangent = np.column_stack([-p[:, 1], p[:, 0], np.zeros(4)])
        d = previous.copy()
        for i in range(4):
            if analysis.in_swing[i]:
                target = omega * stance_time / 2.0 * tangent[i]
                d[i] = RateLimited(previous[i], target, c.max_rate_mps, dt)
            else:
                s = analysis.stance_fraction[i]
                d[i] = omega * stance_time * (0.5 - s) * tangent[i]
        d[:, 2] = 0.0
        return d
