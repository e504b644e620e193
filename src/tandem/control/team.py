"""A leader, a follower and the sensor between them: the controller of eqs 3–8."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray
from tandem.control.feedback import ArmFeedback
from tandem.control.follower import Follower
from tandem.control.leader import Leader
from tandem.control.sensor import Sensor
from tandem.errors import ShapeError


@dataclass(frozen=True)
class Team:
    """The two-arm controller of the paper: the leader (eq 3), the follower (eq 4), and
    the sensor that measures ``F_c`` between them.

    The desired internal force ``F_d`` is the follower's; the leader applies it as the
    feed-forward ``−F_d``.
    """

    leader: Leader
    follower: Follower
    sensor: Sensor
    _follower_target: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.leader.dof != self.follower.dof:
            raise ShapeError(
                f"the leader has {self.leader.dof} task dimensions (target), the follower "
                f"{self.follower.dof} (desired_force)"
            )
        self.sensor.length_vector(self.dof)  # raises if the sensor's dimension disagrees
        target = self.leader.target + self.sensor.rest_offset(self.desired_force)
        target.flags.writeable = False
        object.__setattr__(self, "_follower_target", target)

    @property
    def dof(self) -> int:
        """Task dimensions m."""
        return self.leader.dof

    @property
    def desired_force(self) -> FloatArray:
        """``F_d`` [N], tension positive."""
        return self.follower.desired_force

    @property
    def stiffness(self) -> FloatArray:
        """``k_s`` [N/m] as a matrix."""
        return self.sensor.stiffness_matrix(self.dof)

    def follower_target(self) -> FloatArray:
        """``x2d = x1d + L + k_s⁻¹ F_d`` [m]: where the follower rests (eq 16 with L)."""
        return self._follower_target

    def errors(
        self, leader_position: ArrayLike, follower_position: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(e1, e2, e_f)`` of eqs 9–11 [m, m, N]."""
        x1 = np.asarray(leader_position, dtype=float)
        x2 = np.asarray(follower_position, dtype=float)
        e1 = x1 - self.leader.target
        e2 = x2 - self.follower_target()
        ef = self.sensor.measure(x1, x2) - self.desired_force
        return e1, e2, ef

    def torques(
        self, leader: ArmFeedback, follower: ArmFeedback, sensor_force: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Joint torques ``(T1, T2)`` of eqs 3 and 4 [N·m].

        ``sensor_force`` is the reading ``F_c`` the follower uses; by default the sensor's
        reading at the current positions (a delayed reading can be passed instead).
        """
        fc = (
            self.sensor.measure(leader.position, follower.position)
            if sensor_force is None
            else sensor_force
        )
        return (
            self.leader.torque(leader, self.desired_force),
            self.follower.torque(follower, fc),
        )

    def forces(
        self,
        leader_position: ArrayLike,
        leader_velocity: ArrayLike,
        follower_position: ArrayLike,
        follower_velocity: ArrayLike,
        sensor_force: ArrayLike | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Operational-space forces ``(f1, f2)`` [N] of the reduced model (eqs 3, 4, G = 0)."""
        fc = (
            self.sensor.measure(leader_position, follower_position)
            if sensor_force is None
            else sensor_force
        )
        return (
            self.leader.force(leader_position, leader_velocity, self.desired_force),
            self.follower.force(fc, follower_velocity),
        )
