"""Analytic leg kinematics vs Drake's MultibodyPlant of the URDF."""

import numpy as np
import pytest
from pydrake.geometry import SceneGraph, Sphere
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from cpg_drake.cpg.gaits import LEGS
from cpg_drake.robot.kinematics import (DEFAULT_LEG_GEOMETRY, FootPosition,
                                  FootPositionInBody, InverseJacobian,
                                  InverseKinematics, InverseKinematicsInBody,
                                  Jacobian, LegGeometry, LegIndex,
                                  LegKinematics)
from cpg_drake.robot.model import (JOINT_TYPES, SLIDER, AddQuadruped, JointName,
                             LinkName, RobotConfig)

G = DEFAULT_LEG_GEOMETRY


@pytest.fixture(scope="module")
def plant_and_model():
    # Continuous plant without PD (kinematics only); a SceneGraph so that the
    # foot geometry can be checked.
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    model = AddQuadruped(plant, RobotConfig(pd_controlled=False))
    plant.Finalize()
    return plant, scene_graph, model


def _RandomJoints(rng, leg, n):
    """Random configurations inside the URDF limits, knee bent the leg's
    way."""
    q = np.column_stack([
        rng.uniform(-0.6, 0.6, n), rng.uniform(-1.2, 1.2, n),
        G.knee_sign(leg) * rng.uniform(0.1, 2.2, n), rng.uniform(-1.2, 1.2,
                                                                 n)])
    return q


def _SetLeg(plant, context, model, leg, q4, slider):
    for k, joint_type in enumerate(JOINT_TYPES):
        plant.GetJointByName(JointName(leg, joint_type), model).set_angle(
            context, q4[k])
    plant.GetJointByName(JointName(leg, SLIDER), model).set_translation(
        context, slider)


def test_geometry_matches_urdf(plant_and_model):
    plant, scene_graph, model = plant_and_model
    context = plant.CreateDefaultContext()
    body_frame = plant.GetFrameByName("body", model)
    inspector = scene_graph.model_inspector()
    for leg in LEGS:
        def p_B(link):
            return plant.CalcRelativeTransform(
                context, body_frame,
                plant.GetFrameByName(LinkName(leg, link), model)
            ).translation()
        np.testing.assert_allclose(p_B("hip"), G.p_BH(leg), atol=1e-12)
        np.testing.assert_allclose(p_B("thigh"), G.p_BH(leg), atol=1e-12)
        np.testing.assert_allclose(p_B("hip") - p_B("shank"),
                                   [0, 0, G.thigh_length], atol=1e-12)
        np.testing.assert_allclose(p_B("shank") - p_B("shock"),
                                   [0, 0, G.shank_length], atol=1e-12)
        np.testing.assert_allclose(p_B("shock") - p_B("foot"),
                                   [0, 0, G.foot_length], atol=1e-12)
        foot = plant.GetBodyByName(LinkName(leg, "foot"), model)
        (geometry_id,) = plant.GetCollisionGeometriesForBody(foot)
        shape = inspector.GetShape(geometry_id)
        assert isinstance(shape, Sphere)
        assert shape.radius() == pytest.approx(G.foot_radius)
        # The sphere is centered on the foot frame origin.
        np.testing.assert_allclose(
            inspector.GetPoseInFrame(geometry_id).translation(), 0,
            atol=1e-12)
        slider = plant.GetJointByName(JointName(leg, SLIDER), model)
        assert slider.position_lower_limits()[0] == 0.0
        assert slider.position_upper_limits()[0] == pytest.approx(
            G.slider_travel)
        knee = plant.GetJointByName(JointName(leg, "knee"), model)
        # The knee's range is on the side of its bend sign.
        lo = knee.position_lower_limits()[0]
        hi = knee.position_upper_limits()[0]
        assert (hi if G.knee_sign(leg) > 0 else -lo) > 2.0
        assert (-lo if G.knee_sign(leg) > 0 else hi) <= 0.1


