"""§III-A: the k vector. The CPG units' targets loaded from the k-library.

The paper controls the legs' motion through the vector k of the pattern
q(t, k) (stride, speed, ...): the Fourier coefficients of the joint
patterns are computed offline over a grid of k and loaded into the CPG
units at run time. The ``CpgCommander`` does that loading. For the
commanded gait it takes the gait's network, leg offsets (Table I) and
period, and each unit's coefficients from the gait's k-library at
k = (stride speed, step height), per leg: the supervisor may stride the
right legs faster than the left ones to turn. It blends the units to new
targets (C¹, ``cpg_drake.cpg.params.Retarget``) whenever the command or
the supervisor's stride adjustment changes:

* a speed command: the coefficients, over ``CpgConfig.transition_s``;
* a gait command: network, leg offsets, period and coefficients, over
  ``gait_transition_s`` (a stride adjustment in that blend ends with it);
  the leg offsets are the new gait's Table I ones or, with
  ``gait_offsets: least_shift``, those turned by the common rotation that
  moves the legs least (``cpg_drake.cpg.phase_coupling.LeastShiftOffsets``);
* a stride adjustment: the coefficients, over ``HeadingConfig.transition_s``
  (passed as ``stride_transition_s``).

With ``speed_calibration`` the stride speed for a commanded body speed v
is the gait's measured inverse s(v) (``cpg_drake.robot.speed_calibration``)
rather than v itself; the supervisor's boost adds to s(v), and at a gait
command the boost carries over onto the new gait's s(v).

A gait command is taken in at its time (``gait_switch: immediate``) or,
with ``gait_switch: phase``, at the moment of the legs' phases that
``cpg_drake.control.gait_switch`` chooses (within one old-gait period,
looked at every ``gait_switch_check_s``); until then the old gait and its
speed run on.

At start the robot steps in place (the speed-0 entry) and the coefficients
blend to the commanded speed over ``startup_s``. Everything it holds is
discrete state, changed only by its events (at each command time and every
``update_period_s``, the supervisor's rate), so a context holds the whole
run's state.
"""

import dataclasses
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.control.commands import GAIT_NAMES, GaitIndex, GaitName
from cpg_drake.control.gait_route import (GaitRoutesConfig, RouteChecksFrom,
                                          RouteCommand)
from cpg_drake.control.gait_switch import SwitchNow, SwitchPhases
from cpg_drake.cpg.gaits import GAITS, GetGait
from cpg_drake.cpg.hopf import HopfParams, ReflexRate
from cpg_drake.cpg.params import (CpgParams, MakeTargets, NeuronSigns,
                                  OffsetsAt, PackNetwork, Retarget,
                                  StackedCoefficients, WithSigns)
from cpg_drake.cpg.phase_coupling import GaitPhase, LeastShiftOffsets
from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
from cpg_drake.robot.klibrary import GAIT_MOTIONS, KLibrary, LoadKLibrary
from cpg_drake.robot.model import JOINT_TYPES
from cpg_drake.robot.speed_calibration import LoadSpeedCalibrations
from cpg_drake.config_fields import Field, ValidateFields

# Legs on each side, for steering (indices into LEGS = LF, RF, LH, RH).
LEFT_LEGS = [0, 2]
RIGHT_LEGS = [1, 3]

# Far beyond any run: a periodic event with this period fires once.
_ONCE = 1e9

# The CPG models a scenario can run (``CpgConfig.model``).
CPG_MODELS = ("tran2009", "hopf")

# The leg offsets a gait command blends to (``CpgConfig.gait_offsets``).
GAIT_OFFSETS = ("table", "least_shift")

# When a gait command is taken in (``CpgConfig.gait_switch``).
GAIT_SWITCHES = ("immediate", "phase")


