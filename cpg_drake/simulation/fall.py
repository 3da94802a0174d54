"""When a run counts as a fall: ``FallConfig`` and the ``FallDetector``
that stops the simulation then."""

import dataclasses
import math

from pydrake.systems.framework import EventStatus, LeafSystem

from cpg_drake.config_fields import Field, ValidateFields


@dataclasses.dataclass
class FallConfig:
    """When a run counts as a fall (and stops early)."""

    min_body_height_m: float = Field(0.35, "body height above the terrain "
                                     "under which the robot has fallen",
                                     gt=0)
    max_tilt_deg: float = Field(45.0, "roll or pitch beyond which the "
                                "robot has fallen", gt=0, le=90)
    check_period_s: float = Field(0.01, "period of the fall check", gt=0)

    def Validate(self, prefix: str = "fall") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)


class FallDetector(LeafSystem):
    """Ends the simulation when the robot falls or its state goes bad.

    A periodic publish event (``check_period_s``) checks the body height
    above the terrain, the roll and pitch, contact of the body with
    anything, and non-finite values; on a fall it returns "reached
    termination" with the reason as its message, which stops
    ``Simulator.AdvanceTo``: the returned ``SimulatorStatus`` carries it
    (Python calls at the check rate only, not every step).

    .. pydrake_system::

        name: FallDetector
        input_ports:
        - body_pose_rpy
        - body_contact

    Ports:
        body_pose_rpy (6): p_WB and roll, pitch, yaw.
        body_contact (1): force on the body link (N).
    """

    def __init__(self, terrain, config):
        super().__init__()
        self._terrain = terrain
        self._config = config
        self._pose_port = self.DeclareVectorInputPort("body_pose_rpy", 6)
        self._contact_port = self.DeclareVectorInputPort("body_contact", 1)
        self.DeclarePeriodicPublishEvent(config.check_period_s, 0.0,
                                         self._Check)

    def Reason(self, pose, touch, t):
        """Why the robot counts as fallen (None if it has not)."""
        c = self._config
        x, y, z, roll, pitch = (float(v) for v in pose[:5])
        if not (math.isfinite(x + y + z + roll + pitch + float(pose[5])) and
                math.isfinite(touch)):
            return f"non-finite body state at t = {t:.3f} s"
        height = z - self._terrain.HeightAtPoint(x, y)
        tilt = math.degrees(max(abs(roll), abs(pitch)))
        if height < c.min_body_height_m:
            return (f"fell: body {height:.2f} m above the terrain at "
                    f"t = {t:.2f} s (limit {c.min_body_height_m} m)")
        if tilt > c.max_tilt_deg:
            return (f"fell: tilted {tilt:.0f} deg at t = {t:.2f} s (limit "
                    f"{c.max_tilt_deg} deg)")
        if touch > 1.0:
            return f"fell: the body touched the terrain at t = {t:.2f} s"
        return None

    def _Check(self, context):
        reason = self.Reason(self._pose_port.Eval(context),
                             float(self._contact_port.Eval(context)[0]),
                             context.get_time())
        if reason is None:
            return EventStatus.Succeeded()
        return EventStatus.ReachedTermination(self, reason)
