"""Builders of the biomimetic controller of Figs. 4-5 (``AddXxx(builder,
...)``, each returning handles to what it added).

    commands ─> cpg_commander ─ targets ─> cpg_{joint} ×4 ─> plant PD
        supervisor ─ stride_adjustment ─┘       ^ reflex
    plant ─> sensors ─> state_analysis ─> reflexes ─> reflex_sum

With ``cpg.model: hopf`` one ``HopfCpg`` (``hopf_cpg``) takes the place of
the four units: the commander's four targets and its k vector in, the
reflex sum (16) and the phase feedback in, the 32 desired states out into
the same command layout.
"""

import dataclasses
import typing

import numpy as np
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from cpg_drake.control.commands import CommandEvent, CommandSource
from cpg_drake.control.compliance import FootCompliance
from cpg_drake.control.contact_phase import ContactPhaseFeedback
from cpg_drake.control.cpg_commander import (CommanderChecksFrom,
                                             CpgCommander, CpgConfig,
                                             MakeCpgParams, MakeHopfParams)
from cpg_drake.control.gait_route import RoutedGaits
from cpg_drake.control.reflex_config import ReflexConfig
from cpg_drake.control.foot_offsets import FootOffsetReflex
from cpg_drake.control.foot_placement import FootPlacementReflex
from cpg_drake.control.posture import StancePostureController
from cpg_drake.control.reflexes import (BodyBalanceReflex, CollisionReflex,
                                        ReflexSum, RpyBalanceReflex)
from cpg_drake.control.stumble import StumbleCorrection
from cpg_drake.control.yaw_stroke import YawStroke
from cpg_drake.control.sensors import BodyStateSensor, FootContactSensor
from cpg_drake.control.state_analysis import StateAnalysisObserver
from cpg_drake.control.supervisor import (HeadingConfig, SpeedControlConfig,
                                          WalkingSupervisor)
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.cpg.hopf import HopfCpg, HopfParams
from cpg_drake.cpg.params import CpgParams
from cpg_drake.cpg.unit import CpgUnit
from cpg_drake.robot.klibrary import LoadKLibrary
from cpg_drake.robot.model import JOINT_TYPES, QuadrupedIndices, RobotConfig


@dataclasses.dataclass
class CpgController:
    """The CPG side of the controller.

    Attributes:
        units: CpgUnit per joint type, in JOINT_TYPES order (``cpg_<joint>``);
            empty with the Hopf model.
        commander: The ``CpgCommander`` that loads their targets.
        commands: The ``CommandSource`` of the run-time commands.
        joint_command: The system whose output is the 16 commanded joint
            angles then the 16 rates, [joint type, leg] layout.
        hopf: The ``HopfCpg`` (``hopf_cpg``) in place of the units, or None.
    """

    units: list
    commander: CpgCommander
    commands: CommandSource
    joint_command: object
    hopf: typing.Optional[HopfCpg] = None

    @property
    def model(self) -> str:
        """"tran2009" (the paper's units) or "hopf"."""
        return "hopf" if self.hopf is not None else "tran2009"

    @property
    def num_harmonics(self) -> int:
        """N of the joint patterns."""
        return (self.hopf or self.units[0]).num_harmonics

    def get_phase_output_port(self):
        """The gait phase of each leg in [0, 1) (touchdown at 0): the hip
        roll unit's, or the Hopf system's."""
        return (self.hopf or self.units[0]).get_phase_output_port()

    def ReflexTimeConstant(self) -> float:
        """1/λ of the reflex response (the hip roll unit's, which the Hopf
        system shares)."""
        return (self.hopf or self.units[0]).ReflexTimeConstant()

    def CommandedPositions(self, root_context) -> np.ndarray:
        """The commanded joint angles (4 joint types, 4 legs) in
        ``root_context``."""
        if self.hopf is not None:
            return self.hopf.get_position_output_port().Eval(
                self.hopf.GetMyContextFromRoot(root_context)).reshape(
                    len(JOINT_TYPES), NUM_LEGS)
        return np.array([unit.get_position_output_port().Eval(
            unit.GetMyContextFromRoot(root_context)) for unit in self.units])


# After a gait command, when the CpgUnits take in its signs (s).
SIGN_CHANGE_DELAY_S = 1e-3


