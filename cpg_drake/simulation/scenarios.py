"""Scenarios: everything a run needs, as one dataclass of Drake config
structs and our own configs, loaded with Drake's ``yaml_load_typed`` (so an
unknown or mistyped key is an error), from named scenarios in one YAML file
(``models/scenarios.yaml``) plus an optional ``--scenario-text`` override,
as in Drake's ``examples/hardware_sim``.
"""

import dataclasses
import math
import typing
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from cpg_drake.cpg.gaits import GAITS
from cpg_drake.resources import ModelsDir
from cpg_drake.robot.model import RobotConfig
from cpg_drake.control.state_analysis import ReflexConfig
from cpg_drake.control.supervisor import HeadingConfig, SpeedControlConfig
from cpg_drake.robot.terrain import TerrainConfig


# The CpgUnit implementations a scenario may choose (``cpg.implementation``).
CPG_IMPLEMENTATIONS = ("leaf_system", "primitives")


@dataclasses.dataclass
class CpgConfig:
    """The CPG units and the leg motions they run.

    Attributes:
        gait: A Table I gait.
        network: "trained" (shipped RTRL network) or "constructed".
        step_height_m: Swing height, the second entry of k.
        regulation_gain: c of Eq. 5.
        reflex_gain_floor: Smallest neuron-to-output gain |κ| (rad). The
            hip roll pattern is nearly constant (|a_1| < 0.01), so its κ is
            the floor; 0.2 keeps a 0.3 rad reflex step within ~1.5 of the
            neurons' unit cycle.
        transition_s: Blending time of run-time speed/gait changes.
        startup_s: The speed ramps from 0 to ``speed_mps`` over this time.
        interpolate_library: Bilinear interpolation between k-library
            entries (False: the nearest entry, as in the paper).
        implementation: "leaf_system" (default): each unit is a
            ``CpgUnit`` LeafSystem (its arithmetic compiled with numba);
            "primitives": ``cpg_unit_primitives.PrimitivesCpgUnit``, the
            same equations as a Diagram of Drake C++ primitives (no Python
            per step, but no faster in the closed loop; see ``bench``).
    """

    gait: str = "trot"
    network: str = "trained"
    step_height_m: float = 0.08
    regulation_gain: float = 2.0
    reflex_gain_floor: float = 0.2
    transition_s: float = 1.0
    startup_s: float = 1.5
    interpolate_library: bool = True
    implementation: str = "leaf_system"


@dataclasses.dataclass
class CommandEvent:
    """A run-time change of speed and/or gait at ``time_s``."""

    time_s: float = 0.0
    speed_mps: typing.Optional[float] = None
    gait: typing.Optional[str] = None


@dataclasses.dataclass
class PushEvent:
    """A horizontal force on the body (§IV: 2000 N on the left side).

    Attributes:
        time_s: Start of the push.
        force_N: Magnitude.
        duration_s: Length (the paper gives none; 0.1 s = 200 N·s).
        direction_deg: Direction the force points, in the world x-y plane
            from +x; -90 pushes toward -y (right), i.e. it is applied on
            the robot's left side.
        gait_phase: If set (in [0, 1)), the push starts at the first time
            at or after ``time_s`` at which leg LF's gait phase equals it.
    """

    time_s: float = 4.0
    force_N: float = 2000.0
    duration_s: float = 0.1
    direction_deg: float = -90.0
    gait_phase: typing.Optional[float] = None


@dataclasses.dataclass
class InitialConfig:
    """Where the robot starts."""

    x_m: float = 0.0
    y_m: float = 0.0


@dataclasses.dataclass
class FallConfig:
    """When a run counts as a fall (and stops early)."""

    min_body_height_m: float = 0.35
    max_tilt_deg: float = 45.0
    check_period_s: float = 0.01


@dataclasses.dataclass
class CriteriaConfig:
    """What counts as success, beyond finishing without a fall.

    Attributes:
        min_progress_ratio: Forward progress at least this fraction of
            speed_mps × duration_s (issue 4's trials use 0.8).
        max_lateral_drift_per_10m: Lateral drift limit, m per 10 m walked
            (None: not checked).
        check_push_recovery: Judge the roll recovery after each push.
        push_recovery_roll_deg, push_recovery_time_s: After each push ends,
            |roll| must be back under the limit within the time and stay
            there.
    """

    min_progress_ratio: float = 0.0
    max_lateral_drift_per_10m: typing.Optional[float] = None
    check_push_recovery: bool = True
    push_recovery_roll_deg: float = 5.0
    push_recovery_time_s: float = 3.0


