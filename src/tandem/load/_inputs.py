"""Input handling shared by the load-distribution functions (private).

The per-array checks themselves are :mod:`tandem._checks`; this module applies them to
the arm-indexed arguments (biases, Jacobians, weights, internal wrenches) so that every
public function names a bad argument the same way, e.g. ``jacobians[1]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tandem._checks import (
    FloatArray,
    as_array,
    batched_shape,
    check_finite,
    spd,
    spd_stack,
)
from tandem.errors import InputError, NonFiniteError, ShapeError
from tandem.load.grasp import Geometry

_vecmat = getattr(np, "vecmat", None)
_SEQUENCES = (list, tuple)
_F64 = np.dtype(np.float64)


class HasEffortLimit(Protocol):
    """Anything with URDF torque limits, e.g. a :class:`~tandem.robots.ArmModel`."""

    @property
    def effort_limit(self) -> ArrayLike: ...


PerArm = Sequence[ArrayLike] | NDArray[Any]
"""One array per arm: a list or tuple, or an array whose first axis is the arm."""
WeightsArg = Sequence[ArrayLike] | NDArray[Any] | None
"""One SPD matrix or positive scalar ``Q_k`` per arm, or None for identities."""
TorqueLimit = ArrayLike | HasEffortLimit | None
TorqueLimitsArg = Sequence[TorqueLimit] | TorqueLimit
"""Per arm (or one for every arm): an array ``(n_k,)``, a scalar, an ArmModel or None."""


def vecmat(vector: FloatArray, mat: FloatArray) -> FloatArray:
    """``vᵀ M`` over leading batch dimensions: ``(..., 6), (..., 6, n) -> (..., n)``."""
    if _vecmat is not None:
        return _vecmat(vector, mat)
    return np.matmul(vector[..., None, :], mat)[..., 0, :]  # pragma: no cover (numpy < 2.2)


def vecdot(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a · b`` over the last axis, with broadcasting."""
    return np.einsum("...i,...i->...", a, b)


def per_arm(value: object, name: str, arms: int | None = None) -> list[Any]:
    """Split an arm-indexed argument (a sequence, or an array whose first axis is the arm)."""
    if isinstance(value, _SEQUENCES):
        items = list(value)
    elif isinstance(value, np.ndarray):
        items = list(value) if value.ndim >= 1 else []
    elif isinstance(value, Sequence) and not isinstance(value, str):
        items = list(value)
    else:
        raise ShapeError(
            f"{name} must be a sequence with one entry per arm, got {type(value).__name__}"
        )
    if arms is None and len(items) < 2:
        raise ShapeError(f"{name} must have one entry per arm, at least 2, got {len(items)}")
    if arms is not None and len(items) != arms:
        raise ShapeError(f"{name} must have {arms} entries (one per arm), got {len(items)}")
    return items


class ArmArrays(NamedTuple):
    """Validated per-arm arrays: ``B_k`` ``(..., n_k)`` and ``J_k`` ``(..., 6, n_k)``.

    Built by :func:`arm_arrays` only, so a function that takes one knows that the shapes
    match and that every entry is finite (the shapes only with ``finite=False``, whose
    caller tests the finiteness on what it computes).
    """

    biases: list[FloatArray]
    jacobians: list[FloatArray]

    @property
    def sizes(self) -> tuple[int, ...]:
        """The joint counts ``(n_1, …, n_N)``."""
        return tuple([b.shape[-1] for b in self.biases])

    def named(self) -> list[tuple[str, FloatArray]]:
        """``[("biases[0]", B_0), ("jacobians[0]", J_0), …]``, for error messages."""
        out = [(f"biases[{k}]", b) for k, b in enumerate(self.biases)]
        return out + [(f"jacobians[{k}]", j) for k, j in enumerate(self.jacobians)]


def too_large(what: str, named: Sequence[tuple[str, FloatArray]]) -> NonFiniteError:
    """The error for finite inputs whose products overflow, naming the largest input."""
    peaks = [(float(np.abs(a).max()) if a.size else 0.0, name) for name, a in named]
    peak, name = max(peaks, key=lambda item: item[0])
    return NonFiniteError(
        f"the inputs are too large: {what} overflows; {name} reaches {peak:.3g} "
        "(rescale the units or check that argument)"
    )


