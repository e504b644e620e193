"""Shared input checks: one place for shape, finiteness and definiteness tests.

Every public function of tandem validates its inputs through these helpers, so that a
bad input always gets the same kind of error (see :mod:`tandem.errors`) and the checks
are not copied from module to module.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from typing import ParamSpec, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tandem.errors import InputError, NonFiniteError, NotPositiveDefiniteError, ShapeError

FloatArray = NDArray[np.float64]
_P = ParamSpec("_P")
_R = TypeVar("_R")


def _shape_str(shape: Sequence[int | None]) -> str:
    return (
        "("
        + ", ".join("n" if s is None else str(s) for s in shape)
        + ("," if len(shape) == 1 else "")
        + ")"
    )


MAX_DIMENSION = 128
"""The most entries of one state vector, task or joint space (the trailing axis of
:func:`task_vectors`): the most degrees of freedom a model may have
(:data:`tandem.robots._urdf.MAX_DOF`). A scalar gain becomes a matrix of this size
squared, so a vector of a million entries is refused instead of asking for 8 TB."""


def shown(value: object, limit: int = 80) -> str:
    """``repr(value)`` on one line and at most ``limit`` characters, for a message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def as_array(value: ArrayLike, name: str) -> FloatArray:
    """``value`` as a float64 array, or a :class:`ShapeError` naming ``name``.

    Numbers only: a string (even ``"1.0"``), complex values, or ragged nesting are
    refused, never converted.
    """
    if isinstance(value, str | bytes):
        raise ShapeError(f"{name} must be numbers, got the string {shown(value)}")
    try:
        raw = np.asarray(value)
        kind = raw.dtype.kind
        if kind == "c" or (kind == "O" and any(isinstance(x, complex) for x in raw.flat)):
            raise ShapeError(f"{name} must be real numbers, got complex values")
        if kind in "USVMm" or (kind == "O" and any(isinstance(x, str | bytes) for x in raw.flat)):
            raise ShapeError(f"{name} must be numbers, got {shown(value)}")
        arr = raw.astype(np.float64, copy=False)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(exc, ShapeError):
            raise
        raise ShapeError(f"{name} must be an array of numbers, got {shown(value)}") from None
    return arr


def check_finite(arr: FloatArray, name: str) -> FloatArray:
    """Raise :class:`NonFiniteError` if ``arr`` holds NaN or infinity."""
    flat = arr.reshape(-1)
    if not np.isfinite(flat).all():
        bad = np.flatnonzero(~np.isfinite(flat))
        raise NonFiniteError(
            f"{name} must be finite, but holds {flat[bad[0]]} at flat index {bad[0]} "
            f"({bad.size} non-finite entries)"
        )
    return arr


def all_finite(value: object) -> bool:
    """Whether every number in ``value`` (a number, an array, a dataclass, a named tuple,
    a list, tuple or dict of them) is finite."""
    if isinstance(value, float | np.floating):
        return math.isfinite(value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "fc" or bool(np.isfinite(value).all())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return all(all_finite(getattr(value, f.name)) for f in dataclasses.fields(value))
    if isinstance(value, list | tuple):
        return all(all_finite(item) for item in value)
    if isinstance(value, dict):
        return all(all_finite(item) for item in value.values())
    return True


def finite_result(function: Callable[_P, _R]) -> Callable[_P, _R]:
    """Decorate a public numeric function: its arithmetic runs without NumPy warnings,
    and a result that is not finite, from inputs that were checked finite, is an
    :class:`InputError` naming the function (the inputs were so large, or so small, that
    the arithmetic overflowed). The one home of the overflow rule for functions of
    arrays (:class:`~tandem.robots.ArmModel`'s methods test their own terms)."""

    @functools.wraps(function)
    def guarded(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with np.errstate(all="ignore"):
            result = function(*args, **kwargs)
        if not all_finite(result):
            raise InputError(
                f"{function.__name__}: the inputs are finite but so large or so small that "
                "the result overflows; check their units and magnitudes"
            )
        return result

    return guarded


def vector(value: ArrayLike, size: int | None, name: str) -> FloatArray:
    """A finite float vector of length ``size`` (a scalar is a vector of length 1);
    ``size=None`` takes any length."""
    arr = as_array(value, name)
    if size is None:
        size = 1 if arr.ndim == 0 else arr.shape[0]
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got {arr.shape}")
    return check_finite(arr, name)


def matrix(value: ArrayLike, rows: int, cols: int, name: str) -> FloatArray:
    """A finite float matrix of shape ``(rows, cols)``."""
    arr = as_array(value, name)
    if arr.shape != (rows, cols):
        raise ShapeError(f"{name} must have shape ({rows}, {cols}), got {arr.shape}")
    return check_finite(arr, name)


def batched(value: ArrayLike, tail: Sequence[int | None], name: str) -> FloatArray:
    """A finite array whose trailing dimensions are ``tail`` (``None`` = any size).

    Leading dimensions are free; they are the batch dimensions.
    """
    return check_finite(batched_shape(value, tail, name), name)


def batched_shape(value: ArrayLike, tail: Sequence[int | None], name: str) -> FloatArray:
    """:func:`batched` without the finiteness test.

    For large batches whose caller tests the finiteness of what it computes from them
    (and calls :func:`batched` to name the culprit when that test fails).
    """
    arr = as_array(value, name)
    k = len(tail)
    if arr.ndim < k or any(
        t is not None and s != t for s, t in zip(arr.shape[-k:], tail, strict=True)
    ):
        raise ShapeError(
            f"{name} must have shape (..., {_shape_str(tail)[1:-1].rstrip(',')}), got {arr.shape}"
        )
    return arr


def pose(value: ArrayLike, name: str) -> FloatArray:
    """A 4×4 homogeneous transform with an orthonormal, right-handed rotation."""
    arr = matrix(value, 4, 4, name)
    rot = arr[:3, :3]
    if (
        not np.abs(rot).max() <= 1.0 + 1e-6
        or not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6)
        or np.linalg.det(rot) < 0.0
    ):
        raise ShapeError(f"{name} must be a rigid transform: its 3×3 block is not a rotation")
    if not np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0]):
        raise ShapeError(
            f"{name} must be a homogeneous transform: its last row must be [0, 0, 0, 1]"
        )
    return arr


