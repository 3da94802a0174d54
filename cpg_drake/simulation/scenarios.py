"""Scenarios: everything a run needs, as one dataclass of Drake config
structs and our own configs, loaded with Drake's ``yaml_load_typed`` (so an
unknown or mistyped key is an error), from named scenarios in one YAML file
(``models/scenarios.yaml``) plus an optional ``--scenario-text`` override,
as in Drake's ``examples/hardware_sim``.
"""

import dataclasses
import typing
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from cpg_drake.control.commands import CommandEvent
from cpg_drake.control.cpg_commander import CpgConfig
from cpg_drake.control.reflex_config import ReflexConfig
from cpg_drake.control.supervisor import HeadingConfig, SpeedControlConfig
from cpg_drake.cpg.gaits import GAITS
from cpg_drake.resources import ModelsDir
from cpg_drake.robot.model import RobotConfig
from cpg_drake.robot.terrain import TerrainConfig
from cpg_drake.simulation.fall import FallConfig
from cpg_drake.simulation.fields import SetField
from cpg_drake.simulation.metrics import CriteriaConfig
from cpg_drake.simulation.pushes import PushEvent
from cpg_drake.simulation.schema import CheckData
from cpg_drake.config_fields import (Field, IsNumber, Require,
                                     RequireChoice, RequireNumber,
                                     ValidateFields)


@dataclasses.dataclass
class InitialConfig:
    """Where the robot starts (standing, facing +x)."""

    x_m: float = Field(0.0, "start x in the world")
    y_m: float = Field(0.0, "start y in the world (the walking line)")

    def Validate(self, prefix: str = "initial") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class OutputConfig:
    """What a run writes (metrics.json always)."""

    log_period_s: float = Field(0.01, "period of every logger", gt=0)
    command_log_period_s: typing.Optional[float] = Field(
        None, "if set, the period of the joint-command logger alone (e.g. "
        "every plant step, to replay a run)", gt=0)
    save_logs: bool = Field(True, "write logs.npz")
    plot: bool = Field(True, "write rpy.png")

    def Validate(self, prefix: str = "output") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class Scenario:
    """One run of the quadruped.

    The plant defaults to a discrete SAP plant at 1 ms with point contact
    (PD gains on the actuators are applied by SAP only); the CPG units'
    continuous states are integrated by the Simulator between plant updates.

    Note: no ``from __future__ import annotations`` in this module; it
    turns the field types into strings, which yaml_load_typed cannot read.
    """

    description: str = Field("", "one line saying what the run is")
    duration_s: float = Field(10.0, "simulated time", gt=0)
    speed_mps: float = Field(1.0, "commanded body speed (within the gait's "
                             "k-library range)")
    cpg: CpgConfig = Field(factory=CpgConfig, doc="the CPG units (§II)")
    heading: HeadingConfig = Field(factory=HeadingConfig,
                                   doc="the supervisor's heading loop")
    speed_control: SpeedControlConfig = Field(
        factory=SpeedControlConfig, doc="the supervisor's speed loop")
    commands: typing.List[CommandEvent] = Field(
        factory=list, doc="run-time speed and gait changes")
    pushes: typing.List[PushEvent] = Field(factory=list,
                                           doc="pushes on the body")
    terrain: TerrainConfig = Field(factory=TerrainConfig, doc="the ground")
    reflexes: ReflexConfig = Field(factory=ReflexConfig,
                                   doc="the central controller (§III)")
    robot: RobotConfig = Field(factory=RobotConfig, doc="the robot model")
    initial: InitialConfig = Field(factory=InitialConfig,
                                   doc="where the robot starts")
    fall: FallConfig = Field(factory=FallConfig, doc="what is a fall")
    criteria: CriteriaConfig = Field(factory=CriteriaConfig,
                                     doc="what is a success")
    output: OutputConfig = Field(factory=OutputConfig, doc="what is written")
    plant_config: MultibodyPlantConfig = Field(
        factory=lambda: MultibodyPlantConfig(
            time_step=0.001, discrete_contact_approximation="sap",
            contact_model="point"), doc="Drake's MultibodyPlantConfig")
    simulator_config: SimulatorConfig = Field(
        factory=lambda: SimulatorConfig(
            integration_scheme="explicit_euler", max_step_size=0.001,
            use_error_control=False, accuracy=1e-3),
        doc="Drake's SimulatorConfig")


