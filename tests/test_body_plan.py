"""The learned body plan (cpg_drake/robot/body_plan.py): the fit, the
realized plan from logs, storage, and the k-library built on a plan."""

import dataclasses
import json

import numpy as np
import pytest

from cpg_drake.cpg.gaits import GetGait
from cpg_drake.robot.body_plan import (BodyPlanPath, FitBodySeries,
                                       LoadBodyPlan, RealizedBodyPlan,
                                       SaveBodyPlan)
from cpg_drake.robot.klibrary import (GAIT_MOTIONS, BuildKLibrary,
                                      LoadKLibrary)
from cpg_drake.robot.kinematics import FootPosition
from cpg_drake.robot.leg_motion import (BODY_HARMONICS, BodyMotionSeries,
                                        FootPositions, JointPatterns,
                                        SeriesValues)


def _Pitch(tau):
    """A known pitch over the gait phase (rad): mean, two harmonics."""
    return (0.05 + 0.2 * np.cos(2 * np.pi * tau + 0.3) +
            0.04 * np.sin(4 * np.pi * tau))


def test_the_fit_gives_the_series_back():
    tau = np.random.default_rng(3).uniform(0, 1, 400)
    Z = FitBodySeries(tau, _Pitch(tau), harmonics=3)
    assert Z.shape == (BODY_HARMONICS + 1,) and np.all(Z[4:] == 0)
    grid = np.linspace(0, 1, 50)
    np.testing.assert_allclose(SeriesValues(Z, grid), _Pitch(grid),
                               atol=1e-12)
    no_mean = FitBodySeries(tau, _Pitch(tau), harmonics=3, mean=False)
    np.testing.assert_allclose(SeriesValues(no_mean, grid),
                               _Pitch(grid) - 0.05, atol=1e-12)
    with pytest.raises(ValueError, match="at least 7 samples"):
        FitBodySeries(tau[:6], _Pitch(tau[:6]), harmonics=3)


def test_the_realized_plan_is_read_by_the_gait_phase():
    # A bound at 2.9 Hz whose legs run at the gait's offsets turned by a
    # common 0.3 (the legs' phases, not the clock, say where the gait is):
    # the body's pitch and height are known functions of the gait phase.
    gait = GetGait("bound")
    t = np.arange(0, 8, 0.01)
    tau = (t / 0.35) % 1.0
    phases = (tau[None, :] + np.asarray(gait.phase_offsets)[:, None] +
              0.3) % 1.0
    pose = np.zeros((6, t.size))
    pose[2] = 0.64 + 0.02 * np.sin(2 * np.pi * (tau + 0.3))
    pose[4] = _Pitch((tau + 0.3) % 1.0)
    logs = {"t": t, "leg_phase": phases, "body_pose_rpy": pose}
    plan = RealizedBodyPlan(logs, "bound", 4.0, 8.0)
    grid = np.linspace(0, 1, 40)
    np.testing.assert_allclose(SeriesValues(plan[0], grid),
                               0.02 * np.sin(2 * np.pi * grid), atol=1e-9)
    np.testing.assert_allclose(SeriesValues(plan[1], grid), _Pitch(grid),
                               atol=1e-9)
    with pytest.raises(ValueError, match="samples in"):
        RealizedBodyPlan(logs, "bound", 7.99, 8.0)


def test_a_plan_is_stored_and_read_back(tmp_path):
    plan = np.zeros((2, BODY_HARMONICS + 1), dtype=complex)
    plan[0, 1] = 0.01 - 0.02j
    plan[1, :3] = [0.05, 0.1 + 0.2j, -0.03j]
    path = tmp_path / "bound_body_plan.json"
    SaveBodyPlan(path, "bound", plan, {"iterations": 3})
    np.testing.assert_array_equal(LoadBodyPlan(path), plan)
    data = json.loads(path.read_text())
    assert data["gait"] == "bound" and data["learned"] == {"iterations": 3}
    plan[1, 9] = 0.1
    with pytest.raises(ValueError, match="harmonics above 6"):
        SaveBodyPlan(path, "bound", plan, {})
    data["pitch_rad"] = [[0.1, "x"]]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="pitch_rad"):
        LoadBodyPlan(path)