def spd(value: ArrayLike, size: int, name: str, *, allow_scalar: bool = True) -> FloatArray:
    """A symmetric positive definite ``size``×``size`` matrix.

    A positive scalar ``s`` means ``s·I`` when ``allow_scalar`` is true. ``size`` is at
    most :data:`MAX_DIMENSION`.
    """
    if not 1 <= size <= MAX_DIMENSION:
        raise ShapeError(f"{name} must be a {size}×{size} matrix, more than {MAX_DIMENSION} a side")
    arr = as_array(value, name)
    if arr.ndim == 0 and allow_scalar:
        check_finite(arr, name)
        if not arr > 0.0:
            raise NotPositiveDefiniteError(f"{name} must be positive, got {float(arr)}")
        return float(arr) * np.eye(size)
    if arr.shape != (size, size):
        expected = (
            f"a positive scalar or a ({size}, {size}) matrix"
            if allow_scalar
            else f"shape ({size}, {size})"
        )
        raise ShapeError(f"{name} must be {expected}, got shape {arr.shape}")
    return spd_stack(arr, size, name)


def spd_stack(value: ArrayLike, size: int, name: str) -> FloatArray:
    """One or a stack ``(..., size, size)`` of symmetric positive definite matrices."""
    arr = as_array(value, name)
    if arr.ndim < 2 or arr.shape[-2:] != (size, size):
        raise ShapeError(f"{name} must have shape (..., {size}, {size}), got {arr.shape}")
    check_finite(arr, name)
    every = " in every sample" if arr.ndim > 2 else ""
    scale = max(1.0, float(np.abs(arr).max())) if arr.size else 1.0
    if not np.allclose(arr, np.swapaxes(arr, -1, -2), rtol=1e-9, atol=1e-12 * scale):
        raise NotPositiveDefiniteError(f"{name} must be symmetric{every}")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        eig = float(np.linalg.eigvalsh(arr).min())
        raise NotPositiveDefiniteError(
            f"{name} must be positive definite{every}; its smallest eigenvalue is {eig:.3g}"
        ) from None
    return arr


def scalar(value: float, name: str) -> float:
    """A finite float (not a string, not complex)."""
    if isinstance(value, str | bytes | complex | np.complexfloating):
        raise ShapeError(f"{name} must be a real number, got {shown(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ShapeError(f"{name} must be a number, got {shown(value)}") from None
    if not math.isfinite(x):
        raise NonFiniteError(f"{name} must be finite, got {x}")
    return x


def positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    """A finite float that is > 0 (or ≥ 0 with ``allow_zero``)."""
    x = scalar(value, name)
    if x < 0.0 or (x == 0.0 and not allow_zero):
        bound = "≥ 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be {bound}, got {x}")
    return x


def task_rows(rows: Sequence[int], name: str = "task_rows") -> tuple[int, ...]:
    """Distinct row indices into a 6-row wrench or twist, in 0..5: whole real numbers
    (``2`` or ``2.0``; ``0.7``, ``True`` or ``1j`` is not a row)."""
    try:
        given = tuple(rows)
    except TypeError:
        raise InputError(
            f"{name} must be a sequence of integers in 0..5, got {shown(rows)}"
        ) from None
    if not all(_whole(r) for r in given):
        raise InputError(f"{name} must be whole numbers in 0..5, got {shown(given)}")
    out = tuple(int(r) for r in given)
    if not out or len(set(out)) != len(out) or not all(0 <= r < 6 for r in out):
        raise InputError(f"{name} must be distinct indices in 0..5, got {out}")
    return out


