"""A leader, a follower and the sensor between them: the controller of eqs 3–8."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import ArrayLike

from tandem._checks import FloatArray, read_only, vector
from tandem.control.feedback import ArmFeedback
from tandem.control.follower import Follower
from tandem.control.leader import Leader
from tandem.control.protocol import Controller
from tandem.control.sensor import Sensor
from tandem.errors import ShapeError


@dataclass(frozen=True)
class _TeamRecord:
    """The team's parts and its follower target (built only by :class:`Team`)."""

    leader: Leader
    follower: Follower
    sensor: Sensor
    follower_target: FloatArray


class Team(_TeamRecord):
    """The two-arm controller of the paper: the leader (eq 3), the follower (eq 4), and
    the sensor that measures ``F_c`` between them.

    The desired internal force ``F_d`` is the follower's; the leader applies it as the
    feed-forward ``−F_d``. The team calls its two controllers only through the
    :class:`~tandem.control.Controller` protocol (:attr:`controllers`). It is checked
    when built and immutable; ``follower_target`` is ``x2d = x1d + L + k_s⁻¹ F_d`` [m],
    where the follower rests (eq 16 with L).
    """

    def __init__(self, leader: Leader, follower: Follower, sensor: Sensor) -> None:
        if leader.dof != follower.dof:
            raise ShapeError(
                f"the leader has {leader.dof} task dimensions (target), the follower "
                f"{follower.dof} (desired_force)"
            )
        sensor.length_vector(leader.dof)  # raises if the sensor's dimension disagrees
        target = leader.target + sensor.rest_offset(follower.desired_force)
        super().__init__(leader, follower, sensor, read_only(target))

    @property
    def controllers(self) -> tuple[Controller[ArmFeedback], ...]:
        """The arms' controllers in arm order (leader first), as the protocol sees them."""
        return (self.leader, self.follower)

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

    def errors(
        self, leader_position: ArrayLike, follower_position: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(e1, e2, e_f)`` of eqs 9–11 [m, m, N]."""
        x1 = vector(leader_position, self.dof, "leader_position")
        x2 = vector(follower_position, self.dof, "follower_position")
        ef = self.sensor.measure(x1, x2) - self.desired_force
        return x1 - self.leader.target, x2 - self.follower_target, ef

    def torques(
        self, leader: ArmFeedback, follower: ArmFeedback, sensor_force: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Joint torques ``(T1, T2)`` of eqs 3 and 4 [N·m].

        ``sensor_force`` is the reading ``F_c`` the follower uses; by default the sensor's
        reading at the current positions (a delayed reading can be passed instead).
        """
        fc = (
            self.sensor.read(leader, follower)
            if sensor_force is None
            else vector(sensor_force, self.dof, "sensor_force")
        )
        fd = self.desired_force
        # the calls of the Controller protocol: each law reads what it needs
        return (
            self.leader.torque(leader, sensor_force=fc, desired_force=fd),
            self.follower.torque(follower, sensor_force=fc, desired_force=fd),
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
        leader = ArmFeedback.point(leader_position, leader_velocity, dof=self.dof)
        follower = ArmFeedback.point(follower_position, follower_velocity, dof=self.dof)
        return self.torques(leader, follower, sensor_force)