def test_the_feet_are_planned_under_the_plan():
    # The library built on a plan keeps the plan as the body's designed
    # height and pitch, and a stance foot stays on the ground in the world
    # under that body: its height over the ground, seen from the planned
    # hips, is the foot radius at every stance phase.
    gait = GetGait("bound")
    motion = GAIT_MOTIONS["bound"]
    plan = np.zeros((2, BODY_HARMONICS + 1), dtype=complex)
    plan[0, 1] = 0.01j
    plan[1, :2] = [0.05, 0.15]
    library = BuildKLibrary("bound", speeds=[0.5], step_heights=[0.08],
                            body_plan=plan)
    tau = np.linspace(0, 1, 20, endpoint=False)
    np.testing.assert_allclose(library.BodyMotion(0.5, 0.08, tau)[:2],
                               SeriesValues(plan, tau), atol=1e-12)
    from cpg_drake.robot.kinematics import DEFAULT_LEG_GEOMETRY as geometry
    design = motion.design
    Z = library.body_motion[0, 0]
    for leg in range(4):
        u = np.linspace(0.02, motion.duty_factor - 0.02, 9)
        p_HF = FootPositions(leg, u, 0.5, 0.08, motion.period,
                             motion.duty_factor, design, geometry,
                             gait.phase_offsets, body_motion=Z)
        g_tau = (u - gait.phase_offsets[leg]) % 1.0
        z_b, pitch = SeriesValues(Z[:2], g_tau)
        # World height of the foot: body height plus the rotated hip and
        # foot offsets (pitch + nose down: a point at +x goes down).
        p_BF = geometry.p_BH(leg)[None, :] + p_HF
        height = (design.hip_height_m + z_b - np.sin(pitch) * p_BF[:, 0] +
                  np.cos(pitch) * p_BF[:, 2])
        np.testing.assert_allclose(height, geometry.foot_radius, atol=2e-3)
    # The joint patterns are the IK of those paths: without the load
    # compensation their feet are where the plan puts them.
    plain = dataclasses.replace(design, load_compensation=False)
    u, q = JointPatterns(0.5, 0.08, motion.period, motion.duty_factor,
                         plain, geometry, phase_offsets=gait.phase_offsets,
                         body_plan=plan)
    Z = BodyMotionSeries(0.5, motion.period, motion.duty_factor,
                         gait.phase_offsets, plain, geometry, 0.08,
                         body_plan=plan)
    for leg in range(4):
        np.testing.assert_allclose(
            FootPosition(leg, q[:, :, leg], plain.slider_preload_m,
                         geometry),
            FootPositions(leg, u, 0.5, 0.08, motion.period,
                          motion.duty_factor, plain, geometry,
                          gait.phase_offsets, body_motion=Z), atol=1e-6)


def test_the_shipped_bound_is_built_on_its_learned_plan():
    assert GAIT_MOTIONS["bound"].learned_plan
    plan = LoadBodyPlan(BodyPlanPath("bound"))
    library = LoadKLibrary("bound")
    tau = np.linspace(0, 1, 30, endpoint=False)
    for speed in (0.3, 0.8):
        np.testing.assert_allclose(library.BodyMotion(speed, 0.08, tau)[:2],
                                   SeriesValues(plan, tau), atol=1e-9)


def test_a_missing_plan_is_named(monkeypatch, tmp_path):
    import cpg_drake.robot.klibrary as klibrary
    monkeypatch.setattr(klibrary, "BodyPlanPath",
                        lambda gait: tmp_path / f"{gait}_body_plan.json")
    with pytest.raises(ValueError, match="learn_body_plan.py --gait bound"):
        BuildKLibrary("bound", speeds=[0.5], step_heights=[0.08])
