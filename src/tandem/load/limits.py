"""The limits a distribution must respect: joint torques, internal wrench, friction.

Each parser turns a user-facing argument of :func:`tandem.load.distribute` into arrays,
with an error that names the argument (``torque_limits[1]``, ``friction[0].normal``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeGuard

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, count, positive, vector
from tandem.errors import InputError, NonFiniteError, ShapeError
from tandem.load._inputs import HasEffortLimit, TorqueLimit, TorqueLimitsArg, per_arm

if TYPE_CHECKING:
    from typing_extensions import TypeIs  # typing.TypeIs from Python 3.13

__all__ = ["MAX_FACETS", "MAX_NORMAL", "NO_BOUND", "FrictionCone"]

NO_BOUND = 1e30  # DAQP's "no bound"; larger magnitudes are clipped to it
MAX_FACETS = 256
"""The most sides of a friction pyramid. Each is a row of the distribution's QP; at 256
the inscribed pyramid keeps ``cos(π/256) ≈ 0.99992`` of the cone, and 2⁴⁰ facets asked
for terabytes before anything looked at the count."""
MAX_NORMAL = 1e150
"""The largest entry of a friction normal (the load QP's ``TERM_LIMIT``): a direction
given with entries near 1e300 is a unit mistake, and its length overflows float64."""
_F64 = np.dtype(np.float64)
_SEQUENCES = (list, tuple)


@dataclass(frozen=True)
class FrictionCone:
    """A linearised Coulomb cone on the force of one contact grasp.

    Attributes:
        normal: the contact normal, world frame, pointing from the object into the
            end-effector: the direction in which the object pushes on the end-effector.
            Normalised on use; any length, its entries at most :data:`MAX_NORMAL`.
        coefficient: the friction coefficient μ > 0.
        facets: sides of the inscribed pyramid (3 to :data:`MAX_FACETS`); its faces use
            ``μ cos(π/facets)``, so the linearisation never allows more than the true cone.
        min_normal: the least normal force [N] (a minimum grip); 0 by default.

    Only the force is constrained; the torque of the grasp stays free (a contact that can
    transmit torque, such as a gripper pad pressed on a face).
    """

    normal: tuple[float, float, float] | FloatArray
    coefficient: float
    facets: int = 4
    min_normal: float = 0.0

    def rows(self, name: str = "friction") -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(D, lower, upper)`` with the cone ``lower ≤ D f ≤ upper``; ``D`` is ``(facets+1, 3)``.

        The first ``facets`` rows are the pyramid's faces (``≤ 0``), the last is the normal
        force (``≥ min_normal``).
        """
        n = vector(self.normal, 3, f"{name}.normal")
        peak = float(np.abs(n).max())
        if peak == 0.0:
            raise InputError(f"{name}.normal must be a non-zero vector")
        if peak > MAX_NORMAL:
            raise InputError(
                f"{name}.normal has an entry of magnitude {peak:.3g}, beyond {MAX_NORMAL:.0e} "
                "(MAX_NORMAL); give the contact's direction, a unit vector for instance"
            )
        n = n / peak  # entries ≤ 1: n @ n neither overflows nor underflows to 0
        n = n / math.sqrt(float(n @ n))
        mu = positive(self.coefficient, f"{name}.coefficient")
        facets = count(self.facets, f"{name}.facets", 3, MAX_FACETS)
        grip = positive(self.min_normal, f"{name}.min_normal", allow_zero=True)
        t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        angles = 2.0 * np.pi * np.arange(facets) / facets
        tangents = np.cos(angles)[:, None] * t1 + np.sin(angles)[:, None] * t2
        faces = tangents - mu * math.cos(math.pi / facets) * n
        lower = np.concatenate([np.full(facets, -NO_BOUND), [grip]])
        upper = np.concatenate([np.zeros(facets), [NO_BOUND]])
        return np.vstack([faces, n]), lower, upper


FrictionArg = Sequence[FrictionCone | None] | None
"""Per arm a :class:`FrictionCone` or None; None for no friction constraint at all."""


InternalBoundsArg = tuple[ArrayLike | None, ArrayLike | None] | None
"""``(lower, upper)`` on the internal wrench, each broadcastable to ``(N, 6)`` (None for
no bound on that side); None for no bound at all."""


def _gives_effort(value: object) -> TypeIs[HasEffortLimit]:
    """Whether a torque limit comes from an ``effort_limit`` (an ArmModel's): any object
    but an array whose attribute is there and not None. Anything else is read as numbers
    (:func:`~tandem._checks.as_array` refuses what is not)."""
    return type(value) is not np.ndarray and getattr(value, "effort_limit", None) is not None


def _has_effort_attribute(value: object) -> TypeGuard[HasEffortLimit]:
    """Whether ``value`` has an ``effort_limit`` attribute at all (then it is one limit
    meant for every arm)."""
    return hasattr(value, "effort_limit")


def _plain_sequence(value: object) -> TypeGuard[list[TorqueLimit] | tuple[TorqueLimit, ...]]:
    """Whether ``value`` is a list or a tuple itself (a subclass is read as an array)."""
    return type(value) in _SEQUENCES


def torque_limit(value: TorqueLimit, n: int, k: int) -> FloatArray | None:
    """Arm k's symmetric torque limit ``(n,)`` [N m], from an array, a scalar or an ArmModel.

    Anything but an array with an ``effort_limit`` attribute (a
    :class:`~tandem.robots.ArmModel`) gives its URDF limits. Limits must be ≥ 0; inf
    means an unlimited joint. A float array of the right shape is returned as is:
    :func:`torque_limits` checks its values.
    """
    if value is None:
        return None
    if _gives_effort(value):
        return _effort_limit(value, n, k)
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (n,):
        return value
    return _limit_array(value, n, f"torque_limits[{k}]")


def _effort_limit(owner: HasEffortLimit, n: int, k: int) -> FloatArray:
    """Arm k's limit from its ``owner.effort_limit`` (the URDF's, of an ArmModel)."""
    effort = owner.effort_limit
    if type(effort) is np.ndarray and effort.dtype is _F64 and effort.shape == (n,):
        return effort
    return _limit_array(effort, n, f"torque_limits[{k}].effort_limit")


def _limit_array(value: ArrayLike, n: int, name: str) -> FloatArray:
    arr = as_array(value, name)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ShapeError(
            f"{name} must be a scalar or have shape ({n},), one limit per joint, got {arr.shape}"
        )
    _check_limit(arr, name)
    return arr


def _check_limit(arr: FloatArray, name: str) -> None:
    if np.isnan(arr).any():
        raise NonFiniteError(f"{name} must not hold NaN (use inf for an unlimited joint)")
    if (arr < 0.0).any():
        j = int(np.flatnonzero(arr < 0.0)[0])
        raise InputError(f"{name} must be ≥ 0 (|τ| ≤ limit), but joint {j} has {arr[j]}")


def torque_limits(
    value: TorqueLimitsArg, sizes: Sequence[int]
) -> tuple[list[FloatArray | None], FloatArray | None] | None:
    """Every arm's torque limit (None for an unlimited arm), or None for no limits at all.

    ``value`` is one entry per arm, or one entry shared by every arm: a scalar, an object
    with ``effort_limit``, or a 1-D limit whose length is every arm's joint count (and
    not the number of arms). Returns the per-arm list and, when every arm has a limit,
    their concatenation.
    """
    if value is None:
        return None
    items: Sequence[TorqueLimit]
    if _plain_sequence(value) and len(value) == len(sizes):
        items = value  # one entry per arm, the common case
    else:
        items = _shared(value, sizes) or per_arm(value, "torque_limits", len(sizes))
    out = [torque_limit(v, n, k) for k, (v, n) in enumerate(zip(items, sizes, strict=True))]
    given = [lim for lim in out if lim is not None]
    if not given:
        return out, None
    joined = np.concatenate(given)
    if not np.minimum.reduce(joined) >= 0.0:  # false for NaN too
        for k, lim in enumerate(out):
            if lim is not None:
                _check_limit(lim, f"torque_limits[{k}]")
    return out, (joined if len(given) == len(out) else None)


def _shared(value: TorqueLimitsArg, sizes: Sequence[int]) -> list[TorqueLimit] | None:
    """``[value] * N`` if ``value`` is one limit meant for every arm, else None."""
    if _plain_sequence(value):
        if len(value) == len(sizes) or len(set(sizes)) != 1 or len(value) != sizes[0]:
            return None
        if all(isinstance(v, (int, float)) for v in value):
            return [np.asarray(value, dtype=np.float64)] * len(sizes)
        return None
    if isinstance(value, (int, float)) or _has_effort_attribute(value):
        return [value] * len(sizes)
    uniform = len(set(sizes)) == 1
    if isinstance(value, np.ndarray) and (
        value.ndim == 0
        or (value.ndim == 1 and uniform and value.shape[0] == sizes[0] != len(sizes))
    ):
        return [value] * len(sizes)
    return None


def internal_bounds(bounds: InternalBoundsArg, arms: int) -> tuple[FloatArray, FloatArray] | None:
    """``(lower, upper)``, each ``(N, 6)``, on the internal wrench; None if not given."""
    if bounds is None:
        return None
    try:
        low_value, high_value = bounds
    except (TypeError, ValueError):
        raise ShapeError(
            "internal_bounds must be a pair (lower, upper); use None for a side without bound"
        ) from None
    out = []
    for side, value, default in (("lower", low_value, -np.inf), ("upper", high_value, np.inf)):
        name = f"internal_bounds {side}"
        arr = np.full((arms, 6), default) if value is None else as_array(value, name)
        try:
            arr = np.broadcast_to(arr, (arms, 6)).astype(np.float64)
        except ValueError:
            raise ShapeError(
                f"{name} must broadcast to ({arms}, 6) (per arm, per component), got {arr.shape}"
            ) from None
        if np.isnan(arr).any():
            raise NonFiniteError(f"{name} must not hold NaN (use ±inf for no bound)")
        out.append(arr)
    low, high = out
    if (low > high).any():
        k, i = (int(v) for v in np.argwhere(low > high)[0])
        raise InputError(
            f"internal_bounds: lower > upper for arm {k}, component {i} "
            f"({low[k, i]} > {high[k, i]})"
        )
    return low, high


def friction_cones(
    friction: FrictionArg, arms: int
) -> list[tuple[int, FloatArray, FloatArray, FloatArray]]:
    """``(arm, D, lower, upper)`` for every arm that has a :class:`FrictionCone`."""
    if friction is None:
        return []
    out = []
    for k, cone in enumerate(per_arm(friction, "friction", arms)):
        if cone is None:
            continue
        if not isinstance(cone, FrictionCone):
            raise InputError(
                f"friction[{k}] must be a FrictionCone or None, got {type(cone).__name__}"
            )
        out.append((k, *cone.rows(f"friction[{k}]")))
    return out