def count(value: object, name: str, low: int, high: int) -> int:
    """A whole number in ``low..high`` (an ``int``, or a float with no fraction; not a
    bool, a string or an array): the one check of a count, a size or an index."""
    if not _whole(value) or not low <= value <= high:  # type: ignore[operator]
        raise InputError(f"{name} must be a whole number in {low}..{high}, got {shown(value)}")
    return int(value)  # type: ignore[call-overload]


def flag(value: object, name: str) -> bool:
    """``True`` or ``False`` (a NumPy bool too); not 0, 1, a string or an array."""
    if not isinstance(value, bool | np.bool_):
        raise InputError(f"{name} must be True or False, got {shown(value)}")
    return bool(value)


def _whole(value: object) -> bool:
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, int | np.integer):
        return True
    return isinstance(value, float | np.floating) and float(value).is_integer()


# --- trajectories: a state (n,) or a stack of samples (..., n) -------------------------
# Shared by tandem.stability (V of eq 14, V̇ of eq 20, the certificate) and the
# controllers (read-only gains).

# Relative size below which a negative energy or power is taken as round-off.
ROUNDOFF = 1e-12


def read_only(arr: FloatArray) -> FloatArray:
    """A read-only copy of ``arr`` (for values checked once and trusted afterwards)."""
    out = np.array(arr, dtype=np.float64, copy=True)
    out.flags.writeable = False
    return out


def task_vectors(value: ArrayLike, name: str) -> FloatArray:
    """A finite state ``(n,)`` or trajectory ``(..., n)`` of task-space (or joint-space)
    vectors, 1 ≤ n ≤ :data:`MAX_DIMENSION`."""
    arr = as_array(value, name)
    if arr.ndim == 0:
        raise ShapeError(
            f"{name} must be a vector (n,) or a trajectory (T, n); the trailing axis is "
            f"the task dimension (a 1-D trajectory has shape (T, 1)), got a scalar"
        )
    if not 1 <= arr.shape[-1] <= MAX_DIMENSION:
        raise ShapeError(
            f"{name} must have 1 to {MAX_DIMENSION} entries along its trailing axis (the "
            f"task or joint dimension; a 1-D trajectory has shape (T, 1)), got shape {arr.shape}"
        )
    return check_finite(arr, name)


def per_sample(value: ArrayLike, batch: tuple[int, ...], name: str) -> FloatArray:
    """A finite per-sample scalar with the batch shape ``batch``."""
    arr = check_finite(as_array(value, name), name)
    if arr.shape != batch:
        raise ShapeError(f"{name} must have shape {batch} (one value per sample), got {arr.shape}")
    return arr


def same_shape(arr: FloatArray, reference: FloatArray, name: str, reference_name: str) -> None:
    """Raise :class:`ShapeError` unless ``arr`` has the shape of ``reference``."""
    if arr.shape != reference.shape:
        raise ShapeError(
            f"{name} must have the shape of {reference_name}, {reference.shape}, got {arr.shape}"
        )


def mass_matrices(value: ArrayLike, size: int, batch: tuple[int, ...], name: str) -> FloatArray:
    """An SPD mass: a positive scalar, ``(n, n)``, or one matrix per sample ``(..., n, n)``."""
    arr = as_array(value, name)
    if arr.ndim <= 2:
        return spd(arr, size, name)
    if arr.shape != (*batch, size, size):
        raise ShapeError(
            f"{name} must be a positive scalar, a ({size}, {size}) matrix or one matrix per "
            f"sample {(*batch, size, size)}, got shape {arr.shape}"
        )
    return spd_stack(arr, size, name)


def nonnegative(arr: FloatArray, name: str) -> FloatArray:
    """Reject entries that are negative beyond round-off (an energy or a dissipated power)."""
    if arr.size:
        floor = -ROUNDOFF * max(1.0, float(np.abs(arr).max()))
        if float(arr.min()) < floor:
            raise InputError(
                f"{name} must be ≥ 0 (an energy or a dissipated power), but its smallest entry "
                f"is {float(arr.min()):.6g}"
            )
    return arr


def time_grid(value: ArrayLike, name: str = "time") -> FloatArray:
    """Finite sample times ``(T,)``, strictly increasing, T ≥ 2 [s]."""
    t = check_finite(as_array(value, name), name)
    if t.ndim != 1 or t.size < 2:
        raise ShapeError(f"{name} must have shape (T,) with T ≥ 2, got {t.shape}")
    if not np.all(np.diff(t) > 0.0):
        raise InputError(f"{name} must be strictly increasing")
    return t


def task_vector(value: ArrayLike, name: str) -> FloatArray:
    """A vector whose length sets a controller's task dimensions m: finite, 1 ≤ m ≤ 6
    (a task has at least one direction, and a 6-D pose at most six)."""
    size = as_array(value, name).size
    if not 1 <= size <= 6:
        raise ShapeError(
            f"{name} must have between 1 and 6 task dimensions, got {size} "
            f"(shape {as_array(value, name).shape})"
        )
    return vector(value, size, name)
