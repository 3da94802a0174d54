"""The 20-DOF quadruped of Tran et al. (2009), §IV, as a Drake MultibodyPlant
model: parsing, slider springs, joint PD controllers, collision filters,
state/actuation indexing and a standing posture.

Typical use::

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3,
                             discrete_contact_approximation="sap",
                             contact_model="point"), builder)
    model = AddQuadruped(plant)
    AddTerrain(plant, TerrainConfig())
    plant.Finalize()
    indices = QuadrupedIndices.FromPlant(plant, model)
    # q_cmd[k, i]: angle of joint JOINT_TYPES[k] of leg LEGS[i].
    builder.Connect(...,  plant.get_desired_state_input_port(model))

The actuated joints are position-controlled by Drake's joint-level PD
controllers (τ = kp (q_d - q) + kd (v_d - v), clamped to the URDF effort
limits), which SAP solves implicitly; the command is the plant's
desired-state input port.
"""

# No `from __future__ import annotations`: pydrake's yaml_load_typed reads
# the dataclass field types, which must then be real types, not strings.
import dataclasses
from pathlib import Path

import numpy as np
from pydrake.geometry import (CollisionFilterDeclaration, ProximityProperties,
                              RoleAssign)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (CoulombFriction, DiscreteContactSolver,
                                     MultibodyPlant)
from pydrake.multibody.tree import (BodyIndex, ForceElementIndex,
                                    ModelInstanceIndex,
                                    PdControllerGains, PrismaticJoint,
                                    PrismaticSpring, RevoluteJoint)

from cpg_drake.cpg.gaits import LEGS, NUM_LEGS
from cpg_drake.robot.kinematics import (DEFAULT_LEG_GEOMETRY, InverseKinematics,
                                  LegGeometry)
from cpg_drake.resources import ModelsDir
from cpg_drake.config_fields import Field, Join, Require, ValidateFields

# CPG unit k drives joint JOINT_TYPES[k] of all four legs.
JOINT_TYPES = ("hip_roll", "hip_pitch", "knee", "ankle")
NUM_JOINT_TYPES = len(JOINT_TYPES)
SLIDER = "slider"
# Links of a leg, from the body down.
LINK_TYPES = ("hip", "thigh", "shank", "shock", "foot")
BODY_NAME = "body"
PACKAGE_NAME = "cpg_drake"
QUADRUPED_URL = f"package://{PACKAGE_NAME}/quadruped.urdf"
# Standing hip height above the ground (m); the body top is 0.09 m higher.
STANDING_HIP_HEIGHT = 0.70

__all__ = [
    "JOINT_TYPES", "NUM_JOINT_TYPES", "SLIDER", "LINK_TYPES", "BODY_NAME",
    "QUADRUPED_URL", "STANDING_HIP_HEIGHT", "JointName", "LinkName",
    "ModelsDir", "RegisterModelsPackage", "PdGains", "RobotConfig",
    "AddQuadruped", "CheckQuadrupedModel", "QuadrupedIndices",
    "StandingPose", "StaticSliderCompression", "SetStandingState",
]


def JointName(leg: str, joint_type: str) -> str:
    """Name of a joint in the model, e.g. JointName("LF", "knee") ==
    "LF_knee". ``joint_type`` is one of JOINT_TYPES or SLIDER."""
    if leg not in LEGS:
        raise ValueError(f"Unknown leg {leg!r}; expected one of {LEGS}")
    if joint_type not in JOINT_TYPES + (SLIDER,):
        raise ValueError(f"Unknown joint type {joint_type!r}; expected one "
                         f"of {JOINT_TYPES + (SLIDER,)}")
    return f"{leg}_{joint_type}"


def LinkName(leg: str, link_type: str) -> str:
    """Name of a leg link, e.g. LinkName("RH", "foot") == "RH_foot"."""
    if leg not in LEGS:
        raise ValueError(f"Unknown leg {leg!r}; expected one of {LEGS}")
    if link_type not in LINK_TYPES:
        raise ValueError(f"Unknown link type {link_type!r}; expected one of "
                         f"{LINK_TYPES}")
    return f"{leg}_{link_type}"


