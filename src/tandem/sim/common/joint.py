"""A real arm in joint space (eq 1), for the paper engine.

The arm's dynamics come from its :class:`~tandem.robots.ArmModel` (Pinocchio): the
controller reads ``D(q)``, ``G(q)`` and the task rows of the world-aligned Jacobian, and the
state advances by the model's forward dynamics with the sensor's force as the
end-effector wrench, ``D q̈ + C q̇ + G = τ + Jᵀ F``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, flag, vector
from tandem.control import ArmFeedback
from tandem.errors import InputError, ModelError

if TYPE_CHECKING:
    from tandem.robots import ArmModel


def position_rows(arm: ArmModel) -> tuple[int, ...]:
    """The translational task rows of an arm: its task rows below 3 (x, y, z)."""
    rows = tuple(int(r) for r in getattr(arm, "task_rows", (0, 1, 2)) if int(r) < 3)
    return rows or (0, 1, 2)


def facing_base(position_world: ArrayLike, *, facing: bool) -> FloatArray:
    """A 4×4 base pose at ``position_world`` [m]; turned π about world z when ``facing``
    (so an arm at the other end of the x axis faces the first one)."""
    pose = np.eye(4)
    pose[:3, 3] = vector(position_world, 3, "base position [m]")
    if flag(facing, "facing"):
        pose[:3, :3] = np.diag([-1.0, -1.0, 1.0])
    return pose


class JointArm:
    """One arm of the paper engine in joint space: state ``[q, q̇]``.

    Args:
        arm: the ArmModel (with its base placed in the world).
        rows: the task rows of the 6×nv Jacobian (translational: a subset of 0, 1, 2);
            by default :func:`position_rows`.
    """

    def __init__(self, arm: ArmModel, rows: tuple[int, ...] | None = None) -> None:
        if int(arm.nq) != int(arm.nv):
            raise ModelError(
                f"the paper engine integrates q̇ directly and needs nq == nv; {arm!r} has "
                f"nq = {arm.nq}, nv = {arm.nv} (continuous or spherical joints)"
            )
        self.arm = arm
        self.rows = position_rows(arm) if rows is None else tuple(int(r) for r in rows)
        if any(r not in (0, 1, 2) for r in self.rows):
            raise InputError(f"task rows must be translational (0, 1, 2), got {self.rows}")
        self._rows = list(self.rows)
        self.nv = int(arm.nv)
        self.dof = len(self.rows)

    @property
    def state_size(self) -> int:
        return 2 * self.nv

    def feedback(self, state: FloatArray) -> ArmFeedback:
        q, qd = state[: self.nv], state[self.nv :]
        return ArmFeedback.from_dynamics(self.arm.dynamics(q, qd), qd, self._rows)

    def wrench(self, ee_force: FloatArray) -> FloatArray:
        """The 6-vector wrench [N, N·m] with the task force in its task rows."""
        out = np.zeros(6)
        out[self._rows] = ee_force
        return out

    def derivative(
        self, state: FloatArray, feedback: ArmFeedback, command: FloatArray, ee_force: FloatArray
    ) -> FloatArray:
        """``[q̇, q̈]`` with ``q̈`` from the model's forward dynamics (eq 1)."""
        q, qd = state[: self.nv], state[self.nv :]
        qdd = self.arm.forward_dynamics(q, qd, command, ee_wrench=self.wrench(ee_force))
        return np.concatenate([qd, qdd])

    def configuration(self, state: FloatArray) -> FloatArray:
        """The joint angles q [rad]."""
        return state[: self.nv]

    def ee_position(self, q: ArrayLike) -> FloatArray:
        """The end-effector position in the task rows [m]."""
        return np.asarray(self.arm.ee_pose(q))[:3, 3][self._rows]

    def solve_position(self, position_task: ArrayLike, seeds: list[FloatArray]) -> FloatArray:
        """A configuration with the end-effector at ``position_task`` [m] (task rows).

        Position-only inverse kinematics (the model's damped least squares) from each seed
        in turn. Raises :class:`InputError` when none reaches the point.
        """
        target_task = vector(position_task, self.dof, "position")
        last: Exception | None = None
        for seed in seeds:
            target = np.asarray(self.arm.ee_pose(seed))[:3, 3].copy()
            target[self._rows] = target_task
            try:
                q = np.asarray(self.arm.inverse_kinematics(target, q0=seed), dtype=float)
            except InputError as exc:
                last = exc
                continue
            if np.abs(self.ee_position(q) - target_task).max() < 1e-8:
                return q
        raise InputError(
            f"no configuration of {self.arm!r} puts its end-effector at "
            f"{target_task.tolist()} m: {last}"
        )

    def default_seeds(self) -> list[FloatArray]:
        """Seeds for :meth:`solve_position`: a bent configuration, neutral, then random ones."""
        arm = self.arm
        lower = np.maximum(np.asarray(arm.lower, dtype=float), -np.pi)
        upper = np.minimum(np.asarray(arm.upper, dtype=float), np.pi)
        neutral = np.asarray(arm.neutral(), dtype=float)
        signs = np.where(np.arange(self.nv) % 2 == 0, 1.0, -1.0)
        bent = np.clip(neutral + 0.5 * signs, lower, upper)
        rng = np.random.default_rng(0)
        randoms = [lower + (upper - lower) * rng.random(self.nv) for _ in range(8)]
        return [bent, np.clip(neutral, lower, upper), *randoms]

    def initial_state(
        self,
        q: ArrayLike | None = None,
        *,
        position: ArrayLike | None = None,
        velocity: ArrayLike | None = None,
        seeds: list[FloatArray] | None = None,
    ) -> FloatArray:
        """``[q(0), q̇(0)]`` from joint angles, or from an end-effector position [m].

        ``velocity`` is the end-effector velocity [m/s] (task rows); q̇ is its
        minimum-norm joint velocity.
        """
        if q is not None:
            q0 = vector(q, self.nv, "q")
            if (
                position is not None
                and np.abs(self.ee_position(q0) - vector(position, self.dof, "position")).max()
                > 1e-6
            ):
                raise InputError("the initial joint angles and end-effector position disagree")
        elif position is not None:
            q0 = self.solve_position(position, seeds or self.default_seeds())
        else:
            q0 = np.asarray(self.arm.neutral(), dtype=float)
        qd0 = np.zeros(self.nv)
        if velocity is not None:
            jac = np.asarray(self.arm.jacobian(q0))[self._rows]
            qd0 = np.linalg.pinv(jac) @ vector(velocity, self.dof, "velocity")
        return np.concatenate([q0, qd0])
