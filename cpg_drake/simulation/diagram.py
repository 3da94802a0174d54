"""The quadruped diagram: a MultibodyPlant loaded from URDF on a terrain,
driven by four CpgUnits (one per actuated joint type) through the plant's
desired-state input, with the command source, the CPG commander, the
sensor group, the central controller (state analysis and the three
reflexes, Figs. 4-5), the supervisor, the fall detector and loggers.

    commands ──> cpg_commander ── targets ──> cpg_{joint} ×4 ──> plant
       └──> supervisor ─ stride_adjustment ─┘      ^ reflex       │
    plant ─> body_state_sensor, foot_contact_sensor, body_acceleration
            └─> state_analysis ─> rpy_balance, collision, body_balance
                                  └─> reflex_sum ─> reflex_per_joint_type

With ``cpg.model: hopf`` one ``hopf_cpg`` (``cpg_drake.cpg.hopf``) replaces
the four units, wired the same way (the reflex sum straight into it), and
its state is logged (``hopf_state``) instead of the neurons.

Everything that changes during a run is in the diagram's Context, and the
default context is the scenario's initial state (the robot standing in the
CPG's first pose, the start-up ramp and the command schedule armed), so

    built = MakeQuadrupedDiagram(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.AdvanceTo(scenario.duration_s)

is the run that ``cpg-drake run`` makes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (LogVectorOutput, MatrixGain,
                                        TrajectorySource)

from cpg_drake.control.controller import (AddCpgController,
                                          AddReflexController, AddSensors,
                                          AddWalkingSupervisor, CpgController,
                                          ReflexController, SensorGroup)
from cpg_drake.cpg.gaits import GetGait
from cpg_drake.robot.klibrary import LoadKLibrary
from cpg_drake.robot.leg_motion import LegMotionDesign
from cpg_drake.robot.model import (JOINT_TYPES, AddQuadruped,
                                   QuadrupedIndices, SetStandingState)
from cpg_drake.robot.terrain import AddTerrain
from cpg_drake.simulation.energy import ActuatorWork
from cpg_drake.simulation.fall import FallDetector
from cpg_drake.simulation.pushes import PushProfile, PushStartTimes


@dataclasses.dataclass
class QuadrupedDiagram:
    """A built quadruped diagram and handles to its parts."""

    diagram: object
    plant: object
    scene_graph: object
    indices: QuadrupedIndices
    terrain: object
    cpg: CpgController
    sensors: SensorGroup
    loggers: dict
    design: LegMotionDesign
    push_times: list
    fall_detector: FallDetector
    reflex_controller: ReflexController
    supervisor: object = None
    visualizer: object = None
    actuator_work: object = None
    robot_mass_kg: float = 0.0

    @property
    def units(self) -> list:
        """The four CpgUnits, in JOINT_TYPES order (empty with the Hopf
        model)."""
        return self.cpg.units

    @property
    def hopf(self):
        """The HopfCpg, or None (``cpg.model: tran2009``)."""
        return self.cpg.hopf

    @property
    def commander(self):
        """The CpgCommander."""
        return self.cpg.commander

    def Logs(self, root_context) -> dict:
        """Every logger's data, by name, plus their sample times ``t`` (and
        ``t_joint_command`` for the joint-command logger, which may run at
        its own period)."""
        logs = {}
        t = None
        for name, logger in self.loggers.items():
            log = logger.FindLog(root_context)
            logs[name] = log.data().copy()
            if name == "joint_command":
                logs["t_joint_command"] = log.sample_times().copy()
            else:
                t = log.sample_times().copy()
        logs["t"] = t if t is not None else np.zeros(0)
        logs["robot_mass_kg"] = np.array(self.robot_mass_kg)
        return logs


def _SetDefaultStance(built: QuadrupedDiagram, scenario, library) -> None:
    """The plant's default state: standing at the scenario's start, the
    feet on the ground, the joints in the CPG's first pose (stepping in
    place, t = 0), the body where the gait's design has it then (its
    height, pitch and roll at the gait phase 0: a bound starts rocked)."""
    context = built.diagram.CreateDefaultContext()
    plant = built.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x0, y0 = scenario.initial.x_m, scenario.initial.y_m
    ground = float(built.terrain.HeightAtPoint(x0, y0))
    height, pitch, roll, _ = library.BodyMotion(
        0.0, scenario.cpg.step_height_m, 0.0)
    SetStandingState(plant, plant_context,
                     hip_height=built.design.hip_height_m + float(height),
                     x=x0, y=y0, ground_z=ground, model=built.indices.model)
    if pitch or roll:
        body = plant.get_body(built.indices.body_index)
        X_WB = plant.GetFreeBodyPose(plant_context, body)
        plant.SetFreeBodyPose(plant_context, body, RigidTransform(
            RollPitchYaw(float(roll), float(pitch), 0.0),
            X_WB.translation()))
    q = plant.GetPositions(plant_context).copy()
    commanded = built.cpg.CommandedPositions(context)
    for k in range(len(JOINT_TYPES)):
        q[built.indices.q_index[k]] = commanded[k]
    plant.SetDefaultPositions(q)


def _AddActuatorWork(builder, plant, indices, scenario):
    """The actuators' torques in command layout (``actuation``) and their
    work (``ActuatorWork``), from the plant's net actuation."""
    actuation = plant.get_net_actuation_output_port(indices.model)
    to_command = builder.AddNamedSystem(
        "actuation_in_command_order",
        MatrixGain(indices.command_to_actuation.T))
    builder.Connect(actuation, to_command.get_input_port())
    step = scenario.plant_config.time_step or \
        scenario.simulator_config.max_step_size
    work = builder.AddNamedSystem("actuator_work", ActuatorWork(
        indices.ActuatedStateSelector()[indices.num_actuators:], step))
    builder.Connect(actuation, work.GetInputPort("actuation"))
    builder.Connect(plant.get_state_output_port(),
                    work.GetInputPort("state"))
    return to_command, work


