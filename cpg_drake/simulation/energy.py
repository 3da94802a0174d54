"""What the actuators spend: the work of the 16 joint actuators, integrated
at every plant step, and the cost of transport it gives.

The torques are the plant's net actuation (``MultibodyPlant``'s
``net_actuation`` output port of the robot's model instance: the joint PD
servos that SAP applies implicitly, clamped to the effort limits, are in
it), the joint rates those of the plant's state. At each plant step dt the
``ActuatorWork`` system adds, with the torque τ_j and the rate q̇_j at the
start of the step,

    W_net      += Σ_j τ_j q̇_j dt            (the net mechanical work),
    W_positive += Σ_j max(τ_j q̇_j, 0) dt    (each actuator's positive work),
    W_absolute += Σ_j |τ_j q̇_j| dt.

The mechanical cost of transport is W_net / (m g d) over a distance d: on
level ground at a steady speed the net work is what the slider dampers,
the contacts and the servos' damping dissipate. The positive-work
("electrical-style") cost Σ W⁺ / (m g d) charges every actuator for the
work it does and credits nothing for the work done on it (motors that do
not regenerate): what a gait costs a robot whose drives waste braking
energy, the measure of the biology literature's "cost of transport" used
for robots. Neither includes the motors' copper losses (τ²R/k_t²), which
need a motor model.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

GRAVITY = 9.81


class ActuatorWork(LeafSystem):
    """The actuators' work, integrated at a fixed step (see the module).

    .. pydrake_system::

        name: ActuatorWork
        input_ports:
        - actuation
        - state
        output_ports:
        - work

    Ports:
        actuation (n): the torque of each actuator (N·m).
        state (nx): the plant's state; ``velocity_selector`` picks each
            actuator's joint rate from it.
        work (3): [W_net, W_positive, W_absolute] (J) since t = 0.
    """

    def __init__(self, velocity_selector, period_s: float):
        """
        Args:
            velocity_selector: (n, nx) matrix with q̇_actuators = S x.
            period_s: The integration step (the plant's time step).
        """
        super().__init__()
        self._S = np.asarray(velocity_selector, dtype=float)
        if not period_s > 0:
            raise ValueError(f"ActuatorWork needs a positive period, got "
                             f"{period_s!r}")
        self._dt = float(period_s)
        n, nx = self._S.shape
        self._actuation_port = self.DeclareVectorInputPort("actuation", n)
        self._state_port = self.DeclareVectorInputPort("state", nx)
        self._work = self.DeclareDiscreteState(BasicVector(np.zeros(3)))
        self.DeclareStateOutputPort("work", self._work)
        self.DeclarePeriodicDiscreteUpdateEvent(
            # At the plant's own event times (offset 0): an offset of one
            # step makes event times that differ from the plant's by
            # rounding, extra integrator steps of the continuous CPG, and
            # a run that differs from one without this system (measured,
            # flat_trot: 3.8 mm in 20 s; with offset 0: identical).
            period_sec=self._dt, offset_sec=0.0, update=self._Update)

    @staticmethod
    def Increment(torques, rates, dt: float) -> np.ndarray:
        """[ΔW_net, ΔW_positive, ΔW_absolute] of one step (pure)."""
        power = np.asarray(torques, dtype=float) * np.asarray(rates,
                                                              dtype=float)
        return dt * np.array([power.sum(), np.maximum(power, 0.0).sum(),
                              np.abs(power).sum()])

    def _Update(self, context, discrete_state):
        work = context.get_discrete_state(self._work).get_value()
        rates = self._S @ self._state_port.Eval(context)
        discrete_state.get_mutable_vector(self._work).SetFromVector(
            work + self.Increment(self._actuation_port.Eval(context), rates,
                                  self._dt))


def CostOfTransport(work_J, mass_kg: float, distance_m: float):
    """W / (m g d); None when the robot did not get anywhere (d ≤ 0.5 m)."""
    if distance_m is None or distance_m <= 0.5:
        return None
    return float(work_J) / (mass_kg * GRAVITY * distance_m)
