"""Inverse kinematics by damped least squares within the joint limits (position or pose).

One solver serves both: :func:`inverse_kinematics` reaches a point with the end-effector
origin (the arm's translational task rows), :func:`pose_inverse_kinematics` a full pose
(position and orientation, 6-D). Each step is ``Δq = Jᵀ (J Jᵀ + λ I)⁻¹ e`` with
``λ = 1e-6 + 1e-2 |e|²``, clipped to the limits; a point that is not reached raises
:class:`~tandem.errors.InputError` with the residual.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from tandem import _checks
from tandem._checks import FloatArray
from tandem._so3 import rotation_log
from tandem.errors import InputError

__all__ = ["MAX_IK_TOLERANCE", "inverse_kinematics", "pose_inverse_kinematics"]

MAX_IK_TOLERANCE = 1e-3
"""[m] (and [rad]) the loosest residual that may count as reached."""


def _settings(tolerance: float, max_iterations: int) -> float:
    tolerance = _checks.scalar(tolerance, "tolerance [m]")
    if not 0.0 < tolerance <= MAX_IK_TOLERANCE:
        raise InputError(
            f"tolerance must be in (0, {MAX_IK_TOLERANCE}] m (a looser one would call a "
            f"pose that misses the target reached), got {tolerance}"
        )
    _checks.count(max_iterations, "max_iterations", 1, 10_000)
    return tolerance


def _norm(vector: FloatArray) -> float:
    """|v| for a message, without overflow warnings (inf for a residual near 1e300)."""
    with np.errstate(all="ignore"):
        return float(np.linalg.norm(vector))


def _solve(
    arm: object,
    error: Callable[[FloatArray], FloatArray],
    rows: list[int],
    q0: FloatArray,
    tolerance: float,
    max_iterations: int,
) -> tuple[FloatArray, FloatArray]:
    """``(q, e)``: the last configuration and its error; converged when ``|e|∞ < tolerance``."""
    q = q0.copy()
    with np.errstate(all="ignore"):  # a target far out of reach: its residual overflows
        err = error(q)
        eye = np.eye(len(rows))
        for _ in range(max_iterations):
            if float(np.abs(err).max()) < tolerance:
                break
            jac = arm.jacobian(q)[rows]  # type: ignore[attr-defined]
            damping = 1e-6 + 1e-2 * float(err @ err)
            step = jac.T @ np.linalg.solve(jac @ jac.T + damping * eye, err)
            if not np.isfinite(step).all():  # the residual's square overflowed: out of reach
                break
            q = np.clip(q + step, arm.lower, arm.upper)  # type: ignore[attr-defined]
            err = error(q)
    return q, err


def inverse_kinematics(
    arm: object,
    position_world: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    tolerance: float = 1e-10,  # [m]
    max_iterations: int = 200,
) -> FloatArray:
    """A configuration whose end-effector origin is at ``position_world`` [m].

    Position only (the arm's translational task rows), from ``q0`` (default: neutral).

    Args:
        tolerance: the residual [m] that counts as reached, in (0, 1e-3].
        max_iterations: the most steps to take, 1 to 10 000.
    """
    tolerance = _settings(tolerance, max_iterations)
    target = _checks.vector(position_world, 3, "position_world [m]")
    nq = arm.nq  # type: ignore[attr-defined]
    start = arm.neutral() if q0 is None else _checks.vector(q0, nq, "q0 [rad]")  # type: ignore[attr-defined]
    rows = [r for r in arm.task_rows if r < 3] or [0, 1, 2]  # type: ignore[attr-defined]

    def error(q: FloatArray) -> FloatArray:
        return (target - arm.ee_pose(q)[:3, 3])[rows]  # type: ignore[attr-defined]

    q, err = _solve(arm, error, rows, start, tolerance, max_iterations)
    if float(np.abs(err).max()) < tolerance:
        return q
    raise InputError(
        f"inverse kinematics did not reach {target.tolist()} (residual "
        f"{_norm(err):.3g} m after {max_iterations} iterations); "
        "the point may be out of reach: give another q0 or target"
    )


def pose_inverse_kinematics(
    arm: object,
    pose_world: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    tolerance: float = 1e-9,  # [m] and [rad]
    max_iterations: int = 500,
) -> FloatArray:
    """A configuration whose end-effector pose is ``pose_world`` (4×4): position and
    orientation, the error ``[p_d − p; log(R_d Rᵀ)]`` in the world frame."""
    tolerance = _settings(tolerance, max_iterations)
    target = _checks.pose(pose_world, "pose_world")
    nq = arm.nq  # type: ignore[attr-defined]
    start = arm.neutral() if q0 is None else _checks.vector(q0, nq, "q0 [rad]")  # type: ignore[attr-defined]

    def error(q: FloatArray) -> FloatArray:
        pose = arm.ee_pose(q)  # type: ignore[attr-defined]
        out = np.empty(6)
        out[:3] = target[:3, 3] - pose[:3, 3]
        out[3:] = rotation_log(target[:3, :3] @ pose[:3, :3].T)
        return out

    q, err = _solve(arm, error, list(range(6)), start, tolerance, max_iterations)
    if float(np.abs(err).max()) < tolerance:
        return q
    raise InputError(
        f"the pose at {np.round(target[:3, 3], 4).tolist()} m is not reachable: inverse "
        f"kinematics left {_norm(err[:3]):.3g} m and {_norm(err[3:]):.3g} rad of error"
    )