def AddCpgUnits(builder: DiagramBuilder, plant, indices: QuadrupedIndices,
                params: typing.Sequence[CpgParams],
                robot_config: typing.Optional[RobotConfig] = None,
                sign_change_times: typing.Sequence[float] = (),
                sign_checks: typing.Optional[
                    typing.Tuple[float, float]] = None):
    """Adds one CpgUnit per joint type and wires their outputs into the
    plant's desired-state input port (``plant`` None: the CPG alone).
    ``sign_change_times``: when the units take in new neuron-gain signs,
    and ``sign_checks`` (first time, period) when they also look for them
    (``CpgUnit``).

    With ``robot_config.pd_controlled`` False (e.g. a continuous plant) the
    commands go through a PidController to the actuation input instead.

    Returns:
        (units, joint_command): the units, in JOINT_TYPES order, named
        ``cpg_<joint type>``, and the system ``cpg_joint_command`` whose
        output is the 32 commanded joint positions then velocities in
        [joint type, leg] layout.
    """
    if len(params) != len(JOINT_TYPES):
        raise ValueError(f"AddCpgUnits needs one CpgParams per joint type "
                         f"{JOINT_TYPES}, got {len(params)}")
    units = [builder.AddNamedSystem(f"cpg_{joint}", CpgUnit(
        p, joint, sign_change_times=sign_change_times,
        sign_checks=sign_checks))
             for joint, p in zip(JOINT_TYPES, params)]
    # Each unit's desired_state is [θ (4); θ̇ (4)]; one port per unit keeps
    # the Python calls per step down. `per_unit` reorders the stacked ports
    # into the command layout [q_cmd (16); v_cmd (16)].
    stacked = builder.AddNamedSystem(
        "cpg_desired_states", Multiplexer([2 * NUM_LEGS] * len(units)))
    for k, unit in enumerate(units):
        builder.Connect(unit.get_desired_state_output_port(),
                        stacked.get_input_port(k))
    command = _ConnectDesiredStates(builder, plant, indices,
                                    stacked.get_output_port(), robot_config)
    return units, command


def AddHopfCpg(builder: DiagramBuilder, plant, indices: QuadrupedIndices,
               params: typing.Sequence[CpgParams], hopf_params: HopfParams,
               robot_config: typing.Optional[RobotConfig] = None):
    """Adds one HopfCpg (``hopf_cpg``) for the four joint types and wires
    its desired states (32, the layout of the units' stacked ports) into
    the plant as ``AddCpgUnits`` does.

    Returns:
        (hopf, joint_command), as ``AddCpgUnits``.
    """
    if len(params) != len(JOINT_TYPES):
        raise ValueError(f"AddHopfCpg needs one CpgParams per joint type "
                         f"{JOINT_TYPES}, got {len(params)}")
    hopf = builder.AddNamedSystem("hopf_cpg", HopfCpg(params, hopf_params))
    command = _ConnectDesiredStates(builder, plant, indices,
                                    hopf.get_desired_state_output_port(),
                                    robot_config)
    return hopf, command


def _ConnectDesiredStates(builder, plant, indices, stacked, robot_config):
    """The stacked [θ; θ̇] of the four joint types into the plant (PD in SAP,
    or a PidController; no plant: the CPG alone); returns the
    ``cpg_joint_command`` system."""
    num_units = len(JOINT_TYPES)
    per_unit = _CommandLayout(num_units)
    command = builder.AddNamedSystem("cpg_joint_command",
                                     MatrixGain(per_unit))
    builder.Connect(stacked, command.get_input_port())
    if plant is None:
        return command
    to_actuators = builder.AddNamedSystem(
        "command_to_actuator_order",
        MatrixGain(indices.DesiredStateGain() @ per_unit))
    builder.Connect(stacked, to_actuators.get_input_port())
    if robot_config is None or robot_config.pd_controlled:
        # SAP applies the actuators' PD gains implicitly, inside the solve.
        builder.Connect(to_actuators.get_output_port(),
                        plant.get_desired_state_input_port(indices.model))
    else:
        # Torque control (e.g. a continuous plant): the same PD law as an
        # explicit PidController.
        gains = [robot_config.Gains(joint) for _, joint in
                 indices.actuator_order]
        pid = builder.AddNamedSystem("joint_pd", PidController(
            state_projection=indices.ActuatedStateSelector(),
            kp=[g.kp for g in gains], ki=np.zeros(len(gains)),
            kd=[g.kd for g in gains]))
        builder.Connect(plant.get_state_output_port(),
                        pid.get_input_port_estimated_state())
        builder.Connect(to_actuators.get_output_port(),
                        pid.get_input_port_desired_state())
        builder.Connect(pid.get_output_port_control(),
                        plant.get_actuation_input_port(indices.model))
    return command


