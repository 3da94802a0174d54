"""The quadruped diagram: a MultibodyPlant loaded from URDF on a terrain,
driven by four CpgUnits (one per actuated joint type) through the plant's
desired-state input, with the sensor group, the central controller (state
analysis and the three reflexes, Figs. 4-5) and loggers.

    plant ─ state ─> body_state_sensor ─┐
      ├─ contact_results ─> foot_contact_sensor ─┤
      ├─ generalized_acceleration ─> body_acceleration ─┤
      │                                     state_analysis (rate_hz)
      │                         rpy_balance, collision, body_balance reflexes
      │                          reflex_sum ─> Demultiplexer (per joint type)
      └── desired_state <── MatrixGain <── Multiplexer <── cpg_{joint} ×4
                                                  └─> cpg_joint_command (logged)
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource,
                                        Demultiplexer, LogVectorOutput,
                                        MatrixGain, Multiplexer,
                                        TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from cpg_drake.cpg.unit import CpgParams, CpgUnit
from cpg_drake.cpg.gaits import NUM_LEGS, GetGait
from cpg_drake.robot.klibrary import KLibrary, LoadKLibrary
from cpg_drake.robot.leg_motion import LegMotionDesign
from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
from cpg_drake.robot.model import (JOINT_TYPES, AddQuadruped, QuadrupedIndices,
                             SetStandingState)
from cpg_drake.control.reflexes import (BodyBalanceReflex, CollisionReflex,
                                ReflexSum, RpyBalanceReflex)
from cpg_drake.control.sensors import BodyStateSensor, FallDetector, FootContactSensor
from cpg_drake.control.state_analysis import ReflexConfig, StateAnalysisObserver
from cpg_drake.robot.terrain import AddTerrain


# Legs on each side, for steering (indices into LEGS = LF, RF, LH, RH).
LEFT_LEGS = [0, 2]
RIGHT_LEGS = [1, 3]


@dataclasses.dataclass
class CpgController:
    """The four CpgUnits and what they need to change speed or gait.

    The k vector of §III-A is chosen per leg: a speed difference between
    the sides (``Steer``) makes the robot turn, which is how the heading
    controller holds the walking line.

    Attributes:
        units: CpgUnit per joint type, in JOINT_TYPES order.
        desired: The system whose output is the 16 commanded joint angles
            then the 16 rates, [joint type, leg] layout.
    """

    units: list
    desired: object
    libraries: dict
    networks: dict
    step_height_m: float
    network_kind: str
    gait: str
    speed_mps: float
    speed_difference_mps: float = 0.0
    command_mps: float = 0.0

    def Library(self, gait: str) -> KLibrary:
        """The k-library of ``gait`` (loaded once)."""
        if gait not in self.libraries:
            self.libraries[gait] = LoadKLibrary(gait)
        return self.libraries[gait]

    def Network(self, gait: str, period: float):
        """The network of ``gait`` (loaded once)."""
        if gait not in self.networks:
            self.networks[gait] = LoadGaitNetwork(gait, self.network_kind,
                                                  period)
        return self.networks[gait]

    def Coefficients(self):
        """(a, b), each (4 joint types, 4 legs, N+1), for the current gait,
        speed and side speed difference (right minus left)."""
        lib = self.Library(self.gait)
        lo, hi = lib.speed_range
        half = 0.5 * self.speed_difference_mps
        a, b = lib.Coefficients(self.speed_mps, self.step_height_m)
        if half != 0.0:
            a, b = a.copy(), b.copy()
            for legs, v in ((LEFT_LEGS, self.speed_mps - half),
                            (RIGHT_LEGS, self.speed_mps + half)):
                a_s, b_s = lib.Coefficients(float(np.clip(v, lo, hi)),
                                            self.step_height_m)
                a[:, legs], b[:, legs] = a_s[:, legs], b_s[:, legs]
        return a, b

    def _Apply(self, root_context, transition_s):
        a, b = self.Coefficients()
        for k, unit in enumerate(self.units):
            unit.SetFourierCoefficients(
                unit.GetMyMutableContextFromRoot(root_context), a[k], b[k],
                transition_s)

    def SetSpeed(self, root_context, speed: float,
                 transition_s: float | None = None) -> None:
        """Commands a body speed: blends every unit to the k-library
        coefficients at ``speed`` (the supervisor may add a boost)."""
        lo, hi = self.Library(self.gait).speed_range
        if not lo <= speed <= hi:
            raise ValueError(f"speed {speed} m/s is outside the {self.gait} "
                             f"k-library range [{lo:g}, {hi:g}]")
        self.command_mps = speed
        self.SetStride(root_context, speed, self.speed_difference_mps,
                       transition_s)

    def SetStride(self, root_context, speed: float, speed_difference: float,
                  transition_s: float | None = None) -> None:
        """The stroke speed of the legs and the right-minus-left difference
        (positive turns left), clipped to the library's range."""
        lo, hi = self.Library(self.gait).speed_range
        self.speed_mps = float(np.clip(speed, lo, hi))
        self.speed_difference_mps = float(speed_difference)
        self._Apply(root_context, transition_s)

    def SetGait(self, root_context, gait: str, speed: float | None = None,
                transition_s: float | None = None) -> None:
        """Changes gait at run time: network, leg offsets, period and the
        gait's leg-motion coefficients, all without a rebuild."""
        g = GetGait(gait)
        lib = self.Library(g.name)
        self.gait = g.name
        if speed is not None:
            self.command_mps = speed
        lo, hi = lib.speed_range
        self.command_mps = float(np.clip(self.command_mps, lo, hi))
        self.speed_mps = float(np.clip(self.speed_mps, lo, hi))
        network = self.Network(g.name, lib.period)
        for unit in self.units:
            context = unit.GetMyMutableContextFromRoot(root_context)
            unit.SetPeriod(context, lib.period, transition_s)
            unit.SetGait(context, g, network=network,
                         transition_s=transition_s)
        self._Apply(root_context, transition_s)