def RegisterModelsPackage(parser: Parser) -> None:
    """Makes ``package://cpg_drake/...`` resolve to `ModelsDir()`, for a
    checkout on PYTHONPATH and for an installed wheel alike."""
    package_map = parser.package_map()
    path = str(ModelsDir())
    if package_map.Contains(PACKAGE_NAME):
        if Path(package_map.GetPath(PACKAGE_NAME)).resolve() != Path(
                path).resolve():
            raise ValueError(
                f"The parser already maps package {PACKAGE_NAME!r} to "
                f"{package_map.GetPath(PACKAGE_NAME)}, not {path}")
        return
    package_map.Add(PACKAGE_NAME, path)


@dataclasses.dataclass
class PdGains:
    """Joint PD gains: τ = kp (q_d - q) + kd (v_d - v)."""

    kp: float = Field(3000.0, "stiffness", unit="N·m/rad", gt=0)
    kd: float = Field(60.0, "damping", unit="N·m·s/rad", ge=0)

    def Validate(self, prefix: str) -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


@dataclasses.dataclass
class RobotConfig:
    """Parameters of the robot model that a user may tweak.

    A leg (≈10 kg) has about 0.5 kg·m² about the hip, so kp = 3000 gives
    ≈ 12 Hz and kd = 60 a damping ratio ≈ 0.7; the body load at stance
    (≈ 60-130 N·m at the knee) costs ≈ 1-2°. The PD gains need a discrete
    plant solved by SAP (discrete_contact_approximation "sap", "similar" or
    "lagged"); with ``pd_controlled`` false the actuators take torques on
    the plant's actuation input port and any plant works (the diagram then
    closes the loop with a PidController). The 40 kN/m slider spring
    compresses ≈ 6.6 mm standing and ≈ 16 mm on two feet in a trot, within
    the 50 mm travel; 800 N·s/m is ζ ≈ 0.3 with a quarter of the body on
    it. Drake combines two surfaces' μ as 2 μ1 μ2 / (μ1 + μ2), so robot and
    terrain both at 0.7 give 0.7.
    """

    hip_roll: PdGains = Field(factory=lambda: PdGains(kp=3000.0, kd=60.0),
                              doc="PD gains of the four hip-roll joints")
    hip_pitch: PdGains = Field(factory=lambda: PdGains(kp=3000.0, kd=60.0),
                               doc="PD gains of the four hip-pitch joints")
    knee: PdGains = Field(factory=lambda: PdGains(kp=3000.0, kd=50.0),
                          doc="PD gains of the four knees")
    ankle: PdGains = Field(factory=lambda: PdGains(kp=1000.0, kd=20.0),
                           doc="PD gains of the four ankles")
    pd_controlled: bool = Field(True, "joint PD inside the plant (SAP); "
                                "false: a PidController and torques")
    slider_stiffness: float = Field(40000.0, "shock-absorber spring",
                                    unit="N/m", gt=0)
    slider_damping: float = Field(800.0, "shock-absorber damper (overrides "
                                  "the URDF)", unit="N·s/m", ge=0)
    slider_preload: float = Field(100.0, "spring force with the slider "
                                  "fully extended", unit="N", ge=0)
    friction: float = Field(0.7, "Coulomb friction of the robot's "
                            "collision geometry", unit="", gt=0)
    model_url: str = Field(QUADRUPED_URL, "the model to parse (a user URDF "
                           "must pass CheckQuadrupedModel)")

    def Gains(self, joint_type: str) -> PdGains:
        """The PD gains of ``joint_type`` (one of JOINT_TYPES)."""
        if joint_type not in JOINT_TYPES:
            raise ValueError(f"Unknown joint type {joint_type!r}; expected "
                             f"one of {JOINT_TYPES}")
        return getattr(self, joint_type)

    @property
    def slider_nominal_position(self) -> float:
        """PrismaticSpring nominal position: the preload as a (negative)
        compression, since positive slider q compresses the spring."""
        return -self.slider_preload / self.slider_stiffness

    @property
    def slider_capacity_N(self) -> float:
        """The static foot force that compresses a slider through its whole
        travel: above it the foot meets the world through the slider's
        stop."""
        return (self.slider_preload +
                self.slider_stiffness * DEFAULT_LEG_GEOMETRY.slider_travel)

    def Validate(self, prefix: str = "robot") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        for joint_type in JOINT_TYPES:
            gains = getattr(self, joint_type)
            Require(isinstance(gains, PdGains), Join(prefix, joint_type),
                    "PD gains {kp, kd}", gains)
        ValidateFields(self, prefix)
        Require(bool(self.model_url), Join(prefix, "model_url"),
                "a non-empty URL or path", self.model_url)