@dataclasses.dataclass
class OutputConfig:
    """What a run writes.

    Attributes:
        log_period_s: Period of every logger.
        command_log_period_s: If set, the period of the joint-command logger
            alone (e.g. every plant step, to replay a run).
        save_logs, plot: Write logs.npz and rpy.png.
    """

    log_period_s: float = 0.01
    command_log_period_s: typing.Optional[float] = None
    save_logs: bool = True
    plot: bool = True


@dataclasses.dataclass
class Scenario:
    """One run of the quadruped.

    The plant defaults to a discrete SAP plant at 1 ms with point contact
    (PD gains on the actuators are applied by SAP only); the CPG units'
    continuous states are integrated by the Simulator between plant updates.

    Note: no ``from __future__ import annotations`` in this module; it
    turns the field types into strings, which yaml_load_typed cannot read.
    """

    description: str = ""
    duration_s: float = 10.0
    speed_mps: float = 1.0
    seed: int = 0
    cpg: CpgConfig = dataclasses.field(default_factory=CpgConfig)
    heading: HeadingConfig = dataclasses.field(default_factory=HeadingConfig)
    speed_control: SpeedControlConfig = dataclasses.field(
        default_factory=SpeedControlConfig)
    commands: typing.List[CommandEvent] = dataclasses.field(
        default_factory=list)
    pushes: typing.List[PushEvent] = dataclasses.field(default_factory=list)
    terrain: TerrainConfig = dataclasses.field(default_factory=TerrainConfig)
    reflexes: ReflexConfig = dataclasses.field(default_factory=ReflexConfig)
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    initial: InitialConfig = dataclasses.field(default_factory=InitialConfig)
    fall: FallConfig = dataclasses.field(default_factory=FallConfig)
    criteria: CriteriaConfig = dataclasses.field(
        default_factory=CriteriaConfig)
    output: OutputConfig = dataclasses.field(default_factory=OutputConfig)
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.001, discrete_contact_approximation="sap",
            contact_model="point"))
    simulator_config: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(
            integration_scheme="explicit_euler", max_step_size=0.001,
            use_error_control=False, accuracy=1e-3))


def DefaultScenariosFile() -> Path:
    """models/scenarios.yaml."""
    return ModelsDir() / "scenarios.yaml"


def LoadScenario(filename=None, scenario_name: typing.Optional[str] = None,
                 scenario_text: str = "{}") -> Scenario:
    """Loads ``scenario_name`` from ``filename`` (default: the shipped
    scenarios), then applies ``scenario_text`` on top, then validates.

    With no name, the result is the defaults (the main job: trot on flat
    ground at 1 m/s for 10 s) plus the text.

    Raises:
        ValueError: an unknown scenario, an unknown or mistyped key, or an
            out-of-range value, with a message naming it.
    """
    result = Scenario()
    if scenario_name is not None:
        path = Path(filename) if filename else DefaultScenariosFile()
        if not path.exists():
            raise ValueError(f"scenario file not found: {path}")
        names = ScenarioNames(path)
        if scenario_name not in names:
            raise ValueError(f"unknown scenario {scenario_name!r} in {path};"
                             f" the scenarios are {names}")
        result = _Load(lambda: yaml_load_typed(
            schema=Scenario, filename=str(path), child_name=scenario_name,
            defaults=result), f"scenario {scenario_name!r} in {path}")
        if not result.description:
            result.description = scenario_name
    elif filename:
        raise ValueError("--scenario-file needs --scenario-name")
    if scenario_text and scenario_text.strip() not in ("", "{}"):
        result = _Load(lambda: yaml_load_typed(
            schema=Scenario, data=scenario_text, defaults=result),
            "--scenario-text")
    ValidateScenario(result)
    return result


def _Load(fn, what):
    try:
        return fn()
    except (RuntimeError, ValueError, TypeError, KeyError) as e:
        message = str(e).strip().splitlines()[0] if str(e).strip() else \
            type(e).__name__
        raise ValueError(f"{what}: {message}") from None
    except Exception as e:  # yaml.YAMLError and friends
        raise ValueError(f"{what}: not valid YAML: "
                         f"{str(e).splitlines()[0]}") from None


