"""The quadruped model: parsing, AddQuadruped, indices, and standing."""

import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (AddMultibodyPlant, MultibodyPlant,
                                     MultibodyPlantConfig)
from pydrake.multibody.tree import (ForceElementIndex, PrismaticSpring,
                                    RevoluteJoint)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from cpg_drake.cpg.gaits import LEGS
from cpg_drake.robot.kinematics import DEFAULT_LEG_GEOMETRY, FootPosition
from cpg_drake.robot.model import (BODY_NAME, JOINT_TYPES, LINK_TYPES,
                             QUADRUPED_URL, SLIDER, STANDING_HIP_HEIGHT,
                             AddQuadruped, CheckQuadrupedModel, JointName,
                             LinkName, ModelsDir, PdGains, QuadrupedIndices,
                             RegisterModelsPackage, RobotConfig,
                             SetStandingState, StandingPose,
                             StaticSliderCompression)
from cpg_drake.robot.terrain import AddTerrain, TerrainConfig

G = DEFAULT_LEG_GEOMETRY
SAP_POINT = dict(time_step=1e-3, discrete_contact_approximation="sap",
                 contact_model="point")


def _MakePlant(config=None, **plant_config):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(**(plant_config or SAP_POINT)), builder)
    model = AddQuadruped(plant, config)
    return builder, plant, scene_graph, model


@pytest.fixture(scope="module")
def finalized():
    builder, plant, scene_graph, model = _MakePlant()
    AddTerrain(plant, TerrainConfig())
    plant.Finalize()
    return plant, scene_graph, model


def test_models_dir_and_url():
    models = ModelsDir()
    assert (models / "quadruped.urdf").is_file()
    assert (models / "package.xml").is_file()
    assert "<name>cpg_drake</name>" in (models / "package.xml").read_text()
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    RegisterModelsPackage(parser)
    RegisterModelsPackage(parser)  # Idempotent.
    assert Path(parser.package_map().GetPath("cpg_drake")).resolve() == \
        models.resolve()
    (model,) = parser.AddModels(url=QUADRUPED_URL)
    assert plant.GetModelInstanceName(model) == "quadruped"


def test_model_structure(finalized):
    plant, _, model = finalized
    # 20 joints + the floating base: q = 7 + 20, v = 6 + 20.
    assert plant.num_positions(model) == 27
    assert plant.num_velocities(model) == 26
    assert plant.num_actuators(model) == 16
    assert plant.num_actuated_dofs(model) == 16
    context = plant.CreateDefaultContext()
    assert plant.CalcTotalMass(context, [model]) == pytest.approx(150.0)
    body = plant.GetBodyByName(BODY_NAME, model)
    assert body.is_floating_base_body()
    assert body.default_mass() == pytest.approx(110.0)
    effort = dict(hip_roll=250, hip_pitch=350, knee=350, ankle=150)
    for leg in LEGS:
        leg_mass = sum(plant.GetBodyByName(LinkName(leg, link),
                                           model).default_mass()
                       for link in LINK_TYPES)
        assert leg_mass == pytest.approx(10.0)
        for joint_type in JOINT_TYPES:
            joint = plant.GetJointByName(JointName(leg, joint_type), model)
            assert isinstance(joint, RevoluteJoint)
            axis = [1, 0, 0] if joint_type == "hip_roll" else [0, 1, 0]
            np.testing.assert_array_equal(joint.revolute_axis(), axis)
            lo = joint.position_lower_limits()[0]
            hi = joint.position_upper_limits()[0]
            assert lo <= 0.0 <= hi  # The zero configuration is allowed.
            actuator = plant.GetJointActuatorByName(
                JointName(leg, joint_type) + "_motor", model)
            assert actuator.effort_limit() == effort[joint_type]
        slider = plant.GetJointByName(JointName(leg, SLIDER), model)
        np.testing.assert_array_equal(slider.translation_axis(), [0, 0, 1])
        assert slider.default_damping() == RobotConfig().slider_damping
    # Rotational inertia of the body: a solid 0.84 x 0.30 x 0.18 m box.
    I = body.default_rotational_inertia().CopyToFullMatrix3()
    a, b, c = 0.84, 0.30, 0.18
    np.testing.assert_allclose(np.diag(I), 110 / 12 * np.array(
        [b * b + c * c, a * a + c * c, a * a + b * b]), rtol=1e-3)


