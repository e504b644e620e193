"""The force sensor between the two end-effectors: a linear spring (section 2)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, check_finite, vector
from tandem.control._gains import gain_matrix
from tandem.errors import ShapeError


@dataclass(frozen=True)
class Sensor:
    """``F_c = k_s (x2 − x1 − L)``: the reaction force the sensor measures [N] (section 2).

    ``F_c`` is *tension positive*: ``F_c > 0`` (along an axis) means the sensor is stretched,
    ``x2 − x1 > L``. The stretched spring pulls the leader toward the follower and the
    follower toward the leader: it exerts ``+F_c`` on the leader's end-effector and ``−F_c``
    on the follower's, which is how eqs 5–8 read with the desired-force feed-forward.

    Args:
        stiffness: ``k_s`` [N/m], a positive scalar or an SPD matrix in the task dimensions.
        length: ``L`` [m], the offset ``x2 − x1`` at which the sensor reads zero. A vector
            gives it per task dimension; a scalar ``L`` is the same in every dimension
            (``F_c = k_s (x2 − x1 − L)`` read with NumPy broadcasting), so for arms that face
            each other along one axis give a vector such as ``[0.3, 0.0]``.
        dof: the task dimensions; inferred from a matrix ``stiffness`` or a vector
            ``length``, otherwise the sensor adapts to whatever dimension it is used in.
    """

    stiffness: float | FloatArray
    length: float | FloatArray
    dof: int | None = None
    _size: int | None = field(init=False, repr=False, compare=False, default=None)
    _cache: dict[int, tuple[FloatArray, FloatArray]] = field(
        init=False, repr=False, compare=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        ks = as_array(self.stiffness, "stiffness")
        ln = as_array(self.length, "length")
        sizes = {int(a.shape[0]) for a in (ks, ln) if a.ndim > 0}
        if self.dof is not None:
            sizes.add(int(self.dof))
        if len(sizes) > 1:
            raise ShapeError(
                f"sensor dimensions disagree: stiffness, length and dof give {sorted(sizes)}"
            )
        size = sizes.pop() if sizes else None
        if ks.ndim == 0:
            gain_matrix(ks, 1, "stiffness")
            object.__setattr__(self, "stiffness", float(ks))
        else:
            object.__setattr__(self, "stiffness", gain_matrix(ks, int(ks.shape[0]), "stiffness"))
        if ln.ndim == 0:
            object.__setattr__(self, "length", float(check_finite(ln, "length")))
        else:
            object.__setattr__(self, "length", vector(ln, int(ln.shape[0]), "length"))
        object.__setattr__(self, "_size", size)

    def _dims(self, dof: int) -> int:
        if self._size is not None and dof != self._size:
            raise ShapeError(f"this sensor has {self._size} task dimensions, used with {dof}")
        return dof

    def _matrices(self, dof: int) -> tuple[FloatArray, FloatArray]:
        if dof not in self._cache:
            self._dims(dof)
            if isinstance(self.stiffness, float):
                ks = self.stiffness * np.eye(dof)
            else:
                ks = np.asarray(self.stiffness)
            if isinstance(self.length, float):
                ln = np.full(dof, self.length)
            else:
                ln = np.asarray(self.length)
            ks.flags.writeable = False
            ln.flags.writeable = False
            self._cache[dof] = (ks, ln)
        return self._cache[dof]

    def stiffness_matrix(self, dof: int) -> FloatArray:
        """``k_s`` as a ``dof``×``dof`` matrix [N/m]."""
        return self._matrices(dof)[0]

    def length_vector(self, dof: int) -> FloatArray:
        """``L`` as a vector in the task dimensions [m] (a scalar in every dimension)."""
        return self._matrices(dof)[1]

    def measure(self, leader_position: ArrayLike, follower_position: ArrayLike) -> FloatArray:
        """``F_c = k_s (x2 − x1 − L)`` [N] for end-effector positions x1, x2 [m] (eq 17 with L)."""
        x1 = vector(leader_position, np.size(leader_position), "leader_position")
        x2 = vector(follower_position, x1.shape[0], "follower_position")
        return self.force(x1, x2)

    def force(self, x1: FloatArray, x2: FloatArray) -> FloatArray:
        """:meth:`measure` without the input checks, for the simulation loop: ``x1`` and
        ``x2`` must already be float vectors of the same task dimension."""
        ks, length = self._matrices(x1.shape[0])
        return ks @ (x2 - x1 - length)

    def rest_offset(self, desired_force: ArrayLike) -> FloatArray:
        """``x2d − x1d = L + k_s⁻¹ F_d`` [m]: the offset at which ``F_c = F_d`` (eq 16 with L)."""
        fd = vector(desired_force, np.size(desired_force), "desired_force")
        m = self._dims(fd.shape[0])
        return self.length_vector(m) + np.linalg.solve(self.stiffness_matrix(m), fd)
