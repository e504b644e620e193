"""The terms of eq 1 for a serial chain of revolute and prismatic joints, in one C pass.

    D(q) q̈ + C(q, q̇) q̇ + G(q) = τ + Jᵀ F                                  (eq 1)

A 1 kHz task-space controller needs ``D``, ``C q̇ + G``, ``G``, the world-aligned
Jacobian ``J`` at the end-effector and its pose at every step. Pinocchio gives them in
five calls that each walk the chain (about 8 µs for a Panda, and twice that with the
bindings' overhead); :class:`ChainTerms` walks it once in C, from the parameters of the
same Pinocchio model, and writes into buffers it owns. The equations are in
``_kernels_chain.c``; the tests hold the result to Pinocchio's on random states.

:meth:`ChainTerms.dynamics` adds ``C`` itself (the Christoffel form) and ``J̇ q̇``, as
:meth:`~tandem.robots.ArmModel.dynamics` returns them.

Only serial chains of one-degree-of-freedom revolute or prismatic joints (any axis) are
taken: :func:`chain_parameters` returns None for any other model, and the caller keeps
Pinocchio's path.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tandem._checks import FloatArray
from tandem._native import kernel

__all__ = ["ChainTerms", "chain_parameters"]

_chain_terms = kernel("chain_terms")
_chain_dynamics = kernel("chain_dynamics")
HEADER = 20
"""Numbers before the first joint's: n, the frame's joint, gravity (3), the frame's
placement (R 9, p 3) and 3 reserved (see ``_kernels_chain.c``)."""
PER_JOINT = 32
"""Numbers per joint: placement (R 9, p 3), kind and axis (4), mass, centre of mass (3),
rotational inertia (9), armature and 3 reserved."""
MAX_JOINTS = 64
"""The kernel's largest chain (its work arrays live on the stack)."""
_REVOLUTE, _PRISMATIC = 0.0, 1.0


def chain_parameters(model: pin.Model, frame_id: int) -> FloatArray | None:
    """The model flattened for the kernel, or None if it is not a serial chain of
    one-degree-of-freedom revolute or prismatic joints (or has more than 64 joints)."""
    n = int(model.njoints) - 1
    if not 1 <= n <= MAX_JOINTS or int(model.nq) != n or int(model.nv) != n:
        return None
    if any(int(model.parents[i]) != i - 1 for i in range(1, n + 1)):
        return None
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    out = np.zeros(HEADER + PER_JOINT * n)
    frame = model.frames[frame_id]
    out[0], out[1] = n, int(frame.parentJoint)
    if not 1 <= out[1] <= n:
        return None
    out[2:5] = model.gravity.linear
    out[5:14] = frame.placement.rotation.reshape(-1)
    out[14:17] = frame.placement.translation
    for i in range(1, n + 1):
        kind = _joint_kind(model.joints[i], data.joints[i])
        if kind is None:
            return None
        row = out[HEADER + PER_JOINT * (i - 1) : HEADER + PER_JOINT * i]
        placement, inertia = model.jointPlacements[i], model.inertias[i]
        row[0:9] = placement.rotation.reshape(-1)
        row[9:12] = placement.translation
        row[12], row[13:16] = kind
        row[16] = inertia.mass
        row[17:20] = inertia.lever
        row[20:29] = inertia.inertia.reshape(-1)
        row[29] = model.armature[i - 1]
    return out