def _ActuatorIndices(plant, model):
    """The model's actuators in increasing JointActuatorIndex (the order of
    its actuation and desired-state ports). GetJointActuatorIndices(model)
    returns nothing before Finalize(), so filter the plant-wide list."""
    return [a for a in plant.GetJointActuatorIndices()
            if plant.get_joint_actuator(a).model_instance() == model]


def _CheckPlantSupportsPd(plant: MultibodyPlant) -> None:
    if plant.time_step() == 0:
        raise ValueError(
            "AddQuadruped: the plant is continuous (time_step = 0), where "
            "Drake does not support joint PD controllers. Use a discrete "
            "plant, e.g. MultibodyPlantConfig(time_step=1e-3, "
            "discrete_contact_approximation='sap'), or pass "
            "RobotConfig(pd_controlled=False) and drive the actuation input "
            "port with a controller (e.g. PidController).")
    if plant.get_discrete_contact_solver() != DiscreteContactSolver.kSap:
        raise ValueError(
            "AddQuadruped: joint PD controllers are only applied by Drake's "
            "SAP solver (TAMSI silently ignores them), but this plant uses "
            f"{plant.get_discrete_contact_approximation()}. Use "
            "MultibodyPlantConfig(discrete_contact_approximation='sap') "
            "('similar' or 'lagged' also solve with SAP), or pass "
            "RobotConfig(pd_controlled=False).")


def CheckQuadrupedModel(plant: MultibodyPlant,
                        model: ModelInstanceIndex) -> None:
    """Checks that ``model`` has the structure this library expects: a body
    named "body", and per leg the revolute joints {leg}_{JOINT_TYPES}, each
    with one actuator, a prismatic {leg}_slider and a body {leg}_foot; no
    other joint may be actuated.

    Raises:
        ValueError: listing everything missing or of the wrong kind.
    """
    problems = []
    if not plant.HasBodyNamed(BODY_NAME, model):
        problems.append(f"body {BODY_NAME!r}")
    actuated = {plant.get_joint_actuator(a).joint().name()
                for a in _ActuatorIndices(plant, model)}
    expected = {JointName(leg, t) for leg in LEGS for t in JOINT_TYPES}
    for name in sorted(actuated - expected):
        # The desired-state layout assumes exactly the 16 leg actuators.
        problems.append(f"no actuator expected on joint {name!r}")
    for leg in LEGS:
        for joint_type in JOINT_TYPES + (SLIDER,):
            name = JointName(leg, joint_type)
            if not plant.HasJointNamed(name, model):
                problems.append(f"joint {name!r}")
                continue
            joint = plant.GetJointByName(name, model)
            kind = PrismaticJoint if joint_type == SLIDER else RevoluteJoint
            if not isinstance(joint, kind):
                problems.append(f"joint {name!r} must be {kind.__name__}, "
                                f"is {joint.type_name()}")
            elif joint_type != SLIDER and name not in actuated:
                problems.append(f"actuator on joint {name!r}")
        foot = LinkName(leg, "foot")
        if not plant.HasBodyNamed(foot, model):
            problems.append(f"body {foot!r}")
    if problems:
        raise ValueError(
            f"Model instance {plant.GetModelInstanceName(model)!r} is not a "
            f"quadruped of the expected structure; missing or wrong: "
            + "; ".join(problems))


