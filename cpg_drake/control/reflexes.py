"""The three reflex modules of §III-C..E, each a Drake LeafSystem.

Each turns the observer's ``StateAnalysis`` into a desired foot velocity
per leg (in the body frame B), maps it through the leg's inverse Jacobian
J⁻¹ to joint angular velocities, and outputs all 16 in the [joint type,
leg] command layout; their sum feeds the CpgUnits' ``reflex`` inputs.

How a reflex velocity becomes motion: a CpgUnit turns a reflex r into a
neuron input that holds the commanded angle about r/λ away from the
pattern, λ = τ(1 + c) (``CpgUnit.ReflexTimeConstant``, ≈ 20 ms for the
trot). The equations' "velocity over T_reflex" therefore commands a
displacement (d/T_reflex)/λ; with T_reflex ≈ 1/λ, the displacement d the
equations ask for.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.control.reflex_config import (BodyBalanceConfig,
                                             CollisionConfig,
                                             RpyBalanceConfig)
from cpg_drake.control.state_analysis import InitialAnalysis, StateAnalysis


def CapSpeed(v, max_speed):
    """Scales each row of v (foot velocities) down to at most max_speed."""
    speed = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    return v * np.minimum(1.0, max_speed / np.maximum(speed, 1e-12))


def JointRates(analysis: StateAnalysis, v_foot_B) -> np.ndarray:
    """J⁻¹ v per leg, in the [joint type, leg] layout flattened (16,)."""
    v = np.asarray(v_foot_B, dtype=float)
    rates = np.einsum("ijk,ik->ji", analysis.J_inv, v)   # (4 joints, 4 legs)
    return rates.reshape(-1)


class _ReflexModule(LeafSystem):
    """Shared ports: ``state_analysis`` in, ``reflex`` (16) out; the joint
    rates are capped at ``max_joint_rate_rad_s``."""

    def __init__(self, config, max_joint_rate_rad_s: float = np.inf):
        super().__init__()
        self._config = config
        self._max_rate = float(max_joint_rate_rad_s)
        self._analysis_port = self.DeclareAbstractInputPort(
            "state_analysis", AbstractValue.Make(InitialAnalysis()))
        self.DeclareVectorOutputPort(
            "reflex", 4 * NUM_LEGS, self._CalcReflex,
            prerequisites_of_calc={self._analysis_port.ticket()})

    @property
    def config(self):
        return self._config

    def FootVelocities(self, analysis: StateAnalysis) -> np.ndarray:
        """Desired foot velocity of each leg in B, (4, 3)."""
        raise NotImplementedError

    def Reflex(self, analysis: StateAnalysis) -> np.ndarray:
        """The module's output for one analysis (16,)."""
        if not self._config.enabled:
            return np.zeros(4 * NUM_LEGS)
        # np.minimum/maximum: np.clip costs several times more per call.
        return np.minimum(np.maximum(
            JointRates(analysis, self.FootVelocities(analysis)),
            -self._max_rate), self._max_rate)

    def _CalcReflex(self, context, output):
        output.SetFromVector(self.Reflex(self._analysis_port.Eval(context)))


class RpyBalanceReflex(_ReflexModule):
    """Eq. 6, roll-pitch-yaw balance:

        r_i = -k_rpy J_i⁻¹ Rᵀ (R_desired - R_real) p_i / T_reflex.

    (R_desired - R_real) p_i is how far shoulder i is from where the
    desired attitude puts it (in W); the foot moves the opposite way
    relative to the body (in B, hence Rᵀ), which moves the shoulder there.
    With ``correct_yaw`` the heading error is included too. The retracting
    (foot-up) part is scaled by ``retract_gain``; with ``stance_legs_only``
    the swing legs are left alone. Foot speeds are capped at
    ``max_foot_speed_mps``.

    .. pydrake_system::

        name: RpyBalanceReflex
        input_ports:
        - state_analysis
        output_ports:
        - reflex
    """

    def __init__(self, config: RpyBalanceConfig,
                 max_joint_rate_rad_s: float = np.inf):
        super().__init__(config, max_joint_rate_rad_s)

    def FootVelocities(self, analysis):
        if not analysis.rpy_active:
            return np.zeros((NUM_LEGS, 3))
        c = self._config
        shoulder_W = (analysis.R_desired - analysis.R_WB) @ analysis.p_BH.T
        if c.rate_gain_s > 0.0:
            # Less the way the body's turning carries each shoulder.
            shoulder_W = shoulder_W - c.rate_gain_s * analysis.R_WB @ \
                np.cross(analysis.omega_B, analysis.p_BH).T
        v = -c.k_rpy * (analysis.R_WB.T @ shoulder_W).T / c.reflex_time_s
        # Foot up relative to the body (in W) retracts the leg.
        up_B = analysis.R_WB.T[:, 2]
        up = v @ up_B
        v = v - np.outer((1.0 - c.retract_gain) * np.maximum(up, 0.0), up_B)
        swing_scale = 0.0 if c.stance_legs_only else c.swing_gain
        if swing_scale != 1.0:
            v = v * np.where(analysis.in_swing, swing_scale, 1.0)[:, None]
        return CapSpeed(v, c.max_foot_speed_mps)