def _AddLoggers(builder, built_parts, scenario) -> dict:
    sensors, cpg, reflex, plant, energy = built_parts
    dt = scenario.output.log_period_s
    body, feet = sensors.body, sensors.feet
    loggers = {
        "body_pose_rpy": LogVectorOutput(
            body.GetOutputPort("body_pose_rpy"), builder, dt),
        "body_velocity": LogVectorOutput(
            body.GetOutputPort("body_velocity"), builder, dt),
        "joint_state": LogVectorOutput(
            body.GetOutputPort("joint_state"), builder, dt),
        "joint_command": LogVectorOutput(
            cpg.joint_command.get_output_port(), builder,
            scenario.output.command_log_period_s or dt),
        "foot_forces": LogVectorOutput(
            feet.GetOutputPort("foot_forces"), builder, dt),
        "body_contact": LogVectorOutput(
            feet.GetOutputPort("body_contact"), builder, dt),
        "active_reflexes": LogVectorOutput(
            reflex.observer.GetOutputPort("active_reflexes"), builder, dt),
        "reflex": LogVectorOutput(
            reflex.total.get_total_output_port(), builder, dt),
        **{f"reflex_{name}": LogVectorOutput(
            module.GetOutputPort("reflex"), builder, dt)
           for name, module in reflex.reflexes.items()},
        **{f"offsets_{name}": LogVectorOutput(
            module.GetOutputPort("foot_offsets"), builder, dt)
           for name, module in reflex.offset_modules.items()},
        **({"phase_feedback": LogVectorOutput(
            reflex.phase_feedback.GetOutputPort("phase_feedback"), builder,
            dt)} if reflex.phase_feedback is not None else {}),
        "k_vector": LogVectorOutput(
            cpg.commander.get_k_vector_output_port(), builder, dt),
        # Each leg's CPG phase in [0, 1) (touchdown at 0), as the state
        # analysis reads it.
        "leg_phase": LogVectorOutput(cpg.get_phase_output_port(), builder,
                                     dt),
        # The full [q; v], for replays and videos.
        "plant_state": LogVectorOutput(plant.get_state_output_port(),
                                       builder, dt),
        # Joint torques ([joint type, leg] layout) and their work (J).
        "actuation": LogVectorOutput(energy[0].get_output_port(), builder,
                                     dt),
        "actuator_work": LogVectorOutput(energy[1].GetOutputPort("work"),
                                         builder, dt),
    }
    for joint, unit in zip(JOINT_TYPES, cpg.units):
        loggers[f"neurons_{joint}"] = LogVectorOutput(
            unit.get_neurons_output_port(), builder, dt)
    if cpg.hopf is not None:
        # [r (4); ψ (4); reflex offsets (16); β; β̇].
        loggers["hopf_state"] = LogVectorOutput(
            cpg.hopf.get_cpg_state_output_port(), builder, dt)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    return loggers


