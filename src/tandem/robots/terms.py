"""The terms of eq 1 that :class:`~tandem.robots.ArmModel` returns at one state.

    D(q) q̈ + C(q, q̇) q̇ + G(q) = τ + Jᵀ F                                  (eq 1)

``J`` is the 6×n Jacobian world-aligned at the end-effector origin (Pinocchio's
``LOCAL_WORLD_ALIGNED``), rows ``[linear; angular]``.
"""

from __future__ import annotations

from typing import NamedTuple

from tandem._checks import FloatArray

__all__ = ["ArmDynamics", "ControlTerms"]


class ArmDynamics(NamedTuple):
    """The terms of eq 1 at one state ``(q, q̇)``. All arrays are fresh copies."""

    mass: FloatArray
    """D(q), the joint-space inertia matrix (nv×nv, symmetric positive definite), with the
    joints' armature on its diagonal."""
    coriolis: FloatArray
    """C(q, q̇), Christoffel form: ``Ḋ − 2C`` is skew-symmetric (nv×nv)."""
    gravity: FloatArray
    """G(q), the generalised gravity torque [N m] (nv)."""
    bias: FloatArray
    """C(q, q̇) q̇ + G(q) [N m] (nv)."""
    jacobian: FloatArray
    """J(q), 6×nv, world-aligned at the end-effector origin: [linear; angular]."""
    jacobian_dot_qd: FloatArray
    """J̇ q̇, the end-effector's classical acceleration at q̈ = 0 (6)."""
    ee_pose: FloatArray
    """The end-effector pose in the world, a 4×4 homogeneous matrix."""


class ControlTerms(NamedTuple):
    """The terms of eq 1 a task-space controller reads at one state (fresh arrays)."""

    mass: FloatArray
    """D(q) (nv×nv), armature included."""
    bias: FloatArray
    """C(q, q̇) q̇ + G(q) [N m]: B of eq 32 at q̈ = 0."""
    gravity: FloatArray
    """G(q) [N m]."""
    jacobian: FloatArray
    """J(q), 6×nv, world-aligned at the end-effector origin."""
    ee_pose: FloatArray
    """The end-effector pose in the world (4×4)."""
