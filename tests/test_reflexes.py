"""The state analysis and the three reflexes against Eqs. 6-8."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue

from cpg_drake.cpg.gaits import LEGS
from cpg_drake.robot.kinematics import InverseJacobian
from cpg_drake.control.reflexes import (BodyBalanceReflex, CollisionReflex,
                                RpyBalanceReflex)
from cpg_drake.robot.model import StandingPose
from cpg_drake.simulation.run import RunScenario
from cpg_drake.simulation.scenarios import LoadScenario
from cpg_drake.control.reflex_config import (BodyBalanceConfig,
                                             CollisionConfig, ReflexConfig,
                                             RpyBalanceConfig)
from cpg_drake.control.state_analysis import (RotationRpy,
                                              StateAnalysisObserver)

Q = StandingPose(0.64)          # (4 joint types, 4 legs), knees bent


def _Analysis(**changes):
    """A StateAnalysis at the standing pose, with fields replaced."""
    observer = StateAnalysisObserver(_PaperReflexes(), duty_factor=0.6)
    joint_state = np.concatenate([Q.reshape(-1), np.zeros(16)])
    pose = np.array([0, 0, 0.64, 0, 0, 0.0])
    a = observer.Analyze(0.0, joint_state, pose, np.zeros(6), np.zeros(3),
                         np.zeros(12), np.zeros(4),
                         _Initial(observer))
    return dataclasses.replace(a, **changes)


def _PaperReflexes(**config):
    """The paper's three reflexes on (RPY and body balance are off by
    default, in favour of the posture and foot-placement modules)."""
    config.setdefault("rpy", RpyBalanceConfig(enabled=True))
    config.setdefault("body_balance", BodyBalanceConfig(enabled=True))
    return ReflexConfig(**config)


def _Initial(observer):
    context = observer.CreateDefaultContext()
    return observer.GetOutputPort("state_analysis").Eval(context)


def _Output(reflex, analysis):
    context = reflex.CreateDefaultContext()
    reflex.GetInputPort("state_analysis").FixValue(
        context, AbstractValue.Make(analysis))
    return reflex.GetOutputPort("reflex").Eval(context).reshape(4, 4)


def _Jinv(leg):
    return InverseJacobian(LEGS[leg], Q[:, leg], damping=0.05)


def test_rpy_balance_is_equation_6():
    config = RpyBalanceConfig(enabled=True, k_rpy=2.0, reflex_time_s=0.05,
                              max_foot_speed_mps=100.0)
    rpy = np.radians([3.0, -2.0, 10.0])
    R = RotationRpy(rpy)
    R_d = RotationRpy((0.0, 0.0, rpy[2]))      # level, same heading
    analysis = _Analysis(rpy=rpy, R_WB=R, R_desired=R_d, rpy_active=True)
    r = _Output(RpyBalanceReflex(config), analysis)
    for leg in range(4):
        p_i = analysis.p_BH[leg]
        v = -2.0 * R.T @ (R_d - R) @ p_i / 0.05
        np.testing.assert_allclose(r[:, leg], _Jinv(leg) @ v, atol=1e-9)
    # Leveling: a pure roll to the right (roll > 0, the right side low)
    # lengthens the right legs (feet down relative to the body) and
    # shortens the left ones.
    roll = RotationRpy(np.radians([3.0, 0.0, 0.0]))
    r_roll = _Output(RpyBalanceReflex(config), dataclasses.replace(
        analysis, rpy=np.radians([3.0, 0, 0]), R_WB=roll,
        R_desired=np.eye(3)))
    foot_z = [np.linalg.lstsq(_Jinv(leg), r_roll[:, leg], rcond=None)[0][2]
              for leg in range(4)]
    assert foot_z[1] < 0 and foot_z[3] < 0       # RF, RH
    assert foot_z[0] > 0 and foot_z[2] > 0       # LF, LH
    # Inactive (attitude error in the deadband) or disabled: nothing.
    assert not np.any(_Output(RpyBalanceReflex(config),
                              dataclasses.replace(analysis,
                                                  rpy_active=False)))
    off = dataclasses.replace(config, enabled=False)
    assert not np.any(_Output(RpyBalanceReflex(off), analysis))


def test_rpy_balance_rate_term_and_swing_gain():
    """τ_d ω × p_i is taken off each shoulder's error; the swinging legs'
    part is scaled by swing_gain (-1: the opposite way)."""
    config = RpyBalanceConfig(enabled=True, k_rpy=2.0, reflex_time_s=0.05,
                              max_foot_speed_mps=100.0, rate_gain_s=0.1)
    rpy = np.radians([3.0, -2.0, 10.0])
    R = RotationRpy(rpy)
    R_d = RotationRpy((0.0, 0.0, rpy[2]))
    omega_B = np.array([0.8, -0.3, 0.2])
    analysis = _Analysis(rpy=rpy, R_WB=R, R_desired=R_d, rpy_active=True,
                         omega_B=omega_B)
    r = _Output(RpyBalanceReflex(config), analysis)
    for leg in range(4):
        p_i = analysis.p_BH[leg]
        error = (R_d - R) @ p_i - 0.1 * R @ np.cross(omega_B, p_i)
        v = -2.0 * R.T @ error / 0.05
        np.testing.assert_allclose(r[:, leg], _Jinv(leg) @ v, atol=1e-9)
    # Without the rate term, Eq. 6 whatever the body's turning.
    plain = _Output(RpyBalanceReflex(dataclasses.replace(
        config, rate_gain_s=0.0)), analysis)
    still = _Output(RpyBalanceReflex(dataclasses.replace(
        config, rate_gain_s=0.0)), dataclasses.replace(
            analysis, omega_B=np.zeros(3)))
    np.testing.assert_allclose(plain, still, atol=1e-12)
    swing = np.array([True, False, False, True])
    flipped = _Output(RpyBalanceReflex(dataclasses.replace(
        config, swing_gain=-1.0)), dataclasses.replace(analysis,
                                                       in_swing=swing))
    np.testing.assert_allclose(flipped[:, swing], -r[:, swing], atol=1e-12)
    np.testing.assert_allclose(flipped[:, ~swing], r[:, ~swing], atol=1e-12)
    with pytest.raises(ValueError, match="reflexes.rpy.swing_gain"):
        dataclasses.replace(config, swing_gain=2.0).Validate()


def test_collision_is_equation_7_and_its_variants():
    f = np.array([-300.0, 20.0, 150.0])          # off a bar's face, on LH
    active = np.array([False, False, True, False])
    analysis = _Analysis(collision_active=active,
                         collision_force_B=np.outer(active, f))
    config = CollisionConfig(k_vs=2000.0, reflex_time_s=0.05,
                             direction="force", max_foot_speed_mps=100.0)
    r = _Output(CollisionReflex(config), analysis)
    np.testing.assert_allclose(r[:, 2], _Jinv(2) @ (f / (2000.0 * 0.05)),
                               atol=1e-9)
    assert not np.any(r[:, [0, 1, 3]])
    # The paper's constant-velocity variant: v along the force.
    const = dataclasses.replace(config, constant_speed_mps=0.5)
    r = _Output(CollisionReflex(const), analysis)
    np.testing.assert_allclose(r[:, 2], _Jinv(2) @ (0.5 * f /
                                                    np.linalg.norm(f)),
                               atol=1e-9)
    # Lift: the same speed, straight up.
    lift = dataclasses.replace(config, direction="lift")
    r = _Output(CollisionReflex(lift), analysis)
    up = np.array([0, 0, np.linalg.norm(f) / (2000.0 * 0.05)])
    np.testing.assert_allclose(r[:, 2], _Jinv(2) @ up, atol=1e-9)
    # The foot-speed cap.
    capped = dataclasses.replace(config, max_foot_speed_mps=1.0)
    r = _Output(CollisionReflex(capped), analysis)
    v = np.linalg.lstsq(_Jinv(2), r[:, 2], rcond=None)[0]
    assert np.linalg.norm(v) == pytest.approx(1.0)


def test_body_balance_is_equation_8():
    offsets = np.array([-0.2, -0.2, 0.0, -0.1])   # steps to the right
    yaw = math.radians(30.0)
    R = RotationRpy((0.0, 0.0, yaw))
    analysis = _Analysis(rpy=np.array([0, 0, yaw]), R_WB=R,
                         body_balance_active=True,
                         body_balance_offsets=offsets)
    config = BodyBalanceConfig(enabled=True, reflex_time_s=0.05)
    r = _Output(BodyBalanceReflex(config), analysis)
    for leg in range(4):
        # Δy along the robot's sideways (heading-frame y) axis, in B.
        dy_B = np.array([0.0, offsets[leg], 0.0])
        np.testing.assert_allclose(r[:, leg], _Jinv(leg) @ dy_B / 0.05,
                                   atol=1e-9)
    # It is mostly the hip roll that steps sideways.
    assert np.all(np.abs(r[0, [0, 1, 3]]) > np.abs(r[1:, [0, 1, 3]]).max(0))
    assert not np.any(_Output(BodyBalanceReflex(config), dataclasses.replace(
        analysis, body_balance_active=False)))


def test_joint_rate_cap():
    analysis = _Analysis(rpy=np.radians([20.0, 0, 0]),
                         R_WB=RotationRpy(np.radians([20.0, 0, 0])),
                         R_desired=np.eye(3), rpy_active=True)
    reflex = RpyBalanceReflex(RpyBalanceConfig(enabled=True,
                                               max_foot_speed_mps=1e3),
                              max_joint_rate_rad_s=5.0)
    assert np.abs(_Output(reflex, analysis)).max() == pytest.approx(5.0)


# --- The observer's thresholds ---------------------------------------------


def _Observer(**config):
    return StateAnalysisObserver(_PaperReflexes(**config), duty_factor=0.6)


def _Tick(observer, previous=None, t=0.005, rpy=(0, 0, 0), velocity=None,
          accel=(0, 0, 0), forces=None, phase=(0.0, 0.5, 0.5, 0.0)):
    joint_state = np.concatenate([Q.reshape(-1), np.zeros(16)])
    pose = np.array([0, 0, 0.64, *rpy])
    previous = previous or _Initial(observer)
    return observer.Analyze(
        t, joint_state, pose, np.zeros(6) if velocity is None else velocity,
        np.asarray(accel, float), np.zeros(12) if forces is None else forces,
        np.asarray(phase, float), previous)


def test_rpy_threshold_window():
    observer = _Observer()
    deg = math.radians
    assert not _Tick(observer, rpy=(deg(0.2), 0, 0)).rpy_active  # deadband
    assert _Tick(observer, rpy=(deg(2.0), 0, 0)).rpy_active
    assert _Tick(observer, rpy=(0, deg(-10.0), 0)).rpy_active
    assert not _Tick(observer, rpy=(deg(30.0), 0, 0)).rpy_active  # too big
    off = _Observer(rpy=RpyBalanceConfig(enabled=False))
    assert not _Tick(off, rpy=(deg(2.0), 0, 0)).rpy_active


def test_collision_threshold_and_mid_swing():
    observer = _Observer()
    forces = np.zeros(12)
    forces[6:9] = [-200.0, 0.0, 50.0]       # LH: sideways, 206 N
    swing_mid = (0.0, 0.5, 0.8, 0.0)        # LH at half its swing
    a = _Tick(observer, forces=forces, phase=swing_mid)
    assert list(a.collision_active) == [False, False, True, False]
    np.testing.assert_allclose(a.collision_force_B[2], forces[6:9])
    # Held for hold_s, then released.
    later = _Tick(observer, a, t=0.05, phase=swing_mid)
    assert later.collision_active[2]
    done = _Tick(observer, a, t=0.2, phase=swing_mid)
    assert not done.collision_active[2]
    # Not a collision: in stance, at touchdown, too weak, or mostly
    # vertical (on level ground the friction cone keeps |F_h| < 0.7 F_z).
    for phase in ((0.0, 0.5, 0.3, 0.0), (0.0, 0.5, 0.98, 0.0)):
        assert not _Tick(observer, forces=forces, phase=phase
                         ).collision_active[2]
    weak = forces * 0.1
    assert not _Tick(observer, forces=weak, phase=swing_mid
                     ).collision_active[2]
    scuff = np.zeros(12)
    scuff[6:9] = [-100.0, 0.0, 300.0]
    assert not _Tick(observer, forces=scuff, phase=swing_mid
                     ).collision_active[2]


def test_body_balance_trigger_capture_step_and_release():
    observer = _Observer()
    b = observer.config.body_balance
    # Normal walking: under every threshold.
    assert not _Tick(observer, accel=(0, 3.0, 0)).body_balance_active
    # A push toward -y: the filtered lateral acceleration crosses 7 m/s².
    a = None
    t = 0.0
    for _ in range(10):
        t += 0.005
        a = _Tick(observer, a, t=t, accel=(0, -13.0, 0),
                  velocity=np.array([1.0, -1.2, 0, 0, 0, 0]))
    assert a.body_balance_active and a.body_balance_sign == -1.0
    # With phases (0, 0.5, 0.5, 0) and duty 0.6 every leg is in stance:
    # none has stepped yet (planted feet are not moved sideways).
    assert not np.any(a.body_balance_offsets)
    swing = _Tick(observer, a, t=t + 0.005,
                  velocity=np.array([1.0, -0.6, 0, 0, 0, 0]),
                  phase=(0.7, 0.2, 0.2, 0.7))
    step = -0.6 * math.sqrt(b.com_height_m / 9.81)      # under the cap
    assert abs(step) < b.delta_y_m
    np.testing.assert_allclose(swing.body_balance_offsets,
                               [step, 0, 0, step])
    # Once the lateral speed is down (after hold_s), it is released.
    slow = _Tick(observer, swing, t=t + b.hold_s + 0.01,
                 velocity=np.array([1.0, -0.05, 0, 0, 0, 0]))
    assert slow.body_balance_release_start <= t + b.hold_s + 0.01
    gone = _Tick(observer, slow, t=t + b.hold_s + b.release_s + 0.05,
                 velocity=np.array([1.0, -0.05, 0, 0, 0, 0]))
    assert not gone.body_balance_active
    assert not np.any(gone.body_balance_offsets)


def test_observer_runs_at_its_rate():
    from pydrake.systems.analysis import Simulator
    observer = _Observer(rate_hz=250.0)
    simulator = Simulator(observer)
    context = simulator.get_mutable_context()
    observer.GetInputPort("joint_state").FixValue(
        context, np.concatenate([Q.reshape(-1), np.zeros(16)]))
    for name, size in (("body_pose_rpy", 6), ("body_velocity", 6),
                       ("body_acceleration", 3), ("foot_forces", 12),
                       ("gait_phase", 4)):
        observer.GetInputPort(name).FixValue(context, np.zeros(size))
    port = observer.GetOutputPort("state_analysis")
    simulator.AdvanceTo(0.019)
    assert port.Eval(context).time == pytest.approx(0.016)   # 250 Hz ticks
    simulator.AdvanceTo(0.0201)
    assert port.Eval(context).time == pytest.approx(0.020)


# --- A reflex changing the outcome ----------------------------------------


def test_reflexes_save_the_push():
    text = ("{duration_s: 3.5, pushes: [{time_s: 2.0, force_N: 2000.0, "
            "duration_s: 0.1, direction_deg: -90.0}], criteria: "
            "{check_push_recovery: false}}")
    with_reflexes = RunScenario(LoadScenario(None, "push_2000N", text))
    assert not with_reflexes.metrics["fell"], \
        with_reflexes.metrics["failure_reason"]
    none = LoadScenario(None, "push_2000N", text)
    for field in dataclasses.fields(none.reflexes):
        module = getattr(none.reflexes, field.name)
        if hasattr(module, "enabled"):
            module.enabled = False
    without = RunScenario(none)
    assert without.metrics["fell"], without.metrics
