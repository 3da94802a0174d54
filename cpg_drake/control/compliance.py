"""Compliance where the foot meets the world (beyond the paper): an
admittance on each foot's commanded position.

The joints are stiff position servos (kp 3000 N·m/rad, fixed when the
plant is built), so a foot that lands early, lands on a bar's edge or is
thrown against the ground after a push meets whatever force it takes to
hold the pattern: kilonewtons over a few milliseconds. This module puts a
damper in series with each servo. With f the measured contact force on
the foot in B and f_lim its force limits,

    e = [h(f_xy), max(f_z - F_z, 0)],  h(f_xy) = f_xy (1 - F_xy / |f_xy|)⁺,
    ḋ = e / b                              while e ≠ 0,
    ḋ = -d / release_s                      otherwise,

with |ḋ| and |d| capped. Under its limits the foot follows its pattern;
above them it moves along the force (up when pushed up, back when pushed
back), so the force it bears stays near the limit. ``swing_only`` keeps
stance feet stiff after their touchdown window, and
``stiff_above_side_speed_mps`` every foot while the body moves sideways
that fast (a push, whose catch needs legs that bear 2-2.6 kN).
"""

import numpy as np

from cpg_drake.control.foot_offsets import FootOffsetModule, RateLimited


def ForceExcess(f_B: np.ndarray, vertical_limit: float,
                horizontal_limit: float) -> np.ndarray:
    """The part of each foot's force (4, 3) in B above its limits, (4, 3):
    the horizontal part beyond ``horizontal_limit`` along its direction,
    the upward part beyond ``vertical_limit``."""
    f = np.asarray(f_B, dtype=float)
    e = np.zeros_like(f)
    horizontal = np.hypot(f[:, 0], f[:, 1])
    scale = np.clip(1.0 - horizontal_limit / np.maximum(horizontal, 1e-12),
                    0.0, None)
    e[:, :2] = f[:, :2] * scale[:, None]
    e[:, 2] = np.clip(f[:, 2] - vertical_limit, 0.0, None)
    return e


class FootCompliance(FootOffsetModule):
    """A damper in series with each foot's servo (see the module).

    .. pydrake_system::

        name: FootCompliance
        input_ports:
        - state_analysis
        output_ports:
        - foot_offsets
    """

    def Acting(self, analysis) -> np.ndarray:
        """Feet allowed to yield now, (4,) bool."""
        c = self._config
        n = len(analysis.in_swing)
        if 0.0 < c.stiff_above_side_speed_mps <= abs(analysis.v_H[1]):
            return np.zeros(n, dtype=bool)
        if not c.swing_only:
            return np.ones(n, dtype=bool)
        return analysis.in_swing | (analysis.stance_fraction <
                                    c.touchdown_fraction)

    def Offsets(self, analysis, previous, dt, context):
        c = self._config
        e = ForceExcess(analysis.f_B, c.vertical_limit_N,
                        c.horizontal_limit_N)
        yielding = self.Acting(analysis) & np.any(e > 0.0, axis=1)
        moved = RateLimited(previous, previous + e / c.damping_Ns_per_m * dt,
                            c.max_rate_mps, dt)
        size = np.linalg.norm(moved, axis=1, keepdims=True)
        moved *= np.minimum(1.0, c.max_offset_m / np.maximum(size, 1e-12))
        released = previous * np.exp(-dt / c.release_s)
        return np.where(yielding[:, None], moved, released)