def test_springs_and_gains():
    config = RobotConfig(knee=PdGains(kp=1234.0, kd=5.0),
                         slider_stiffness=30000.0, slider_preload=60.0)
    _, plant, _, model = _MakePlant(config)
    plant.Finalize()
    elements = [plant.get_force_element(ForceElementIndex(i))
                for i in range(plant.num_force_elements())]
    springs = [e for e in elements if isinstance(e, PrismaticSpring)]
    assert sorted(s.joint().name() for s in springs) == sorted(
        JointName(leg, SLIDER) for leg in LEGS)
    for s in springs:
        assert s.stiffness() == 30000.0
        assert s.nominal_position() == pytest.approx(-60.0 / 30000.0)
    for a in plant.GetJointActuatorIndices(model):
        actuator = plant.get_joint_actuator(a)
        joint_type = actuator.joint().name().split("_", 1)[1]
        gains = actuator.get_controller_gains()
        assert gains.p == config.Gains(joint_type).kp
        assert gains.d == config.Gains(joint_type).kd


def test_friction_and_collision_filters():
    _, plant, scene_graph, model = _MakePlant(RobotConfig(friction=0.5))
    inspector = scene_graph.model_inspector()

    def geometry(name):
        (g,) = plant.GetCollisionGeometriesForBody(
            plant.GetBodyByName(name, model))
        return g

    for name in ("body", "LF_foot", "RH_shank"):
        friction = inspector.GetProximityProperties(
            geometry(name)).GetProperty("material", "coulomb_friction")
        assert friction.static_friction() == 0.5
        assert friction.dynamic_friction() == 0.5
    filtered = inspector.CollisionFiltered
    assert filtered(geometry("LF_foot"), geometry("LF_shank"))
    assert filtered(geometry("LF_foot"), geometry("body"))
    assert filtered(geometry("RH_shank"), geometry("body"))
    # Different legs still collide with each other.
    assert not filtered(geometry("LF_foot"), geometry("LH_foot"))
    assert not filtered(geometry("LF_shank"), geometry("RF_shank"))


def test_plant_checks():
    with pytest.raises(ValueError, match="SAP"):
        _MakePlant(time_step=1e-3, discrete_contact_approximation="tamsi")
    with pytest.raises(ValueError, match="continuous"):
        _MakePlant(time_step=0.0)
    # "lagged" (the MultibodyPlantConfig default) is solved by SAP too.
    _MakePlant(time_step=1e-3, discrete_contact_approximation="lagged")
    # Without PD, any plant is fine.
    _MakePlant(RobotConfig(pd_controlled=False), time_step=0.0)
    builder, plant, _, _ = _MakePlant()
    plant.Finalize()
    with pytest.raises(ValueError, match="before"):
        AddQuadruped(plant)


@pytest.mark.parametrize("field, value, match", [
    ("knee", PdGains(kp=0.0, kd=1.0), r"knee\.kp"),
    ("ankle", PdGains(kp=10.0, kd=-1.0), r"ankle\.kd"),
    ("slider_stiffness", -1.0, "slider_stiffness"),
    ("slider_preload", -1.0, "slider_preload"),
    ("friction", 0.0, "friction"),
    ("model_url", "", "model_url"),
])
def test_config_validation(field, value, match):
    config = RobotConfig(**{field: value})
    with pytest.raises(ValueError, match=match):
        config.Validate()
    with pytest.raises(ValueError, match=match):
        AddQuadruped(MultibodyPlant(1e-3), config)


