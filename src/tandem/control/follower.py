"""The follower: force control on the sensor's reading (eq 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, positive, read_only, task_vector, vector
from tandem.control.feedback import ArmFeedback, task_torque
from tandem.control.gains import (
    damping_matrix,
    follower_damping_weight,
    follower_gain,
    follower_metric,
    scalar_multiple,
)


@dataclass(frozen=True)
class _FollowerRecord:
    """The follower's checked gains (built only by :class:`Follower`)."""

    kf: FloatArray
    desired_force: FloatArray
    damping: FloatArray | None
    null_damping: float
    unproven: bool
    kf_scalar: float | None


class Follower(_FollowerRecord):
    """Force control of the follower (eq 4), with the desired-force feed-forward.

    The law is::

        T2 = J2ᵀ [k_f (F_d − F_c) + F_d − k_d ẋ2] + G2

    where ``F_d`` is the feed-forward that eqs 6 and 8 imply and ``k_d ẋ2`` an optional
    damping that is not in the paper (off by default). With ``k_d = 0`` the closed loop is
    eq 8, ``D2 ẍ2 + H2 ẋ2 − k_f (F_d − F_c) = F_d − F_c``. The follower implements
    :class:`~tandem.control.Controller`; ``desired_force`` is its own ``F_d`` unless a
    step passes another one (an N-arm team recomputes it from the load distribution).

    Which ``k_f`` keep the proof (eq 14 → 20) valid (:mod:`tandem.control.gains`):

    * a scalar ``k_f > −1`` (or ``c·I``, ``c > −1``), for any arm;
    * a full matrix only with a constant follower mass D2 (the point model, where H2 = 0),
      and only when ``(I + k_f)⁻¹ D2`` is symmetric positive definite
      (checked by :meth:`check_mass`).

    Others raise :class:`~tandem.errors.GainError` unless ``unproven=True``, which the
    limits study uses to simulate ``k_f ≤ −1`` on purpose. The gains are checked here,
    once; the instance is immutable. Attributes ``kf``, ``damping`` (matrices or
    ``None``), ``desired_force``, ``null_damping`` and ``unproven`` hold the checked values,
    ``kf_scalar`` is ``c`` when ``k_f = c·I`` (else ``None``).

    Args:
        kf: force gain ``k_f`` (dimensionless).
        desired_force: ``F_d`` [N], the desired internal force, tension positive.
        damping: ``k_d`` [N·s/m], a scalar ≥ 0 or a symmetric PSD matrix; ``None`` = off.
        null_damping: ``k_null`` [N·m·s/rad] ≥ 0 for a redundant arm's self-motion.
        unproven: accept gains outside the proof's conditions.
    """

    def __init__(
        self,
        kf: ArrayLike,
        desired_force: ArrayLike,
        damping: ArrayLike | None = None,
        *,
        null_damping: float = 1.0,
        unproven: bool = False,
    ) -> None:
        fd = task_vector(desired_force, "desired_force")
        m = fd.shape[0]
        gain = follower_gain(kf, m, "kf", unproven=unproven)
        kd = None if damping is None else damping_matrix(damping, m, "damping")
        kf_scalar = scalar_multiple(gain)
        if kd is not None and kf_scalar is None and not unproven:
            follower_damping_weight(gain, kd)  # raises if (I + k_f)⁻¹ k_d adds energy
        super().__init__(
            kf=read_only(gain),
            desired_force=read_only(fd),
            damping=None if kd is None else read_only(kd),
            null_damping=positive(null_damping, "null_damping", allow_zero=True),
            unproven=bool(unproven),
            kf_scalar=kf_scalar,
        )

    @property
    def dof(self) -> int:
        """Task dimensions m."""
        return int(self.desired_force.shape[0])

    def check_mass(self, follower_mass: ArrayLike | None) -> None:
        """Raise GainError if ``k_f`` breaks eq 14 for this follower mass.

        ``follower_mass`` is the constant operational-space D2, or ``None`` when it depends
        on the configuration (then ``k_f`` must be a multiple of the identity). Nothing is
        checked for an ``unproven`` follower.
        """
        if self.unproven:
            return
        mass = None if follower_mass is None else as_array(follower_mass, "follower_mass")
        follower_metric(self.kf, mass)

    def feedforward(self, desired_force: FloatArray | None = None) -> FloatArray:
        """The desired-force feed-forward of the follower, ``+F_d`` [N] (eq 6, 8); its own
        ``F_d`` by default."""
        return self.desired_force if desired_force is None else desired_force

    def task_force(
        self,
        feedback: ArmFeedback,
        sensor_force: FloatArray,
        *,
        desired_force: FloatArray | None = None,
    ) -> FloatArray:
        """``k_f(F_d − F_c) + F_d − k_d ẋ2`` [N] (eq 4 without G2)."""
        fd = self.feedforward(desired_force)
        force = self.kf @ (fd - sensor_force) + fd
        if self.damping is not None:
            force = force - self.damping @ feedback.velocity
        return force

    def torque(
        self,
        feedback: ArmFeedback,
        sensor_force: FloatArray,
        *,
        desired_force: FloatArray | None = None,
    ) -> FloatArray:
        """Joint torques ``T2 = J2ᵀ[k_f(F_d − F_c) + F_d − k_d ẋ2] + G2`` [N·m] (eq 4)."""
        force = self.task_force(feedback, sensor_force, desired_force=desired_force)
        return task_torque(feedback, force, self.null_damping)

    def force(self, sensor_force: ArrayLike, velocity: ArrayLike) -> FloatArray:
        """:meth:`task_force` of the reduced model (J = I) from plain arrays, checked:
        ``k_f(F_d − F_c) + F_d − k_d ẋ2`` [N]."""
        v2 = vector(velocity, self.dof, "velocity")
        feedback = ArmFeedback.point(np.zeros(self.dof), v2)  # the law reads ẋ2 only
        return self.task_force(feedback, vector(sensor_force, self.dof, "sensor_force"))
