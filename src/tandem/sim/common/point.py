"""The reduced model of the paper: each arm is a point with an operational-space mass.

Eq 2 without gravity (the controllers compensate it exactly):
``D(x) ẍ + H(x, ẋ) ẋ = f + F``, where ``f`` is the controller's force and ``F`` the force
the sensor spring exerts on the end-effector. D is constant (:class:`ConstantMass`) or
depends on the configuration (:class:`VaryingMass`, :class:`OperationalMass`); then H is
built from the Christoffel symbols of D, so that ``Ḋ − 2H`` is skew-symmetric, the premise
of eq 20.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import MAX_DIMENSION, FloatArray, count, spd, vector
from tandem.control import ArmFeedback
from tandem.errors import ShapeError

if TYPE_CHECKING:
    from tandem.robots import ArmModel


class TaskMass(Protocol):
    """An operational-space inertia ``D(x)`` with its Coriolis matrix ``H(x, ẋ)``."""

    @property
    def dof(self) -> int:
        """Task dimensions."""
        ...

    @property
    def constant(self) -> FloatArray | None:
        """D when it does not depend on x, else ``None``."""
        ...

    def mass(self, position: FloatArray) -> FloatArray:
        """``D(x)`` (dof × dof, SPD)."""
        ...

    def coriolis(self, position: FloatArray, velocity: FloatArray) -> FloatArray:
        """``H(x, ẋ)`` (dof × dof) with ``Ḋ − 2H`` skew-symmetric."""
        ...


@dataclass(frozen=True, init=False)
class ConstantMass:
    """A constant operational-space mass D [kg] (then H = 0)."""

    matrix: FloatArray

    inverse: FloatArray

    def __init__(self, mass: ArrayLike, dof: int) -> None:
        size = count(dof, "dof", 1, MAX_DIMENSION)
        object.__setattr__(self, "matrix", spd(mass, size, "mass"))
        object.__setattr__(self, "inverse", np.linalg.inv(self.matrix))

    @property
    def dof(self) -> int:
        return int(self.matrix.shape[0])

    @property
    def constant(self) -> FloatArray:
        return self.matrix

    def mass(self, position: FloatArray) -> FloatArray:
        return self.matrix

    def coriolis(self, position: FloatArray, velocity: FloatArray) -> FloatArray:
        return np.zeros((self.dof, self.dof))


def christoffel_coriolis(mass_gradient: FloatArray, velocity: FloatArray) -> FloatArray:
    """``H_ij = Σ_k Γ_ijk ẋ_k`` with ``Γ_ijk = ½(∂_k D_ij + ∂_j D_ik − ∂_i D_jk)``.

    ``mass_gradient[i, j, k] = ∂D_ij/∂x_k``. With this H, ``Ḋ − 2H`` is skew-symmetric:
    ``(Ḋ − 2H)_ij = Σ_k (∂_i D_jk − ∂_j D_ik) ẋ_k``.
    """
    d_k = np.einsum("ijk,k->ij", mass_gradient, velocity)  # Σ_k ∂_k D_ij ẋ_k = Ḋ
    d_j = np.einsum("ikj,k->ij", mass_gradient, velocity)  # Σ_k ∂_j D_ik ẋ_k
    d_i = np.einsum("jki,k->ij", mass_gradient, velocity)  # Σ_k ∂_i D_jk ẋ_k
    return 0.5 * (d_k + d_j - d_i)


def _central_gradient(
    function: Callable[[FloatArray], FloatArray], position: FloatArray, step: float
) -> FloatArray:
    """``∂D_ij/∂x_k`` by central differences (shape dof × dof × dof)."""
    m = position.shape[0]
    out = np.empty((m, m, m))
    for k in range(m):
        dx = np.zeros(m)
        dx[k] = step
        out[:, :, k] = (function(position + dx) - function(position - dx)) / (2.0 * step)
    return out


class VaryingMass:
    """A configuration-dependent operational-space mass ``D(x)`` given as a function.

    Args:
        function: ``x ↦ D(x)``, SPD for every x the run visits.
        dof: task dimensions.
        gradient: ``x ↦ ∂D/∂x`` with ``[i, j, k] = ∂D_ij/∂x_k``; central differences of
            ``function`` (step ``step`` [m]) when omitted.
    """

    def __init__(
        self,
        function: Callable[[FloatArray], ArrayLike],
        dof: int,
        *,
        gradient: Callable[[FloatArray], ArrayLike] | None = None,
        step: float = 1e-6,
    ) -> None:
        self._function = function
        self._gradient = gradient
        self._step = float(step)
        self._dof = int(dof)

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def constant(self) -> None:
        return None

    def mass(self, position: FloatArray) -> FloatArray:
        return np.asarray(self._function(position), dtype=float).reshape(self.dof, self.dof)

    def gradient(self, position: FloatArray) -> FloatArray:
        """``∂D_ij/∂x_k`` (dof × dof × dof)."""
        if self._gradient is not None:
            return np.asarray(self._gradient(position), dtype=float).reshape((self.dof,) * 3)
        return _central_gradient(self.mass, position, self._step)

    def coriolis(self, position: FloatArray, velocity: FloatArray) -> FloatArray:
        return christoffel_coriolis(self.gradient(position), velocity)


class OperationalMass(VaryingMass):
    """The operational-space mass of a real arm, ``D(x) = J⁻ᵀ D(q) J⁻¹`` (eq 2), as a
    function of the end-effector position: the reduced model the paper analyses.

    The configuration ``q(x)`` comes from Newton iterations on the position, warm-started
    from the last solution (so the arm stays on one branch); the task Jacobian must be
    square (as many joints as task dimensions) and non-singular along the run.

    Args:
        arm: an ArmModel (``tandem.robots``).
        rows: the task rows of the world-aligned Jacobian (e.g. ``(0, 2)`` for x–z).
        q_start: a configuration near the run's start [rad].
    """

    def __init__(
        self, arm: ArmModel, rows: tuple[int, ...], q_start: ArrayLike, *, step: float = 1e-6
    ) -> None:
        self.arm = arm
        self.rows = tuple(int(r) for r in rows)
        self._q = vector(q_start, int(arm.nq), "q_start")
        if len(self.rows) != int(arm.nv):
            raise ShapeError(
                f"OperationalMass needs a square task Jacobian: {len(self.rows)} task rows, "
                f"{arm.nv} joints"
            )
        super().__init__(self._mass_at, len(self.rows), step=step)

    def configuration(self, position: FloatArray) -> FloatArray:
        """``q(x)`` [rad] by Newton's method from the last solution."""
        q = self._q.copy()
        rows = list(self.rows)
        for _ in range(50):
            dyn = self.arm.dynamics(q, np.zeros(self.arm.nv))
            err = position - dyn.ee_pose[:3, 3][rows]
            if float(np.abs(err).max()) < 1e-13:
                break
            q = q + np.linalg.solve(dyn.jacobian[rows], err)
        self._q = q
        return q

    def _mass_at(self, position: FloatArray) -> FloatArray:
        q = self.configuration(np.asarray(position, dtype=float))
        dyn = self.arm.dynamics(q, np.zeros(self.arm.nv))
        jac_inv = np.linalg.inv(dyn.jacobian[list(self.rows)])
        lam = jac_inv.T @ dyn.mass @ jac_inv
        return 0.5 * (lam + lam.T)