def DefaultScenariosFile() -> Path:
    """models/scenarios.yaml."""
    return ModelsDir() / "scenarios.yaml"


def LoadScenario(filename=None, scenario_name: typing.Optional[str] = None,
                 scenario_text: str = "{}",
                 text_source: str = "--scenario-text") -> Scenario:
    """Loads ``scenario_name`` from ``filename`` (default: the shipped
    scenarios), then applies ``scenario_text`` on top, then validates.

    With no name, the result is the defaults (the main job: trot on flat
    ground at 1 m/s for 10 s) plus the text.

    The defaults are those of the scenario's gait: a gait designed with its
    own controller (``GaitMotion.controller``: the pace, bound, jump and
    pronk) starts from it, and the named scenario and the text apply over
    it (``cpg.gait_controller: false`` keeps the plain defaults).

    ``text_source`` names where the text came from in error messages.

    Raises:
        ValueError: an unknown scenario, an unknown or mistyped key, or an
            out-of-range value, with a message naming it.
    """
    result = _LoadOnto(Scenario(), filename, scenario_name, scenario_text,
                       text_source)
    controller = _GaitController(result)
    if controller:
        # The gait's designed controller as the defaults, the scenario's
        # own settings over it.
        defaults = _Load(lambda: yaml_load_typed(
            schema=Scenario, data=_FlowYaml(controller),
            defaults=Scenario()), f"the {result.cpg.gait} gait's controller")
        result = _LoadOnto(defaults, filename, scenario_name, scenario_text,
                           text_source)
    ValidateScenario(result)
    return result


def _GaitController(scenario) -> typing.Optional[dict]:
    """``GaitMotion.controller`` of the scenario's gait, if it asks for it
    (``cpg.gait_controller``)."""
    from cpg_drake.robot.klibrary import GAIT_MOTIONS
    motion = GAIT_MOTIONS.get(scenario.cpg.gait)
    if motion is None or not scenario.cpg.gait_controller:
        return None
    return motion.controller


def _FlowYaml(data) -> str:
    import yaml
    return yaml.safe_dump(data, default_flow_style=True)


def _LoadOnto(result, filename, scenario_name, scenario_text, text_source):
    """The named scenario and the text applied over ``result``."""
    if scenario_name is not None:
        path = Path(filename) if filename else DefaultScenariosFile()
        scenarios = _ReadScenarioFile(path)
        if scenario_name not in scenarios:
            raise ValueError(f"unknown scenario {scenario_name!r} in {path};"
                             f" the scenarios are {list(scenarios)}")
        what = f"scenario {scenario_name!r} in {path}"
        CheckData(scenarios[scenario_name] or {}, Scenario, what=what)
        result = _Load(lambda: yaml_load_typed(
            schema=Scenario, filename=str(path), child_name=scenario_name,
            defaults=result), what)
        if not result.description:
            result.description = scenario_name
    elif filename:
        raise ValueError("--scenario-file needs --scenario-name")
    if scenario_text and scenario_text.strip() not in ("", "{}"):
        CheckData(_ParseYaml(scenario_text, text_source), Scenario,
                  what=text_source)
        result = _Load(lambda: yaml_load_typed(
            schema=Scenario, data=scenario_text, defaults=result),
            text_source)
    return result


def _ParseYaml(text: str, what: str):
    import yaml
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        data = yaml.load(text, Loader=loader)
    except yaml.YAMLError as e:
        raise ValueError(f"{what}: not valid YAML: "
                         f"{str(e).splitlines()[0]}") from None
    return {} if data is None else data


def _Load(fn, what):
    """Runs Drake's yaml_load_typed, its errors as one-line ValueErrors
    (CheckData has caught what it can name first)."""
    try:
        return fn()
    except (RuntimeError, ValueError, TypeError, KeyError) as e:
        message = str(e).strip().splitlines()[0] if str(e).strip() else \
            type(e).__name__
        raise ValueError(f"{what}: {message}") from None


_FILES: dict = {}


