"""The force sensor between the two end-effectors: a linear spring (section 2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, check_finite, read_only, vector
from tandem.control.feedback import ArmFeedback
from tandem.control.gains import gain_matrix
from tandem.errors import ShapeError


@dataclass(frozen=True)
class _SensorRecord:
    """The sensor's checked constants (built only by :class:`Sensor`)."""

    stiffness: float | FloatArray
    length: float | FloatArray
    dof: int | None


class Sensor(_SensorRecord):
    """``F_c = k_s (x2 − x1 − L)``: the reaction force the sensor measures [N] (section 2).

    ``F_c`` is *tension positive*: ``F_c > 0`` (along an axis) means the sensor is stretched,
    ``x2 − x1 > L``. The stretched spring pulls the leader toward the follower and the
    follower toward the leader: it exerts ``+F_c`` on the leader's end-effector and ``−F_c``
    on the follower's, which is how eqs 5–8 read with the desired-force feed-forward.

    The inputs are checked here, once; the instance is immutable. Attributes
    ``stiffness`` (a float or a matrix), ``length`` (a float or a vector) and ``dof``
    (``None`` when the sensor adapts to its use) hold the checked values.

    Args:
        stiffness: ``k_s`` [N/m], a positive scalar or an SPD matrix in the task dimensions.
        length: ``L`` [m], the offset ``x2 − x1`` at which the sensor reads zero. A vector
            gives it per task dimension; a scalar ``L`` is the same in every dimension
            (``F_c = k_s (x2 − x1 − L)`` read with NumPy broadcasting), so for arms that face
            each other along one axis give a vector such as ``[0.3, 0.0]``.
        dof: the task dimensions; inferred from a matrix ``stiffness`` or a vector
            ``length``, otherwise the sensor adapts to whatever dimension it is used in.
    """

    def __init__(
        self, stiffness: float | ArrayLike, length: float | ArrayLike, dof: int | None = None
    ) -> None:
        ks = as_array(stiffness, "stiffness")
        ln = as_array(length, "length")
        sizes = {int(a.shape[0]) for a in (ks, ln) if a.ndim > 0}
        if dof is not None:
            sizes.add(int(dof))
        if len(sizes) > 1:
            raise ShapeError(
                f"sensor dimensions disagree: stiffness, length and dof give {sorted(sizes)}"
            )
        if ks.ndim == 0:
            gain_matrix(ks, 1, "stiffness")
        stiffness_checked: float | FloatArray = (
            float(ks) if ks.ndim == 0 else read_only(gain_matrix(ks, int(ks.shape[0]), "stiffness"))
        )
        length_checked: float | FloatArray = (
            float(check_finite(ln, "length"))
            if ln.ndim == 0
            else read_only(vector(ln, int(ln.shape[0]), "length"))
        )
        super().__init__(
            stiffness=stiffness_checked,
            length=length_checked,
            dof=sizes.pop() if sizes else None,
        )

    def _dims(self, dof: int) -> int:
        if self.dof is not None and dof != self.dof:
            raise ShapeError(f"this sensor has {self.dof} task dimensions, used with {dof}")
        return dof

    def stiffness_matrix(self, dof: int) -> FloatArray:
        """``k_s`` as a ``dof``×``dof`` matrix [N/m]."""
        self._dims(dof)
        if isinstance(self.stiffness, float):
            return self.stiffness * np.eye(dof)
        return self.stiffness

    def length_vector(self, dof: int) -> FloatArray:
        """``L`` as a vector in the task dimensions [m] (a scalar in every dimension)."""
        self._dims(dof)
        if isinstance(self.length, float):
            return np.full(dof, self.length)
        return self.length

    def _spring(self, offset: FloatArray) -> FloatArray:
        """``k_s (offset − L)`` [N] for ``offset = x2 − x1`` [m]: eq 17 with L."""
        stretch = offset - self.length
        if isinstance(self.stiffness, float):
            return self.stiffness * stretch
        return self.stiffness @ stretch

    def measure(self, leader_position: ArrayLike, follower_position: ArrayLike) -> FloatArray:
        """``F_c = k_s (x2 − x1 − L)`` [N] for end-effector positions x1, x2 [m] (eq 17 with L)."""
        x1 = vector(leader_position, None, "leader_position")
        x2 = vector(follower_position, self._dims(x1.shape[0]), "follower_position")
        return self._spring(x2 - x1)

    def read(self, leader: ArmFeedback, follower: ArmFeedback) -> FloatArray:
        """``F_c`` [N] between two arms' checked states (what a loop calls every step)."""
        return self._spring(follower.position - leader.position)

    def rest_offset(self, desired_force: ArrayLike) -> FloatArray:
        """``x2d − x1d = L + k_s⁻¹ F_d`` [m]: the offset at which ``F_c = F_d`` (eq 16 with L)."""
        fd = vector(desired_force, None, "desired_force")
        m = self._dims(fd.shape[0])
        return self.length_vector(m) + np.linalg.solve(self.stiffness_matrix(m), fd)
