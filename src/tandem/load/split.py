"""The load partition (eq 30, 31) and the joint torques it costs (eq 32, 33).

``split`` is eq 31 for two arms, extended to the full grasp matrix (eq 29) so that
``W @ F = F_o`` holds exactly in both forms:

    F_1 = θ W_1⁻¹ F_o + F_i
    F_2 = (1 − θ) W_2⁻¹ F_o − W_2⁻¹ W_1 F_i

``W_k⁻¹ F_o`` is ``F_o`` moved to grasp point k (with ``offsets=None``, ``W_k = I6`` and
this is eq 31, ``[θ I6; (1−θ) I6] F_o + [I6; −I6] F_i``). ``internal`` (``F_i``) is the internal
wrench of arm 1 at its own grasp point; arm 2 carries the wrench that cancels it at the
reference point, so ``W_1 F_i + W_2 F_i2 = 0`` (with ``offsets=None``: ``F_i2 = −F_i``,
eq 24). ``split_shares`` is the same for N arms with shares ``θ_k`` summing to one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, batched, check_finite
from tandem.errors import InputError, ShapeError
from tandem.load._inputs import PerArm, arm_arrays, internal_wrenches, vecmat
from tandem.load.grasp import geometry

__all__ = ["joint_torques", "split", "split_shares"]


def split(
    wrench: ArrayLike,
    theta: ArrayLike,
    internal: ArrayLike | None = None,
    offsets: ArrayLike | None = None,
) -> FloatArray:
    """Eq 31: the two end-effector wrenches ``(..., 2, 6)`` for a share θ of ``F_o``.

    Args:
        wrench: ``F_o`` ``(..., 6)`` [N, N m], the object's wrench on the arms at its
            reference point.
        theta: arm 1's share ``(...)``; any real number (the clamp to [0, 1] belongs to
            the optimisation, not to the partition).
        internal: ``F_i`` ``(..., 6)``, arm 1's internal wrench at its grasp point; None
            for zero.
        offsets: ``(2, 3)`` grasp points relative to the reference point, world frame
            [m] (eq 29); None for ``W = [I6 I6]`` (eq 28).

    Returns:
        ``F`` with ``F[..., k, :]`` the wrench the object exerts on end-effector k and
        ``Σ_k W_k F_k = F_o``.
    """
    f_o = batched(wrench, (6,), "wrench")
    share = check_finite(as_array(theta, "theta"), "theta")
    internal_arr = None if internal is None else batched(internal, (6,), "internal")
    geo = geometry(offsets, 2)
    shapes = [share.shape, f_o.shape[:-1]] + (
        [] if internal_arr is None else [internal_arr.shape[:-1]]
    )
    try:
        np.broadcast_shapes(*shapes)
    except ValueError:
        raise ShapeError(
            f"the batch shapes of theta, wrench and internal do not broadcast: {shapes}"
        ) from None
    shares = np.stack(np.broadcast_arrays(share, 1.0 - share), axis=-1)
    out = shares[..., None] * geo.shift(f_o)
    if internal_arr is not None:
        out = out + geo.internal_from_coordinates(internal_arr[..., None, :])
    return out


def split_shares(
    wrench: ArrayLike,
    shares: ArrayLike,
    internal: ArrayLike | None = None,
    offsets: ArrayLike | None = None,
) -> FloatArray:
    """Eq 31 for N arms: ``F_k = θ_k W_k⁻¹ F_o + F_int,k``, shape ``(..., N, 6)``.

    Args:
        wrench: ``F_o`` ``(..., 6)`` [N, N m].
        shares: ``θ`` ``(..., N)``, summing to 1 (to 1e-9) so that ``W F = F_o``.
        internal: the internal wrenches, ``(..., N−1, 6)`` for arms 0…N−2 (the last arm
            balances them), ``(..., N, 6)`` per arm in null(W), or for two arms ``(6,)``.
        offsets: ``(N, 3)`` grasp points [m] (eq 29); None for ``W = [I6 …]``.
    """
    f_o = batched(wrench, (6,), "wrench")
    theta = batched(shares, (None,), "shares")
    arms = theta.shape[-1]
    if arms < 2:
        raise ShapeError(f"shares must have one entry per arm, at least 2, got shape {theta.shape}")
    total = theta.sum(axis=-1)
    if np.any(np.abs(total - 1.0) > 1e-9 * np.maximum(1.0, np.abs(theta).sum(axis=-1))):
        raise InputError(
            f"shares must sum to 1 so that W F = F_o; they sum to {np.ravel(total)[:3]}"
        )
    geo = geometry(offsets, arms)
    out = theta[..., None] * geo.shift(f_o)
    extra = internal_wrenches(internal, geo)
    return out if extra is None else out + extra


def _stack_wrenches(wrenches: ArrayLike | Sequence[ArrayLike], arms: int) -> FloatArray:
    """``(..., N, 6)`` from an array, or from a sequence of N arrays ``(..., 6)``."""
    if isinstance(wrenches, Sequence) and not isinstance(wrenches, str):
        if len(wrenches) != arms:
            raise ShapeError(
                f"wrenches must have {arms} entries (one per arm), got {len(wrenches)}"
            )
        items = [batched(w, (6,), f"wrenches[{k}]") for k, w in enumerate(wrenches)]
        return np.stack(np.broadcast_arrays(*items), axis=-2)
    arr = batched(wrenches, (arms, 6), "wrenches")
    return arr


def joint_torques(
    biases: PerArm, jacobians: PerArm, wrenches: ArrayLike | Sequence[ArrayLike]
) -> list[FloatArray]:
    """Eq 32 and 33: ``τ_k = B_k − J_kᵀ F_k`` for every arm.

    Args:
        biases: ``B_k`` ``(..., n_k)`` [N m], free-space inverse dynamics
            ``D q̈ + C q̇ + G``.
        jacobians: ``J_k`` ``(..., 6, n_k)``, world-aligned at the end-effector.
        wrenches: ``F`` ``(..., N, 6)`` (e.g. the output of :func:`split`), or a sequence
            of N wrenches ``(..., 6)``: what the object exerts on each end-effector.

    Returns:
        ``[τ_1, …, τ_N]``, each ``(..., n_k)`` [N m].
    """
    bs, js = arm_arrays(biases, jacobians)
    forces = _stack_wrenches(wrenches, len(bs))
    return [b - vecmat(forces[..., k, :], j) for k, (b, j) in enumerate(zip(bs, js, strict=True))]