def _ReadScenarioFile(path: Path) -> dict:
    """The named scenarios of a file as plain data (read once per file
    version: every LoadScenario of a named scenario asks)."""
    try:
        key = (str(path), path.stat().st_mtime_ns)
    except FileNotFoundError:
        raise ValueError(f"scenario file not found: {path}") from None
    if key not in _FILES:
        data = _ParseYaml(path.read_text(), f"scenario file {path}")
        if not isinstance(data, dict) or not all(
                isinstance(v, (dict, type(None))) for v in data.values()):
            raise ValueError(f"scenario file {path} must map names to "
                             f"scenarios (mappings of fields)")
        _FILES[key] = data
    return _FILES[key]


def ScenarioNames(filename=None) -> typing.List[str]:
    """The named scenarios of a scenario file, in file order."""
    path = Path(filename) if filename else DefaultScenariosFile()
    return list(_ReadScenarioFile(path))


def DumpScenario(scenario: Scenario) -> str:
    """The scenario as YAML text (every field), e.g. for workers."""
    return yaml_dump_typed(scenario)


def WithFields(scenario: Scenario, fields: dict) -> Scenario:
    """A copy of ``scenario`` with fields set by dotted path, validated.

    Example: ``WithFields(s, {"reflexes.rpy.enabled": False,
    "pushes.0.force_N": 1500})``. Paths are those of ``cpg-drake sweep``.
    """
    import yaml
    data = yaml.safe_load(DumpScenario(scenario))
    for path, value in fields.items():
        SetField(data, path, value, schema=Scenario)
    return LoadScenario(scenario_text=yaml.safe_dump(data))


def ValidateScenario(s: Scenario) -> None:
    """Rejects out-of-range values before any simulation starts, with a
    message that names the field and the allowed range."""
    from cpg_drake.robot.klibrary import LibraryPath, LoadKLibrary

    RequireNumber(s.duration_s, "duration_s", gt=0)
    RequireNumber(s.speed_mps, "speed_mps")
    Require(isinstance(s.description, str), "description", "text",
            s.description)
    s.cpg.Validate("cpg")
    speeds = [("speed_mps", s.speed_mps, s.cpg.gait)]
    gait = s.cpg.gait
    for n, c in enumerate(s.commands):
        field = f"commands[{n}]"
        Require(IsNumber(c.time_s) and 0 <= c.time_s <= s.duration_s,
                f"{field}.time_s", f"within [0, {s.duration_s}] s", c.time_s)
        if c.gait is not None:
            RequireChoice(c.gait, f"{field}.gait", GAITS)
        gait = c.gait or gait
        if c.speed_mps is not None:
            RequireNumber(c.speed_mps, f"{field}.speed_mps")
            speeds.append((f"{field}.speed_mps", c.speed_mps, gait))
    for field, speed, gait in speeds:
        if not LibraryPath(gait).exists():
            continue  # the library is built on demand (reported there)
        lo, hi = LoadKLibrary(gait).speed_range
        Require(lo <= speed <= hi, field,
                f"within the {gait} k-library range [{lo:g}, {hi:g}] m/s",
                speed)
    if LibraryPath(s.cpg.gait).exists():
        lo, hi = LoadKLibrary(s.cpg.gait).step_height_range
        Require(lo <= s.cpg.step_height_m <= hi, "cpg.step_height_m",
                f"within the {s.cpg.gait} k-library range [{lo:g}, {hi:g}] m",
                s.cpg.step_height_m)
    s.terrain.Validate("terrain")
    if s.terrain.kind == "rock_bars":
        clear = s.cpg.step_height_m - 0.02   # the foot sphere's lower half
        Require(s.terrain.bar_height_max_m <= clear,
                "terrain.bar_height_max_m",
                f"the legs cannot clear bars above cpg.step_height_m - 0.02 ="
                f" {clear:.3f} m (raise cpg.step_height_m, up to the "
                f"k-library's maximum)", s.terrain.bar_height_max_m)
    for n, push in enumerate(s.pushes):
        push.Validate(f"pushes[{n}]", s.duration_s)
    for n, c in enumerate(s.commands):
        ValidateFields(c, f"commands[{n}]")
    s.initial.Validate("initial")
    s.fall.Validate("fall")
    s.heading.Validate("heading")
    s.speed_control.Validate("speed_control")
    s.criteria.Validate("criteria")
    s.output.Validate("output")
    s.robot.Validate("robot")
    s.reflexes.Validate("reflexes")
    RequireNumber(s.plant_config.time_step, "plant_config.time_step", ge=0)