def test_forward_kinematics_matches_plant(plant_and_model):
    plant, _, model = plant_and_model
    context = plant.CreateDefaultContext()
    body_frame = plant.GetFrameByName("body", model)
    rng = np.random.default_rng(0)
    for leg in LEGS:
        foot_frame = plant.GetFrameByName(LinkName(leg, "foot"), model)
        qs = _RandomJoints(rng, leg, 20)
        sliders = rng.uniform(0, G.slider_travel, 20)
        p_BF = FootPositionInBody(leg, qs, sliders)  # vectorized
        for q4, s, expected in zip(qs, sliders, p_BF):
            _SetLeg(plant, context, model, leg, q4, s)
            actual = plant.CalcRelativeTransform(
                context, body_frame, foot_frame).translation()
            np.testing.assert_allclose(expected, actual, atol=1e-12)
            np.testing.assert_allclose(FootPosition(leg, q4, s),
                                       actual - G.p_BH(leg), atol=1e-12)


def test_zero_configuration_points_down():
    for leg in LEGS:
        np.testing.assert_allclose(
            FootPosition(leg, np.zeros(4)),
            [0, 0, -(G.thigh_length + G.shank_length + G.foot_length)])
    # Sign conventions: +roll moves the foot to +y, +pitch moves it to -x.
    assert FootPosition("LF", [0.1, 0, 0, 0])[1] > 0
    assert FootPosition("LF", [0, 0.1, 0, 0])[0] < 0


def test_jacobian_matches_finite_differences_and_plant(plant_and_model):
    plant, _, model = plant_and_model
    context = plant.CreateDefaultContext()
    body_frame = plant.GetFrameByName("body", model)
    rng = np.random.default_rng(1)
    h = 1e-6
    for leg in LEGS:
        foot_frame = plant.GetFrameByName(LinkName(leg, "foot"), model)
        qs = _RandomJoints(rng, leg, 5)
        J = Jacobian(leg, qs, 0.01)
        assert J.shape == (5, 3, 4)
        for q4, Jq in zip(qs, J):
            numeric = np.column_stack([
                (FootPosition(leg, q4 + h * e, 0.01)
                 - FootPosition(leg, q4 - h * e, 0.01)) / (2 * h)
                for e in np.eye(4)])
            np.testing.assert_allclose(Jq, numeric, atol=1e-8)
            _SetLeg(plant, context, model, leg, q4, 0.01)
            Jv = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, foot_frame, [0, 0, 0],
                body_frame, body_frame)
            v_index = [plant.GetJointByName(JointName(leg, t),
                                            model).velocity_start()
                       for t in JOINT_TYPES]
            np.testing.assert_allclose(Jq, Jv[:, v_index], atol=1e-12)


def test_inverse_kinematics_round_trip():
    rng = np.random.default_rng(2)
    for leg in LEGS:
        # Targets in a box around the standing foot position.
        p_HF = np.column_stack([rng.uniform(-0.25, 0.25, 50),
                                rng.uniform(-0.15, 0.15, 50),
                                rng.uniform(-0.66, -0.45, 50)])
        for s in (0.0, 0.02):
            q = InverseKinematics(leg, p_HF, s)
            assert q.shape == (50, 4)
            np.testing.assert_allclose(FootPosition(leg, q, s), p_HF,
                                       atol=1e-12)
            # The foot segment is vertical in the leg plane.
            np.testing.assert_allclose(q[:, 1] + q[:, 2] + q[:, 3], 0,
                                       atol=1e-12)
            assert np.all(np.sign(q[:, 2]) == G.knee_sign(leg))
        # Single target, body-frame variant.
        q1 = InverseKinematicsInBody(leg, G.p_BH(leg) + p_HF[0])
        np.testing.assert_allclose(q1, InverseKinematics(leg, p_HF[0]))


def test_inverse_kinematics_recovers_constrained_configuration():
    rng = np.random.default_rng(3)
    for leg in LEGS:
        q = _RandomJoints(rng, leg, 30)
        q[:, 3] = -(q[:, 1] + q[:, 2])
        # Keep the foot below the hip in the leg plane; above it the IK
        # picks the other roll solution (|roll| > π/2).
        in_plane = q * [0, 1, 1, 1]  # roll zeroed
        q = q[FootPosition(leg, in_plane)[:, 2] < -0.05]
        assert len(q) > 10
        np.testing.assert_allclose(
            InverseKinematics(leg, FootPosition(leg, q)), q, atol=1e-10)


