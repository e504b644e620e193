"""ArmModel: one robot arm over Pinocchio, giving the quantities of the paper's eq 1.

    D(q) q̈ + C(q, q̇) q̇ + G(q) = τ + Jᵀ F                                  (eq 1)

``F`` is the wrench that the environment (the held object) exerts on the end-effector,
world-aligned at the end-effector frame's origin, and ``J`` is the 6×n Jacobian in the
same frame (Pinocchio's ``LOCAL_WORLD_ALIGNED``). The paper writes ``H`` for ``C``;
here ``C`` is the Christoffel form, so that ``Ḋ − 2C`` is skew-symmetric.

A model is not thread-safe: it owns one Pinocchio ``Data`` work area. Use one model per
thread (models pickle, so a dask worker gets its own copy).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from tandem import _checks
from tandem._native import kernel
from tandem._stderr import captured_stderr
from tandem.errors import InputError, ModelError, UnknownFrameError
from tandem.robots import _urdf
from tandem.robots._model_checks import (
    check_damping_law,
    check_inertias,
    joint_parameter,
    task_rows,
)
from tandem.robots._urdf import PreparedUrdf
from tandem.robots.chain import ChainTerms
from tandem.robots.opspace import MAX_DAMPING, SINGULAR_THRESHOLD, OpSpace, operational_space
from tandem.robots.terms import ArmDynamics, ControlTerms

FloatArray = NDArray[np.float64]
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_F64 = np.dtype(np.float64)
_ALL_ROWS = (0, 1, 2, 3, 4, 5)
"""The loosest residual [m] that inverse_kinematics may call reached."""
_bias_terms = kernel("bias_terms")


class ArmModel:
    """A robot arm: a kinematic chain from a URDF, with one end-effector frame.

    Build one with :func:`tandem.robots.load` or :func:`tandem.robots.from_urdf`.
    """

    def __init__(
        self,
        prepared: PreparedUrdf,
        ee_frame: str,
        name: str,
        urdf_path: Path | None,
        base_world: FloatArray,
        locked_joints: Mapping[str, float],
        task_rows: Sequence[int] = (0, 1, 2, 3, 4, 5),
        armature: ArrayLike | None = None,
        damping: ArrayLike | None = None,
    ) -> None:
        self._prepared = prepared
        self.name = name
        self.urdf_path = urdf_path
        self.base_world = base_world.copy()
        self.locked_joints = dict(locked_joints)
        try:
            with captured_stderr() as parser:  # urdfdom's own "Error:" lines
                model = pin.buildModelFromXML(prepared.xml)
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"Pinocchio cannot read the URDF of {name!r}: {exc}") from exc
        errors = [line[6:].strip() for line in parser.lines if line.startswith("Error:")]
        if errors:  # urdfdom skipped an element it could not parse: refuse the model
            raise ModelError(f"the URDF of {name!r} is malformed: {'; '.join(errors[:2])}")
        if model.nv == 0:
            raise ModelError(
                f"the model {name!r} has no moving joint (all are fixed or locked); an arm "
                "needs at least one"
            )
        if not isinstance(ee_frame, str) or not model.existFrame(ee_frame):
            frames = sorted({f.name for f in model.frames} - {"universe"})
            raise UnknownFrameError(
                f"the model {name!r} has no frame {_checks.shown(ee_frame)}; "
                f"its frames are {frames}"
            )
        self.armature = joint_parameter(armature, model.nv, "armature [kg m² or kg]")
        """Rotor inertia added to each joint's diagonal of D(q) (nv) [kg m² or kg]."""
        urdf_damping = np.array(model.damping, dtype=float)  # <dynamics damping=...>
        self.damping = (
            urdf_damping
            if damping is None
            else joint_parameter(damping, model.nv, "damping [N m s/rad or N s/m]")
        )
        """Viscous joint damping of the plant (nv) [N m s/rad or N s/m]: τ_damping = −d q̇.
        Not in the terms of eq 1; a plant or a controller applies it."""
        for parameter in (self.armature, self.damping):
            parameter.setflags(write=False)  # Pinocchio holds a copy: changes would not reach it
        model.armature = self.armature  # crba, aba, rnea and Minv include it
        model.damping = self.damping  # no Pinocchio algorithm reads it
        self._model = model
        self._data = model.createData()
        self._frame_id = model.getFrameId(ee_frame)
        self._chain = ChainTerms.of(model, self._frame_id)  # None: Pinocchio's calls
        self.ee_frame = ee_frame
        self.ee_parent_joint = model.names[model.frames[self._frame_id].parentJoint]
        self.task_rows = tuple(int(r) for r in task_rows)
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.joint_names = tuple(model.names[1:])
        self.lower = np.array(model.lowerPositionLimit, dtype=float)  # [rad] or [m]
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)  # [rad/s] or [m/s]
        self.effort_limit = np.array(model.effortLimit, dtype=float)  # [N m] or [N]
        for limit in (self.velocity_limit, self.effort_limit):
            limit[limit >= _urdf.UNLIMITED] = np.inf
        for joint in prepared.unbounded_joints:  # continuous joints: no position limits
            index = model.idx_qs[model.getJointId(joint)]
            self.lower[index], self.upper[index] = -np.inf, np.inf
        check_inertias(model, self._data, name)
        # the fast path of _state needs q and q̇ of one length (else it never applies)
        self._fast_shape = (self.nv,) if self.nq == self.nv else None
        self._ones_v = np.ones(self.nv)
        self._zeros_v = np.zeros(self.nv)

    # --- construction helpers -----------------------------------------------------

    def __reduce__(self) -> tuple[Any, ...]:
        return (
            ArmModel,
            (
                self._prepared,
                self.ee_frame,
                self.name,
                self.urdf_path,
                self.base_world,
                self.locked_joints,
                self.task_rows,
                self.armature,
                self.damping,
            ),
        )

    def __repr__(self) -> str:
        return f"ArmModel({self.name!r}, nv={self.nv}, ee_frame={self.ee_frame!r})"

    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying Pinocchio model (read it; don't modify it)."""
        return self._model

    @property
    def urdf_xml(self) -> str:
        """The prepared URDF text that both Pinocchio and MuJoCo read."""
        return self._prepared.xml

    @property
    def prepared_urdf(self) -> PreparedUrdf:
        return self._prepared

    @property
    def position_limits(self) -> tuple[FloatArray, FloatArray]:
        """(lower, upper) joint position limits from the URDF [rad or m]."""
        return self.lower, self.upper

    @property
    def redundant(self) -> bool:
        """True when the arm has more joints than task directions."""
        return self.nv > len(self.task_rows)

    def neutral(self) -> FloatArray:
        """The neutral configuration (zeros for revolute and prismatic joints)."""
        return np.array(pin.neutral(self._model))

    def random_configuration(self, rng: np.random.Generator | None = None) -> FloatArray:
        """A configuration drawn uniformly within the position limits."""
        rng = np.random.default_rng() if rng is None else rng
        lo = np.maximum(self.lower, -np.pi)
        hi = np.minimum(self.upper, np.pi)
        return lo + (hi - lo) * rng.random(self.nq)

    # --- input checks -------------------------------------------------------------

    def _state(self, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``q`` and ``q̇`` as float arrays, checked for shape and finiteness.

        Checked once, then trusted: a state that is already float64 arrays of the right
        shape, all finite (what a simulation or a previous call hands on), costs two type
        tests, two shape and two dtype comparisons and two float sums. Anything else
        goes through the full checks, so that the error names the argument.
        """
        if (
            type(q) is np.ndarray
            and type(qd) is np.ndarray
            and q.shape == self._fast_shape
            and qd.shape == self._fast_shape
            and q.dtype is _F64
            and qd.dtype is _F64
            # A sum of Python floats keeps any NaN or ±inf and never warns (NumPy's sums
            # warn on inf − inf and overflow); one that overflows (entries near 1e308)
            # only sends the state to the full check.
            and math.isfinite(sum(q.tolist()) + sum(qd.tolist()))
        ):
            return q, qd
        return (
            _checks.vector(q, self.nq, "q [rad]"),
            _checks.vector(qd, self.nv, "qd [rad/s]"),
        )

    def _vector_v(self, value: ArrayLike, name: str) -> FloatArray:
        return _checks.vector(value, self.nv, name)

    # --- eq 1 -----------------------------------------------------------------------

    def _motion_terms(
        self, q: FloatArray, qd: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """C, J, J̇ (6×nv, world-aligned) and G at a checked state; also updates the
        joint placements in the work area. Pinocchio's bindings return fresh arrays, so
        nothing returned aliases it."""
        model, data, fid = self._model, self._data, self._frame_id
        coriolis = pin.computeCoriolisMatrix(model, data, q, qd)  # also J, J̇ and oMi
        jacobian = pin.getFrameJacobian(model, data, fid, _LWA)
        jdot = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
        if self.nv == 1:  # Pinocchio returns a 6×1 matrix as a vector
            jacobian, jdot = jacobian.reshape(6, 1), jdot.reshape(6, 1)
        return coriolis, jacobian, jdot, pin.computeGeneralizedGravity(model, data, q)

    def dynamics(self, q: ArrayLike, qd: ArrayLike) -> ArmDynamics:
        """D, C, G, C q̇ + G, J, J̇ q̇ and the end-effector pose at ``(q, q̇)`` (eq 1)."""
        q, qd = self._state(q, qd)
        terms = None if self._chain is None else self._chain.dynamics(q, qd)
        if terms is not None:  # one C pass over the chain (tests hold it to Pinocchio)
            if not _finite(terms[3], terms[5]):
                raise _overflow("dynamics")
            return ArmDynamics(*terms)
        coriolis, jacobian, jdot, gravity = self._motion_terms(q, qd)
        model, data = self._model, self._data
        pose = pin.updateFramePlacement(model, data, self._frame_id).homogeneous
        mass = pin.crba(model, data, q)  # symmetric copy
        if _bias_terms is not None:
            bias, jdot_qd = np.empty(self.nv), np.empty(6)
            done = _bias_terms(coriolis, qd, gravity, jdot, bias, jdot_qd)
            if done:
                return ArmDynamics(mass, coriolis, gravity, bias, jacobian, jdot_qd, pose)
            if done is False:
                raise _overflow("dynamics")
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
            bias, jdot_qd = coriolis.dot(qd) + gravity, jdot.dot(qd)
        if not _finite(bias, jdot_qd):
            raise _overflow("dynamics")
        return ArmDynamics(mass, coriolis, gravity, bias, jacobian, jdot_qd, pose)

    def control_terms(self, q: ArrayLike, qd: ArrayLike) -> ControlTerms:
        """D, C q̇ + G, G, J and the end-effector pose at ``(q, q̇)``: what a 1 kHz
        task-space controller needs, without C itself or J̇ (cheaper than :meth:`dynamics`).
        """
        q, qd = self._state(q, qd)
        terms = None if self._chain is None else self._chain.fresh(q, qd)
        if terms is not None:  # one C pass over the chain (tests hold it to Pinocchio)
            if not math.isfinite(float(terms[1].sum())):
                raise _overflow("control_terms")
            return ControlTerms(*terms)
        model, data, fid = self._model, self._data, self._frame_id
        pin.computeJointJacobians(model, data, q)  # also the joint placements
        jacobian = pin.getFrameJacobian(model, data, fid, _LWA)
        if self.nv == 1:
            jacobian = jacobian.reshape(6, 1)
        pose = pin.updateFramePlacement(model, data, fid).homogeneous
        bias = pin.rnea(model, data, q, qd, self._zeros_v)  # C q̇ + G (q̈ = 0)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        mass = pin.crba(model, data, q)
        if not math.isfinite(float(bias.sum())):
            raise _overflow("control_terms")
        return ControlTerms(mass, bias, gravity, jacobian, pose)

    def chain_terms(self) -> ChainTerms | None:
        """A one-pass C kernel for :meth:`control_terms`' five terms, in buffers it reuses
        (the 1 kHz controllers' path; see :mod:`tandem.robots.chain`), or None when the
        kernels are absent or the model is not a serial chain of 1-DOF joints."""
        return ChainTerms.of(self._model, self._frame_id)

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """D(q) alone (armature included)."""
        q = _checks.vector(q, self.nq, "q [rad]")
        return pin.crba(self._model, self._data, q)

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q) alone [N m]."""
        q = _checks.vector(q, self.nq, "q [rad]")
        return pin.computeGeneralizedGravity(self._model, self._data, q).copy()

    def potential_energy(self, q: ArrayLike) -> float:
        """The arm's gravitational potential energy [J] (world z up, g = 9.81 m/s²)."""
        q = _checks.vector(q, self.nq, "q [rad]")
        return float(pin.computePotentialEnergy(self._model, self._data, q))

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """½ q̇ᵀ D(q) q̇ [J] (the armature's rotor energy included)."""
        q, qd = self._state(q, qd)
        # From D itself: Pinocchio 4.1's computeKineticEnergy adds the armature of some
        # joint types only (axis-aligned revolute joints, not unaligned ones).
        mass = pin.crba(self._model, self._data, q)
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
            energy = 0.5 * float(qd.dot(mass.dot(qd)))
        if not math.isfinite(energy):
            raise _overflow("kinetic_energy")
        return energy

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """J(q), 6×nv, world-aligned at the end-effector origin."""
        q = _checks.vector(q, self.nq, "q [rad]")
        jac = pin.computeFrameJacobian(self._model, self._data, q, self._frame_id, _LWA)
        return jac.reshape(6, self.nv)

    def ee_pose(self, q: ArrayLike) -> FloatArray:
        """The end-effector pose in the world (4×4)."""
        q = _checks.vector(q, self.nq, "q [rad]")
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, self._frame_id).homogeneous

    def ee_twist(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """J q̇: the end-effector's [linear; angular] velocity in the world."""
        q, qd = self._state(q, qd)
        return self.jacobian(q).dot(qd)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> FloatArray:
        """B = D q̈ + C q̇ + G, the free-space inverse dynamics (B of eq 32) [N m]."""
        q, qd = self._state(q, qd)
        qdd = self._vector_v(qdd, "qdd [rad/s²]")
        tau = pin.rnea(self._model, self._data, q, qd, qdd).copy()
        if not math.isfinite(tau.dot(self._ones_v)):
            raise _overflow("inverse_dynamics")
        return tau

    def forward_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        ee_wrench: ArrayLike | None = None,
    ) -> FloatArray:
        """q̈ from eq 1: D q̈ + C q̇ + G = τ + Jᵀ F.

        Args:
            q, qd: the state.
            tau: joint torques [N m].
            ee_wrench: F, the wrench [N, N m] that the environment (the held object)
                exerts on the end-effector, world-aligned at its origin. None means 0.
        """
        q, qd = self._state(q, qd)
        tau = self._vector_v(tau, "tau [N m]")
        if ee_wrench is not None:
            wrench = _checks.vector(ee_wrench, 6, "ee_wrench [N, N m]")
            tau = tau + self.jacobian(q).T.dot(wrench)
        qdd = pin.aba(self._model, self._data, q, qd, tau)
        if not math.isfinite(qdd.dot(self._ones_v)):
            raise _overflow("forward_dynamics")
        return qdd

    def opspace(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        *,
        rows: Sequence[int] | None = None,
        singular_threshold: float = SINGULAR_THRESHOLD,
        max_damping: float = MAX_DAMPING,
    ) -> OpSpace:
        """The operational-space model of eq 2 at ``(q, q̇)`` (see :mod:`tandem.robots.opspace`).

        Args:
            q, qd: the state.
            rows: the Jacobian rows that form the task (default: ``task_rows``).
            singular_threshold: σ_min(J)/σ_max(J) in [0, 1) below which Λ is damped.
            max_damping: λ² ≥ 0 at σ_min = 0, relative to the mean eigenvalue of J D⁻¹ Jᵀ.
        """
        q, qd = self._state(q, qd)
        if singular_threshold is not SINGULAR_THRESHOLD or max_damping is not MAX_DAMPING:
            singular_threshold, max_damping = check_damping_law(singular_threshold, max_damping)
        task = self.task_rows if rows is None else task_rows(rows, "rows")
        terms = None if self._chain is None else self._chain.dynamics(q, qd, jacobian_dot=True)
        if terms is None:
            coriolis, jac, jdot, gravity = self._motion_terms(q, qd)
        else:  # one C pass over the chain (tests hold it to Pinocchio)
            coriolis, gravity, jac, jdot = terms[1], terms[2], terms[4], terms[7]
        mass_inv = pin.computeMinverse(self._model, self._data, q)
        if task != _ALL_ROWS:
            jac, jdot = jac[task, :], jdot[task, :]
        return operational_space(
            jac, jdot, mass_inv, coriolis, qd, gravity, singular_threshold, max_damping
        )

    def inverse_kinematics(
        self,
        position_world: ArrayLike,
        q0: ArrayLike | None = None,
        *,
        tolerance: float = 1e-10,  # [m]
        max_iterations: int = 200,
    ) -> FloatArray:
        """A configuration whose end-effector origin is at ``position_world`` [m].

        Position only, by damped least squares from ``q0`` (default: neutral), kept within
        the joint limits (:func:`tandem.robots.kinematics.inverse_kinematics`). Raises
        :class:`~tandem.errors.InputError` when the point is not reached (out of reach,
        or a local minimum).

        Args:
            tolerance: the residual [m] that counts as reached, in (0, 1e-3].
            max_iterations: the most steps to take, 1 to 10 000.
        """
        from tandem.robots.kinematics import inverse_kinematics

        return inverse_kinematics(
            self, position_world, q0, tolerance=tolerance, max_iterations=max_iterations
        )


opspace = ArmModel.opspace
"""``opspace(arm, q, qd, ...)``: the operational-space model of eq 2, :meth:`ArmModel.opspace`."""


def _finite(*terms: FloatArray) -> bool:
    """Whether the terms are finite: Python's sums keep inf − inf as NaN without NumPy's
    "invalid value" warning (and cost less than np.isfinite for a few entries)."""
    return math.isfinite(sum(sum(term.tolist()) for term in terms))


def _overflow(what: str) -> InputError:
    return InputError(
        f"{what}: the inputs are finite but so large that the result overflows; "
        "check their units and magnitudes"
    )