def _LegBodies(plant, model, leg):
    """The bodies of a leg: the chain from its foot up to (not including)
    the base body, whatever the links are called."""
    base = plant.GetBodyByName(BODY_NAME, model)
    bodies = []
    body = plant.GetBodyByName(LinkName(leg, "foot"), model)
    while body.index() != base.index():
        bodies.append(body)
        joint = next(plant.get_joint(j) for j in plant.GetJointIndices(model)
                     if plant.get_joint(j).child_body().index()
                     == body.index())
        body = joint.parent_body()
    return bodies


def AddQuadruped(plant: MultibodyPlant, config: RobotConfig | None = None,
                 parser: Parser | None = None) -> ModelInstanceIndex:
    """Adds the quadruped to ``plant`` (before Finalize()).

    Parses ``config.model_url``, adds a PrismaticSpring to each slider (the
    URDF parser ignores spring attributes) and sets its damping, sets the
    PD gains of the 16 actuators, sets the friction of the robot's collision
    geometry, and filters collisions within each leg and between each leg
    and the body (feet and shanks of different legs still collide).

    Args:
        plant: An unfinalized plant. With config.pd_controlled (default) it
            must be discrete and solved by SAP.
        config: Robot parameters; default RobotConfig().
        parser: Parser to use (e.g. one with auto-renaming for several
            robots); default Parser(plant).

    Returns:
        The model instance. Its name is "quadruped" (unless renamed).

    Raises:
        ValueError: on a bad config, an unsupported plant, or a model that
            fails `CheckQuadrupedModel`.
    """
    config = RobotConfig() if config is None else config
    config.Validate()
    if plant.is_finalized():
        raise ValueError("AddQuadruped must be called before "
                         "plant.Finalize()")
    if config.pd_controlled:
        _CheckPlantSupportsPd(plant)
    parser = Parser(plant) if parser is None else parser
    RegisterModelsPackage(parser)
    models = parser.AddModels(url=config.model_url)
    if len(models) != 1:
        raise ValueError(f"{config.model_url} must hold one model, got "
                         f"{len(models)}")
    model = models[0]
    CheckQuadrupedModel(plant, model)

    for leg in LEGS:
        slider = plant.GetJointByName(JointName(leg, SLIDER), model)
        slider.set_default_damping(config.slider_damping)
        plant.AddForceElement(PrismaticSpring(
            slider, config.slider_nominal_position, config.slider_stiffness))

    if config.pd_controlled:
        for a in _ActuatorIndices(plant, model):
            actuator = plant.get_joint_actuator(a)
            joint_type = actuator.joint().name().split("_", 1)[1]
            gains = config.Gains(joint_type)
            actuator.set_controller_gains(PdControllerGains(p=gains.kp,
                                                            d=gains.kd))

    scene_graph = parser.scene_graph()
    if scene_graph is not None:
        _SetFriction(plant, scene_graph, model, config.friction)
        base = plant.GetBodyByName(BODY_NAME, model)
        manager = scene_graph.collision_filter_manager()
        for leg in LEGS:
            # A leg's links overlap each other and the body at the hip by
            # design; these contacts are not physical.
            geometries = plant.CollectRegisteredGeometries(
                [base] + _LegBodies(plant, model, leg))
            manager.Apply(CollisionFilterDeclaration().ExcludeWithin(
                geometries))
    return model


