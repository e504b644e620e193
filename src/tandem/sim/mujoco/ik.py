"""6-D inverse kinematics for placing arms at a grasp (damped least squares, joint limits)."""

from __future__ import annotations

import numpy as np

from tandem._checks import FloatArray
from tandem.control.path import rotation_log
from tandem.errors import InputError

__all__ = ["pose_ik"]


def pose_ik(
    arm: object,
    target_world: FloatArray,
    q0: FloatArray,
    *,
    tolerance: float = 1e-9,  # [m] and [rad]
    max_iterations: int = 500,
) -> FloatArray:
    """A configuration whose end-effector pose is ``target_world`` (4×4).

    Damped least squares on the 6-D pose error from ``q0``, clipped to the joint limits.
    Raises :class:`~tandem.errors.InputError` naming the residual when it does not
    converge (the pose is out of reach, or a limit is in the way).
    """
    q = np.array(q0, dtype=float)
    lower, upper = arm.lower, arm.upper  # type: ignore[attr-defined]
    error = np.full(6, np.inf)
    for _ in range(max_iterations):
        pose = arm.ee_pose(q)  # type: ignore[attr-defined]
        error = np.r_[
            target_world[:3, 3] - pose[:3, 3], rotation_log(target_world[:3, :3] @ pose[:3, :3].T)
        ]
        if float(np.abs(error).max()) < tolerance:
            return q
        jac = arm.jacobian(q)  # type: ignore[attr-defined]
        damping = 1e-6 + 1e-2 * float(error @ error)
        step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), error)
        q = np.clip(q + step, lower, upper)
    raise InputError(
        f"the grasp pose at {np.round(target_world[:3, 3], 4).tolist()} m is not reachable: "
        f"inverse kinematics left {float(np.linalg.norm(error[:3])):.3g} m and "
        f"{float(np.linalg.norm(error[3:])):.3g} rad of error"
    )
