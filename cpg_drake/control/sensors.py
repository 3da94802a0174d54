"""The sensor group of Fig. 4: what a robot's sensors report, computed from
the plant's outputs.

* ``BodyStateSensor``: body position, roll-pitch-yaw, velocities and
  acceleration (an IMU plus a position reference), and the joint angles and
  rates in the [joint type, leg] command layout.
* ``FootContactSensor``: the contact force on each foot from the plant's
  contact results.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem, ValueProducer

from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.robot.model import QuadrupedIndices


def QuaternionToRpy(w, x, y, z) -> tuple:
    """Roll, pitch, yaw (Drake's RollPitchYaw convention, R = Rz Ry Rx) of
    the quaternion (w, x, y, z), normalized first; scalar math (the body
    sensor calls it at every controller tick)."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(min(1.0, max(-1.0, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


class BodyStateSensor(LeafSystem):
    """Body pose in roll-pitch-yaw and the joint state, from the plant state.

    .. pydrake_system::

        name: BodyStateSensor
        input_ports:
        - plant_state
        output_ports:
        - body_pose_rpy
        - body_velocity
        - joint_state

    Ports:
        plant_state: the plant's state output [q; v].
        body_pose_rpy (6): p_WB (x, y, z) and roll, pitch, yaw (rad).
        body_velocity (6): v_WB (m/s, in W) and ω_WB (rad/s, in W).
        joint_state (32): the 16 actuated joint angles, then their rates, in
            the [joint type, leg] command layout.
    """

    def __init__(self, indices: QuadrupedIndices):
        super().__init__()
        self._indices = indices
        nx = indices.num_positions + indices.num_velocities
        self._nq = indices.num_positions
        self._state_port = self.DeclareVectorInputPort("plant_state", nx)
        self.DeclareVectorOutputPort("body_pose_rpy", 6, self._CalcPose)
        self.DeclareVectorOutputPort("body_velocity", 6, self._CalcVelocity)
        self._selector = indices.StateSelector()
        self._base_q = [int(k) for k in indices.base_q_index]
        self.DeclareVectorOutputPort("joint_state", 32, self._CalcJoints)

    def _CalcPose(self, context, output):
        x = self._state_port.Eval(context)
        i = self._base_q
        out = output.get_mutable_value()
        out[0], out[1], out[2] = x[i[4]], x[i[5]], x[i[6]]
        out[3], out[4], out[5] = QuaternionToRpy(x[i[0]], x[i[1]], x[i[2]],
                                                 x[i[3]])

    def _CalcVelocity(self, context, output):
        x = self._state_port.Eval(context)
        vb = x[self._nq + self._indices.base_v_index]
        output.SetFromVector(np.concatenate([vb[3:6], vb[0:3]]))

    def _CalcJoints(self, context, output):
        output.SetFromVector(self._selector @ self._state_port.Eval(context))


class FootContactSensor(LeafSystem):
    """Force of the ground on each foot, from the plant's contact results.

    .. pydrake_system::

        name: FootContactSensor
        input_ports:
        - contact_results
        output_ports:
        - foot_forces
        - body_contact

    Ports:
        contact_results: the plant's contact results (abstract).
        foot_forces (12): f_W on LF, RF, LH, RH (N, in W), 3 per foot.
        body_contact (1): total force magnitude on the body link (N); > 0
            means the body touches something, i.e. the robot has fallen.

    Point contacts only: the model declares no hydroelastic geometry, so
    under "hydroelastic_with_fallback" its contacts are point pairs too.
    """

    def __init__(self, indices: QuadrupedIndices):
        super().__init__()
        self._feet = {int(b): i for i, b in
                      enumerate(indices.foot_body_indices)}
        self._body = int(indices.body_index)
        self._contacts_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        cache = self.DeclareCacheEntry(
            description="forces",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    np.zeros(3 * NUM_LEGS + 1)),
                calc=self._CalcForces),
            prerequisites_of_calc={self._contacts_port.ticket()})
        self._cache = cache
        self.DeclareVectorOutputPort(
            "foot_forces", 3 * NUM_LEGS,
            lambda context, out: out.SetFromVector(
                self._cache.Eval(context)[:3 * NUM_LEGS]),
            prerequisites_of_calc={cache.ticket()})
        self.DeclareVectorOutputPort(
            "body_contact", 1,
            lambda context, out: out.SetFromVector(
                self._cache.Eval(context)[3 * NUM_LEGS:]),
            prerequisites_of_calc={cache.ticket()})

    def _CalcForces(self, context, value):
        results = self._contacts_port.Eval(context)
        f = np.zeros(3 * NUM_LEGS + 1)
        for n in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(n)
            # contact_force() is the force on body B, applied at the contact.
            force = np.asarray(info.contact_force())
            for body, sign in ((int(info.bodyA_index()), -1.0),
                               (int(info.bodyB_index()), 1.0)):
                leg = self._feet.get(body)
                if leg is not None:
                    f[3 * leg:3 * leg + 3] += sign * force
                elif body == self._body:
                    f[-1] += np.linalg.norm(force)
        value.set_value(f)