def _joint_kind(joint: object, joint_data: object) -> tuple[float, FloatArray] | None:
    """(kind, unit axis in the joint frame) of a 1-DOF revolute or prismatic joint, read
    from its motion subspace S = [linear; angular] (6×1), or None for any other joint."""
    name = joint.shortname()  # type: ignore[attr-defined]
    if not (name.startswith("JointModelR") or name.startswith("JointModelP")):
        return None
    if name.startswith(("JointModelRUB", "JointModelPlanar")) or "Mimic" in name:
        return None
    subspace: FloatArray = np.asarray(joint_data.S, dtype=np.float64).reshape(-1)  # type: ignore[attr-defined]
    if subspace.shape != (6,):
        return None
    linear, angular = subspace[:3], subspace[3:]
    if np.allclose(linear, 0.0, atol=1e-15) and abs(np.linalg.norm(angular) - 1.0) < 1e-12:
        return _REVOLUTE, angular.copy()
    if np.allclose(angular, 0.0, atol=1e-15) and abs(np.linalg.norm(linear) - 1.0) < 1e-12:
        return _PRISMATIC, linear.copy()
    return None


class ChainTerms:
    """``(D, C q̇ + G, G, J, pose)`` of one chain at ``(q, q̇)``, in buffers it reuses.

    The arrays returned by :meth:`__call__` are overwritten by the next call: copy what
    must outlive the step. ``q`` and ``q̇`` must be float64 arrays of the chain's length
    (the caller checks them once, where the state is read).
    """

    __slots__ = ("_params", "bias", "gravity", "jacobian", "mass", "nv", "pose")

    def __init__(self, params: FloatArray) -> None:
        if _chain_terms is None:
            raise RuntimeError("ChainTerms needs tandem's C kernels")
        self._params = np.ascontiguousarray(params, dtype=float)
        self.nv = int(params[0])
        n = self.nv
        self.mass = np.zeros((n, n))
        self.bias = np.zeros(n)
        self.gravity = np.zeros(n)
        self.jacobian = np.zeros((6, n))
        self.pose = np.zeros((4, 4))

    @property
    def params(self) -> FloatArray:
        """The chain's parameters as the kernels read them (a copy)."""
        return self._params.copy()

    @classmethod
    def of(cls, model: pin.Model, frame_id: int) -> ChainTerms | None:
        """The kernel for a Pinocchio model and frame, or None (no kernels, or not a
        chain it takes)."""
        if _chain_terms is None:
            return None
        params = chain_parameters(model, frame_id)
        return None if params is None else cls(params)

    def __call__(
        self, q: FloatArray, qd: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray] | None:
        """``(D, C q̇ + G, G, J, pose)``, or None when ``q`` or ``q̇`` is not a float64
        array of the chain's length."""
        done = _chain_terms(  # type: ignore[misc]
            self._params, q, qd, self.mass, self.bias, self.gravity, self.jacobian, self.pose
        )
        if done is None:
            return None
        return self.mass, self.bias, self.gravity, self.jacobian, self.pose

    def fresh(
        self, q: FloatArray, qd: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray] | None:
        """:meth:`__call__`'s terms in fresh arrays (nothing aliases the buffers)."""
        n = self.nv
        out = (np.empty((n, n)), np.empty(n), np.empty(n), np.empty((6, n)), np.empty((4, 4)))
        if _chain_terms(self._params, q, qd, *out) is None:  # type: ignore[misc]
            return None
        return out

    def dynamics(
        self, q: FloatArray, qd: FloatArray, *, jacobian_dot: bool = False
    ) -> tuple[FloatArray, ...] | None:
        """``(D, C, G, C q̇ + G, J, J̇ q̇, pose)`` at ``(q, q̇)`` in fresh arrays (C in the
        Christoffel form, from ``C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i)``, see
        ``_kernels_chain.c``), and ``J̇`` (6×n) last when ``jacobian_dot``; or None when
        ``q`` or ``q̇`` is not a float64 array of the chain's length."""
        n = self.nv
        out = (
            np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n), np.empty((6, n)),
            np.empty(6), np.empty((4, 4)),
        )  # fmt: skip
        jdot = np.empty((6, n)) if jacobian_dot else None
        if _chain_dynamics(self._params, q, qd, *out, jdot) is None:  # type: ignore[misc]
            return None
        return out if jdot is None else (*out, jdot)