def test_config_yaml():
    config = yaml_load_typed(schema=RobotConfig, data="""
knee: {kp: 2500.0, kd: 40.0}
slider_stiffness: 35000.0
""")
    assert config.knee == PdGains(kp=2500.0, kd=40.0)
    assert config.hip_roll == RobotConfig().hip_roll
    assert config.slider_stiffness == 35000.0
    config.Validate()


def test_check_quadruped_model_lists_missing():
    plant = MultibodyPlant(1e-3)
    urdf = """<robot name="tripod">
      <link name="body"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
      </inertial></link>
      <link name="LF_hip"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
      </inertial></link>
      <joint name="LF_hip_roll" type="continuous">
        <parent link="body"/><child link="LF_hip"/><axis xyz="1 0 0"/>
      </joint>
    </robot>"""
    (model,) = Parser(plant).AddModelsFromString(urdf, "urdf")
    with pytest.raises(ValueError) as info:
        CheckQuadrupedModel(plant, model)
    message = str(info.value)
    assert "actuator on joint 'LF_hip_roll'" in message
    assert "joint 'RH_slider'" in message and "body 'LF_foot'" in message


def test_indices(finalized):
    plant, _, model = finalized
    indices = QuadrupedIndices.FromPlant(plant, model)
    assert indices.num_actuators == 16
    for k, joint_type in enumerate(JOINT_TYPES):
        for i, leg in enumerate(LEGS):
            joint = plant.GetJointByName(JointName(leg, joint_type), model)
            assert indices.q_index[k, i] == joint.position_start()
            assert indices.v_index[k, i] == joint.velocity_start()
    P = indices.command_to_actuation
    np.testing.assert_array_equal(P @ P.T, np.eye(16))  # A permutation.
    # Desired state: a distinct value per (joint type, leg) lands on that
    # joint's actuator, for both q_d and v_d.
    q_cmd = np.arange(16.0).reshape(4, 4)
    v_cmd = 100 + q_cmd
    x_d = indices.DesiredState(q_cmd, v_cmd)
    np.testing.assert_array_equal(
        x_d, indices.DesiredStateGain() @ np.concatenate(
            [q_cmd.reshape(-1), v_cmd.reshape(-1)]))
    for row, a in enumerate(plant.GetJointActuatorIndices(model)):
        leg, joint_type = plant.get_joint_actuator(a).joint().name().split(
            "_", 1)
        assert indices.actuator_order[row] == (leg, joint_type)
        k, i = JOINT_TYPES.index(joint_type), LEGS.index(leg)
        assert x_d[row] == q_cmd[k, i] and x_d[16 + row] == v_cmd[k, i]
    # The state selector reads joint (q, v) back in command order, and
    # Drake's own actuation matrix agrees with the actuator order.
    context = plant.CreateDefaultContext()
    q = plant.GetPositions(context)
    q[indices.q_index.reshape(-1)] = 0.01 * np.arange(16)
    plant.SetPositions(context, q)
    x = plant.GetPositionsAndVelocities(context)
    np.testing.assert_allclose(indices.StateSelector() @ x,
                               np.concatenate([0.01 * np.arange(16),
                                               np.zeros(16)]))
    np.testing.assert_allclose(indices.JointPositions(q).reshape(-1),
                               0.01 * np.arange(16))
    B = plant.MakeActuationMatrix()  # (nv, nu), columns in actuator order.
    np.testing.assert_array_equal(
        indices.ActuatedStateSelector()[16:, plant.num_positions():], B.T)
    assert len(indices.FootFrames(plant)) == 4
    assert indices.BodyFrame(plant).name() == BODY_NAME
    assert len(set(indices.base_q_index) & set(indices.q_index.flat)) == 0
    with pytest.raises(ValueError, match="shape"):
        indices.DesiredState(np.zeros(5))