def test_inverse_kinematics_unreachable():
    with pytest.raises(ValueError, match=r"unreachable.*distance 0\.8.*"
                                         r"reach \[0\.0000, 0\.6400\]"):
        InverseKinematics("RH", [0.0, 0.0, -0.93])
    # One bad target in a batch is reported.
    targets = np.array([[0, 0, -0.6], [0.9, 0, -0.5]])
    with pytest.raises(ValueError, match="RF.*unreachable"):
        InverseKinematics("RF", targets)
    with pytest.raises(ValueError, match="roll axis"):
        InverseKinematics("LF", [0.3, 0.0, 0.0])


def test_inverse_jacobian():
    rng = np.random.default_rng(4)
    for leg in LEGS:
        q = _RandomJoints(rng, leg, 10)
        q[:, 3] = -(q[:, 1] + q[:, 2])
        Jinv = InverseJacobian(leg, q)
        assert Jinv.shape == (10, 4, 3)
        np.testing.assert_allclose(Jacobian(leg, q) @ Jinv,
                                   np.broadcast_to(np.eye(3), (10, 3, 3)),
                                   atol=1e-10)
        # Rates keep the ankle constraint.
        np.testing.assert_allclose(Jinv[:, 3], -(Jinv[:, 1] + Jinv[:, 2]),
                                   atol=1e-12)
        # Consistent with differentiating the IK.
        p = FootPosition(leg, q[0])
        v = np.array([0.3, -0.2, 0.1])
        h = 1e-6
        dq = (InverseKinematics(leg, p + h * v)
              - InverseKinematics(leg, p - h * v)) / (2 * h)
        np.testing.assert_allclose(Jinv[0] @ v, dq, atol=1e-6)
        # Damped least squares stays close away from singularities.
        np.testing.assert_allclose(InverseJacobian(leg, q[0], damping=1e-4),
                                   Jinv[0], atol=1e-3)


def test_inverse_jacobian_singular():
    with pytest.raises(ValueError, match="singular"):
        InverseJacobian("LF", np.zeros(4))
    Jinv = InverseJacobian("LF", np.zeros(4), damping=0.05)
    assert np.all(np.isfinite(Jinv))


def test_bad_arguments():
    with pytest.raises(ValueError, match="Unknown leg"):
        FootPosition("XX", np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        FootPosition("LF", np.zeros(3))
    with pytest.raises(ValueError, match="slider"):
        FootPosition("LF", np.zeros(4), slider=0.2)
    with pytest.raises(ValueError, match="thigh_length"):
        LegGeometry(thigh_length=-1.0)
    with pytest.raises(ValueError, match="knee_bend_signs"):
        LegGeometry(knee_bend_signs=(1, 1, 1, 0))
    assert LegIndex("RH") == 3 and LegIndex(2) == 2


@pytest.mark.parametrize("damping", [0.05, 0.0])
def test_compiled_leg_kinematics_match_the_numpy_functions(damping):
    """The observer's compiled per-tick call equals FootPosition and
    InverseJacobian of every leg."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(-1.2, 1.2, (4, 4))      # (joint, leg)
        q[2] = np.where(np.abs(q[2]) < 0.2, 0.5, q[2])   # bent knees
        p_HF, J_inv = LegKinematics(q, damping=damping)
        np.testing.assert_allclose(p_HF, FootPosition("LF", q.T),
                                   atol=1e-13)
        expected = InverseJacobian("LF", q.T, damping=damping)
        np.testing.assert_allclose(J_inv, expected, rtol=1e-9,
                                   atol=1e-11 * np.abs(expected).max())


def test_compiled_leg_kinematics_rejects_bad_input():
    with pytest.raises(ValueError, match="shape"):
        LegKinematics(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="singular"):
        LegKinematics(np.zeros((4, 4)), damping=0.0)   # straight legs