class CollisionReflex(_ReflexModule):
    """Eq. 7, collision reflex, per leg while its collision is active:

        r_i = J_i⁻¹ F_contact / (k_vs T_reflex)

    or, with ``constant_speed_mps`` v, r_i = J_i⁻¹ v F̂ (the paper's variant
    for noisy force readings). The foot moves along the reaction force,
    e.g. up and back off the edge of a rock bar. Foot speeds are capped at
    ``max_foot_speed_mps``.

    .. pydrake_system::

        name: CollisionReflex
        input_ports:
        - state_analysis
        output_ports:
        - reflex
    """

    def __init__(self, config: CollisionConfig,
                 max_joint_rate_rad_s: float = np.inf):
        super().__init__(config, max_joint_rate_rad_s)

    def FootVelocities(self, analysis):
        c = self._config
        f = analysis.collision_force_B * analysis.collision_active[:, None]
        if c.direction == "lift":
            # The same magnitude, straight up in W (expressed in B).
            up_B = analysis.R_WB.T @ np.array([0.0, 0.0, 1.0])
            f = np.outer(np.linalg.norm(f, axis=1), up_B)
        if c.constant_speed_mps is not None:
            norm = np.linalg.norm(f, axis=1, keepdims=True)
            v = c.constant_speed_mps * np.divide(
                f, norm, out=np.zeros_like(f), where=norm > 0)
        else:
            v = f / (c.k_vs * c.reflex_time_s)
        return CapSpeed(v, c.max_foot_speed_mps)


class BodyBalanceReflex(_ReflexModule):
    """Eq. 8, body balance: a lateral step,

        r_i = k_body J_i⁻¹ Δy_i / T_reflex,

    with the step Δy_i of each leg (along the heading frame's y, the
    robot's level sideways axis, expressed in B) chosen by the observer: half the robot width in the paper's
    "fixed" mode, or the capture-point offset of the lateral speed in the
    "capture" mode (see ``BodyBalanceConfig``).

    .. pydrake_system::

        name: BodyBalanceReflex
        input_ports:
        - state_analysis
        output_ports:
        - reflex
    """

    def __init__(self, config: BodyBalanceConfig,
                 max_joint_rate_rad_s: float = np.inf):
        super().__init__(config, max_joint_rate_rad_s)

    def FootVelocities(self, analysis):
        if not analysis.body_balance_active:
            return np.zeros((NUM_LEGS, 3))
        yaw = analysis.rpy[2]
        lateral_W = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        steps_W = np.outer(analysis.body_balance_offsets, lateral_W)
        return steps_W @ analysis.R_WB / self._config.reflex_time_s


class ReflexSum(LeafSystem):
    """The reflex modules' outputs summed: what the CpgUnits' ``reflex``
    inputs receive, split per joint type by a Demultiplexer.

    The sum changes only when the modules' outputs do (at the observer's
    rate), so the output is declared to depend on the inputs alone and is
    cached across the simulator's 1 kHz steps (a C++ Adder depends on time
    and recomputes at every step, pulling its inputs).

    .. pydrake_system::

        name: ReflexSum
        input_ports:
        - reflex_0
        - ...
        - reflex_{n-1}
        output_ports:
        - total

    Ports:
        reflex_k (16): module k's joint rates, [joint type, leg] layout.
        total (16): their sum, in the same layout.
    """

    def __init__(self, num_inputs: int):
        super().__init__()
        self._inputs = [
            self.DeclareVectorInputPort(f"reflex_{k}", 4 * NUM_LEGS)
            for k in range(num_inputs)]
        self._total_port = self.DeclareVectorOutputPort(
            "total", 4 * NUM_LEGS, self._CalcTotal,
            prerequisites_of_calc={port.ticket() for port in self._inputs})

    def get_total_output_port(self):
        return self._total_port

    def _CalcTotal(self, context, output):
        total = self._inputs[0].Eval(context).copy()
        for port in self._inputs[1:]:
            total += port.Eval(context)   # in input order, as Adder sums
        output.SetFromVector(total)