def arm_arrays(
    biases: PerArm,
    jacobians: PerArm,
    *,
    arms: int | None = None,
    batch: bool = True,
    finite: bool = True,
) -> ArmArrays:
    """Validated ``B_k`` ``(..., n_k)`` and ``J_k`` ``(..., 6, n_k)``, one per arm.

    With ``batch=False`` there may be no leading dimensions. Float64 arrays of the right
    shapes are taken as they are. ``finite=False`` checks the shapes only: for a builder
    that tests finiteness once, on the terms it computes from these arrays (every NaN or
    inf of them reaches those terms), and calls this again to name the culprit when that
    test fails.
    """
    b_items = per_arm(biases, "biases", arms)
    j_items = per_arm(jacobians, "jacobians", len(b_items))
    bs: list[FloatArray] = []
    js: list[FloatArray] = []
    for k, (b, j) in enumerate(zip(b_items, j_items, strict=True)):
        # float64 arrays of the right shapes as they are (batched_shape returns them too)
        if not (type(b) is np.ndarray and b.dtype is _F64 and b.ndim >= 1):
            b = batched_shape(b, (None,), f"biases[{k}]")
        if finite:
            check_finite(b, f"biases[{k}]")
        if not (type(j) is np.ndarray and j.dtype is _F64 and j.shape[-2:] == (6, b.shape[-1])):
            j = batched_shape(j, (6, b.shape[-1]), f"jacobians[{k}]")
        if finite:
            check_finite(j, f"jacobians[{k}]")
        if not batch and (b.ndim != 1 or j.ndim != 2):
            raise ShapeError(
                f"biases[{k}] and jacobians[{k}] must have shapes (n,) and (6, n) (no batch "
                f"dimensions here), got {b.shape} and {j.shape}"
            )
        bs.append(b)
        js.append(j)
    return ArmArrays(bs, js)


def arm_weights(
    weights: WeightsArg, sizes: Sequence[int], *, batch: bool = True
) -> list[FloatArray] | None:
    """One SPD weight per arm (a positive scalar means ``s·I``), or None.

    With ``batch`` a weight may also be a stack ``(..., n, n)``.
    """
    if weights is None:
        return None
    items = per_arm(weights, "weights", len(sizes))
    out = []
    for k, (value, n) in enumerate(zip(items, sizes, strict=True)):
        name = f"weights[{k}]"
        arr = as_array(value, name)
        if arr.ndim > 2 and batch:
            out.append(spd_stack(arr, n, name))
        else:
            out.append(spd(arr, n, name))
    return out


def weighted(weight: FloatArray | None, vector: FloatArray) -> FloatArray:
    """``W v`` over batch dimensions (``v`` itself when there is no weight)."""
    if weight is None:
        return vector
    return np.matmul(weight, vector[..., None])[..., 0]


def internal_wrenches(
    internal: ArrayLike | None, geo: Geometry, name: str = "internal"
) -> FloatArray | None:
    """Per-arm internal wrenches ``(..., N, 6)`` in null(W), from any accepted form.

    Accepted: ``(..., N−1, 6)`` star coordinates (the internal wrenches of arms 0…N−2 at
    their grasp points; the last arm balances them); ``(..., N, 6)`` per-arm wrenches that
    already satisfy ``W F_int = 0``; and for two arms ``(6,)``, eq 31's ``F_i``.
    """
    if internal is None:
        return None
    arr = as_array(internal, name)
    n = geo.arms
    if arr.shape == (6,) and n == 2:
        arr = arr[None]
    tail = arr.shape[-2:]
    if tail == (n - 1, 6):
        check_finite(arr, name)
        return geo.internal_from_coordinates(arr)
    if tail == (n, 6):
        check_finite(arr, name)
        flat = arr.reshape(*arr.shape[:-2], 6 * n)
        residual = np.matmul(geo.grasp, flat[..., None])[..., 0]
        scale = float(np.abs(arr).max()) if arr.size else 0.0
        worst = float(np.abs(residual).max()) if residual.size else 0.0
        if worst > 1e-9 * max(scale, 1e-300):
            raise InputError(
                f"{name} given per arm, shape (..., {n}, 6), must lie in the null space of W "
                f"(Σ W_k F_k = 0), but |W·{name}| reaches {worst:.3g} (entries up to {scale:.3g})"
            )
        return arr
    two = " or (6,) (eq 31's F_i)" if n == 2 else ""
    raise ShapeError(
        f"{name} must have shape (..., {n - 1}, 6) (the internal wrenches of arms 0…{n - 2}), "
        f"(..., {n}, 6) (per arm, in null(W)){two}, got {arr.shape}"
    )
