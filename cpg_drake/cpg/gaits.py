"""The primary quadruped gaits of Table I of Tran et al. (2009).

Legs are numbered 1..4 in the paper and indexed 0..3 here, in the order
``LEGS = ("LF", "RF", "LH", "RH")`` (left-front, right-front, left-hind,
right-hind). Leg i runs the pattern q(t + φ_i): its phase offset φ_i is a
fraction of the period T, so φ_1i = ω (t + φ_i T) in radians.
"""

from __future__ import annotations

import dataclasses

import numpy as np

LEGS = ("LF", "RF", "LH", "RH")
NUM_LEGS = len(LEGS)


@dataclasses.dataclass(frozen=True)
class Gait:
    """A gait: the phase offset of each leg as a fraction of the period.

    Attributes:
        name: Table I name.
        phase_offsets: φ_i / T for LF, RF, LH, RH, each in [0, 1).

    The leg motions run with a gait (period, duty factor) are our design,
    not Table I's: see ``cpg_drake.robot.klibrary.GAIT_MOTIONS``.
    """

    name: str
    phase_offsets: tuple[float, float, float, float]

    def __post_init__(self):
        offsets = np.asarray(self.phase_offsets, dtype=float)
        if offsets.shape != (NUM_LEGS,) or not np.all(np.isfinite(offsets)):
            raise ValueError(
                f"Gait {self.name!r}: phase_offsets must be {NUM_LEGS} finite "
                f"fractions of the period, got {self.phase_offsets!r}")

    def phases_rad(self) -> np.ndarray:
        """Leg phases ψ_i = 2π φ_i / T (radians), shape (4,)."""
        return 2.0 * np.pi * np.asarray(self.phase_offsets, dtype=float)

    def phase_lags_deg(self) -> np.ndarray:
        """Phase of each leg relative to leg 1 (LF), in degrees in [0, 360)."""
        lags = 360.0 * (np.asarray(self.phase_offsets) - self.phase_offsets[0])
        return np.mod(lags, 360.0)


# Table I.
GAITS: dict[str, Gait] = {
    g.name: g
    for g in (
        Gait("walk", (0.0, 0.5, 0.25, 0.75)),
        Gait("trot", (0.0, 0.5, 0.5, 0.0)),
        Gait("pace", (0.0, 0.5, 0.0, 0.5)),
        Gait("jump", (0.25, 0.25, 0.0, 0.0)),
        Gait("bound", (0.0, 0.0, 0.5, 0.5)),
        Gait("pronk", (0.0, 0.0, 0.0, 0.0)),
    )
}


def GetGait(name: str) -> Gait:
    """Returns the Table I gait called ``name``; a clear error otherwise."""
    try:
        return GAITS[name]
    except KeyError:
        raise ValueError(
            f"Unknown gait {name!r}; the gaits of Table I are "
            f"{sorted(GAITS)}") from None