def _CommandLayout(num_units: int) -> np.ndarray:
    """(32, 32) permutation from the units' stacked [θ; θ̇] ports to the
    command layout [θ of every unit; θ̇ of every unit]."""
    n = 2 * NUM_LEGS * num_units
    P = np.zeros((n, n))
    for k in range(num_units):
        for i in range(NUM_LEGS):
            P[k * NUM_LEGS + i, 2 * NUM_LEGS * k + i] = 1.0
            P[(num_units + k) * NUM_LEGS + i,
              2 * NUM_LEGS * k + NUM_LEGS + i] = 1.0
    return P


def AddCpgController(builder: DiagramBuilder, plant,
                     indices: QuadrupedIndices, config: CpgConfig,
                     speed_mps: float,
                     commands: typing.Sequence[CommandEvent] = (),
                     robot_config: typing.Optional[RobotConfig] = None,
                     update_period_s: typing.Optional[float] = None,
                     stride_transition_s: float = 0.2) -> CpgController:
    """Adds the command source, the CpgCommander and the four CpgUnits
    driving the plant (§III-A), or with ``config.model`` "hopf" the
    HopfCpg in their place (``plant`` and ``indices`` None: the CPG alone,
    its commands on ``joint_command``).

    The units are built with the k-library coefficients at the commanded
    speed (so κ_i = a_1i, Eq. 4 exactly, where the robot walks); the
    commander starts them stepping in place and ramps them to the speed
    over ``config.startup_s``.

    Args:
        commands: Run-time speed and gait changes.
        update_period_s: The supervisor's period, if there is one (the
            commander looks at its stride adjustment then).
    """
    params = MakeCpgParams(config, speed_mps)
    gaits = [c.gait for c in sorted(commands, key=lambda c: c.time_s)
             if c.gait]
    gaits += RoutedGaits(config.gait_routes, config.gait, gaits)
    checks_from = CommanderChecksFrom(config, commands)
    hopf = None
    units = []
    if config.model == "hopf":
        hopf_params = MakeHopfParams(
            config, params, {g: LoadKLibrary(g).duty_factor
                             for g in (config.gait, *gaits)})
        hopf, joint_command = AddHopfCpg(builder, plant, indices, params,
                                         hopf_params, robot_config)
    else:
        # The commander's event at a gait command comes after the units'
        # own events at that time: the units take in its signs one step
        # (of the default 1 ms plant) later. A command that waits for the
        # legs' phases is taken in at one of the commander's phase checks:
        # the units look one step after each.
        units, joint_command = AddCpgUnits(
            builder, plant, indices, params, robot_config,
            sign_change_times=[c.time_s + SIGN_CHANGE_DELAY_S
                               for c in commands if c.gait],
            sign_checks=(None if checks_from is None else
                         (checks_from + SIGN_CHANGE_DELAY_S,
                          config.gait_switch_check_s)))
    source = builder.AddNamedSystem(
        "commands", CommandSource(config.gait, speed_mps, commands))
    commander = builder.AddNamedSystem("cpg_commander", CpgCommander(
        config, params, speed_mps, gaits=gaits,
        update_period_s=update_period_s,
        command_times=source.command_times,
        stride_transition_s=stride_transition_s,
        checks_from_s=checks_from))
    builder.Connect(source.get_command_output_port(),
                    commander.get_command_input_port())
    if commander.phase_switch:
        builder.Connect((hopf or units[0]).get_phase_output_port(),
                        commander.get_gait_phase_input_port())
    if hopf is not None:
        for k in range(len(JOINT_TYPES)):
            builder.Connect(commander.get_targets_output_port(k),
                            hopf.get_targets_input_port(k))
        builder.Connect(commander.get_k_vector_output_port(),
                        hopf.get_k_vector_input_port())
    for k, unit in enumerate(units):
        builder.Connect(commander.get_targets_output_port(k),
                        unit.get_targets_input_port())
    return CpgController(units=units, commander=commander, commands=source,
                         joint_command=joint_command, hopf=hopf)


@dataclasses.dataclass
class SensorGroup:
    """The sensor group of Fig. 4."""

    body: BodyStateSensor
    feet: FootContactSensor
    body_acceleration: object

    def Port(self, name: str):
        """The sensor output called ``name``."""
        if name == "body_acceleration":
            return self.body_acceleration.get_output_port()
        for sensor in (self.body, self.feet):
            if sensor.HasOutputPort(name):
                return sensor.GetOutputPort(name)
        raise ValueError(f"no sensor output {name!r}")