class PointArm:
    """One arm of the reduced model: state ``[x, ẋ]`` in the task dimensions."""

    def __init__(self, mass: TaskMass) -> None:
        self.task_mass = mass
        self.dof = mass.dof
        self._jacobian = np.eye(self.dof)  # J = I and G = 0 at every step: build them once
        self._gravity = np.zeros(self.dof)
        self._jacobian.flags.writeable = False
        self._gravity.flags.writeable = False

    @property
    def state_size(self) -> int:
        return 2 * self.dof

    def initial_state(self, position: ArrayLike, velocity: ArrayLike | None = None) -> FloatArray:
        """``[x(0), ẋ(0)]`` for a position [m] and velocity [m/s] (0 by default)."""
        x0 = vector(position, self.dof, "position")
        v0 = np.zeros(self.dof) if velocity is None else vector(velocity, self.dof, "velocity")
        return np.concatenate([x0, v0])

    def feedback(self, state: FloatArray) -> ArmFeedback:
        x, v = state[: self.dof], state[self.dof :]
        return ArmFeedback(
            position=x,
            velocity=v,
            jacobian=self._jacobian,
            gravity=self._gravity,
            mass=self.task_mass.mass(x),
            joint_velocity=v,
        )

    def derivative(
        self, state: FloatArray, feedback: ArmFeedback, command: FloatArray, ee_force: FloatArray
    ) -> FloatArray:
        """``[ẋ, D⁻¹(f + F − H ẋ)]`` for the command ``f`` and the external force ``F`` [N]."""
        x, v = feedback.position, feedback.velocity
        if isinstance(self.task_mass, ConstantMass):
            return np.concatenate([v, self.task_mass.inverse @ (command + ee_force)])
        rhs = command + ee_force - self.task_mass.coriolis(x, v) @ v
        return np.concatenate([v, np.linalg.solve(feedback.mass, rhs)])

    def configuration(self, state: FloatArray) -> FloatArray:
        """The arm's generalised coordinates: here the position itself."""
        return state[: self.dof]