_NAMES: dict = {}


def ScenarioNames(filename=None) -> typing.List[str]:
    """The named scenarios of a scenario file, in file order (read once per
    file version: every LoadScenario of a named scenario asks)."""
    import yaml
    path = Path(filename) if filename else DefaultScenariosFile()
    try:
        key = (str(path), path.stat().st_mtime_ns)
    except FileNotFoundError:
        raise ValueError(f"scenario file not found: {path}") from None
    if key in _NAMES:
        return list(_NAMES[key])
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        data = yaml.load(path.read_text(), Loader=loader)
    except yaml.YAMLError as e:
        raise ValueError(f"scenario file {path} is not valid YAML: "
                         f"{str(e).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise ValueError(f"scenario file {path} must map names to "
                         f"scenarios")
    _NAMES[key] = list(data)
    return list(data)


def DumpScenario(scenario: Scenario) -> str:
    """The scenario as YAML text (every field), e.g. for workers."""
    return yaml_dump_typed(scenario)


def WithFields(scenario: Scenario, fields: dict) -> Scenario:
    """A copy of ``scenario`` with fields set by dotted path, validated.

    Example: ``WithFields(s, {"reflexes.rpy.enabled": False,
    "pushes.0.force_N": 1500})``. Paths are those of ``cpg-drake sweep``.
    """
    import yaml
    from cpg_drake.studies.sweep.runner import SetField
    data = yaml.safe_load(DumpScenario(scenario))
    for path, value in fields.items():
        SetField(data, path, value)
    return LoadScenario(scenario_text=yaml.safe_dump(data))


def _Check(ok, field, allowed, value):
    if not ok:
        raise ValueError(f"{field} = {value!r} is out of range: {allowed}")


def _Finite(value):
    return isinstance(value, (int, float)) and math.isfinite(value)