def _SetFriction(plant, scene_graph, model, friction):
    inspector = scene_graph.model_inspector()
    for b in plant.GetBodyIndices(model):
        for geometry_id in plant.GetCollisionGeometriesForBody(
                plant.get_body(b)):
            props = inspector.GetProximityProperties(geometry_id)
            props = ProximityProperties(props)  # A mutable copy.
            mu = CoulombFriction(friction, friction)
            if props.HasProperty("material", "coulomb_friction"):
                props.UpdateProperty("material", "coulomb_friction", mu)
            else:
                props.AddProperty("material", "coulomb_friction", mu)
            scene_graph.AssignRole(plant.get_source_id(), geometry_id, props,
                                   RoleAssign.kReplace)


@dataclasses.dataclass
class QuadrupedIndices:
    """Where the quadruped's quantities live in a finalized plant.

    Joint arrays use the layout [k, i] = joint JOINT_TYPES[k] of leg LEGS[i]
    (CPG unit k drives row k); flattened, that is index 4 k + i
    ("command order").

    Attributes:
        model: The model instance.
        num_positions, num_velocities: Sizes of the whole plant's q and v.
        q_index, v_index: (4, 4) int arrays, index of each joint in the
            plant's q and v.
        slider_q_index, slider_v_index: (4,) per leg.
        base_q_index: (7,) floating-base q (quaternion w x y z, then p_WB).
        base_v_index: (6,) floating-base v (ω_WB, then v_WB), both in W.
        actuator_order: (leg, joint_type) of each entry of the model's
            actuation input port, i.e. increasing JointActuatorIndex; the
            desired-state input port is [q_d; v_d] in this order.
        command_to_actuation: (num_actuators, 16) permutation matrix P with
            u = P @ cmd.reshape(16) for cmd in the [k, i] layout.
        body_index: The "body" link.
        foot_body_indices: The "{leg}_foot" links (origin = sphere center).
    """

    model: ModelInstanceIndex
    num_positions: int
    num_velocities: int
    q_index: np.ndarray
    v_index: np.ndarray
    slider_q_index: np.ndarray
    slider_v_index: np.ndarray
    base_q_index: np.ndarray
    base_v_index: np.ndarray
    actuator_order: tuple
    command_to_actuation: np.ndarray
    body_index: BodyIndex
    foot_body_indices: tuple

    @classmethod
    def FromPlant(cls, plant: MultibodyPlant,
                  model: ModelInstanceIndex) -> "QuadrupedIndices":
        """Reads the indices from a finalized plant."""
        if not plant.is_finalized():
            raise ValueError("QuadrupedIndices.FromPlant needs a finalized "
                             "plant")
        CheckQuadrupedModel(plant, model)
        q_index = np.zeros((NUM_JOINT_TYPES, NUM_LEGS), dtype=int)
        v_index = np.zeros_like(q_index)
        for k, joint_type in enumerate(JOINT_TYPES):
            for i, leg in enumerate(LEGS):
                joint = plant.GetJointByName(JointName(leg, joint_type),
                                             model)
                q_index[k, i] = joint.position_start()
                v_index[k, i] = joint.velocity_start()
        sliders = [plant.GetJointByName(JointName(leg, SLIDER), model)
                   for leg in LEGS]
        body = plant.GetBodyByName(BODY_NAME, model)
        if not body.is_floating_base_body():
            raise ValueError("QuadrupedIndices: the body must be a floating "
                             "base (is it welded to the world?)")
        base_q = body.floating_positions_start() + np.arange(7)
        base_v = body.floating_velocities_start_in_v() + np.arange(6)
        actuators = [plant.get_joint_actuator(a)
                     for a in _ActuatorIndices(plant, model)]
        order = []
        P = np.zeros((len(actuators), NUM_JOINT_TYPES * NUM_LEGS))
        for row, actuator in enumerate(actuators):
            leg, joint_type = actuator.joint().name().split("_", 1)
            order.append((leg, joint_type))
            k, i = JOINT_TYPES.index(joint_type), LEGS.index(leg)
            P[row, NUM_LEGS * k + i] = 1.0
        return cls(
            model=model,
            num_positions=plant.num_positions(),
            num_velocities=plant.num_velocities(),
            q_index=q_index, v_index=v_index,
            slider_q_index=np.array([j.position_start() for j in sliders]),
            slider_v_index=np.array([j.velocity_start() for j in sliders]),
            base_q_index=base_q, base_v_index=base_v,
            actuator_order=tuple(order),
            command_to_actuation=P,
            body_index=body.index(),
            foot_body_indices=tuple(
                plant.GetBodyByName(LinkName(leg, "foot"), model).index()
                for leg in LEGS))

    @property
    def num_actuators(self) -> int:
        """Number of actuators of the model (16)."""
        return self.command_to_actuation.shape[0]

    def DesiredStateGain(self) -> np.ndarray:
        """(2 n_a, 32) matrix D with x_d = D @ [q_cmd(16); v_cmd(16)] in
        command order, for a MatrixGain feeding the desired-state port."""
        P = self.command_to_actuation
        Z = np.zeros_like(P)
        return np.block([[P, Z], [Z, P]])

    def DesiredState(self, q_cmd, v_cmd=None) -> np.ndarray:
        """The desired-state port value [q_d; v_d] for joint commands in the
        [k, i] layout (shape (4, 4) or (16,)); v_cmd defaults to zero."""
        q = _CommandVector(q_cmd, "q_cmd")
        v = np.zeros(16) if v_cmd is None else _CommandVector(v_cmd, "v_cmd")
        P = self.command_to_actuation
        return np.concatenate([P @ q, P @ v])

    def StateSelector(self) -> np.ndarray:
        """(32, nq + nv) matrix S with S @ x = [q(16); v(16)] in command
        order, for x the plant's full state (get_state_output_port())."""
        nx = self.num_positions + self.num_velocities
        S = np.zeros((32, nx))
        S[np.arange(16), self.q_index.reshape(-1)] = 1.0
        S[16 + np.arange(16), self.num_positions
          + self.v_index.reshape(-1)] = 1.0
        return S

    def ActuatedStateSelector(self) -> np.ndarray:
        """(2 n_a, nq + nv) matrix with rows [q; v] of the actuated joints in
        actuator order, e.g. the state_projection of a PidController whose
        output goes straight to the actuation input port."""
        S = self.StateSelector()
        return self.DesiredStateGain() @ S

    def JointPositions(self, q) -> np.ndarray:
        """(4, 4) [k, i] joint angles from the plant's q."""
        return np.asarray(q)[self.q_index]

    def JointVelocities(self, v) -> np.ndarray:
        """(4, 4) [k, i] joint rates from the plant's v."""
        return np.asarray(v)[self.v_index]

    def BodyFrame(self, plant: MultibodyPlant):
        """The body frame B."""
        return plant.get_body(self.body_index).body_frame()

    def FootFrames(self, plant: MultibodyPlant) -> list:
        """The foot frames F (origin = foot-sphere center), in LEGS order."""
        return [plant.get_body(b).body_frame()
                for b in self.foot_body_indices]