def MakeQuadrupedDiagram(scenario, meshcat=None) -> QuadrupedDiagram:
    """Builds the named diagram "quadruped" for a Scenario; its default
    context is the scenario's initial state (see the module)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    plant.set_name("plant")
    model = AddQuadruped(plant, scenario.robot)
    terrain = AddTerrain(plant, scenario.terrain)
    plant.Finalize()
    indices = QuadrupedIndices.FromPlant(plant, model)

    gait = GetGait(scenario.cpg.gait)
    library = LoadKLibrary(gait.name)
    supervised = scenario.heading.enabled or scenario.speed_control.enabled
    cpg = AddCpgController(
        builder, plant, indices, scenario.cpg, scenario.speed_mps,
        scenario.commands, scenario.robot,
        update_period_s=(scenario.heading.update_period_s if supervised
                         else None),
        stride_transition_s=scenario.heading.transition_s)
    sensors = AddSensors(builder, plant, indices)
    reflex_controller = AddReflexController(
        builder, cpg, sensors, scenario.reflexes, library.duty_factor,
        scenario.cpg.step_height_m, y0=scenario.initial.y_m)
    supervisor = None
    if supervised:
        supervisor = AddWalkingSupervisor(
            builder, sensors, cpg, scenario.heading, scenario.speed_control,
            y0=scenario.initial.y_m, start_s=scenario.cpg.startup_s)

    fall_detector = builder.AddNamedSystem(
        "fall_detector", FallDetector(terrain, scenario.fall))
    builder.Connect(sensors.Port("body_pose_rpy"),
                    fall_detector.GetInputPort("body_pose_rpy"))
    builder.Connect(sensors.Port("body_contact"),
                    fall_detector.GetInputPort("body_contact"))

    push_times = PushStartTimes(scenario.pushes, library.period,
                                gait.phase_offsets[0])
    if scenario.pushes:
        pushes = builder.AddNamedSystem("pushes", TrajectorySource(
            PushProfile(scenario.pushes, indices, push_times,
                        scenario.duration_s)))
        builder.Connect(pushes.get_output_port(),
                        plant.get_applied_generalized_force_input_port())

    energy = _AddActuatorWork(builder, plant, indices, scenario)
    loggers = _AddLoggers(builder, (sensors, cpg, reflex_controller, plant,
                                    energy), scenario)
    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph,
                                                    meshcat)
    diagram = builder.Build()
    diagram.set_name("quadruped")
    design = LegMotionDesign(**library.design) if library.design else \
        LegMotionDesign()
    built = QuadrupedDiagram(
        diagram=diagram, plant=plant, scene_graph=scene_graph,
        indices=indices, terrain=terrain, cpg=cpg, sensors=sensors,
        loggers=loggers, design=design, push_times=push_times,
        fall_detector=fall_detector, reflex_controller=reflex_controller,
        supervisor=supervisor, visualizer=visualizer,
        actuator_work=energy[1],
        robot_mass_kg=float(plant.CalcTotalMass(
            plant.CreateDefaultContext(), [indices.model])))
    _SetDefaultStance(built, scenario, library)
    return built
