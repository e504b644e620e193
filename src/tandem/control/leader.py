"""The leader: position control with gravity compensation (eq 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, positive, vector
from tandem.control._gains import gain_matrix
from tandem.control.feedback import ArmFeedback, task_torque


@dataclass(frozen=True, init=False)
class Leader:
    """PD position control of the leader with gravity compensation (eq 3).

    The law, with the desired-force feed-forward that eqs 5 and 7 imply, is::

        T1 = J1ᵀ [k_p (x1d − x1) − k_v ẋ1 − F_d] + G1

    so that the closed loop is eq 7, ``D1 ẍ1 + (H1 + k_v) ẋ1 + k_p (x1 − x1d) = −(F_d − F_c)``.

    Args:
        kp: position gain ``k_p`` [N/m], a positive scalar or an SPD matrix.
        kv: velocity gain ``k_v`` [N·s/m], a positive scalar or an SPD matrix.
        target: ``x1d`` [m], the leader's set point in the task dimensions (world frame).
        null_damping: ``k_null`` [N·m·s/rad] ≥ 0, the joint damping of a redundant arm's
            self-motion (not in the paper; it only adds dissipation).
    """

    kp: FloatArray
    kv: FloatArray
    target: FloatArray
    null_damping: float

    def __init__(
        self, kp: ArrayLike, kv: ArrayLike, target: ArrayLike, *, null_damping: float = 1.0
    ) -> None:
        x1d = vector(target, as_array(target, "target").size, "target")
        m = x1d.shape[0]
        object.__setattr__(self, "target", x1d)
        object.__setattr__(self, "kp", gain_matrix(kp, m, "kp"))
        object.__setattr__(self, "kv", gain_matrix(kv, m, "kv"))
        object.__setattr__(
            self, "null_damping", positive(null_damping, "null_damping", allow_zero=True)
        )

    @property
    def dof(self) -> int:
        """Task dimensions m."""
        return int(self.target.shape[0])

    @staticmethod
    def feedforward(desired_force: FloatArray) -> FloatArray:
        """The desired-force feed-forward of the leader, ``−F_d`` [N] (eq 5, 7)."""
        return -np.asarray(desired_force, dtype=float)

    def force(
        self, position: ArrayLike, velocity: ArrayLike, desired_force: ArrayLike
    ) -> FloatArray:
        """The operational-space force ``k_p(x1d − x1) − k_v ẋ1 − F_d`` [N] (eq 3 without G1)."""
        return self._law(
            vector(position, self.dof, "position"),
            vector(velocity, self.dof, "velocity"),
            vector(desired_force, self.dof, "desired_force"),
        )

    def _law(self, x1: FloatArray, v1: FloatArray, fd: FloatArray) -> FloatArray:
        return self.kp @ (self.target - x1) - self.kv @ v1 + self.feedforward(fd)

    def torque(self, feedback: ArmFeedback, desired_force: ArrayLike) -> FloatArray:
        """Joint torques ``T1 = J1ᵀ[k_p(x1d − x1) − k_v ẋ1 − F_d] + G1`` [N·m] (eq 3)."""
        fd = vector(desired_force, self.dof, "desired_force")
        f = self._law(feedback.position, feedback.velocity, fd)
        return task_torque(feedback, f, self.null_damping)
