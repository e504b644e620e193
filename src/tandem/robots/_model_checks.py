"""The checks an :class:`~tandem.robots.ArmModel` makes when it is built (private).

Task rows (:func:`tandem._checks.task_rows`, re-exported), the singularity damping law's
arguments, per-joint parameters (armature, damping) and the model's inertias are checked
once, here, and trusted afterwards.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from tandem import _checks
from tandem._checks import FloatArray, task_rows
from tandem.errors import InputError, ModelError, ShapeError

__all__ = [
    "MAX_LINK_INERTIA",
    "check_damping_law",
    "check_inertias",
    "joint_parameter",
    "task_rows",
]

MAX_LINK_INERTIA = 1e30
"""The largest mass [kg] and moment of inertia [kg m²] of a model's link: the dynamics
multiply them by squared velocities and lever arms, and beyond it the energies and the
torques of a carry leave the float range (the bound of a scenario's numbers too)."""


def check_damping_law(singular_threshold: float, max_damping: float) -> tuple[float, float]:
    """The singularity damping law's arguments as floats: a threshold in [0, 1) and a
    damping ≥ 0."""
    threshold = _checks.positive(singular_threshold, "singular_threshold", allow_zero=True)
    if threshold >= 1.0:
        raise InputError(f"singular_threshold must be in [0, 1), got {threshold}")
    return threshold, _checks.positive(max_damping, "max_damping", allow_zero=True)


def joint_parameter(value: ArrayLike | None, nv: int, name: str) -> FloatArray:
    """A per-joint parameter ≥ 0: None (zeros), a scalar for every joint, or an nv-vector."""
    if value is None:
        return np.zeros(nv)
    arr = _checks.as_array(value, name)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    elif arr.shape != (nv,):
        raise ShapeError(f"{name} must be a scalar or have shape ({nv},), got {arr.shape}")
    _checks.check_finite(arr, name)
    if (arr < 0.0).any():
        index = int(np.flatnonzero(arr < 0.0)[0])
        raise InputError(f"{name} must be ≥ 0 for every joint, got {arr[index]} at joint {index}")
    return arr.copy()


def check_inertias(model: pin.Model, data: pin.Data, name: str) -> None:
    """Refuse a model whose links have negative masses or an indefinite mass matrix.

    ``data`` is the model's own work area: a second one would double the peak memory of
    building a model (Pinocchio's ``Data`` holds nv×nv×nv tensors)."""
    for joint, inertia in zip(model.names[1:], list(model.inertias)[1:], strict=True):
        if not inertia.mass >= 0.0:
            raise ModelError(
                f"the body moved by joint {joint!r} of {name!r} has mass {inertia.mass}; "
                "masses must be ≥ 0"
            )
        moments = float(np.abs(inertia.inertia).max())
        if not max(inertia.mass, moments) <= MAX_LINK_INERTIA:
            raise ModelError(
                f"the body moved by joint {joint!r} of {name!r} has mass {inertia.mass:g} kg "
                f"and moments of inertia up to {moments:g} kg m²; each must be at most "
                f"{MAX_LINK_INERTIA:g}, or its dynamics leave the float range"
            )
    mass = pin.crba(model, data, pin.neutral(model))
    if not np.isfinite(mass).all() or np.linalg.eigvalsh(mass).min() <= 0.0:
        raise ModelError(
            f"the joint-space inertia of {name!r} is not positive definite at the neutral "
            "configuration; check the URDF's <inertial> elements"
        )