def AddSensors(builder: DiagramBuilder, plant,
               indices: QuadrupedIndices) -> SensorGroup:
    """Adds the body-state and foot-contact sensors and the body's linear
    acceleration (from the plant's generalized acceleration)."""
    body = builder.AddNamedSystem("body_state_sensor",
                                  BodyStateSensor(indices))
    builder.Connect(plant.get_state_output_port(), body.get_input_port())
    feet = builder.AddNamedSystem("foot_contact_sensor",
                                  FootContactSensor(indices))
    builder.Connect(plant.get_contact_results_output_port(),
                    feet.get_input_port())
    select = np.zeros((3, indices.num_velocities))
    select[np.arange(3), indices.base_v_index[3:6]] = 1.0
    accel = builder.AddNamedSystem("body_acceleration", MatrixGain(select))
    builder.Connect(plant.get_generalized_acceleration_output_port(),
                    accel.get_input_port())
    return SensorGroup(body=body, feet=feet, body_acceleration=accel)


@dataclasses.dataclass
class ReflexController:
    """The central controller's systems (Fig. 5)."""

    observer: StateAnalysisObserver
    reflexes: dict
    total: object
    offset_modules: dict = dataclasses.field(default_factory=dict)
    phase_feedback: object = None


def AddReflexController(builder: DiagramBuilder, cpg: CpgController,
                        sensors: SensorGroup, config: ReflexConfig,
                        duty_factor: float,
                        step_height_m: float = 0.08,
                        y0: float = 0.0) -> ReflexController:
    """Adds the state-analysis observer, the three reflex modules of the
    paper and the enabled foot-offset modules (posture, foot placement,
    stumble correction, with their ``FootOffsetReflex``), and connects the
    sum to every CpgUnit's ``reflex`` input (or the HopfCpg's).

    The observer reads the sensors as a robot would: joint angles and
    rates, body roll-pitch-yaw, body acceleration and foot contact forces,
    plus the CPG's gait phase. ``y0``: the walking line y = y0 (W) of the
    foot placement's line-holding step.
    """
    observer = builder.AddNamedSystem(
        "state_analysis", StateAnalysisObserver(config, duty_factor))
    for name in ("joint_state", "body_pose_rpy", "body_velocity",
                 "body_acceleration", "foot_forces"):
        builder.Connect(sensors.Port(name), observer.GetInputPort(name))
    builder.Connect(cpg.get_phase_output_port(),
                    observer.GetInputPort("gait_phase"))
    # The running pattern's stance fraction (blended after a gait command)
    # in a run with a flight gait (bound, jump, pronk: beta = 0.4 against
    # the walking gaits' 0.6-0.75). A run of the walk, the trot and the
    # pace alone keeps the starting gait's beta, as before: on main's
    # default controller (posture and contact-driven phase on) the blended
    # beta moved gait_change (trot, then walk) from 8.02 m to 8.36 m.
    if any(cpg.commander.Library(g).common_clock
           for g in cpg.commander.gaits):
        builder.Connect(cpg.commander.get_duty_factor_output_port(),
                        observer.GetInputPort("duty_factor"))
    cap = config.max_joint_rate_rad_s
    reflexes = {
        "rpy_balance": RpyBalanceReflex(config.rpy, cap),
        "collision": CollisionReflex(config.collision, cap),
        "body_balance": BodyBalanceReflex(config.body_balance, cap),
    }
    offset_modules = {}
    rate = config.rate_hz
    if config.posture.enabled:
        offset_modules["posture"] = StancePostureController(
            config.posture, rate, {g: cpg.commander.Library(g)
                                   for g in cpg.commander.gaits},
            step_height_m)
    if config.foot_placement.enabled:
        offset_modules["foot_placement"] = FootPlacementReflex(
            config.foot_placement, rate, y0)
    if config.stumble.enabled:
        offset_modules["stumble"] = StumbleCorrection(config.stumble, rate)
    if config.compliance.enabled:
        offset_modules["compliance"] = FootCompliance(config.compliance,
                                                      rate)
    if config.yaw_stroke.enabled:
        offset_modules["yaw_stroke"] = YawStroke(
            config.yaw_stroke, rate,
            {g: cpg.commander.Library(g).period
             for g in cpg.commander.gaits})
    if offset_modules:
        offsets = builder.AddNamedSystem("foot_offset_reflex",
                                         FootOffsetReflex(
                                             len(offset_modules),
                                             1.0 / cpg.ReflexTimeConstant(),
                                             cap))
        builder.Connect(observer.GetOutputPort("state_analysis"),
                        offsets.GetInputPort("state_analysis"))
        for n, (name, module) in enumerate(offset_modules.items()):
            builder.AddNamedSystem(name, module)
            builder.Connect(observer.GetOutputPort("state_analysis"),
                            module.GetInputPort("state_analysis"))
            builder.Connect(module.GetOutputPort("foot_offsets"),
                            offsets.GetInputPort(f"foot_offsets_{n}"))
            if module.HasInputPort("k_vector"):
                builder.Connect(cpg.commander.get_k_vector_output_port(),
                                module.GetInputPort("k_vector"))
        reflexes["foot_offsets"] = offsets
    total = builder.AddNamedSystem("reflex_sum", ReflexSum(len(reflexes)))
    for n, (name, reflex) in enumerate(reflexes.items()):
        if name != "foot_offsets":
            builder.AddNamedSystem(f"{name}_reflex", reflex)
            builder.Connect(observer.GetOutputPort("state_analysis"),
                            reflex.GetInputPort("state_analysis"))
        builder.Connect(reflex.GetOutputPort("reflex"),
                        total.get_input_port(n))
    if cpg.hopf is not None:
        # The Hopf system takes the 16 rates in the sum's layout.
        builder.Connect(total.get_total_output_port(),
                        cpg.hopf.get_reflex_input_port())
    else:
        split = builder.AddNamedSystem("reflex_per_joint_type",
                                       Demultiplexer(4 * NUM_LEGS, NUM_LEGS))
        builder.Connect(total.get_total_output_port(),
                        split.get_input_port())
        for k, unit in enumerate(cpg.units):
            builder.Connect(split.get_output_port(k),
                            unit.get_reflex_input_port())
    phase_feedback = None
    if config.contact_phase.enabled:
        phase_feedback = builder.AddNamedSystem(
            "contact_phase", ContactPhaseFeedback(
                config.contact_phase, rate, cpg.num_harmonics,
                {g: cpg.commander.Library(g) for g in cpg.commander.gaits}))
        builder.Connect(cpg.commander.get_k_vector_output_port(),
                        phase_feedback.GetInputPort("k_vector"))
        builder.Connect(observer.GetOutputPort("state_analysis"),
                        phase_feedback.GetInputPort("state_analysis"))
        builder.Connect(cpg.commander.get_targets_output_port(0),
                        phase_feedback.GetInputPort("targets"))
        for system in ([cpg.hopf] if cpg.hopf is not None else cpg.units):
            builder.Connect(phase_feedback.GetOutputPort("phase_feedback"),
                            system.get_phase_feedback_input_port())
    return ReflexController(observer=observer, reflexes=reflexes,
                            total=total, offset_modules=offset_modules,
                            phase_feedback=phase_feedback)


