"""The gain rules of eqs 3, 4 and 14, in one place.

A gain is a positive scalar or a symmetric positive definite matrix; both become a
``dof``×``dof`` matrix through :func:`tandem._checks.spd`. The follower's force gain
``k_f`` has rules of its own, because eq 14 weighs the follower's kinetic energy by
``(k_f + 1)⁻¹``:

* a scalar ``k_f > −1`` (or ``c·I`` with ``c > −1``) keeps eq 20 for any arm;
* a full matrix keeps it only with a constant follower mass D2 (the point model, where
  H2 = 0) and only when ``(I + k_f)⁻¹ D2`` is symmetric positive definite.

The controllers (:class:`~tandem.control.Follower`), the Lyapunov functions of
:mod:`tandem.stability` and the engine's energy adapter all call these functions; none
of them restates a rule.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, check_finite, matrix, spd
from tandem.errors import GainError, InputError, ShapeError

__all__ = [
    "FOLLOWER_GAIN_RULE",
    "damping_matrix",
    "follower_damping_weight",
    "follower_gain",
    "follower_metric",
    "gain_matrix",
    "kf_in_proof",
    "kf_matrix",
    "scalar_kf",
    "scalar_multiple",
]

FOLLOWER_GAIN_RULE = (
    "allowed: a scalar k_f > -1 for any arm, or a matrix k_f with a constant follower mass D2 "
    "(the point model) and (I + k_f)⁻¹ D2 symmetric positive definite"
)

_VARYING_MASS = (
    "{name} must be a scalar (or c·I) when D2 varies with the configuration: the proof needs "
    "(I + k_f)⁻¹ (Ḋ2 − 2 H2) to be skew-symmetric, which holds for every skew matrix only "
    "if I + k_f is a multiple of the identity; "
)


def gain_matrix(value: ArrayLike, dof: int, name: str) -> FloatArray:
    """A positive scalar or an SPD matrix as a ``dof``×``dof`` matrix; else GainError."""
    try:
        return spd(value, dof, name)
    except InputError as exc:
        raise GainError(str(exc)) from exc


def damping_matrix(value: ArrayLike, size: int, name: str) -> FloatArray:
    """A damping gain: a scalar ≥ 0 (0 turns the term off) or a symmetric PSD matrix."""
    arr = as_array(value, name)
    if arr.ndim == 0:
        check_finite(arr, name)
        if float(arr) < 0.0:
            raise GainError(f"{name} must be ≥ 0, got {float(arr)}")
        return float(arr) * np.eye(size)
    try:
        arr = matrix(arr, size, size, name)
    except InputError as exc:
        raise GainError(f"{name} must be a scalar ≥ 0 or a ({size}, {size}) matrix: {exc}") from exc
    if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(arr).max()))):
        raise GainError(f"{name} must be symmetric")
    low = float(np.linalg.eigvalsh(arr).min())
    if low < -1e-12 * max(1.0, float(np.abs(arr).max())):
        raise GainError(
            f"{name} must be positive semi-definite; its smallest eigenvalue is {low:.3g}"
        )
    return arr


def scalar_multiple(mat: FloatArray) -> float | None:
    """``c`` when the square matrix ``mat`` is ``c·I`` (to round-off), else ``None``.

    This is the one test of "k_f is a scalar in disguise" in tandem.
    """
    size = mat.shape[0]
    c = float(np.trace(mat)) / size
    entries = [(value, i == j) for i, row in enumerate(mat.tolist()) for j, value in enumerate(row)]
    if not all(math.isfinite(value) for value, _ in entries):  # NumPy's rules for inf, NaN
        scale = max(1.0, float(np.abs(mat).max()))
        return c if np.allclose(mat, c * np.eye(size), rtol=0.0, atol=1e-12 * scale) else None
    # np.allclose(mat, c·I, rtol=0, atol=1e-12·max(1, |mat|)) on plain floats: a tenth of
    # its cost for the small gains it sees (it runs several times per scenario built)
    scale = max(1.0, max(abs(value) for value, _ in entries))
    worst = max(abs(value - c) if diagonal else abs(value) for value, diagonal in entries)
    return c if worst <= 1e-12 * scale else None


def scalar_kf(value: float, name: str, *, unproven: bool | None) -> float:
    """A scalar ``k_f``, refused (GainError) when ``≤ −1`` unless ``unproven`` is true.

    ``unproven=None`` means the caller has no opt-in (V of eq 14 is simply undefined there).
    """
    if value > -1.0 or unproven:
        return value
    opt_in = " (opt in with unproven to simulate it)" if unproven is not None else ""
    raise GainError(
        f"{name} must be > -1, got {value}: eq 14 weighs the follower's energy by "
        f"(k_f + 1)⁻¹, not positive for k_f ≤ -1, and the follower's force loop changes sign "
        f"there{opt_in}"
    )


def kf_matrix(kf: ArrayLike, size: int, name: str = "kf") -> FloatArray:
    """The follower gain as a finite ``(size, size)`` matrix (a scalar means ``kf·I``)."""
    arr = check_finite(as_array(kf, name), name)
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.shape != (size, size):
        raise ShapeError(f"{name} must be a scalar or a ({size}, {size}) matrix, got {arr.shape}")
    return arr


def follower_gain(value: ArrayLike, dof: int, name: str, *, unproven: bool) -> FloatArray:
    """The follower's force gain ``k_f`` as a ``dof``×``dof`` matrix (eq 4).

    A scalar (or ``c·I``) ``k_f ≤ −1`` raises :class:`GainError` unless ``unproven`` is
    true (the limits study simulates it on purpose). A matrix ``k_f`` is checked here for
    its shape and for ``I + k_f`` being similar to a positive diagonal: otherwise no
    follower mass D2 can make ``(I + k_f)⁻¹ D2`` positive definite. Whether a given mass
    does is :func:`follower_metric`'s question.
    """
    arr = as_array(value, name)
    if arr.ndim == 0:
        return scalar_kf(float(check_finite(arr, name)), name, unproven=unproven) * np.eye(dof)
    try:
        mat = matrix(arr, dof, dof, name)
    except InputError as exc:
        raise GainError(f"{name}: {exc}; {FOLLOWER_GAIN_RULE}") from exc
    c = scalar_multiple(mat)
    if c is not None:
        return scalar_kf(c, name, unproven=unproven) * np.eye(dof)
    if not unproven and not _similar_to_positive_diagonal(np.eye(dof) + mat):
        raise GainError(
            f"{name}: I + k_f must have real positive eigenvalues and be diagonalisable, so "
            f"that (I + k_f)⁻¹ D2 can be positive definite; {FOLLOWER_GAIN_RULE}"
        )
    return mat


def _similar_to_positive_diagonal(mat: FloatArray) -> bool:
    """Whether ``mat`` = V Λ V⁻¹ with Λ real, positive and V well conditioned.

    ``(I + k_f)⁻¹ D2`` is SPD for some SPD D2 exactly when ``I + k_f`` is a product of two
    SPD matrices, that is, diagonalisable with real positive eigenvalues.
    """
    values, vectors = np.linalg.eig(mat)
    scale = max(1.0, float(np.abs(values).max()))
    if np.abs(values.imag).max() > 1e-12 * scale or values.real.min() <= 1e-12 * scale:
        return False
    return bool(np.linalg.cond(vectors) < 1e8)


def kf_in_proof(kf: FloatArray) -> bool:
    """Whether some follower mass makes eq 14 a Lyapunov function for the matrix ``kf``:
    ``c > −1`` for ``c·I``, else ``I + k_f`` similar to a positive diagonal."""
    c = scalar_multiple(kf)
    if c is not None:
        return c > -1.0
    return _similar_to_positive_diagonal(np.eye(kf.shape[0]) + kf)


def follower_metric(kf: FloatArray, mass: FloatArray | None, name: str = "kf") -> FloatArray:
    """The follower's kinetic weight ``(I + k_f)⁻¹ D2`` of eq 14, checked.

    Args:
        kf: ``k_f`` [-] as an ``(n, n)`` matrix (finite).
        mass: D2 [kg], a checked SPD ``(n, n)``; one matrix per sample ``(..., n, n)``
            or ``None`` when it depends on the configuration.
        name: the gain's name in messages.

    Returns:
        ``D2 / (c + 1)`` for ``k_f = c·I`` (``None`` → ``(c + 1)⁻¹ I``), else
        ``(I + k_f)⁻¹ D2`` with the shape of ``mass``.

    Raises:
        GainError: ``c ≤ −1``, a matrix ``k_f`` with a varying (or unknown) D2, or a
            weight that is not symmetric positive definite.
    """
    size = kf.shape[0]
    c = scalar_multiple(kf)
    if c is not None:
        scale = 1.0 / (1.0 + scalar_kf(c, name, unproven=None))
        return scale * (np.eye(size) if mass is None else mass)
    if mass is None or mass.ndim > 2:
        raise GainError(_VARYING_MASS.format(name=name) + FOLLOWER_GAIN_RULE)
    try:
        weight = np.linalg.solve(np.eye(size) + kf, mass)
    except np.linalg.LinAlgError:
        raise GainError(f"I + {name} must be invertible ({name} has an eigenvalue −1)") from None
    try:
        return spd(weight, size, f"(I + {name})⁻¹ D2", allow_scalar=False)
    except InputError as exc:
        raise GainError(
            f"{name} breaks eq 14 (a matrix k_f keeps eq 20 only if (I + k_f)⁻¹ D2 is symmetric "
            f"positive definite): {exc}; {FOLLOWER_GAIN_RULE}"
        ) from None


def follower_damping_weight(
    kf: FloatArray, damping: FloatArray, name: str = "damping"
) -> FloatArray:
    """``(I + k_f)⁻¹ k_d``: the follower damping as eq 13 and V̇ see it.

    The damping adds ``−ė2ᵀ (I + k_f)⁻¹ k_d ė2`` to V̇ (``docs/stability.md``); with a
    matrix ``k_f`` its symmetric part must be positive semi-definite, or the damping would
    add energy. Raises :class:`GainError` otherwise (or when ``I + k_f`` is singular).
    """
    c = scalar_multiple(kf)
    if c is not None:
        return damping / (1.0 + scalar_kf(c, "kf", unproven=None))
    try:
        weight = np.linalg.solve(np.eye(kf.shape[0]) + kf, damping)
    except np.linalg.LinAlgError:
        raise GainError("I + kf must be invertible (kf has an eigenvalue −1)") from None
    symmetric = 0.5 * (weight + np.swapaxes(weight, -1, -2))
    lowest = float(np.linalg.eigvalsh(symmetric).min())
    if lowest < -1e-12 * max(1.0, float(np.abs(symmetric).max())):
        raise GainError(
            f"{name}: with a matrix kf the damping must make (I + kf)⁻¹ k_d positive "
            f"semi-definite, or it would add energy to V (its smallest eigenvalue is "
            f"{lowest:.3g})"
        )
    return np.asarray(weight, dtype=np.float64)
