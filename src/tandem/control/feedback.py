"""What a controller reads from one arm, and the map from a task force to joint torques.

A controller of tandem computes an operational-space force ``f`` in the task dimensions
(eq 3 or eq 4 without the gravity term). :func:`task_torque` turns it into joint torques
in the Jacobian-transpose form ``τ = Jᵀ f + G(q) + τ_null``, which is what eqs 3 and 4 mean
for any arm: ``(Jᵀ)⁻¹ τ = f + G(x)`` when J is square. For a redundant arm (more joints
than task dimensions) the self-motion is damped in the null space of the task,
``τ_null = −k_null Nᵀ N q̇`` with ``N = I − J̄ J`` and J̄ the dynamically consistent inverse.
This torque does not accelerate the task (``J D⁻¹ Nᵀ = 0``) and removes the power
``k_null |N q̇|² ≥ 0``, so it only adds dissipation to eq 20.

The reduced model of the paper is the special case ``J = I``, ``G = 0``, ``D = D(x)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, matrix, vector

if TYPE_CHECKING:
    from tandem.robots import ArmDynamics


@dataclass(frozen=True, slots=True)
class ArmFeedback:
    """The state of one arm as its controller sees it, at one instant.

    This is the checked type the controllers trust: build it with :meth:`point` or
    :meth:`from_dynamics`, which check the inputs. An engine that builds it directly from
    its integrator state (float vectors of consistent sizes) skips those checks.

    Attributes:
        position: end-effector position in the task dimensions, world frame [m].
        velocity: end-effector velocity in the task dimensions, world frame [m/s].
        jacobian: the task rows of the world-aligned Jacobian (m × nv).
        gravity: the gravity torque G(q) the controller compensates [N·m] (nv).
        mass: the joint-space inertia D(q) (nv × nv).
        joint_velocity: q̇ [rad/s] (nv).
    """

    position: FloatArray
    velocity: FloatArray
    jacobian: FloatArray
    gravity: FloatArray
    mass: FloatArray
    joint_velocity: FloatArray

    @property
    def dof(self) -> int:
        """Task dimensions m."""
        return int(self.position.shape[0])

    @property
    def redundancy(self) -> int:
        """Joints beyond the task dimensions (0 for a square Jacobian)."""
        return int(self.jacobian.shape[1] - self.jacobian.shape[0])

    @classmethod
    def from_dynamics(
        cls, dynamics: ArmDynamics, joint_velocity: ArrayLike, rows: Sequence[int]
    ) -> ArmFeedback:
        """The feedback of a real arm from its :class:`~tandem.robots.ArmDynamics` at
        ``(q, q̇)``: the task rows ``rows`` (a subset of 0, 1, 2 = x, y, z) of the
        end-effector position and of the world-aligned Jacobian."""
        picked = list(rows)
        qd = np.asarray(joint_velocity, dtype=float)
        jac = np.asarray(dynamics.jacobian)[picked]
        return cls(
            position=np.asarray(dynamics.ee_pose)[:3, 3][picked],
            velocity=jac @ qd,
            jacobian=jac,
            gravity=np.asarray(dynamics.gravity),
            mass=np.asarray(dynamics.mass),
            joint_velocity=qd,
        )

    @classmethod
    def point(
        cls,
        position: ArrayLike,
        velocity: ArrayLike,
        mass: ArrayLike | None = None,
        *,
        dof: int | None = None,
    ) -> ArmFeedback:
        """The reduced model's arm: a point with operational-space mass D(x) (eq 2), J = I,
        G = 0.

        ``mass`` [kg] is ``(m, m)``; ``None`` gives the unit mass, for evaluating a law
        (eqs 3, 4 never read the mass). ``dof`` is the expected task dimension m
        (inferred from ``position`` when ``None``).
        """
        x = vector(position, dof, "position")
        m = x.shape[0]
        v = vector(velocity, m, "velocity")
        return cls(
            position=x,
            velocity=v,
            jacobian=np.eye(m),
            gravity=np.zeros(m),
            mass=np.eye(m) if mass is None else matrix(mass, m, m, "mass"),
            joint_velocity=v,
        )


def nullspace_projector(feedback: ArmFeedback) -> FloatArray | None:
    """``N = I − J̄ J`` of the task Jacobian, or ``None`` when the arm is not redundant.

    ``J̄ = D⁻¹ Jᵀ (J D⁻¹ Jᵀ)⁻¹`` is the dynamically consistent generalised inverse.
    """
    if feedback.redundancy <= 0:
        return None
    jac = feedback.jacobian
    dinv_jt = np.linalg.solve(feedback.mass, jac.T)
    lam_inv = jac @ dinv_jt
    jbar = dinv_jt @ np.linalg.pinv(lam_inv, rcond=1e-10, hermitian=True)
    return np.eye(jac.shape[1]) - jbar @ jac


def null_damping_torque(feedback: ArmFeedback, null_damping: float) -> FloatArray:
    """``τ_null = −k_null Nᵀ N q̇`` [N·m]: zero for a non-redundant arm."""
    proj = nullspace_projector(feedback)
    if proj is None:
        return np.zeros(feedback.jacobian.shape[1])
    return -null_damping * (proj.T @ (proj @ feedback.joint_velocity))


def self_motion(feedback: ArmFeedback) -> FloatArray:
    """``N q̇`` [rad/s]: the part of the joint velocity that does not move the task
    (zeros for a non-redundant arm). The null-space damping removes ``k_null |N q̇|²``."""
    proj = nullspace_projector(feedback)
    if proj is None:
        return np.zeros(feedback.jacobian.shape[1])
    return proj @ feedback.joint_velocity


def task_torque(feedback: ArmFeedback, force_task: FloatArray, null_damping: float) -> FloatArray:
    """Joint torques ``τ = Jᵀ f + G(q) − k_null Nᵀ N q̇`` [N·m] for the task force ``f`` [N].

    This is the Jacobian-transpose form of eqs 3 and 4: ``f`` is the bracket of the law,
    ``G`` its gravity compensation term.
    """
    tau = feedback.jacobian.T @ force_task + feedback.gravity
    if feedback.redundancy > 0:
        tau = tau + null_damping_torque(feedback, null_damping)
    return tau