def _CommandVector(cmd, what):
    cmd = np.asarray(cmd, dtype=float)
    if cmd.shape not in ((NUM_JOINT_TYPES, NUM_LEGS),
                         (NUM_JOINT_TYPES * NUM_LEGS,)):
        raise ValueError(f"{what} must have shape (4, 4) [joint type, leg] "
                         f"or (16,), got {cmd.shape}")
    return cmd.reshape(-1)


def StandingPose(hip_height: float = STANDING_HIP_HEIGHT,
                 slider: float = 0.0,
                 geometry: LegGeometry | None = None) -> np.ndarray:
    """Joint angles with every foot straight under its hip, the hips
    ``hip_height`` above the ground, the body level and the foot segments
    vertical.

    Args:
        hip_height: Hip (and body-center) height above the ground (m).
        slider: Slider compression (m) assumed in every leg.

    Returns:
        (4, 4) array [k, i]: joint JOINT_TYPES[k] of leg LEGS[i].
    """
    g = DEFAULT_LEG_GEOMETRY if geometry is None else geometry
    if not np.isfinite(hip_height) or hip_height <= g.foot_radius:
        raise ValueError(f"hip_height must exceed the foot radius "
                         f"{g.foot_radius} m, got {hip_height!r}")
    p_HF = np.array([0.0, 0.0, -(hip_height - g.foot_radius)])
    return np.stack([InverseKinematics(leg, p_HF, slider, g)
                     for leg in LEGS], axis=1)


