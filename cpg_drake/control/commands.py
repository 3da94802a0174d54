"""Run-time commands (beyond the paper's fixed trials): the commanded gait
and body speed over time, as a Drake system.

A scenario's ``commands:`` list (``CommandEvent``) becomes a
``CommandSource``, whose output is the command in force at the context's
time; the ``CpgCommander`` acts on a change at the command's time (it has
an event there) and the ``WalkingSupervisor`` reads the commanded speed.
"""

import bisect
import dataclasses
import typing

import numpy as np
from pydrake.systems.framework import LeafSystem

from cpg_drake.config_fields import Field
from cpg_drake.cpg.gaits import GAITS, GetGait

# The gait of a command vector is its index in this tuple.
GAIT_NAMES = tuple(GAITS)


def GaitIndex(gait: str) -> int:
    """The index of a Table I gait in GAIT_NAMES."""
    return GAIT_NAMES.index(GetGait(gait).name)


def GaitName(index) -> str:
    """The gait of a command vector's first entry."""
    k = int(round(float(index)))
    if not 0 <= k < len(GAIT_NAMES):
        raise ValueError(f"gait index {index!r} is not one of "
                         f"0..{len(GAIT_NAMES) - 1} ({GAIT_NAMES})")
    return GAIT_NAMES[k]


@dataclasses.dataclass
class CommandEvent:
    """A run-time change of speed and/or gait at ``time_s``.

    A new gait blends its network, leg offsets, period and coefficients in
    over ``cpg.gait_transition_s`` (from ``time_s``, or with
    ``cpg.gait_switch: phase`` from a moment of the legs' phases within
    one old-gait period after it), a new speed its coefficients over
    ``cpg.transition_s``.
    """

    time_s: float = Field(0.0, "when it takes effect", ge=0)
    speed_mps: typing.Optional[float] = Field(
        None, "the new commanded body speed (null: keep it)")
    gait: typing.Optional[str] = Field(None, "the new gait (null: keep it)",
                                       choices=tuple(GAITS))


class CommandSource(LeafSystem):
    """The commanded gait and speed at each time: piecewise constant, each
    ``CommandEvent`` holding from its time on.

    .. pydrake_system::

        name: CommandSource
        output_ports:
        - command

    Ports:
        command (2): [gait index into ``GAIT_NAMES``, body speed (m/s)].
    """

    def __init__(self, gait: str, speed_mps: float,
                 commands: typing.Sequence[CommandEvent] = ()):
        super().__init__()
        events = sorted(commands, key=lambda c: c.time_s)
        values = [np.array([GaitIndex(gait), float(speed_mps)])]
        times = []
        for c in events:
            value = values[-1].copy()
            if c.gait:
                value[0] = GaitIndex(c.gait)
            if c.speed_mps is not None:
                value[1] = float(c.speed_mps)
            times.append(float(c.time_s))
            values.append(value)
        self._times = times
        self._values = values
        self._command_port = self.DeclareVectorOutputPort(
            "command", 2, self._CalcCommand,
            prerequisites_of_calc={self.time_ticket()})

    def get_command_output_port(self):
        return self._command_port

    @property
    def command_times(self) -> typing.List[float]:
        """The times at which the command changes, in order."""
        return list(self._times)

    def CommandAt(self, t: float) -> np.ndarray:
        """The command in force at time t."""
        # A command at t holds at t itself (events land on it exactly, up
        # to the rounding of their time).
        return self._values[bisect.bisect_right(self._times, t + 1e-9)]

    def _CalcCommand(self, context, output):
        output.SetFromVector(self.CommandAt(context.get_time()))
