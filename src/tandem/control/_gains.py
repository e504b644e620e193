"""Gain validation shared by the controllers (private).

A gain is a positive scalar or a symmetric positive definite matrix; both become a
``dof``×``dof`` matrix through :func:`tandem._checks.spd`. The follower's force gain
``k_f`` has its own rules (:func:`follower_gain`), because eq 14 weighs the follower's
kinetic energy by ``(k_f + 1)⁻¹``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, check_finite, matrix, spd
from tandem.errors import GainError, InputError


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
    """``c`` when ``mat`` is ``c·I`` (to round-off), else ``None``."""
    c = float(np.trace(mat)) / mat.shape[0]
    scale = max(1.0, float(np.abs(mat).max()))
    return c if np.allclose(mat, c * np.eye(mat.shape[0]), rtol=0.0, atol=1e-12 * scale) else None


FOLLOWER_GAIN_RULE = (
    "allowed: a scalar k_f > -1 for any arm, or a matrix k_f with a constant follower mass D2 "
    "(the point model) and (I + k_f)⁻¹ D2 symmetric positive definite"
)


def follower_gain(value: ArrayLike, dof: int, name: str, *, unproven: bool) -> FloatArray:
    """The follower's force gain ``k_f`` as a ``dof``×``dof`` matrix (eq 4).

    Eq 14 holds ``(k_f + 1)⁻¹ D2``: it is a positive definite weight only for ``k_f > −1``.
    A scalar ``k_f ≤ −1`` raises :class:`GainError` unless ``unproven`` is true (the limits
    study simulates it on purpose). A matrix ``k_f`` is checked here for shape and for
    ``I + k_f`` being invertible; whether it keeps the proof valid depends on the follower's
    mass and is checked by :func:`check_follower_mass`.
    """
    arr = as_array(value, name)
    if arr.ndim == 0:
        check_finite(arr, name)
        kf = float(arr)
        if kf <= -1.0 and not unproven:
            raise GainError(
                f"{name} must be > -1, got {kf}: eq 14 weighs the follower's energy by "
                "(k_f + 1)⁻¹, not positive for k_f ≤ -1 (opt in with unproven to simulate it)"
            )
        return kf * np.eye(dof)
    try:
        mat = matrix(arr, dof, dof, name)
    except InputError as exc:
        raise GainError(f"{name}: {exc}; {FOLLOWER_GAIN_RULE}") from exc
    c = scalar_multiple(mat)
    if c is not None:
        return follower_gain(c, dof, name, unproven=unproven)
    if not unproven and not _similar_to_positive_diagonal(np.eye(dof) + mat):
        # (I + k_f)⁻¹ D2 can be SPD for some SPD D2 only if I + k_f is diagonalisable with
        # real positive eigenvalues; no follower mass can repair any other matrix.
        raise GainError(
            f"{name}: I + k_f must have real positive eigenvalues and be diagonalisable, so "
            f"that (I + k_f)⁻¹ D2 can be positive definite; {FOLLOWER_GAIN_RULE}"
        )
    return mat


def _similar_to_positive_diagonal(mat: FloatArray) -> bool:
    """Whether ``mat`` = V Λ V⁻¹ with Λ real, positive and V well conditioned."""
    values, vectors = np.linalg.eig(mat)
    scale = max(1.0, float(np.abs(values).max()))
    if np.abs(values.imag).max() > 1e-12 * scale or values.real.min() <= 1e-12 * scale:
        return False
    return bool(np.linalg.cond(vectors) < 1e8)


def check_follower_mass(
    kf: FloatArray, follower_mass: FloatArray | None, name: str, *, unproven: bool
) -> None:
    """Check that ``k_f`` keeps eq 14 valid for this follower.

    ``follower_mass`` is the constant operational-space mass D2, or ``None`` when the mass
    depends on the configuration (a real arm, or a point with ``D2(x)``). There the
    skew-symmetry of ``Ḋ2 − 2H2`` only gives eq 20 when ``(k_f + 1)⁻¹`` is a multiple of the
    identity. With a constant D2 (so H2 = 0) any ``k_f`` with ``(I + k_f)⁻¹ D2`` symmetric
    positive definite works. Raises :class:`GainError` otherwise, unless ``unproven``.
    """
    if unproven:
        return
    c = scalar_multiple(kf)
    if c is not None:
        return
    if follower_mass is None:
        raise GainError(
            f"{name} is a full matrix, but the follower's mass depends on its configuration: "
            f"{FOLLOWER_GAIN_RULE}"
        )
    weight = np.linalg.solve(np.eye(kf.shape[0]) + kf, follower_mass)
    try:
        spd(weight, kf.shape[0], f"(I + {name})⁻¹ D2", allow_scalar=False)
    except InputError as exc:
        raise GainError(f"{name} breaks eq 14: {exc}; {FOLLOWER_GAIN_RULE}") from exc