def MakeCpgParams(gait: str, speed: float, step_height: float,
                  network_kind: str = "trained", regulation_gain: float = 2.0,
                  reflex_gain_floor: float = 0.2, transition_s: float = 1.0,
                  library: KLibrary | None = None, interpolate: bool = True,
                  ) -> list[CpgParams]:
    """CpgParams for the four joint types, from the k-library and the
    shipped network of ``gait``."""
    g = GetGait(gait)
    lib = library or LoadKLibrary(g.name)
    a, b = lib.Coefficients(speed, step_height, interpolate)
    network = LoadGaitNetwork(g.name, network_kind, lib.period)
    return [CpgParams(network=network, a=a[k], b=b[k], period=lib.period,
                      phase_offsets=g.phase_offsets,
                      regulation_gain=regulation_gain,
                      reflex_gain_floor=reflex_gain_floor,
                      transition_s=transition_s)
            for k in range(len(JOINT_TYPES))]


def AddCpgController(builder: DiagramBuilder, plant, indices:
                     QuadrupedIndices, params: list[CpgParams],
                     connect_zero_reflexes: bool = True,
                     robot_config=None,
                     implementation: str = "leaf_system"
                     ) -> list:
    """Adds one CpgUnit per joint type and wires their outputs into the
    plant's desired-state input port.

    With ``robot_config.pd_controlled`` False (e.g. a continuous plant) the
    commands go through a PidController to the actuation input instead.

    Returns:
        (units, joint_command): the units, in JOINT_TYPES order, named
        ``cpg_<joint type>``, and the system ``cpg_joint_command`` whose
        output is the 32 commanded joint positions then velocities in
        [joint type, leg] layout.
    """
    if len(params) != len(JOINT_TYPES):
        raise ValueError(f"AddCpgController needs one CpgParams per joint "
                         f"type {JOINT_TYPES}, got {len(params)}")
    if implementation == "primitives":
        from cpg_drake.cpg.unit_primitives import MakePrimitivesCpgUnit as Make
    elif implementation == "leaf_system":
        Make = CpgUnit
    else:
        raise ValueError(f"Unknown CPG implementation {implementation!r}; "
                         f"use 'leaf_system' or 'primitives'")
    units = [builder.AddNamedSystem(f"cpg_{joint}", Make(p, joint))
             for joint, p in zip(JOINT_TYPES, params)]
    # Each unit's desired_state is [θ (4); θ̇ (4)]; one port per unit keeps
    # the Python calls per step down. `per_unit` reorders the stacked ports
    # into the command layout [q_cmd (16); v_cmd (16)].
    stacked = builder.AddNamedSystem(
        "cpg_desired_states", Multiplexer([2 * NUM_LEGS] * len(units)))
    for k, unit in enumerate(units):
        builder.Connect(unit.get_desired_state_output_port(),
                        stacked.get_input_port(k))
    per_unit = _CommandLayout(len(units))
    command = builder.AddNamedSystem("cpg_joint_command",
                                     MatrixGain(per_unit))
    builder.Connect(stacked.get_output_port(), command.get_input_port())
    to_actuators = builder.AddNamedSystem(
        "command_to_actuator_order",
        MatrixGain(indices.DesiredStateGain() @ per_unit))
    builder.Connect(stacked.get_output_port(), to_actuators.get_input_port())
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
    if connect_zero_reflexes:
        zero = builder.AddNamedSystem("zero_reflex",
                                      ConstantVectorSource(np.zeros(4)))
        for unit in units:
            builder.Connect(zero.get_output_port(),
                            unit.get_reflex_input_port())
    return units, command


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


