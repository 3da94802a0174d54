"""The sensor group against the plant's own kinematics."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from cpg_drake.robot.model import AddQuadruped, QuadrupedIndices
from cpg_drake.control.sensors import BodyStateSensor, QuaternionToRpy


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_to_rpy_matches_drake(seed):
    q = np.random.default_rng(seed).normal(size=4)
    expected = RollPitchYaw(Quaternion(q / np.linalg.norm(q))).vector()
    # Unnormalized input is normalized first.
    np.testing.assert_allclose(QuaternionToRpy(*(3.0 * q)), expected,
                               atol=1e-12)


def test_body_state_sensor_reports_the_plant_state():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3),
                                 builder)
    model = AddQuadruped(plant)
    plant.Finalize()
    indices = QuadrupedIndices.FromPlant(plant, model)
    sensor = builder.AddSystem(BodyStateSensor(indices))
    builder.Connect(plant.get_state_output_port(), sensor.get_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    rng = np.random.default_rng(4)
    body = plant.get_body(indices.body_index)
    X_WB = RigidTransform(RollPitchYaw(0.2, -0.3, 1.1), [1.0, -2.0, 0.6])
    plant.SetFreeBodyPose(plant_context, body, X_WB)
    v = rng.normal(size=plant.num_velocities())
    plant.SetVelocities(plant_context, v)
    q = plant.GetPositions(plant_context).copy()
    q[indices.q_index.reshape(-1)] = rng.uniform(-0.5, 0.5, 16)
    plant.SetPositions(plant_context, q)
    sensor_context = sensor.GetMyContextFromRoot(context)

    pose = sensor.GetOutputPort("body_pose_rpy").Eval(sensor_context)
    np.testing.assert_allclose(pose[:3], X_WB.translation(), atol=1e-12)
    np.testing.assert_allclose(pose[3:], [0.2, -0.3, 1.1], atol=1e-12)
    V_WB = plant.EvalBodySpatialVelocityInWorld(plant_context, body)
    velocity = sensor.GetOutputPort("body_velocity").Eval(sensor_context)
    np.testing.assert_allclose(velocity[:3], V_WB.translational(),
                               atol=1e-12)
    np.testing.assert_allclose(velocity[3:], V_WB.rotational(), atol=1e-12)
    joints = sensor.GetOutputPort("joint_state").Eval(sensor_context)
    np.testing.assert_array_equal(joints[:16], indices.JointPositions(q)
                                  .reshape(-1))
    np.testing.assert_array_equal(joints[16:], indices.JointVelocities(v)
                                  .reshape(-1))