def StaticSliderCompression(stiffness: float, nominal_position: float,
                            supported_weight: float,
                            travel: float = DEFAULT_LEG_GEOMETRY.slider_travel
                            ) -> float:
    """Static slider compression (m) under ``supported_weight`` (N) on one
    foot: the spring balance nominal + W / k, clipped to [0, travel]."""
    return float(np.clip(nominal_position + supported_weight / stiffness,
                         0.0, travel))


def _SliderSprings(plant, model):
    """The PrismaticSpring on each leg's slider (None where there is none)."""
    springs = {}
    for f in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(f))
        if (isinstance(element, PrismaticSpring)
                and element.joint().model_instance() == model):
            springs[element.joint().name()] = element
    return {leg: springs.get(JointName(leg, SLIDER)) for leg in LEGS}


def SetStandingState(plant: MultibodyPlant, plant_context, hip_height:
                     float = STANDING_HIP_HEIGHT, x: float = 0.0,
                     y: float = 0.0, ground_z: float = 0.0,
                     model: ModelInstanceIndex | None = None,
                     geometry: LegGeometry | None = None) -> np.ndarray:
    """Puts the robot in ``plant_context`` at the standing posture: body
    level, facing +x, at (x, y, ground_z + hip_height), feet on the ground
    under the hips, the sliders at their static compression (from the
    plant's slider springs and the weight above them), all velocities zero.

    Args:
        model: The quadruped's model instance; default the one named
            "quadruped".

    Returns:
        The joint angles used, (4, 4) [k, i] (command layout), e.g. for
        QuadrupedIndices.DesiredState.
    """
    g = DEFAULT_LEG_GEOMETRY if geometry is None else geometry
    if model is None:
        model = plant.GetModelInstanceByName("quadruped")
    body = plant.GetBodyByName(BODY_NAME, model)
    feet = [plant.GetBodyByName(LinkName(leg, "foot"), model) for leg in LEGS]
    springs = _SliderSprings(plant, model)
    gravity = -plant.gravity_field().gravity_vector()[2]
    mass = plant.CalcTotalMass(plant_context, [model])
    foot_mass = sum(f.get_mass(plant_context) for f in feet)
    weight = (mass - foot_mass) * gravity / NUM_LEGS
    compressions = []
    for leg in LEGS:
        spring = springs[leg]
        compressions.append(0.0 if spring is None else StaticSliderCompression(
            spring.stiffness(), spring.nominal_position(), weight,
            g.slider_travel))
    pose = np.stack([StandingPose(hip_height, compressions[i], g)[:, i]
                     for i in range(NUM_LEGS)], axis=1)

    plant.SetFreeBodyPose(plant_context, body, RigidTransform(
        [x, y, ground_z + hip_height]))
    for i, leg in enumerate(LEGS):
        for k, joint_type in enumerate(JOINT_TYPES):
            plant.GetJointByName(JointName(leg, joint_type), model).set_angle(
                plant_context, pose[k, i])
        plant.GetJointByName(JointName(leg, SLIDER), model).set_translation(
            plant_context, compressions[i])
    plant.SetVelocities(plant_context, model,
                        np.zeros(plant.num_velocities(model)))
    return pose