def ValidateScenario(s: Scenario) -> None:
    """Rejects out-of-range values before any simulation starts, with a
    message that names the field and the allowed range."""
    from cpg_drake.robot.klibrary import LibraryPath, LoadKLibrary

    _Check(_Finite(s.duration_s) and s.duration_s > 0, "duration_s",
           "must be > 0 s", s.duration_s)
    _Check(s.cpg.gait in GAITS, "cpg.gait", f"one of {sorted(GAITS)}",
           s.cpg.gait)
    _Check(s.cpg.network in ("trained", "constructed"), "cpg.network",
           "'trained' or 'constructed'", s.cpg.network)
    _Check(s.cpg.implementation in CPG_IMPLEMENTATIONS, "cpg.implementation",
           " or ".join(repr(k) for k in CPG_IMPLEMENTATIONS),
           s.cpg.implementation)
    for name in ("regulation_gain", "transition_s", "startup_s"):
        value = getattr(s.cpg, name)
        _Check(_Finite(value) and value >= 0, f"cpg.{name}", "must be >= 0",
               value)
    _Check(_Finite(s.cpg.reflex_gain_floor) and s.cpg.reflex_gain_floor > 0,
           "cpg.reflex_gain_floor", "must be > 0", s.cpg.reflex_gain_floor)
    gaits = [s.cpg.gait] + [c.gait for c in s.commands if c.gait]
    for gait in gaits:
        _Check(gait in GAITS, "commands[].gait", f"one of {sorted(GAITS)}",
               gait)
    speeds = [("speed_mps", s.speed_mps, s.cpg.gait)]
    gait = s.cpg.gait
    for n, c in enumerate(s.commands):
        _Check(_Finite(c.time_s) and 0 <= c.time_s <= s.duration_s,
               f"commands[{n}].time_s", f"within [0, {s.duration_s}] s",
               c.time_s)
        gait = c.gait or gait
        if c.speed_mps is not None:
            speeds.append((f"commands[{n}].speed_mps", c.speed_mps, gait))
    for field, speed, gait in speeds:
        _Check(_Finite(speed), field, "a finite speed in m/s", speed)
        if not LibraryPath(gait).exists():
            continue  # the library is built on demand (reported there)
        lo, hi = LoadKLibrary(gait).speed_range
        _Check(lo <= speed <= hi, field,
               f"within the {gait} k-library range [{lo:g}, {hi:g}] m/s",
               speed)
    if LibraryPath(s.cpg.gait).exists():
        lo, hi = LoadKLibrary(s.cpg.gait).step_height_range
        _Check(_Finite(s.cpg.step_height_m) and lo <= s.cpg.step_height_m
               <= hi, "cpg.step_height_m",
               f"within the {s.cpg.gait} k-library range [{lo:g}, {hi:g}] m",
               s.cpg.step_height_m)
    if s.terrain.kind == "rock_bars":
        clear = s.cpg.step_height_m - 0.02   # the foot sphere's lower half
        _Check(s.terrain.bar_height_max_m <= clear,
               "terrain.bar_height_max_m",
               f"the legs cannot clear bars above cpg.step_height_m - 0.02 ="
               f" {clear:.3f} m (raise cpg.step_height_m, up to the "
               f"k-library's maximum)", s.terrain.bar_height_max_m)
    for n, p in enumerate(s.pushes):
        _Check(_Finite(p.force_N) and p.force_N >= 0, f"pushes[{n}].force_N",
               "must be >= 0 N", p.force_N)
        _Check(_Finite(p.duration_s) and p.duration_s > 0,
               f"pushes[{n}].duration_s", "must be > 0 s (a push needs a "
               "duration)", p.duration_s)
        _Check(_Finite(p.time_s) and 0 <= p.time_s < s.duration_s,
               f"pushes[{n}].time_s", f"within [0, {s.duration_s}) s",
               p.time_s)
        _Check(_Finite(p.direction_deg), f"pushes[{n}].direction_deg",
               "a finite angle", p.direction_deg)
        if p.gait_phase is not None:
            _Check(_Finite(p.gait_phase) and 0 <= p.gait_phase < 1,
                   f"pushes[{n}].gait_phase", "within [0, 1)", p.gait_phase)
    _Check(_Finite(s.fall.min_body_height_m) and s.fall.min_body_height_m > 0,
           "fall.min_body_height_m", "must be > 0 m", s.fall.min_body_height_m)
    _Check(_Finite(s.fall.max_tilt_deg) and 0 < s.fall.max_tilt_deg <= 90,
           "fall.max_tilt_deg", "within (0, 90] deg", s.fall.max_tilt_deg)
    _Check(_Finite(s.fall.check_period_s) and s.fall.check_period_s > 0,
           "fall.check_period_s", "must be > 0 s", s.fall.check_period_s)
    h = s.heading
    for name in ("heading_gain_per_s", "line_gain_per_m", "max_heading_deg",
                 "max_speed_difference_mps", "foot_spacing_m",
                 "update_period_s"):
        value = getattr(h, name)
        _Check(_Finite(value) and value > 0, f"heading.{name}", "must be > 0",
               value)
    _Check(_Finite(h.transition_s) and h.transition_s >= 0,
           "heading.transition_s", "must be >= 0", h.transition_s)
    for name in ("kp", "ki_per_s", "max_boost_mps", "filter_s"):
        value = getattr(s.speed_control, name)
        _Check(_Finite(value) and value >= 0, f"speed_control.{name}",
               "must be >= 0", value)
    _Check(_Finite(s.criteria.min_progress_ratio) and
           0 <= s.criteria.min_progress_ratio <= 2,
           "criteria.min_progress_ratio", "within [0, 2]",
           s.criteria.min_progress_ratio)
    for name in ("push_recovery_roll_deg", "push_recovery_time_s"):
        value = getattr(s.criteria, name)
        _Check(_Finite(value) and value > 0, f"criteria.{name}", "must be > 0",
               value)
    if s.output.command_log_period_s is not None:
        _Check(_Finite(s.output.command_log_period_s) and
               s.output.command_log_period_s > 0,
               "output.command_log_period_s", "must be > 0",
               s.output.command_log_period_s)
    _Check(_Finite(s.output.log_period_s) and s.output.log_period_s > 0,
           "output.log_period_s", "must be > 0 s", s.output.log_period_s)
    _Check(_Finite(s.plant_config.time_step) and s.plant_config.time_step
           >= 0, "plant_config.time_step", "must be >= 0 (0 = continuous)",
           s.plant_config.time_step)
    # The configs name their own fields; say where they sit in the scenario.
    for prefix, config in (("robot", s.robot), ("terrain", s.terrain),
                           ("reflexes", s.reflexes)):
        try:
            config.Validate()
        except ValueError as e:
            message = str(e).replace(f"{type(config).__name__}.",
                                     f"{prefix}.")
            raise ValueError(message) from None
