"""V̇ of the Lyapunov function (eqs 15–20): the prediction and the numeric derivative.

Eq 20 predicts ``V̇ = −ė1ᵀ kv ė1`` along eqs 12, 13; extra damping terms (a follower
damping, a redundant arm's null-space damping) each remove a power ≥ 0 of their own
(:func:`damping_power` and its two special cases). :func:`numeric_vdot` differentiates a
sampled V for comparison. Shapes follow :mod:`tandem.stability.lyapunov`: the trailing
axis of a vector is the task dimension, leading axes are samples.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import (
    ROUNDOFF,
    FloatArray,
    as_array,
    batched,
    check_finite,
    finite_result,
    nonnegative,
    per_sample,
    spd,
    task_vectors,
    time_grid,
)
from tandem.control import gains
from tandem.errors import InputError, NotPositiveDefiniteError, ShapeError
from tandem.stability._quadratic import as_output, quadratic

__all__ = [
    "damping_power",
    "follower_damping_power",
    "null_space_damping_power",
    "numeric_vdot",
    "predicted_vdot",
]


@finite_result
def damping_power(
    velocity: ArrayLike, damping: ArrayLike, *, scale: float = 1.0
) -> FloatArray | float:
    """scale · vᵀ c v per sample [W]: the power a damping term ``−c v`` removes.

    Only the symmetric part of ``c`` dissipates; it must be positive semi-definite.

    Args:
        velocity: ``(n,)`` or ``(..., n)``.
        damping: c, a scalar ≥ 0, ``(n, n)`` or one matrix per sample ``(..., n, n)``.
        scale: a factor ≥ 0 (e.g. (kf+1)⁻¹ for a follower term).
    """
    v = task_vectors(velocity, "velocity")
    factor = float(scale)
    if not np.isfinite(factor) or factor < 0.0:
        raise InputError(f"scale must be finite and ≥ 0, got {scale}")
    weight = _damping(damping, v)
    symmetric = 0.5 * (weight + np.swapaxes(weight, -1, -2))
    lowest = float(np.linalg.eigvalsh(symmetric).min())
    if lowest < -ROUNDOFF * max(1.0, float(np.abs(symmetric).max())):
        raise NotPositiveDefiniteError(
            f"damping must be positive semi-definite (its symmetric part has eigenvalue "
            f"{lowest:.3g}); a negative damping adds energy and breaks V̇ ≤ 0"
        )
    return as_output(factor * quadratic(v, weight))


@finite_result
def follower_damping_power(
    velocity_follower: ArrayLike, damping: ArrayLike, kf: ArrayLike
) -> FloatArray | float:
    """ė2ᵀ (I + kf)⁻¹ c ė2 [W]: the dissipation of the optional follower damping.

    With the follower's closed loop ``D2 ë2 + H2 ė2 + c ė2 = −(I + kf) e_f`` (the law
    ``T2 = J2ᵀ[kf(F_d − F_c) + F_d − c ẋ2] + G2``), eq 13 gains ``(I + kf)⁻¹ c ė2`` and
    V̇ gains ``−ė2ᵀ (I + kf)⁻¹ c ė2 ≤ 0`` (``docs/stability.md``); for a scalar kf that is
    ``−(kf+1)⁻¹ ė2ᵀ c ė2``. Pass the result to :func:`predicted_vdot` as a dissipation.

    Args:
        velocity_follower: ė2 = ẋ2 [m/s], ``(n,)`` or ``(..., n)``.
        damping: c [N s/m], a scalar ≥ 0 or ``(n, n)``.
        kf: the follower's force gain, a scalar > −1 or an ``(n, n)`` matrix (then the
            symmetric part of ``(I + kf)⁻¹ c`` must be positive semi-definite).
    """
    v2 = task_vectors(velocity_follower, "velocity_follower")
    gain = gains.kf_matrix(kf, v2.shape[-1])
    return damping_power(v2, gains.follower_damping_weight(gain, _damping(damping, v2)))


@finite_result
def null_space_damping_power(
    joint_velocity: ArrayLike, projector: ArrayLike, gain: ArrayLike, *, scale: float = 1.0
) -> FloatArray | float:
    """scale · (N q̇)ᵀ k_null (N q̇) [W]: the dissipation of null-space joint damping.

    A redundant arm's torque ``τ_null = −Nᵀ k_null N q̇`` (N a null-space projector of its
    task Jacobian) does no work on the task but removes ``q̇ᵀ Nᵀ k_null N q̇`` from the
    arm's kinetic energy. For the follower pass ``scale = (kf+1)⁻¹`` (its kinetic energy
    is weighted by (kf+1)⁻¹ in eq 14).

    Args:
        joint_velocity: q̇ [rad/s], ``(m,)`` or ``(..., m)``.
        projector: N, ``(m, m)`` or one per sample ``(..., m, m)``.
        gain: k_null [N m s/rad], a scalar ≥ 0 or ``(m, m)`` PSD.
    """
    qd = task_vectors(joint_velocity, "joint_velocity")
    size = qd.shape[-1]
    proj = batched(projector, (size, size), "projector")
    if proj.ndim > 2 and proj.shape[:-2] != qd.shape[:-1]:
        raise ShapeError(
            f"projector must be ({size}, {size}) or {(*qd.shape[:-1], size, size)}, "
            f"got {proj.shape}"
        )
    projected = np.einsum("...ij,...j->...i", proj, qd)
    return damping_power(projected, gain, scale=scale)


@finite_result
def predicted_vdot(
    velocity_leader: ArrayLike, kv: ArrayLike, *, dissipation: Sequence[ArrayLike] = ()
) -> FloatArray | float:
    """V̇ predicted by eq 20, V̇ = −ė1ᵀ kv ė1, minus any extra dissipated powers [W].

    Args:
        velocity_leader: ė1 = ẋ1 [m/s], the leader's task velocity, ``(n,)`` or ``(..., n)``.
        kv: leader velocity gain [N s/m], a positive scalar or SPD ``(n, n)``.
        dissipation: powers ≥ 0 [W], one value per sample each, that extra damping removes
            (see :func:`follower_damping_power`, :func:`null_space_damping_power`,
            :func:`damping_power`).
    """
    v1 = task_vectors(velocity_leader, "velocity_leader")
    gain_v = spd(kv, v1.shape[-1], "kv")
    vdot = -quadratic(v1, gain_v)
    for index, power in enumerate(dissipation):
        name = f"dissipation[{index}]"
        vdot = vdot - nonnegative(per_sample(power, v1.shape[:-1], name), name)
    return as_output(vdot)


@finite_result
def numeric_vdot(time: ArrayLike, lyapunov_values: ArrayLike) -> FloatArray:
    """dV/dt along a sampled trajectory [W], by finite differences.

    Interior samples use :func:`numpy.gradient`'s second-order formula, which is exact
    for quadratics on non-uniform grids; the two end samples use one-sided first-order
    differences. Both are positively weighted sums of the differences between adjacent
    samples, so the result is ≤ 0 (up to round-off) wherever V does not rise from one
    sample to the next: a positive value marks a real rise, not an artefact of the
    formula (a second-order one-sided end formula would report ``V̇(0) > 0`` for a V that
    starts flat, as it does from rest). The converse does not hold: a short rise next to
    a larger fall can average out; :func:`~tandem.stability.certify` therefore checks the
    samples themselves.

    Args:
        time: t [s], ``(T,)`` strictly increasing, T ≥ 2.
        lyapunov_values: V [J], ``(T,)``.
    """
    t = time_grid(time)
    values = per_sample(lyapunov_values, t.shape, "lyapunov_values")
    return np.gradient(values, t, edge_order=1)


def _damping(value: ArrayLike, velocity: FloatArray) -> FloatArray:
    """A damping c for ``velocity``: a scalar ≥ 0 (c·I), ``(n, n)`` or one per sample."""
    size = velocity.shape[-1]
    arr = check_finite(as_array(value, "damping"), "damping")
    if arr.ndim == 0:
        if float(arr) < 0.0:
            raise InputError(f"damping must be ≥ 0, got {float(arr)}")
        return float(arr) * np.eye(size)
    if arr.shape == (size, size) or arr.shape == (*velocity.shape[:-1], size, size):
        return arr
    raise ShapeError(
        f"damping must be a scalar, ({size}, {size}) or {(*velocity.shape[:-1], size, size)}, "
        f"got {arr.shape}"
    )