def test_standing_pose_puts_feet_under_hips():
    pose = StandingPose(0.68, slider=0.01)
    assert pose.shape == (4, 4)
    for i, leg in enumerate(LEGS):
        np.testing.assert_allclose(FootPosition(leg, pose[:, i], 0.01),
                                   [0, 0, -(0.68 - G.foot_radius)],
                                   atol=1e-12)
        assert np.sign(pose[2, i]) == G.knee_sign(leg)  # The "><" knees.
    with pytest.raises(ValueError, match="unreachable"):
        StandingPose(0.95)


def _StandingSimulation(terrain=None, **plant_config):
    builder, plant, _, model = _MakePlant(**plant_config)
    AddTerrain(plant, terrain or TerrainConfig(kind="flat"))
    plant.Finalize()
    indices = QuadrupedIndices.FromPlant(plant, model)
    pose = SetStandingState(plant, plant.CreateDefaultContext())
    # Commands in command order go through the MatrixGain, as a CPG's would.
    commands = builder.AddSystem(ConstantVectorSource(
        np.concatenate([pose.reshape(-1), np.zeros(16)])))
    gain = builder.AddSystem(MatrixGain(indices.DesiredStateGain()))
    builder.Connect(commands.get_output_port(), gain.get_input_port())
    builder.Connect(gain.get_output_port(),
                    plant.get_desired_state_input_port(model))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant_context = plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context())
    SetStandingState(plant, plant_context)
    simulator.Initialize()
    return simulator, plant, plant_context, indices, pose


def test_robot_stands():
    """2 s of standing on flat ground under the joint PD controllers."""
    simulator, plant, plant_context, indices, pose = _StandingSimulation()
    sliders0 = plant.GetPositions(plant_context)[indices.slider_q_index]
    body = plant.get_body(indices.body_index)
    heights, tilts = [], []
    start = time.perf_counter()
    for t in np.arange(0.05, 2.0 + 1e-9, 0.05):
        simulator.AdvanceTo(t)
        X_WB = plant.EvalBodyPoseInWorld(plant_context, body)
        heights.append(X_WB.translation()[2])
        tilts.append(np.abs(RollPitchYaw(X_WB.rotation()).vector()[:2]))
    wall = time.perf_counter() - start
    print(f"\nstand test: 2.0 s simulated in {wall:.2f} s wall, real-time "
          f"factor {2.0 / wall:.2f}; final hip height {heights[-1]:.4f} m")
    assert np.max(np.abs(np.array(heights) - STANDING_HIP_HEIGHT)) < 0.02
    assert np.degrees(np.max(tilts)) < 2.0
    q = plant.GetPositions(plant_context)
    sliders = q[indices.slider_q_index]
    assert np.all(sliders > 0) and np.all(sliders < G.slider_travel)
    # Static balance of the slider spring: nominal + W / k with W the weight
    # above the sliders, shared by four feet.
    config = RobotConfig()
    weight = (150.0 - 4 * 0.5) * 9.81 / 4
    expected = StaticSliderCompression(config.slider_stiffness,
                                       config.slider_nominal_position, weight)
    np.testing.assert_allclose(sliders0, expected, atol=1e-6)
    np.testing.assert_allclose(sliders, expected, atol=1e-3)
    # The joints hold the pose (the PD sag is about 1°).
    np.testing.assert_allclose(indices.JointPositions(q), pose,
                               atol=np.radians(2))
    # Only the four feet touch the ground.
    contacts = plant.get_contact_results_output_port().Eval(plant_context)
    assert contacts.num_point_pair_contacts() == 4


def test_stands_with_default_plant_config():
    """MultibodyPlantConfig's defaults (lagged SAP, hydroelastic with
    fallback): the model has no hydroelastic geometry, so contact falls back
    to point contact and the robot stands the same."""
    simulator, plant, plant_context, indices, _ = _StandingSimulation(
        time_step=1e-3)
    assert plant.get_discrete_contact_approximation().name == "kLagged"
    simulator.AdvanceTo(0.5)
    z = plant.EvalBodyPoseInWorld(
        plant_context, plant.get_body(indices.body_index)).translation()[2]
    assert abs(z - STANDING_HIP_HEIGHT) < 0.02
