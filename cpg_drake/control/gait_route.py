"""Which gaits a run-time gait change goes through (``CpgConfig.gait_routes``,
issue 14).

A blend from one gait to another moves the legs' phase offsets, the
period and the patterns together over ``gait_transition_s``. Out of the
bound and the jump some of those blends carry the body on one foot for
about a cycle and the new gait starts from a yawed or slowed body
(docs/gaits.md, "Out of the bound"); the same pairs through the trot or
the pace start from a gait that keeps two diagonal or lateral feet down.
So a change out of gait F to gait G may go through a third gait V =
``gait_routes.F.via``: the commander blends to V, runs it for
``gait_via_dwell_s`` after that blend ends, then blends to G. A change to
V itself, to a gait of ``gait_routes.F.direct_to``, or out of a gait with
no via (``none``), is direct. A via gait has no via of its own
(no chains), so a change takes at most two blends.

The route is the commander's state (``CpgCommander``): one flag, set while
the gait in force was entered on the way to another, so a context holds
it; ``RouteCommand`` is the rule, pure.
"""

import dataclasses
import typing

import numpy as np

from cpg_drake.config_fields import (Field, Require, RequireChoice,
                                     ValidateFields)
from cpg_drake.control.commands import GaitIndex, GaitName
from cpg_drake.cpg.gaits import GAITS, GetGait

# The ``via`` of a direct change.
NO_VIA = "none"
VIA_CHOICES = (NO_VIA, *GAITS)


@dataclasses.dataclass
class GaitRoute:
    """How the run-time changes out of one gait go."""

    via: str = Field(NO_VIA, "the gait they go through (none: direct)",
                     choices=VIA_CHOICES)
    direct_to: typing.List[str] = Field(
        factory=list, doc="the gaits they go to directly all the same")

    def Validate(self, prefix: str) -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)
        for n, gait in enumerate(self.direct_to):
            RequireChoice(gait, f"{prefix}.direct_to[{n}]", tuple(GAITS))


def _Route(via: str = NO_VIA, direct_to=()):
    return Field(factory=lambda: GaitRoute(via, list(direct_to)),
                 doc="the changes out of this gait")


@dataclasses.dataclass
class GaitRoutesConfig:
    """For each gait, the gait its run-time changes go through (``via``,
    ``none``: direct) and the gaits it changes to directly all the same
    (``direct_to``); see ``cpg_drake.control.gait_route``. Chosen on the
    transition matrix (docs/gaits.md, "Out of the bound and the jump
    through a third gait")."""

    walk: GaitRoute = _Route()
    trot: GaitRoute = _Route()
    pace: GaitRoute = _Route()
    # Jump to bound is direct: both fly with the pairs in phase, and the
    # matrix's jump to bound through the pace passed 3 of 5 (5 of 5 direct).
    jump: GaitRoute = _Route("pace", ["bound"])
    bound: GaitRoute = _Route("trot")
    pronk: GaitRoute = _Route()

    def Via(self, old: str, new: str) -> typing.Optional[str]:
        """The gait a change from ``old`` to ``new`` goes through (None:
        direct, also for a change to the via gait itself)."""
        old, new = GetGait(old).name, GetGait(new).name
        route = getattr(self, old)
        if route.via in (NO_VIA, new, old) or new in route.direct_to:
            return None
        return route.via

    def Validate(self, prefix: str = "cpg.gait_routes") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``):
        a via gait's own changes must be direct."""
        ValidateFields(self, prefix)
        for gait in GAITS:
            via = getattr(self, gait).via
            if via in (NO_VIA, gait):
                continue
            own = getattr(self, via).via
            Require(own in (NO_VIA, via), f"{prefix}.{gait}.via",
                    f"a gait whose own changes are direct ({prefix}.{via}."
                    f"via is {own!r}: no chains)", via)


def RouteCommand(t: float, command, in_force: str, routed: bool,
                 blend_end: float, via: GaitRoutesConfig, dwell_s: float):
    """(command to act on, routed) at a commander event (pure).

    ``command`` is [gait index, speed]; ``in_force`` the gait in force;
    ``routed`` whether it was entered on the way to another gait;
    ``blend_end`` when its blend ends. Toward gait G out of F: the via
    gait V of the pair if there is one (routed from then), else G, but
    not before ``dwell_s`` after the blend into a gait entered as a via
    (held there, still routed). The speed is always the command's.
    """
    command = np.asarray(command, dtype=float)
    new = GaitName(command[0])
    if new == GetGait(in_force).name:
        return command, False
    through = via.Via(in_force, new)
    if through is not None:
        return np.array([float(GaitIndex(through)), command[1]]), True
    if routed and t < blend_end + dwell_s - 1e-9:
        return np.array([float(GaitIndex(in_force)), command[1]]), True
    return command, False


def _RoutedChanges(via: GaitRoutesConfig, start: str, changes):
    """(time, via gait) of each routed change in ``changes``, (time, gait)
    pairs in command order, from the gait ``start``."""
    out = []
    old = GetGait(start).name
    for t, g in changes:
        new = GetGait(g).name
        through = via.Via(old, new) if new != old else None
        if through is not None:
            out.append((t, through))
        old = new
    return out


def RoutedGaits(via: GaitRoutesConfig, start: str,
                gaits: typing.Sequence[str]) -> typing.List[str]:
    """The via gaits the changes from ``start`` through the gaits
    ``gaits`` (in command order) go through, in order of first use."""
    vias = [v for _, v in _RoutedChanges(via, start,
                                         ((None, g) for g in gaits))]
    return list(dict.fromkeys(vias))


def RouteChecksFrom(via: GaitRoutesConfig, start: str,
                    commands) -> typing.Optional[float]:
    """The time of the first gait command (``CommandEvent``s, from the
    gait ``start``) that goes through a via gait: from then the commander
    looks every ``gait_switch_check_s`` for the end of the via's dwell
    (None: no command is routed)."""
    routed = _RoutedChanges(via, start, (
        (float(c.time_s), c.gait)
        for c in sorted(commands, key=lambda c: c.time_s) if c.gait))
    return routed[0][0] if routed else None