@dataclasses.dataclass
class ReflexController:
    """The central controller's systems (Fig. 5)."""

    observer: StateAnalysisObserver
    reflexes: dict
    total: object


def AddReflexController(builder: DiagramBuilder, plant, indices:
                        QuadrupedIndices, units: list, body_sensor,
                        foot_sensor, config: ReflexConfig,
                        duty_factor: float) -> ReflexController:
    """Adds the state-analysis observer and the three reflex modules, and
    connects their sum to every CpgUnit's ``reflex`` input.

    The observer reads the sensors as a robot would: joint angles and
    rates, body roll-pitch-yaw, body acceleration (from the plant's
    generalized acceleration) and foot contact forces, plus the CPG's gait
    phase.
    """
    observer = builder.AddNamedSystem(
        "state_analysis", StateAnalysisObserver(config, duty_factor))
    builder.Connect(body_sensor.GetOutputPort("joint_state"),
                    observer.GetInputPort("joint_state"))
    builder.Connect(body_sensor.GetOutputPort("body_pose_rpy"),
                    observer.GetInputPort("body_pose_rpy"))
    builder.Connect(body_sensor.GetOutputPort("body_velocity"),
                    observer.GetInputPort("body_velocity"))
    select = np.zeros((3, indices.num_velocities))
    select[np.arange(3), indices.base_v_index[3:6]] = 1.0
    accel = builder.AddNamedSystem("body_acceleration", MatrixGain(select))
    builder.Connect(plant.get_generalized_acceleration_output_port(),
                    accel.get_input_port())
    builder.Connect(accel.get_output_port(),
                    observer.GetInputPort("body_acceleration"))
    builder.Connect(foot_sensor.GetOutputPort("foot_forces"),
                    observer.GetInputPort("foot_forces"))
    builder.Connect(units[0].get_phase_output_port(),
                    observer.GetInputPort("gait_phase"))
    cap = config.max_joint_rate_rad_s
    reflexes = {
        "rpy_balance": RpyBalanceReflex(config.rpy, cap),
        "collision": CollisionReflex(config.collision, cap),
        "body_balance": BodyBalanceReflex(config.body_balance, cap),
    }
    total = builder.AddNamedSystem("reflex_sum", ReflexSum(len(reflexes)))
    for n, (name, reflex) in enumerate(reflexes.items()):
        builder.AddNamedSystem(f"{name}_reflex", reflex)
        builder.Connect(observer.GetOutputPort("state_analysis"),
                        reflex.GetInputPort("state_analysis"))
        builder.Connect(reflex.GetOutputPort("reflex"),
                        total.get_input_port(n))
    split = builder.AddNamedSystem("reflex_per_joint_type",
                                   Demultiplexer(4 * NUM_LEGS, NUM_LEGS))
    builder.Connect(total.get_total_output_port(), split.get_input_port())
    for k, unit in enumerate(units):
        builder.Connect(split.get_output_port(k),
                        unit.get_reflex_input_port())
    return ReflexController(observer=observer, reflexes=reflexes,
                            total=total)