def AddWalkingSupervisor(builder: DiagramBuilder, sensors: SensorGroup,
                         cpg: CpgController, heading: HeadingConfig,
                         speed: SpeedControlConfig, y0: float = 0.0,
                         start_s: float = 0.0) -> WalkingSupervisor:
    """Adds the heading and speed supervisor and connects its stride
    adjustment to the CPG commander (whose ``update_period_s`` must be the
    supervisor's period, ``heading.update_period_s``)."""
    ranges = {g: cpg.commander.Library(g).speed_range
              for g in cpg.commander.gaits}
    supervisor = builder.AddNamedSystem("supervisor", WalkingSupervisor(
        heading, speed, ranges, y0=y0, start_s=start_s,
        gait_transition_s=cpg.commander.gait_transition_s))
    builder.Connect(sensors.Port("body_pose_rpy"),
                    supervisor.GetInputPort("body_pose_rpy"))
    builder.Connect(sensors.Port("body_velocity"),
                    supervisor.GetInputPort("body_velocity"))
    builder.Connect(cpg.commands.get_command_output_port(),
                    supervisor.GetInputPort("command"))
    builder.Connect(supervisor.get_stride_adjustment_output_port(),
                    cpg.commander.get_stride_adjustment_input_port())
    if cpg.commander.phase_switch or cpg.commander.checks:
        # A gait command may wait for the legs' phases or go through a via
        # gait: the supervisor holds its integral while the gait the
        # commander heads for waits and through each blend.
        builder.Connect(cpg.commander.get_gait_blend_output_port(),
                        supervisor.GetInputPort("gait_blend"))
    return supervisor