@dataclasses.dataclass
class HopfConfig:
    """The Hopf oscillators of ``cpg.model: hopf`` (``cpg_drake.cpg.hopf``,
    docs/hopf.md); the patterns, the period, the leg offsets and the reflex
    rate are the paper's units'."""

    coupling: float = Field(0.25, "w, the phase coupling of every pair of "
                            "legs (stronger: faster gait transitions, but "
                            "the phase lags drift further from Table I "
                            "when the duty factor is not 0.5)", unit="1/s",
                            ge=0)
    convergence: float = Field(50.0, "α of the amplitude equation",
                               unit="1/s", gt=0)
    duty_rate_per_s: float = Field(6.0, "k of the duty factor's critically "
                                   "damped filter on a gait change (95% in "
                                   "4.7/k)", gt=0)

    def Validate(self, prefix: str = "cpg.hopf") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class CpgConfig:
    """The CPG units and the leg motions they run.

    The hip roll pattern is nearly constant (|a_1| < 0.01), so its κ is
    ``reflex_gain_floor``; 0.2 keeps a 0.3 rad reflex step within ~1.5 of
    the neurons' unit cycle.
    """

    model: str = Field("tran2009", "the CPG model: the paper's four units "
                       "(tran2009) or coupled Hopf oscillators on the same "
                       "patterns (hopf, docs/hopf.md)", choices=CPG_MODELS)
    gait: str = Field("trot", "the Table I gait", choices=GAIT_NAMES)
    gait_controller: bool = Field(True, "start from the controller the "
                                  "gait is designed with (GaitMotion."
                                  "controller: the pace, bound, jump and "
                                  "pronk run the modules beyond the paper) "
                                  "under the scenario's own settings")
    network: str = Field("trained", "the shipped RTRL network or the "
                         "constructed one", choices=("trained", "constructed"))
    step_height_m: float = Field(0.08, "swing height, the second entry of "
                                 "the k vector", gt=0)
    regulation_gain: float = Field(2.0, "c of Eq. 5", unit="", ge=0)
    reflex_gain_floor: float = Field(0.2, "smallest neuron-to-output gain "
                                     "|κ| (rad)", unit="rad", gt=0)
    transition_s: float = Field(1.0, "blend time of run-time speed "
                                "commands", ge=0)
    # Measured over the 30 ordered pairs of the six gaits at 0.5 m/s: with
    # 1 s the legs run 2-3 cycles with phase relations between the two
    # gaits' and the robot nearly stops (slowest 1 s mean 0.04-0.22 m/s
    # into the bound and the jump); with 0.4 s (about one cycle)
    # 0.23-0.47 m/s, walk to bound excepted (docs/gaits.md).
    gait_transition_s: float = Field(0.4, "blend time of run-time gait "
                                     "commands (network, leg offsets, "
                                     "period and patterns)", ge=0)
    gait_switch: str = Field("immediate", "when a gait command is taken "
                             "in: at its time (immediate) or at the moment "
                             "of the legs' phases at which the legs that "
                             "must shift are in swing at mid-blend (phase, "
                             "within one old-gait period; cpg_drake.control."
                             "gait_switch, docs/gaits.md)",
                             choices=GAIT_SWITCHES)
    gait_switch_check_s: float = Field(0.01, "how often a pending gait "
                                       "command is looked at: the legs' "
                                       "phases (gait_switch: phase) and "
                                       "the end of a via gait's dwell "
                                       "(gait_routes)", gt=0)
    # Measured over the 150 runs of the transition matrix (docs/gaits.md):
    # turned, the transition time of the runs that pass both ways falls
    # from 0.59 to 0.24 s (46 shorter, 9 longer) and 120 pass against 116.
    gait_offsets: str = Field(
        "least_shift", "the leg offsets a gait command blends to: the "
        "new gait's Table I offsets, each leg the shortest way round "
        "(table), or those turned by the common rotation that makes the "
        "legs' largest move least (least_shift: the same phase "
        "relations; trot to bound moves every leg a quarter cycle instead "
        "of two legs half a cycle; "
        "cpg_drake.cpg.phase_coupling.LeastShiftOffsets; the Hopf "
        "oscillators couple relative phases only, so either is the same "
        "to them)",
        choices=GAIT_OFFSETS)
    # Measured over the 150 runs of the transition matrix (docs/gaits.md,
    # "Out of the bound and the jump through a third gait").
    gait_routes: GaitRoutesConfig = Field(
        factory=GaitRoutesConfig, doc="how each gait's run-time changes go: "
        "through which gait, and to which gaits directly all the same "
        "(cpg_drake.control.gait_route)")
    gait_via_dwell_s: float = Field(0.4, "how long a via gait runs after "
                                    "its blend before the blend to the "
                                    "commanded gait starts", ge=0)
    startup_s: float = Field(1.5, "time over which the speed ramps from 0 "
                             "to speed_mps", ge=0)
    # Off by default: the default controller's trot and walk (and every
    # figure measured with them) stride at the commanded speed; next.yaml
    # (the flight gaits' and the pace's controller) switches it on.
    speed_calibration: bool = Field(
        False, "stride at the speed the gait's measured calibration says "
        "makes the commanded body speed (models/library/"
        "speed_calibration.json, scripts/calibrate_speeds.py); off: "
        "stride at the commanded speed")
    speed_calibration_file: typing.Optional[str] = Field(
        None, "the calibration file speed_calibration reads, as "
        "scripts/calibrate_speeds.py --write FILE writes it (e.g. for a "
        "controller of one's own; null: the shipped models/library/"
        "speed_calibration.json)")
    interpolate_library: bool = Field(True, "interpolate between k-library "
                                      "entries (false: the nearest, as in "
                                      "the paper)")
    hopf: HopfConfig = Field(factory=HopfConfig, doc="the Hopf oscillators "
                             "(with model: hopf)")

    @property
    def least_shift(self) -> bool:
        """Whether a gait command turns the new offsets to move the legs
        least (``gait_offsets: least_shift``)."""
        return self.gait_offsets == "least_shift"

    def Validate(self, prefix: str = "cpg") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``);
        the speed and step height are checked against the gait's k-library
        by the scenario, which knows the speeds."""
        ValidateFields(self, prefix)


def LibraryCoefficients(library: KLibrary, speed: float, step_height: float,
                        speed_difference: float = 0.0,
                        interpolate: bool = True):
    """(a, b), each (4 joint types, 4 legs, N+1): the coefficients at
    k = (speed, step height), with the right legs at speed + Δ/2 and the
    left at speed - Δ/2 for a speed difference Δ, clipped to the library's
    speed range."""
    lo, hi = library.speed_range
    a, b = library.Coefficients(speed, step_height, interpolate)
    half = 0.5 * speed_difference
    if half != 0.0:
        a, b = a.copy(), b.copy()
        for legs, v in ((LEFT_LEGS, speed - half), (RIGHT_LEGS, speed + half)):
            a_s, b_s = library.Coefficients(float(np.clip(v, lo, hi)),
                                            step_height, interpolate)
            a[:, legs], b[:, legs] = a_s[:, legs], b_s[:, legs]
    return a, b


def StrideCalibrations(config: CpgConfig, gaits=()) -> dict | None:
    """gait -> SpeedCalibration for ``config.gait`` and ``gaits`` with
    ``config.speed_calibration`` (None without); raises naming a gait
    that has no calibration."""
    if not config.speed_calibration:
        return None
    calibrations = LoadSpeedCalibrations(config.speed_calibration_file)
    for g in dict.fromkeys([config.gait, *gaits]):
        if GetGait(g).name not in calibrations:
            raise ValueError(f"cpg.speed_calibration: no calibration for "
                             f"the {GetGait(g).name} (run scripts/"
                             f"calibrate_speeds.py --gaits "
                             f"{GetGait(g).name})")
    return calibrations


def StrideSpeed(calibrations: dict | None, gait: str, speed: float) -> float:
    """The stride speed for the body speed ``speed`` in ``gait``: the
    speed itself without calibrations (``StrideCalibrations``)."""
    if calibrations is None:
        return speed
    return calibrations[GetGait(gait).name].Stride(speed)


def MakeCpgParams(config: CpgConfig, speed: float,
                  library: KLibrary | None = None) -> typing.List[CpgParams]:
    """CpgParams for the four joint types: the k-library coefficients of
    ``config.gait`` at the stride speed for ``speed`` and the gait's
    shipped network."""
    gait = GetGait(config.gait)
    library = library or LoadKLibrary(gait.name)
    stride = StrideSpeed(StrideCalibrations(config), gait.name, speed)
    a, b = library.Coefficients(stride, config.step_height_m,
                                config.interpolate_library)
    network = LoadGaitNetwork(gait.name, config.network, library.period)
    return [CpgParams(network=network, a=a[k], b=b[k], period=library.period,
                      phase_offsets=gait.phase_offsets,
                      regulation_gain=config.regulation_gain,
                      reflex_gain_floor=config.reflex_gain_floor)
            for k in range(len(JOINT_TYPES))]


def MakeHopfParams(config: CpgConfig, params: typing.Sequence[CpgParams],
                   duty_factors: typing.Optional[dict] = None) -> HopfParams:
    """The Hopf oscillators' parameters for ``config`` (``config.hopf``):
    the duty factor of ``config.gait``'s k-library at start, every gait's
    (``duty_factors`` by gait name, e.g. the commander's libraries',
    otherwise ``GAIT_MOTIONS``'), and the reflex rate λ of the paper's
    units built with ``params``."""
    duty_factors = dict(duty_factors or {})
    gait = GetGait(config.gait).name
    if gait not in duty_factors:
        duty_factors[gait] = LoadKLibrary(gait).duty_factor
    duties = tuple(float(duty_factors.get(g, GAIT_MOTIONS[g].duty_factor))
                   for g in GAITS)
    return HopfParams(duty_factor=duty_factors[gait],
                      reflex_rate_per_s=ReflexRate(params[0]),
                      convergence=config.hopf.convergence,
                      coupling=config.hopf.coupling, duty_factors=duties,
                      duty_rate_per_s=config.hopf.duty_rate_per_s)


def GaitSwitchPhases(config: CpgConfig, old: KLibrary,
                     new: KLibrary) -> np.ndarray:
    """The common phases of gait ``old`` at which a blend to ``new`` may
    start (``gait_switch.SwitchPhases`` with the k-libraries' duty factors
    and periods; empty: no moment is better, at once)."""
    return SwitchPhases(GetGait(old.gait).phase_offsets,
                        GetGait(new.gait).phase_offsets, old.duty_factor,
                        new.duty_factor, old.period, new.period,
                        config.gait_transition_s,
                        least_shift=config.least_shift)


def PhaseChecksFrom(config: CpgConfig, commands) -> typing.Optional[float]:
    """With ``gait_switch: phase``, the time of the first gait command
    (``CommandEvent``s) that may wait for the legs' phases, from which the
    commander checks them (None: immediate, or no command waits: then
    every gait command is taken in at its time, as immediate)."""
    if config.gait_switch != "phase":
        return None
    gait = GetGait(config.gait).name
    for c in sorted(commands, key=lambda c: c.time_s):
        if not c.gait or GetGait(c.gait).name == gait:
            continue
        new = GetGait(c.gait).name
        if GaitSwitchPhases(config, LoadKLibrary(gait),
                            LoadKLibrary(new)).size:
            return float(c.time_s)
        gait = new
    return None


def CommanderChecksFrom(config: CpgConfig,
                        commands) -> typing.Optional[float]:
    """When the commander starts its checks every ``gait_switch_check_s``:
    at the first gait command that waits for the legs' phases
    (``PhaseChecksFrom``) or goes through a via gait (``gait_route.
    RouteChecksFrom``: the end of the via's dwell); None: neither."""
    times = [t for t in (PhaseChecksFrom(config, commands),
                         RouteChecksFrom(config.gait_routes, config.gait,
                                         commands)) if t is not None]
    return min(times) if times else None


class CpgCommander(LeafSystem):
    """The k vector and the CPG units' targets (see the module).

    .. pydrake_system::

        name: CpgCommander
        input_ports:
        - command
        - stride_adjustment
        - gait_phase
        output_ports:
        - targets_hip_roll
        - targets_hip_pitch
        - targets_knee
        - targets_ankle
        - k_vector
        - duty_factor
        - gait_blend

    Ports:
        command (2): [gait index, commanded speed (m/s)] (``CommandSource``).
        stride_adjustment (2): [speed boost, right-minus-left speed
            difference] (m/s) (``WalkingSupervisor``); unconnected: zero.
        gait_phase (4): each leg's gait phase in [0, 1) (``CpgUnit``'s
            ``phase``); read only with ``gait_switch: phase`` while a gait
            command waits.
        targets_<joint> (``TargetsSize(N)``): unit k's targets vector.
        k_vector (4): [gait index, commanded speed, stride speed, speed
            difference] now in force.
        duty_factor (1): the stance fraction β of the pattern now running:
            the gait's, blended (smoothstep, as the patterns) over
            ``gait_transition_s`` after a gait command.
        gait_blend (3): [gait index in force, when its blend ends (s;
            -1 before any gait change), the gait index the commander is
            heading for now: the command's, or the via gait on the way
            to it, or the gait in force while a via gait dwells
            (``cpg.gait_routes``)].
    """

    def __init__(self, config: CpgConfig, params: typing.Sequence[CpgParams],
                 speed_mps: float, gaits: typing.Iterable[str] = (),
                 update_period_s: typing.Optional[float] = None,
                 command_times: typing.Sequence[float] = (),
                 stride_transition_s: float = 0.2,
                 checks_from_s: typing.Optional[float] = None):
        """
        Args:
            config: The CPG config (gait, step height, transitions, ...).
            params: The four units' parameters (``MakeCpgParams``); their
                a_1 signs fix the neuron gains' signs, as in the units.
            speed_mps: The commanded speed at start.
            gaits: Further gaits the commands may switch to (their
                libraries and networks are loaded now, not in an event).
            update_period_s: How often to look at the stride adjustment
                (the supervisor's period); None: only at command times.
            command_times: When the command changes (``CommandSource``).
            checks_from_s: When the commander starts checking the legs'
                phases (``gait_switch: phase``) and the end of a via
                gait's dwell (``cpg.gait_routes``), every
                ``gait_switch_check_s`` (``CommanderChecksFrom``; None: no
                checks, a waiting gait command is looked at only at the
                command times and the supervisor's ticks).
        """
        super().__init__()
        if len(params) != len(JOINT_TYPES):
            raise ValueError(f"CpgCommander needs one CpgParams per joint "
                             f"type {JOINT_TYPES}, got {len(params)}")
        self._config = config
        self._stride_transition_s = float(stride_transition_s)
        gait = GetGait(config.gait).name
        self._libraries = {}
        self._networks = {}
        self._calibrations = StrideCalibrations(config, gaits)
        for g in dict.fromkeys([gait, *gaits]):
            library = LoadKLibrary(g)
            self._libraries[g] = library
            self._networks[g] = LoadGaitNetwork(g, config.network,
                                                library.period)
        initial = [MakeTargets(p) for p in params]
        self._num_harmonics = params[0].num_harmonics
        # Step in place, then blend to the commanded speed over startup_s.
        a0, b0 = LibraryCoefficients(self._libraries[gait], 0.0,
                                     config.step_height_m,
                                     interpolate=config.interpolate_library)
        stride = StrideSpeed(self._calibrations, gait, speed_mps)
        a1, b1 = LibraryCoefficients(self._libraries[gait], stride,
                                     config.step_height_m,
                                     interpolate=config.interpolate_library)
        targets = []
        for k, P in enumerate(initial):
            P = Retarget(P, 0.0, 0.0, StackedCoefficients(a0[k], b0[k]))
            targets.append(Retarget(P, 0.0, config.startup_s,
                                    StackedCoefficients(a1[k], b1[k])))
        self._command_port = self.DeclareVectorInputPort("command", 2)
        self._adjustment_port = self.DeclareVectorInputPort(
            "stride_adjustment", 2)
        self._k = self.DeclareDiscreteState(BasicVector(
            [GaitIndex(gait), speed_mps, stride, 0.0]))
        self._seen = self.DeclareDiscreteState(BasicVector([0.0, 0.0]))
        self._targets = [self.DeclareDiscreteState(BasicVector(P))
                         for P in targets]
        self._targets_ports = [
            self.DeclareStateOutputPort(f"targets_{joint}", index)
            for joint, index in zip(JOINT_TYPES, self._targets)]
        self._k_port = self.DeclareStateOutputPort("k_vector", self._k)
        # [β before, β after, blend start, blend time] of the last gait
        # change.
        beta = self._libraries[gait].duty_factor
        self._duty = self.DeclareDiscreteState(BasicVector(
            [beta, beta, 0.0, 0.0]))
        self._duty_port = self.DeclareVectorOutputPort(
            "duty_factor", 1, self._CalcDutyFactor,
            prerequisites_of_calc={self.time_ticket(),
                                   self.discrete_state_ticket(self._duty)})
        # [commanded gait seen, when it was first seen, the common phase
        # at the last check (NaN: none)]: a gait command waits from then
        # (``gait_switch: phase``).
        self._switch = self.DeclareDiscreteState(BasicVector(
            [GaitIndex(gait), 0.0, np.nan]))
        self._gait_phase_port = self.DeclareVectorInputPort("gait_phase", 4)
        # [1 while the gait in force was entered on the way to another
        # (``cpg.gait_routes``)].
        self._route = self.DeclareDiscreteState(BasicVector([0.0]))
        self._gait_blend_port = self.DeclareVectorOutputPort(
            "gait_blend", 3, self._CalcGaitBlend)
        self._phase_switch = config.gait_switch == "phase"
        # The common phases at which each pair's blend may start.
        self._switch_phases = {
            (old, new): GaitSwitchPhases(config, self._libraries[old],
                                         self._libraries[new])
            for old in self._libraries for new in self._libraries
            if old != new} if self._phase_switch else {}
        self._update_period_s = update_period_s
        self._command_times = sorted(set(float(t) for t in command_times))
        self._checks = checks_from_s is not None
        if self._checks:
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=config.gait_switch_check_s,
                offset_sec=float(checks_from_s),
                update=self._Update)
        if update_period_s is not None:
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=update_period_s, offset_sec=update_period_s,
                update=self._Update)
        for t in sorted(set(command_times)):
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=_ONCE, offset_sec=float(t), update=self._Update)

    # --- Ports. ---

    def get_command_input_port(self):
        return self._command_port

    def get_stride_adjustment_input_port(self):
        return self._adjustment_port

    def get_targets_output_port(self, k: int):
        """The targets of unit k (JOINT_TYPES[k])."""
        return self._targets_ports[k]

    def get_k_vector_output_port(self):
        return self._k_port

    def get_duty_factor_output_port(self):
        return self._duty_port

    def get_gait_phase_input_port(self):
        return self._gait_phase_port

    def get_gait_blend_output_port(self):
        return self._gait_blend_port

    # --- Queries. ---

    @property
    def gaits(self) -> typing.List[str]:
        """The gaits whose libraries and networks are loaded."""
        return list(self._libraries)

    @property
    def phase_switch(self) -> bool:
        """Whether a gait command waits for the legs' phases
        (``gait_switch: phase``)."""
        return self._phase_switch

    @property
    def checks(self) -> bool:
        """Whether the commander looks every ``gait_switch_check_s`` (for
        the legs' phases or the end of a via gait's dwell)."""
        return self._checks

    @property
    def gait_transition_s(self) -> float:
        """The blend time of a gait command (``CpgConfig``)."""
        return float(self._config.gait_transition_s)

    def Library(self, gait: str) -> KLibrary:
        """The k-library of ``gait``, if the commander loaded it."""
        return self._libraries[GetGait(gait).name]

    def Gait(self, context) -> str:
        """The gait in force in ``context`` (the commander's own context)."""
        return GaitName(context.get_discrete_state(self._k).get_value()[0])

    def KVector(self, context) -> dict:
        """The k vector in force: gait, commanded speed, stride speed and
        speed difference."""
        k = context.get_discrete_state(self._k).get_value()
        return {"gait": GaitName(k[0]), "command_mps": float(k[1]),
                "stride_mps": float(k[2]),
                "speed_difference_mps": float(k[3])}

    # --- The update. ---

    def Step(self, t: float, command, adjustment, k_vector, seen, targets,
             gait_blend_end: float = -np.inf):
        """One event (pure): the new k vector, seen adjustment and targets.

        A gait or speed command is applied first, then a changed stride
        adjustment (as the supervisor ticks after the command at the same
        time). ``gait_blend_end``: when the last gait change's blend ends
        (a stride adjustment before then blends until then).
        """
        c = self._config
        gait = GaitName(k_vector[0])
        command_mps, stride, difference = (float(v) for v in k_vector[1:])
        new_gait = GaitName(command[0])
        new_speed = float(command[1])
        targets = list(targets)
        if new_gait != gait:
            if new_gait not in self._libraries:
                raise RuntimeError(
                    f"CpgCommander: gait {new_gait!r} was not loaded (pass "
                    f"it in ``gaits`` when building)")
            library = self._libraries[new_gait]
            lo, hi = library.speed_range
            speed_changed = new_speed != command_mps
            old_base = StrideSpeed(self._calibrations, gait, command_mps)
            command_mps = float(np.clip(new_speed, lo, hi))
            base = StrideSpeed(self._calibrations, new_gait, command_mps)
            # The new gait's stride for the command; the boost on the old
            # stride carries over (as a shift of its base: without a
            # calibration the stride is kept as it is).
            stride = self._ClipSpeed(new_gait, base if speed_changed
                                     else stride + (base - old_base))
            gait = new_gait
            network = PackNetwork(self._networks[gait], library.period)
            offsets = GetGait(gait).phase_offsets
            if c.least_shift:
                offsets = LeastShiftOffsets(OffsetsAt(targets[0], t),
                                            offsets)
            a, b = self._Coefficients(gait, stride, difference)
            targets = [Retarget(P, t, c.gait_transition_s,
                                StackedCoefficients(a[k], b[k]), offsets,
                                network) for k, P in enumerate(targets)]
            gait_blend_end = t + c.gait_transition_s
            # The neuron gains' signs a run of the new gait starts with (a
            # near-zero a_1 of the other sign makes another motion: the
            # bound with the trot's runs 0.68 m/s against 0.55 at 0.5
            # m/s); the units take them in at their next event, θ kept
            # continuous (``CpgUnit``).
            a_start, _ = self._Coefficients(gait, StrideSpeed(
                self._calibrations, gait, command_mps), 0.0)
            targets = [WithSigns(P, NeuronSigns(a_start[k][:, 1]))
                       for k, P in enumerate(targets)]
        elif new_speed != command_mps:
            command_mps = new_speed
            stride = self._ClipSpeed(gait, StrideSpeed(
                self._calibrations, gait, new_speed))
            a, b = self._Coefficients(gait, stride, difference)
            targets = [Retarget(P, t, c.transition_s,
                                StackedCoefficients(a[k], b[k]))
                       for k, P in enumerate(targets)]
        boost, new_difference = (float(v) for v in adjustment)
        if boost != seen[0] or new_difference != seen[1]:
            seen = np.array([boost, new_difference])
            stride = self._ClipSpeed(gait, StrideSpeed(
                self._calibrations, gait, command_mps) + boost)
            difference = new_difference
            a, b = self._Coefficients(gait, stride, difference)
            # During a gait change the patterns keep pace with the leg
            # offsets and the network (a 0.2 s stride blend would bring in
            # the new gait's patterns while the legs' phases are still
            # the old gait's).
            duration = max(self._stride_transition_s, gait_blend_end - t)
            targets = [Retarget(P, t, duration,
                                StackedCoefficients(a[k], b[k]))
                       for k, P in enumerate(targets)]
        k_vector = np.array([GaitIndex(gait), command_mps, stride,
                             difference])
        return k_vector, np.asarray(seen, dtype=float), targets

    def PhaseCommand(self, t: float, command, k_vector, switch, phase):
        """(command to act on, new switch state) at an event with
        ``gait_switch: phase`` (pure): a command whose gait differs from
        the one in force is held back, the old gait and speed kept, until
        ``gait_switch.SwitchNow`` takes it in. ``switch``: [commanded gait
        seen, when first seen, the common phase at the last check (NaN:
        none)]; ``phase``: the legs' phases, or a callable that returns
        them (read only while a command waits)."""
        command = np.asarray(command, dtype=float)
        switch = np.array(switch, dtype=float)
        new = int(round(float(command[0])))
        if new != int(round(switch[0])):
            switch = np.array([float(new), float(t), np.nan])
        in_force = int(round(float(k_vector[0])))
        if new == in_force:
            switch[2] = np.nan
            return command, switch
        old_gait, new_gait = GaitName(in_force), GaitName(new)
        if new_gait not in self._libraries:
            return command, switch   # Step names the missing gait
        phase = phase() if callable(phase) else phase
        common = GaitPhase(phase, GetGait(old_gait).phase_offsets)
        if SwitchNow(t, switch[1], common, switch[2],
                     self._switch_phases[(old_gait, new_gait)],
                     self._libraries[old_gait].period,
                     self._config.gait_switch_check_s):
            switch[2] = np.nan
            return command, switch
        switch[2] = common
        return np.array([float(k_vector[0]), float(k_vector[1])]), switch

    def LooksAtAdjustment(self, t: float) -> bool:
        """Whether an event at t takes in a changed stride adjustment: at
        the supervisor's ticks and the command times, not at the phase
        checks between them (which would take it in sooner than without
        them)."""
        if not self._checks:
            return True
        if any(abs(t - c) < 1e-7 for c in self._command_times):
            return True
        period = self._update_period_s
        if period is None:
            return False
        n = round(t / period)
        return n >= 1 and abs(t - n * period) < 1e-7

    @staticmethod
    def DutyFactorAt(duty_state, t: float) -> float:
        """β at time t from the state [β before, β after, start, blend
        time] (the smoothstep 3u² - 2u³ of the pattern blends)."""
        before, after, start, duration = (float(v) for v in duty_state)
        if duration <= 0.0:
            return after if t >= start else before
        u = min(max((t - start) / duration, 0.0), 1.0)
        return before + (after - before) * u * u * (3.0 - 2.0 * u)

    def _CalcDutyFactor(self, context, output):
        output.SetAtIndex(0, self.DutyFactorAt(
            context.get_discrete_state(self._duty).get_value(),
            context.get_time()))

    def _CalcGaitBlend(self, context, output):
        end = self._GaitBlendEnd(context)
        in_force = context.get_discrete_state(self._k).get_value()[0]
        heading, _ = self._RouteCommand(context)
        output.SetFromVector([in_force, end if np.isfinite(end) else -1.0,
                              heading[0]])

    def _RouteCommand(self, context):
        """(command to act on, routed) now (``gait_route.RouteCommand``)."""
        k = context.get_discrete_state(self._k).get_value()
        return RouteCommand(
            context.get_time(), self._command_port.Eval(context),
            GaitName(k[0]),
            bool(context.get_discrete_state(self._route).get_value()[0]),
            self._GaitBlendEnd(context), self._config.gait_routes,
            self._config.gait_via_dwell_s)

    def _GaitPhase(self, context):
        if not self._gait_phase_port.HasValue(context):
            raise RuntimeError("CpgCommander: gait_switch: phase needs the "
                               "gait_phase input connected")
        return self._gait_phase_port.Eval(context)

    def _GaitBlendEnd(self, context) -> float:
        """When the last gait change's blend ends (-inf: no change yet)."""
        _, _, start, duration = context.get_discrete_state(
            self._duty).get_value()
        return float(start + duration) if duration > 0.0 else -np.inf

    def _ClipSpeed(self, gait, speed):
        lo, hi = self._libraries[gait].speed_range
        return float(np.clip(speed, lo, hi))

    def _Coefficients(self, gait, stride, difference):
        return LibraryCoefficients(
            self._libraries[gait], stride, self._config.step_height_m,
            difference, self._config.interpolate_library)

    def _Update(self, context, discrete_state):
        t = context.get_time()
        seen = context.get_discrete_state(self._seen).get_value()
        if not self.LooksAtAdjustment(t):
            adjustment = seen
        elif self._adjustment_port.HasValue(context):
            adjustment = self._adjustment_port.Eval(context)
        else:
            adjustment = np.zeros(2)
        command, routed = self._RouteCommand(context)
        discrete_state.get_mutable_vector(self._route).SetAtIndex(
            0, float(routed))
        k_now = context.get_discrete_state(self._k).get_value()
        if self._phase_switch:
            command, switch = self.PhaseCommand(
                t, command, k_now,
                context.get_discrete_state(self._switch).get_value(),
                lambda: self._GaitPhase(context))
            discrete_state.get_mutable_vector(self._switch).SetFromVector(
                switch)
        k_vector, seen, targets = self.Step(
            t, command, adjustment, k_now, seen,
            [context.get_discrete_state(i).get_value()
             for i in self._targets], self._GaitBlendEnd(context))
        old_gait = k_now[0]
        if int(round(k_vector[0])) != int(round(old_gait)):
            t = context.get_time()
            beta = self.DutyFactorAt(
                context.get_discrete_state(self._duty).get_value(), t)
            discrete_state.get_mutable_vector(self._duty).SetFromVector(
                [beta, self._libraries[GaitName(k_vector[0])].duty_factor, t,
                 self._config.gait_transition_s])
        discrete_state.get_mutable_vector(self._k).SetFromVector(k_vector)
        discrete_state.get_mutable_vector(self._seen).SetFromVector(seen)
        for index, P in zip(self._targets, targets):
            discrete_state.get_mutable_vector(index).SetFromVector(P)
