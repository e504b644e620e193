"""The follower: force control on the sensor's reading (eq 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, positive, vector
from tandem.control._gains import (
    check_follower_mass,
    damping_matrix,
    follower_gain,
    scalar_multiple,
)
from tandem.control.feedback import ArmFeedback, task_torque
from tandem.errors import GainError


@dataclass(frozen=True, init=False)
class Follower:
    """Force control of the follower (eq 4), with the desired-force feed-forward.

    The law is::

        T2 = J2ᵀ [k_f (F_d − F_c) + F_d − k_d ẋ2] + G2

    where ``F_d`` is the feed-forward that eqs 6 and 8 imply and ``k_d ẋ2`` an optional
    damping that is not in the paper (off by default). With ``k_d = 0`` the closed loop is
    eq 8, ``D2 ẍ2 + H2 ẋ2 − k_f (F_d − F_c) = F_d − F_c``.

    Which ``k_f`` keep the proof (eq 14 → 20) valid:

    * a scalar ``k_f > −1`` (or ``c·I``, ``c > −1``), for any arm;
    * a full matrix only with a constant follower mass D2 (the point model, where H2 = 0),
      and only when ``(I + k_f)⁻¹ D2`` is symmetric positive definite
      (checked by :meth:`check_mass`).

    Others raise :class:`~tandem.errors.GainError` unless ``unproven=True``, which the
    limits study uses to simulate ``k_f ≤ −1`` on purpose.

    Args:
        kf: force gain ``k_f`` (dimensionless).
        desired_force: ``F_d`` [N], the desired internal force, tension positive.
        damping: ``k_d`` [N·s/m], a scalar ≥ 0 or a symmetric PSD matrix; ``None`` = off.
        null_damping: ``k_null`` [N·m·s/rad] ≥ 0 for a redundant arm's self-motion.
        unproven: accept gains outside the proof's conditions.
    """

    kf: FloatArray
    desired_force: FloatArray
    damping: FloatArray | None
    null_damping: float
    unproven: bool
    _kf_scalar: float | None

    def __init__(
        self,
        kf: ArrayLike,
        desired_force: ArrayLike,
        damping: ArrayLike | None = None,
        *,
        null_damping: float = 1.0,
        unproven: bool = False,
    ) -> None:
        fd = vector(desired_force, as_array(desired_force, "desired_force").size, "desired_force")
        m = fd.shape[0]
        gain = follower_gain(kf, m, "kf", unproven=unproven)
        kd = None if damping is None else damping_matrix(damping, m, "damping")
        if kd is not None and scalar_multiple(gain) is None and not unproven:
            weighted = np.linalg.solve(np.eye(m) + gain, kd)
            if float(np.linalg.eigvalsh(0.5 * (weighted + weighted.T)).min()) < -1e-12:
                raise GainError(
                    "damping: with a matrix kf the damping must make (I + kf)⁻¹ k_d positive "
                    "semi-definite, or it would add energy to V"
                )
        object.__setattr__(self, "kf", gain)
        object.__setattr__(self, "desired_force", fd)
        object.__setattr__(self, "damping", kd)
        object.__setattr__(
            self, "null_damping", positive(null_damping, "null_damping", allow_zero=True)
        )
        object.__setattr__(self, "unproven", bool(unproven))
        object.__setattr__(self, "_kf_scalar", scalar_multiple(gain))

    @property
    def dof(self) -> int:
        """Task dimensions m."""
        return int(self.desired_force.shape[0])

    @property
    def kf_scalar(self) -> float | None:
        """``c`` when ``k_f = c·I``, else ``None``."""
        return self._kf_scalar

    def check_mass(self, follower_mass: ArrayLike | None) -> None:
        """Raise GainError if ``k_f`` breaks eq 14 for this follower mass.

        ``follower_mass`` is the constant operational-space D2, or ``None`` when it depends
        on the configuration (then ``k_f`` must be a multiple of the identity).
        """
        mass = None if follower_mass is None else np.asarray(follower_mass, dtype=float)
        check_follower_mass(self.kf, mass, "kf", unproven=self.unproven)

    @property
    def feedforward(self) -> FloatArray:
        """The desired-force feed-forward of the follower, ``+F_d`` [N] (eq 6, 8)."""
        return self.desired_force

    def force(self, sensor_force: ArrayLike, velocity: ArrayLike) -> FloatArray:
        """The operational-space force ``k_f(F_d − F_c) + F_d − k_d ẋ2`` [N] (eq 4 without G2)."""
        return self._law(
            vector(sensor_force, self.dof, "sensor_force"), vector(velocity, self.dof, "velocity")
        )

    def _law(self, fc: FloatArray, v2: FloatArray) -> FloatArray:
        f = self.kf @ (self.desired_force - fc) + self.feedforward
        if self.damping is not None:
            f = f - self.damping @ v2
        return f

    def torque(self, feedback: ArmFeedback, sensor_force: ArrayLike) -> FloatArray:
        """Joint torques ``T2 = J2ᵀ[k_f(F_d − F_c) + F_d − k_d ẋ2] + G2`` [N·m] (eq 4)."""
        f = self._law(vector(sensor_force, self.dof, "sensor_force"), feedback.velocity)
        return task_torque(feedback, f, self.null_damping)
