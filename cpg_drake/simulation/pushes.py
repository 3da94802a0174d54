"""External pushes on the body (§IV: 2000 N on the left side), as the
plant's applied generalized force over time."""

import dataclasses
import typing

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from cpg_drake.config_fields import (Field, IsNumber, Join, Require,
                                     RequireNumber, ValidateFields)


@dataclasses.dataclass
class PushEvent:
    """A horizontal force on the body (§IV: 2000 N on the left side).

    ``direction_deg`` is the direction the force points, in the world x-y
    plane from +x: -90 pushes toward -y (right), i.e. it is applied on the
    robot's left side. The paper gives no duration; 0.1 s is 200 N·s.
    """

    time_s: float = Field(4.0, "start of the push", ge=0)
    force_N: float = Field(2000.0, "magnitude", ge=0)
    duration_s: float = Field(0.1, "length of the push", gt=0)
    direction_deg: float = Field(-90.0, "direction the force points, from "
                                 "+x in the world x-y plane")
    gait_phase: typing.Optional[float] = Field(
        None, "if set, the push starts at the first time at or after "
        "time_s at which leg LF's gait phase equals it", unit="", ge=0, lt=1)

    def Validate(self, prefix: str, duration_s: float) -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        Require(IsNumber(self.duration_s) and self.duration_s > 0,
                Join(prefix, "duration_s"),
                "must be > 0 s (a push needs a duration)", self.duration_s)
        ValidateFields(self, prefix)
        RequireNumber(self.time_s, Join(prefix, "time_s"), ge=0,
                      lt=duration_s)


def PushProfile(pushes, indices, push_times, duration: float):
    """Generalized forces on the floating base for the pushes, as a
    zero-order-hold trajectory of the plant's applied_generalized_force."""
    nv = indices.num_velocities
    breaks = [0.0]
    values = [np.zeros(nv)]
    for push, start in sorted(zip(pushes, push_times), key=lambda p: p[1]):
        angle = np.radians(push.direction_deg)
        force = np.zeros(nv)
        # v of a floating base is [ω_WB; v_WB] in W: the entries conjugate
        # to v_WB are the world-frame force at the body origin.
        force[indices.base_v_index[3:6]] = push.force_N * np.array(
            [np.cos(angle), np.sin(angle), 0.0])
        breaks += [start, start + push.duration_s]
        values += [force, np.zeros(nv)]
    breaks.append(max(duration, breaks[-1]) + 1.0)
    values.append(np.zeros(nv))
    breaks = np.array(breaks)
    keep = np.concatenate([[True], np.diff(breaks) > 1e-12])
    return PiecewisePolynomial.ZeroOrderHold(
        breaks[keep], np.array(values)[keep].T)


def PushStartTimes(pushes, period: float, phase_offset: float):
    """Start of each push: ``time_s``, or the first time after it at which
    leg LF's gait phase equals ``gait_phase`` (for a CPG running at
    ``period`` with LF's offset ``phase_offset``)."""
    times = []
    for push in pushes:
        if push.gait_phase is None:
            times.append(push.time_s)
            continue
        phase = (push.time_s / period + phase_offset) % 1.0
        wait = (push.gait_phase - phase) % 1.0
        times.append(push.time_s + wait * period)
    return times
