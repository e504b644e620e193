"""The leader: position control with gravity compensation (eq 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, positive, read_only, task_vector, vector
from tandem.control.feedback import ArmFeedback, task_torque
from tandem.control.gains import gain_matrix


@dataclass(frozen=True)
class _LeaderRecord:
    """The leader's checked gains (built only by :class:`Leader`)."""

    kp: FloatArray
    kv: FloatArray
    target: FloatArray
    null_damping: float


class Leader(_LeaderRecord):
    """PD position control of the leader with gravity compensation (eq 3).

    The law, with the desired-force feed-forward that eqs 5 and 7 imply, is::

        T1 = J1ᵀ [k_p (x1d − x1) − k_v ẋ1 − F_d] + G1

    so that the closed loop is eq 7, ``D1 ẍ1 + (H1 + k_v) ẋ1 + k_p (x1 − x1d) = −(F_d − F_c)``.
    The leader implements :class:`~tandem.control.Controller`; its law does not read the
    sensor. The gains are checked here, once; the instance is immutable.

    Attributes ``kp``, ``kv`` (matrices), ``target`` and ``null_damping`` hold the checked
    values.

    Args:
        kp: position gain ``k_p`` [N/m], a positive scalar or an SPD matrix.
        kv: velocity gain ``k_v`` [N·s/m], a positive scalar or an SPD matrix.
        target: ``x1d`` [m], the leader's set point in the task dimensions (world frame).
        null_damping: ``k_null`` [N·m·s/rad] ≥ 0, the joint damping of a redundant arm's
            self-motion (not in the paper; it only adds dissipation).
    """

    def __init__(
        self, kp: ArrayLike, kv: ArrayLike, target: ArrayLike, *, null_damping: float = 1.0
    ) -> None:
        x1d = task_vector(target, "target")
        m = x1d.shape[0]
        super().__init__(
            kp=read_only(gain_matrix(kp, m, "kp")),
            kv=read_only(gain_matrix(kv, m, "kv")),
            target=read_only(x1d),
            null_damping=positive(null_damping, "null_damping", allow_zero=True),
        )

    @property
    def dof(self) -> int:
        """Task dimensions m."""
        return int(self.target.shape[0])

    def feedforward(self, desired_force: FloatArray) -> FloatArray:
        """The desired-force feed-forward of the leader, ``−F_d`` [N] (eq 5, 7)."""
        return -np.asarray(desired_force, dtype=float)

    def task_force(
        self,
        feedback: ArmFeedback,
        desired_force: FloatArray,
        *,
        sensor_force: FloatArray | None = None,
    ) -> FloatArray:
        """``k_p(x1d − x1) − k_v ẋ1 − F_d`` [N] (eq 3 without G1); ``sensor_force`` unused."""
        return (
            self.kp @ (self.target - feedback.position)
            - self.kv @ feedback.velocity
            + self.feedforward(desired_force)
        )

    def torque(
        self,
        feedback: ArmFeedback,
        desired_force: FloatArray,
        *,
        sensor_force: FloatArray | None = None,
    ) -> FloatArray:
        """Joint torques ``T1 = J1ᵀ[k_p(x1d − x1) − k_v ẋ1 − F_d] + G1`` [N·m] (eq 3)."""
        force = self.task_force(feedback, desired_force)
        return task_torque(feedback, force, self.null_damping)

    def force(
        self, position: ArrayLike, velocity: ArrayLike, desired_force: ArrayLike
    ) -> FloatArray:
        """:meth:`task_force` of the reduced model (J = I) from plain arrays, checked:
        ``k_p(x1d − x1) − k_v ẋ1 − F_d`` [N]."""
        feedback = ArmFeedback.point(position, velocity, dof=self.dof)
        return self.task_force(feedback, vector(desired_force, self.dof, "desired_force"))