def PushProfile(pushes, indices: QuadrupedIndices, push_times,
                duration: float):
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


def PushStartTimes(scenario, period: float, phase_offset: float):
    """Start of each push: ``time_s``, or the first time after it at which
    leg LF's gait phase equals ``gait_phase``."""
    times = []
    for push in scenario.pushes:
        if push.gait_phase is None:
            times.append(push.time_s)
            continue
        phase = (push.time_s / period + phase_offset) % 1.0
        wait = (push.gait_phase - phase) % 1.0
        times.append(push.time_s + wait * period)
    return times


@dataclasses.dataclass
class QuadrupedDiagram:
    """A built quadruped diagram and handles to its parts."""

    diagram: object
    plant: object
    scene_graph: object
    indices: QuadrupedIndices
    terrain: object
    controller: CpgController
    loggers: dict
    design: LegMotionDesign
    push_times: list
    fall_detector: FallDetector = None
    reflex_controller: ReflexController = None
    visualizer: object = None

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
        return logs

    def SetInitialState(self, root_context, scenario) -> None:
        """The robot at rest in the CPG's first pose, feet on the ground,
        the CPG stepping in place (speed 0)."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        x0, y0 = scenario.initial.x_m, scenario.initial.y_m
        ground = float(self.terrain.HeightAt(np.array([x0]),
                                             np.array([y0]))[0])
        SetStandingState(self.plant, plant_context,
                         hip_height=self.design.hip_height_m, x=x0, y=y0,
                         ground_z=ground, model=self.indices.model)
        q = self.plant.GetPositions(plant_context).copy()
        controller = self.controller
        a, b = controller.Library(controller.gait).Coefficients(
            0.0, controller.step_height_m)
        controller.speed_mps = controller.command_mps = 0.0
        controller.speed_difference_mps = 0.0
        for k, unit in enumerate(controller.units):
            context = unit.GetMyMutableContextFromRoot(root_context)
            unit.SetFourierCoefficients(context, a[k], b[k], transition_s=0.0)
            unit.SetInitialState(context, t=0.0)
            q[self.indices.q_index[k]] = \
                unit.get_position_output_port().Eval(context)
        self.plant.SetPositions(plant_context, q)


def MakeQuadrupedDiagram(scenario, meshcat=None) -> QuadrupedDiagram:
    """Builds the named diagram "quadruped" for a Scenario.

    After ``SetInitialState`` the CPG steps in place (the speed-0 entry of
    the k-library); ``RunScenario`` then ramps it to the commanded speed.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    plant.set_name("plant")
    model = AddQuadruped(plant, scenario.robot)
    terrain = AddTerrain(plant, scenario.terrain)
    plant.Finalize()
    indices = QuadrupedIndices.FromPlant(plant, model)

    gait = GetGait(scenario.cpg.gait)
    library = LoadKLibrary(gait.name)
    # Built at the commanded speed, so that κ_i = a_1i (Eq. 4 exactly) where
    # the robot walks; SetInitialState then starts from stepping in place.
    params = MakeCpgParams(
        gait.name, scenario.speed_mps, scenario.cpg.step_height_m,
        scenario.cpg.network,
        scenario.cpg.regulation_gain, scenario.cpg.reflex_gain_floor,
        scenario.cpg.transition_s, library, scenario.cpg.interpolate_library)
    units, mux = AddCpgController(builder, plant, indices, params,
                                  connect_zero_reflexes=False,
                                  robot_config=scenario.robot,
                                  implementation=scenario.cpg.implementation)
    controller = CpgController(
        units=units, desired=mux, libraries={gait.name: library},
        networks={gait.name: params[0].network},
        step_height_m=scenario.cpg.step_height_m,
        network_kind=scenario.cpg.network, gait=gait.name, speed_mps=0.0)

    body_sensor = builder.AddNamedSystem("body_state_sensor",
                                         BodyStateSensor(indices))
    builder.Connect(plant.get_state_output_port(),
                    body_sensor.get_input_port())
    foot_sensor = builder.AddNamedSystem("foot_contact_sensor",
                                         FootContactSensor(indices))
    builder.Connect(plant.get_contact_results_output_port(),
                    foot_sensor.get_input_port())

    fall_detector = builder.AddNamedSystem(
        "fall_detector", FallDetector(terrain, scenario.fall))
    builder.Connect(body_sensor.GetOutputPort("body_pose_rpy"),
                    fall_detector.GetInputPort("body_pose_rpy"))
    builder.Connect(foot_sensor.GetOutputPort("body_contact"),
                    fall_detector.GetInputPort("body_contact"))

    reflex_controller = AddReflexController(
        builder, plant, indices, units, body_sensor, foot_sensor,
        scenario.reflexes, library.duty_factor)

    push_times = PushStartTimes(scenario, library.period,
                                gait.phase_offsets[0])
    if scenario.pushes:
        pushes = builder.AddNamedSystem("pushes", TrajectorySource(
            PushProfile(scenario.pushes, indices, push_times,
                        scenario.duration_s)))
        builder.Connect(pushes.get_output_port(),
                        plant.get_applied_generalized_force_input_port())

    dt = scenario.output.log_period_s
    loggers = {
        "body_pose_rpy": LogVectorOutput(
            body_sensor.GetOutputPort("body_pose_rpy"), builder, dt),
        "body_velocity": LogVectorOutput(
            body_sensor.GetOutputPort("body_velocity"), builder, dt),
        "joint_state": LogVectorOutput(
            body_sensor.GetOutputPort("joint_state"), builder, dt),
        "joint_command": LogVectorOutput(
            mux.get_output_port(), builder,
            scenario.output.command_log_period_s or dt),
        "foot_forces": LogVectorOutput(
            foot_sensor.GetOutputPort("foot_forces"), builder, dt),
        "body_contact": LogVectorOutput(
            foot_sensor.GetOutputPort("body_contact"), builder, dt),
        "active_reflexes": LogVectorOutput(
            reflex_controller.observer.GetOutputPort("active_reflexes"),
            builder, dt),
        "reflex": LogVectorOutput(
            reflex_controller.total.get_total_output_port(), builder, dt),
        **{f"reflex_{name}": LogVectorOutput(
            reflex.GetOutputPort("reflex"), builder, dt)
           for name, reflex in reflex_controller.reflexes.items()},
        # The full [q; v], for replays and videos.
        "plant_state": LogVectorOutput(plant.get_state_output_port(),
                                       builder, dt),
    }
    for joint, unit in zip(JOINT_TYPES, units):
        loggers[f"neurons_{joint}"] = LogVectorOutput(
            unit.get_neurons_output_port(), builder, dt)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")

    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph,
                                                    meshcat)
    diagram = builder.Build()
    diagram.set_name("quadruped")
    design = LegMotionDesign(**library.design) if library.design else \
        LegMotionDesign()
    return QuadrupedDiagram(
        diagram=diagram, plant=plant, scene_graph=scene_graph,
        indices=indices, terrain=terrain, controller=controller,
        loggers=loggers, design=design, push_times=push_times,
        fall_detector=fall_detector, reflex_controller=reflex_controller,
        visualizer=visualizer)
