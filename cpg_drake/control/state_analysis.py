"""The state-analysis module of §III-B, a Drake LeafSystem.

It monitors the sensors (joint angles and rates, foot contact forces, body
roll-pitch-yaw and acceleration), compares them with thresholds, decides
which reflex is active, and does the shared kinematics (foot positions, leg
Jacobians and their inverses) that the reflexes use. Like a robot's
observer it runs at a fixed controller rate: a periodic unrestricted update
writes a ``StateAnalysis`` into its abstract state, and the output port
reports that state, so the reflexes downstream are recomputed at the
controller rate, not at every integrator stage.
"""

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from cpg_drake.control.reflex_config import ReflexConfig
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.robot.kinematics import (DEFAULT_LEG_GEOMETRY, LegGeometry,
                                  LegKinematics)


def RotationRpy(rpy) -> np.ndarray:
    """R_WB = Rz(yaw) Ry(pitch) Rx(roll) (Drake's RollPitchYaw)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p),
                              math.sin(p), math.cos(y), math.sin(y))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr]])


@dataclasses.dataclass(frozen=True)
class StateAnalysis:
    """What the observer reports at one controller tick.

    Attributes (latches carried from tick to tick are private to the
    observer):
        time: Tick time (s).
        rpy: Body roll, pitch, yaw (rad).
        R_WB, R_desired: Real and desired body orientation.
        p_BH: Shoulder (hip) positions in the body frame, (4, 3).
        q: Joint angles, (4 joint types, 4 legs).
        p_HF: Foot positions in the hip frames, (4, 3).
        J_inv: Leg inverse Jacobians, (4 legs, 4 joints, 3): joint rates
            of a leg for a foot velocity in B.
        f_B: Contact force on each foot in the body frame, (4, 3).
        in_swing: Legs in their swing phase, (4,) bool.
        lateral_accel: Filtered lateral body acceleration, m/s², along the
            heading frame's y (the robot's left, level).
        rpy_active: The RPY balance module's activation.
        collision_active: Per leg, the collision module's activation.
        collision_force_B: The contact force (B) that triggered each leg's
            collision reflex, held while it is active, (4, 3).
        body_balance_active: The body balance module's activation.
        body_balance_offsets: Each leg's lateral step Δy_i (m, along the
            heading frame's y).
        p_WB: Body position in W (m).
        phase: Each leg's gait phase in [0, 1) (touchdown at 0).
        duty_factor: The gait's stance fraction.
        omega_B: Body angular velocity in B (rad/s).
        v_H: Body velocity in the heading frame H (level, turned by the
            yaw): forward, left, up (m/s).
        p_BF: Foot positions in B, (4, 3).
        foot_load: Vertical contact force on each foot, in W (N).
        loaded: Feet bearing more than ``load_threshold_N``.
        contact_W: Where each foot last bore load, in W, (4, 3).
        contact_known: Whether each foot has borne load yet.
        ground_rp: Roll and pitch (rad) of the ground plane through the
            feet's last contact points, seen along the heading: the body
            attitude that keeps it parallel to the ground.
        ground_height: The plane's height under the body (m, in W).
    """

    time: float
    rpy: np.ndarray
    R_WB: np.ndarray
    R_desired: np.ndarray
    p_BH: np.ndarray
    q: np.ndarray
    p_HF: np.ndarray
    J_inv: np.ndarray
    f_B: np.ndarray
    in_swing: np.ndarray
    lateral_accel: float
    rpy_active: bool
    collision_active: np.ndarray
    collision_force_B: np.ndarray
    body_balance_active: bool
    body_balance_offsets: np.ndarray
    p_WB: np.ndarray
    phase: np.ndarray
    duty_factor: float
    omega_B: np.ndarray
    v_H: np.ndarray
    p_BF: np.ndarray
    foot_load: np.ndarray
    loaded: np.ndarray
    contact_W: np.ndarray
    contact_known: np.ndarray
    ground_rp: np.ndarray
    ground_height: float
    # Latches carried between ticks.
    collision_until: np.ndarray
    body_balance_sign: float
    body_balance_start: float
    body_balance_release_start: float
    body_balance_release_from: np.ndarray

    @property
    def swing_fraction(self) -> np.ndarray:
        """How far each leg is through its swing, in [0, 1) (0 in stance)."""
        return np.where(self.in_swing, (self.phase - self.duty_factor) /
                        (1.0 - self.duty_factor), 0.0)

    @property
    def stance_fraction(self) -> np.ndarray:
        """How far each leg is through its stance, in [0, 1) (1 in swing)."""
        return np.where(self.in_swing, 1.0, self.phase / self.duty_factor)

    def __post_init__(self):
        # Immutable, so Drake's state clone (a deepcopy) can share it.
        for value in self.__dict__.values():
            if type(value) is np.ndarray:
                value.setflags(write=False)

    def __deepcopy__(self, memo):
        return self

    def ActiveReflexes(self) -> np.ndarray:
        """[rpy, collision (any leg), body balance] as 0/1, for logging."""
        return np.array([float(self.rpy_active),
                         float(np.any(self.collision_active)),
                         float(self.body_balance_active)])


def InitialAnalysis(geometry: LegGeometry = DEFAULT_LEG_GEOMETRY):
    """The analysis before the first tick: level, nothing active."""
    zeros = np.zeros((NUM_LEGS, 3))
    return StateAnalysis(
        time=0.0, rpy=np.zeros(3), R_WB=np.eye(3), R_desired=np.eye(3),
        p_BH=np.array(geometry.hip_positions, dtype=float),
        q=np.zeros((4, NUM_LEGS)), p_HF=zeros, J_inv=np.zeros((NUM_LEGS, 4,
                                                              3)),
        f_B=zeros, in_swing=np.zeros(NUM_LEGS, dtype=bool),
        lateral_accel=0.0, rpy_active=False,
        collision_active=np.zeros(NUM_LEGS, dtype=bool),
        collision_force_B=zeros, body_balance_active=False,
        body_balance_offsets=np.zeros(NUM_LEGS),
        collision_until=np.full(NUM_LEGS, -np.inf),
        body_balance_sign=0.0, body_balance_start=-np.inf,
        body_balance_release_start=np.inf,
        body_balance_release_from=np.zeros(NUM_LEGS),
        p_WB=np.zeros(3), phase=np.zeros(NUM_LEGS), duty_factor=0.5,
        omega_B=np.zeros(3),
        v_H=np.zeros(3), p_BF=zeros, foot_load=np.zeros(NUM_LEGS),
        loaded=np.zeros(NUM_LEGS, dtype=bool), contact_W=zeros,
        contact_known=np.zeros(NUM_LEGS, dtype=bool), ground_rp=np.zeros(2),
        ground_height=0.0)


class StateAnalysisObserver(LeafSystem):
    """State analysis (§III-B) at a fixed controller rate.

    .. pydrake_system::

        name: StateAnalysisObserver
        input_ports:
        - joint_state
        - body_pose_rpy
        - body_velocity
        - body_acceleration
        - foot_forces
        - gait_phase
        - duty_factor
        output_ports:
        - state_analysis
        - active_reflexes

    Ports:
        joint_state (32): joint angles then rates, [joint type, leg] layout.
        body_pose_rpy (6): p_WB and roll, pitch, yaw.
        body_velocity (6): v_WB and ω_WB in W (a state estimator's output).
        body_acceleration (3): body linear acceleration in W (m/s²).
        foot_forces (12): contact force on each foot in W (N).
        gait_phase (4): each leg's phase in [0, 1) (touchdown at 0).
        duty_factor (1): the running pattern's stance fraction (the
            CpgCommander's, which follows gait changes); unconnected: the
            ``duty_factor`` given at construction.
        state_analysis (abstract): the ``StateAnalysis`` of the last tick.
        active_reflexes (3): [rpy, collision, body balance] activations.
    """

    def __init__(self, config: ReflexConfig, duty_factor: float,
                 desired_yaw: float = 0.0,
                 geometry: LegGeometry = DEFAULT_LEG_GEOMETRY):
        super().__init__()
        config.Validate()
        # Compile (or load) the kinematics kernel now, not at the first tick.
        LegKinematics(np.full((4, NUM_LEGS), 0.3), geometry)
        self._config = config
        self._duty = float(duty_factor)
        self._desired_yaw = float(desired_yaw)
        self._geometry = geometry
        self._period = 1.0 / config.rate_hz
        self._joint_port = self.DeclareVectorInputPort("joint_state", 32)
        self._pose_port = self.DeclareVectorInputPort("body_pose_rpy", 6)
        self._velocity_port = self.DeclareVectorInputPort("body_velocity", 6)
        self._accel_port = self.DeclareVectorInputPort("body_acceleration",
                                                       3)
        self._force_port = self.DeclareVectorInputPort("foot_forces",
                                                       3 * NUM_LEGS)
        self._phase_port = self.DeclareVectorInputPort("gait_phase",
                                                       NUM_LEGS)
        self._duty_port = self.DeclareVectorInputPort("duty_factor", 1)
        self._state_index = self.DeclareAbstractState(
            AbstractValue.Make(InitialAnalysis(geometry)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=self._period, offset_sec=0.0, update=self._Update)
        self.DeclareStateOutputPort("state_analysis", self._state_index)
        self.DeclareVectorOutputPort(
            "active_reflexes", 3,
            lambda context, out: out.SetFromVector(
                self._Analysis(context).ActiveReflexes()),
            prerequisites_of_calc={self.abstract_state_ticket(
                self._state_index)})

    @property
    def config(self) -> ReflexConfig:
        return self._config

    def _Analysis(self, context) -> StateAnalysis:
        return context.get_abstract_state(self._state_index).get_value()

    def Analyze(self, t, joint_state, pose, velocity, accel, forces, phase,
                previous: StateAnalysis,
                duty_factor: float | None = None) -> StateAnalysis:
        """One tick of the analysis (pure; also used by the tests);
        ``duty_factor`` None: the one given at construction."""
        c = self._config
        duty = self._duty if duty_factor is None else float(duty_factor)
        g = self._geometry
        q = np.asarray(joint_state[:16]).reshape(4, NUM_LEGS)
        rpy = np.asarray(pose[3:6], dtype=float)
        R = RotationRpy(rpy)
        yaw_d = self._desired_yaw if c.rpy.correct_yaw else rpy[2]
        R_d = RotationRpy((0.0, 0.0, yaw_d))
        # Foot positions and Jacobians depend only on the joint angles (the
        # knee sign matters to IK only), so the legs go in one stacked call.
        p_HF, J_inv = LegKinematics(q, g, damping=c.jacobian_damping)
        f_W = np.asarray(forces).reshape(NUM_LEGS, 3)
        f_B = f_W @ R            # rows: Rᵀ f
        phase = np.asarray(phase)
        in_swing = phase >= duty
        swing_fraction = (phase - duty) / (1.0 - duty)
        mid_swing = in_swing & (
            swing_fraction >= c.collision.liftoff_margin) & (
            swing_fraction <= 1.0 - c.collision.touchdown_margin)
        # First-order filter of the lateral acceleration (contact spikes).
        dt = max(t - previous.time, 0.0)
        alpha = dt / (dt + c.body_balance.accel_filter_s) if dt > 0 else 1.0
        # Lateral = the heading frame's y: sideways for the robot, level.
        sin_yaw, cos_yaw = math.sin(rpy[2]), math.cos(rpy[2])
        accel_lateral = -sin_yaw * float(accel[0]) + cos_yaw * float(accel[1])
        speed_lateral = (-sin_yaw * float(velocity[0]) +
                         cos_yaw * float(velocity[1]))
        lateral = previous.lateral_accel + alpha * (accel_lateral -
                                                    previous.lateral_accel)
        # RPY balance: small attitude errors.
        err = np.array([rpy[0], rpy[1], _WrapAngle(rpy[2] - yaw_d)])
        err_max = math.degrees(np.max(np.abs(err)))
        rpy_active = bool(c.rpy.enabled and c.rpy.deadband_deg < err_max
                          < c.rpy.max_error_deg)
        # Collision: a swing foot meets a force.
        magnitude = np.linalg.norm(f_W, axis=1)
        sideways = np.hypot(f_W[:, 0], f_W[:, 1]) > \
            c.collision.min_horizontal_ratio * np.abs(f_W[:, 2])
        hit = c.collision.enabled & mid_swing & sideways & (
            magnitude > c.collision.force_threshold_N)
        collision_until = np.where(hit & (previous.collision_until < t),
                                   t + c.collision.hold_s,
                                   previous.collision_until)
        collision_active = collision_until > t
        collision_force = np.where(hit[:, None] & ~(previous.collision_until
                                                    > t)[:, None],
                                   f_B, previous.collision_force_B)
        collision_force = np.where(collision_active[:, None],
                                   collision_force, 0.0)
        bb = self._BodyBalance(t, rpy, lateral, speed_lateral, in_swing,
                               previous)
        # Body velocities in B and in the heading frame.
        v_W = np.asarray(velocity[:3], dtype=float)
        omega_B = R.T @ np.asarray(velocity[3:6], dtype=float)
        v_H = np.array([cos_yaw * v_W[0] + sin_yaw * v_W[1],
                        -sin_yaw * v_W[0] + cos_yaw * v_W[1], v_W[2]])
        # Feet: where they are, which bear load, and the ground plane
        # through where they last did.
        p_BH = np.array(g.hip_positions, dtype=float)
        p_BF = p_BH + p_HF
        p_WF = np.asarray(pose[:3], dtype=float) + p_BF @ R.T
        foot_load = f_W[:, 2].copy()
        loaded = foot_load > c.load_threshold_N
        contact_W = np.where(loaded[:, None], p_WF, previous.contact_W)
        contact_known = previous.contact_known | loaded
        ground_rp, ground_height = GroundPlane(
            contact_W, contact_known, rpy[2], np.asarray(pose[:2]),
            previous.ground_rp, previous.ground_height)
        return StateAnalysis(
            time=t, rpy=rpy, R_WB=R, R_desired=R_d,
            p_BH=p_BH, q=q, p_HF=p_HF,
            J_inv=J_inv, f_B=f_B, in_swing=in_swing, lateral_accel=lateral,
            rpy_active=rpy_active, collision_active=collision_active,
            collision_force_B=collision_force,
            collision_until=collision_until,
            p_WB=np.array(pose[:3], dtype=float), phase=phase.copy(),
            duty_factor=duty, omega_B=omega_B, v_H=v_H, p_BF=p_BF,
            foot_load=foot_load, loaded=loaded, contact_W=contact_W,
            contact_known=contact_known, ground_rp=ground_rp,
            ground_height=ground_height, **bb)

    def _BodyBalance(self, t, rpy, lateral_accel, lateral_speed, in_swing,
                     previous):
        """The body balance module's activation and per-leg steps."""
        b = self._config.body_balance
        active = previous.body_balance_active
        sign = previous.body_balance_sign
        start = previous.body_balance_start
        release_start = previous.body_balance_release_start
        release_from = previous.body_balance_release_from
        offsets = previous.body_balance_offsets.copy()
        roll_deg = abs(math.degrees(rpy[0]))
        accel_hit = abs(lateral_accel) > b.lateral_accel_threshold_mps2
        speed_hit = abs(lateral_speed) > b.lateral_speed_threshold_mps
        triggered = b.enabled and (
            roll_deg > b.roll_threshold_deg or
            abs(math.degrees(rpy[1])) > b.pitch_threshold_deg or
            accel_hit or speed_hit)
        releasing = release_start <= t
        if triggered and (not active or releasing):
            if not active:
                start = t
                if accel_hit:
                    sign = math.copysign(1.0, lateral_accel)
                elif speed_hit:
                    sign = math.copysign(1.0, lateral_speed)
                else:
                    # Rolling right (roll > 0) steps right (-y).
                    sign = -math.copysign(1.0, rpy[0])
            active, release_start, releasing = True, np.inf, False
        if active and not releasing:
            if b.mode == "fixed":
                target = sign * b.delta_y_m
                done = t - start >= b.hold_s
            else:
                target = float(np.clip(
                    b.capture_gain * lateral_speed *
                    math.sqrt(b.com_height_m / 9.81),
                    -b.delta_y_m, b.delta_y_m))
                done = (t - start >= b.hold_s and
                        abs(lateral_speed) < b.release_speed_mps and
                        roll_deg < b.roll_threshold_deg)
            legs = in_swing if b.swing_legs_only else np.ones(NUM_LEGS, bool)
            offsets[legs] = target
            if done or t - start >= b.max_active_s:
                release_start, release_from = t, offsets.copy()
                releasing = True
        if active and releasing:
            fraction = ((t - release_start) / b.release_s if b.release_s > 0
                        else 1.0)
            if fraction >= 1.0:
                active, offsets = False, np.zeros(NUM_LEGS)
                release_start = np.inf
            else:
                offsets = release_from * (1.0 - fraction)
        return dict(body_balance_active=active, body_balance_offsets=offsets,
                    body_balance_sign=sign, body_balance_start=start,
                    body_balance_release_start=release_start,
                    body_balance_release_from=release_from)

    def _Update(self, context, state):
        analysis = self.Analyze(
            context.get_time(), self._joint_port.Eval(context),
            self._pose_port.Eval(context), self._velocity_port.Eval(context),
            self._accel_port.Eval(context),
            self._force_port.Eval(context), self._phase_port.Eval(context),
            self._Analysis(context),
            float(self._duty_port.Eval(context)[0])
            if self._duty_port.HasValue(context) else None)
        state.get_mutable_abstract_state(self._state_index).set_value(
            analysis)


def GroundPlane(contact_W, known, yaw, p_xy, previous_rp, previous_height):
    """(roll, pitch) of the plane z = h + g_x x + g_y y through the feet's
    last contact points, along the heading (the body attitude parallel to
    it: climbing is pitch < 0), and its height under p_xy. With fewer than
    three known points (or a degenerate fit) the previous estimate stays."""
    if np.count_nonzero(known) < 3:
        return previous_rp, previous_height
    pts = contact_W[known]
    A = np.column_stack([np.ones(len(pts)), pts[:, 0], pts[:, 1]])
    try:
        (h, gx, gy), *_ = np.linalg.lstsq(A, pts[:, 2], rcond=None)
    except np.linalg.LinAlgError:
        return previous_rp, previous_height
    if np.linalg.matrix_rank(A) < 3:
        return previous_rp, previous_height
    c, s = math.cos(yaw), math.sin(yaw)
    forward = c * gx + s * gy
    left = -s * gx + c * gy
    rp = np.array([math.atan(left), -math.atan(forward)])
    return rp, float(h + gx * p_xy[0] + gy * p_xy[1])


def _WrapAngle(a):
    return (a + math.pi) % (2 * math.pi) - math.pi
