"""The energy-optimal share θ of two arms (eqs 34–39), exact and batched.

With the partition of eq 31 (see :mod:`tandem.load.split`) the torques are affine in θ,

    τ_1(θ) = c_1 − θ a_1,            a_1 = J_1ᵀ W_1⁻¹ F_o,   c_1 = B_1 − J_1ᵀ F_i
    τ_2(θ) = c_2 − (1 − θ) a_2,      a_2 = J_2ᵀ W_2⁻¹ F_o,   c_2 = B_2 − J_2ᵀ F_i2

(``W_k⁻¹ = I6`` and ``F_i2 = −F_i`` for ``offsets=None``), so the energy
``E(θ) = Σ_k τ_kᵀ Q_k τ_k`` (``Q_k = I`` unless ``weights`` are given) is the quadratic of
eq 36 and its stationary point is eq 37:

    θ* = [a_1ᵀQ_1 c_1 − a_2ᵀQ_2 (c_2 − a_2)] / (a_1ᵀQ_1 a_1 + a_2ᵀQ_2 a_2)

With ``Q_k = I`` and ``offsets=None`` the numerator is the paper's ``b``. The curvature
(eq 38) is twice the denominator, ≥ 0, so θ* is the minimum; with ``clamp=True`` it is
clamped to [0, 1], which is exact because E is a convex function of one variable.

``F_o = 0``. When the load changes no torque by more than a few units in the last place,
``den ≤ 2⁻¹⁰⁰ Σ_k c_kᵀ Q_k c_k`` (this includes ``den = 0`` exactly), every θ gives the
same energy to working precision and θ = 0.5 is returned. If in that case ``F_o`` is not
negligible but both Jacobians annihilate it (``J_kᵀ W_k⁻¹ F_o ≈ 0``, e.g. zero Jacobians),
θ is undetermined by the arms and :class:`~tandem.errors.SingularityError` is raised.

Eq 39. θ* = ½ exactly when ``a_1ᵀQ_1 τ_1(½) = a_2ᵀQ_2 τ_2(½)`` (see
:func:`even_split_residual`; θ* = ½ + residual / den). The printed eq 39,
``J_1 T_1 = J_2 T_2``, implies it (multiply by ``F_oᵀ``) but is not necessary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tandem._checks import FloatArray, batched, flag
from tandem._native import kernel
from tandem.errors import InputError, SingularityError
from tandem.load._inputs import (
    PerArm,
    WeightsArg,
    arm_arrays,
    arm_weights,
    vecdot,
    vecmat,
    weighted,
)
from tandem.load._zero import ZERO_RATIO, annihilated
from tandem.load.grasp import Geometry, geometry
from tandem.load.split import joint_torques, split

__all__ = ["OptimalSplit", "even_split_residual", "optimal_split", "optimal_theta"]

# The load counts as zero when den ≤ _RHO2 · Σ c_kᵀQ_k c_k (see tandem.load._zero).
_RHO2 = ZERO_RATIO
# Batches are processed in chunks of about this many instances (cache-sized temporaries).
_CHUNK = 8192

_SHAPE6 = (6,)
_F64 = np.dtype(np.float64)
_INF = math.inf
_theta_pair = kernel("theta_pair")
_theta_batch = kernel("theta_batch")


@dataclass(frozen=True)
class _Arrays:
    """Validated inputs of the two-arm problem (batch dimensions broadcast)."""

    b: tuple[FloatArray, FloatArray]
    j: tuple[FloatArray, FloatArray]
    wrench: FloatArray
    internal: FloatArray | None
    weights: tuple[FloatArray, FloatArray] | None
    geo: Geometry
    batch: tuple[int, ...]


def _validate(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    internal: ArrayLike | None,
    weights: WeightsArg,
    offsets: ArrayLike | None,
) -> _Arrays:
    """The inputs, validated (shapes, finiteness, weights, offsets)."""
    bs, js = arm_arrays(biases, jacobians, arms=2)
    f_o = batched(wrench, (6,), "wrench")
    f_i = None if internal is None else batched(internal, (6,), "internal")
    ws = arm_weights(weights, [b.shape[-1] for b in bs])
    geo = geometry(offsets, 2)
    shapes = [b.shape[:-1] for b in bs] + [j.shape[:-2] for j in js] + [f_o.shape[:-1]]
    if f_i is not None:
        shapes.append(f_i.shape[:-1])
    if ws is not None:
        shapes += [w.shape[:-2] for w in ws]
    try:
        batch = np.broadcast_shapes(*shapes)
    except ValueError:
        raise InputError(f"the batch dimensions of the inputs do not broadcast: {shapes}") from None
    return _Arrays(
        (bs[0], bs[1]), (js[0], js[1]), f_o, f_i, None if ws is None else (ws[0], ws[1]), geo, batch
    )


def _terms(
    b: tuple[FloatArray, FloatArray],
    j: tuple[FloatArray, FloatArray],
    f_o: FloatArray,
    f_i: FloatArray | None,
    w: tuple[FloatArray, FloatArray] | None,
    geo: Geometry,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(num, den, Σ cᵀQc)`` of eq 37 for a (chunk of a) batch."""
    shifted = geo.shift(f_o)
    a1 = vecmat(shifted[..., 0, :], j[0])
    a2 = vecmat(shifted[..., 1, :], j[1])
    c1, c2 = b
    if f_i is not None:
        e = geo.internal_from_coordinates(f_i[..., None, :])
        c1 = c1 - vecmat(e[..., 0, :], j[0])
        c2 = c2 - vecmat(e[..., 1, :], j[1])
    qa1 = weighted(None if w is None else w[0], a1)
    qa2 = weighted(None if w is None else w[1], a2)
    qc1 = weighted(None if w is None else w[0], c1)
    qc2 = weighted(None if w is None else w[1], c2)
    r = vecdot(a2, qa2)
    den = vecdot(a1, qa1) + r
    num = vecdot(qa1, c1) - vecdot(qa2, c2) + r
    cc = vecdot(c1, qc1) + vecdot(c2, qc2)
    return num, den, cc


def _chunked_terms(x: _Arrays) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`_terms` over the whole batch, in cache-sized chunks along the first axis."""
    batch = x.batch
    size = math.prod(batch)
    if len(batch) == 0 or size <= 2 * _CHUNK:
        num, den, cc = _terms(x.b, x.j, x.wrench, x.internal, x.weights, x.geo)
        return np.broadcast_to(num, batch), np.broadcast_to(den, batch), np.broadcast_to(cc, batch)

    def view(arr: FloatArray, tail: int) -> FloatArray:
        return np.broadcast_to(arr, batch + arr.shape[arr.ndim - tail :])

    b = (view(x.b[0], 1), view(x.b[1], 1))
    j = (view(x.j[0], 2), view(x.j[1], 2))
    f_o = view(x.wrench, 1)
    f_i = None if x.internal is None else view(x.internal, 1)
    w = None if x.weights is None else (view(x.weights[0], 2), view(x.weights[1], 2))
    out = np.empty((3, *batch))
    step = max(1, _CHUNK // max(1, size // batch[0]))
    for start in range(0, batch[0], step):
        sl = slice(start, start + step)
        out[:, sl] = _terms(
            (b[0][sl], b[1][sl]),
            (j[0][sl], j[1][sl]),
            f_o[sl],
            None if f_i is None else f_i[sl],
            None if w is None else (w[0][sl], w[1][sl]),
            x.geo,
        )
    return out[0], out[1], out[2]


def _load_annihilated(x: _Arrays, mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Where, among ``mask``, both Jacobians annihilate a non-zero ``F_o``."""
    index = np.nonzero(mask) if x.batch else ()

    def at(arr: FloatArray, tail: int) -> FloatArray:
        return np.broadcast_to(arr, x.batch + arr.shape[arr.ndim - tail :])[index]

    found = annihilated(
        x.geo.shift(at(x.wrench, 1)),
        [at(j, 2) for j in x.j],
        None if x.weights is None else [at(w, 2) for w in x.weights],
    )
    out = np.zeros(mask.shape, dtype=bool)
    out[index] = found
    return out


def _solve(x: _Arrays) -> FloatArray:
    """The unclamped θ* of eq 37 over the (validated) batch (0.5 where the load is zero)."""
    with np.errstate(all="ignore"):  # non-finite values are reported below
        num, den, cc = _chunked_terms(x)
        regular = den > _RHO2 * cc
        theta = np.where(regular, num / np.where(regular, den, 1.0), 0.5)
    if not regular.all():
        if not (np.isfinite(den) & np.isfinite(cc)).all():
            raise InputError("the inputs are too large: the terms of eq 37 overflow")
        singular = _load_annihilated(x, ~regular)
        if singular.any():
            where = (
                f" at batch index {tuple(int(i) for i in np.argwhere(singular)[0])}"
                if x.batch
                else ""
            )
            raise SingularityError(
                "θ is undetermined: both Jacobians annihilate the object wrench "
                f"(J_kᵀ W_k⁻¹ F_o ≈ 0 for both arms){where}, so no share changes any torque"
            )
    if not np.isfinite(theta).all():
        raise InputError("the inputs are too large: θ of eq 37 overflows")
    return theta


def _result(theta: FloatArray, clamp: bool) -> float | FloatArray:
    if clamp:
        theta = np.clip(theta, 0.0, 1.0)
    return float(theta) if theta.ndim == 0 else theta


def optimal_theta(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    internal: ArrayLike | None = None,
    *,
    clamp: bool = True,
    weights: WeightsArg = None,
    offsets: ArrayLike | None = None,
) -> float | FloatArray:
    """Eq 37: the share θ of ``F_o`` carried by arm 1 that minimises ``Σ_k |τ_k|²``.

    Args:
        biases: ``(B_1, B_2)``, each ``(..., n_k)`` [N m] (the arms may differ in n).
        jacobians: ``(J_1, J_2)``, each ``(..., 6, n_k)``, world-aligned.
        wrench: ``F_o`` ``(..., 6)`` [N, N m], the object's wrench on the arms.
        internal: ``F_i`` ``(..., 6)``, eq 31's internal wrench (arm 1's, at its grasp
            point); None reduces to Zheng and Luh's result.
        clamp: clamp θ to [0, 1] as the paper does (exact: E is convex in θ).
        weights: ``(Q_1, Q_2)``, SPD ``(n_k, n_k)`` (or ``(..., n_k, n_k)``, or positive
            scalars): minimise ``Σ_k τ_kᵀ Q_k τ_k`` instead.
        offsets: ``(2, 3)`` grasp points relative to the object's reference point, world
            frame [m] (eq 29); None for ``W = [I6 I6]``.

    Returns:
        θ as a float, or an array of the broadcast batch shape ``(...)``. 0.5 when the
        load is zero (see the module docstring for the test used).

    Raises:
        ShapeError, NonFiniteError, NotPositiveDefiniteError: bad inputs.
        SingularityError: ``F_o ≠ 0`` but both Jacobians annihilate it.
    """
    if weights is None and _theta_pair is not None:
        # One pair, any float64 layout: the kernel checks the shapes, the finiteness and
        # that clamp is a bool, and returns None for anything else (and for a zero
        # load), which the validating path below then handles.
        single = _theta_pair(biases, jacobians, wrench, internal, offsets, clamp)
        if single is not None:
            return single
    if weights is None:
        batch = _kernel_batch(biases, jacobians, wrench, internal, offsets, clamp)
        if batch is not None:
            return batch
    clamp = flag(clamp, "clamp")
    x = _validate(biases, jacobians, wrench, internal, weights, offsets)
    return _result(_solve(x), clamp)


_TAILS = (1, 1, 2, 2, 1, 1)  # trailing dims of B_1, B_2, J_1, J_2, F_o, F_i


def _kernel_batch(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    internal: ArrayLike | None,
    offsets: ArrayLike | None,
    clamp: object,
) -> FloatArray | None:
    """Eq 37 over a batch through the streaming kernel (Q = I), or None for the
    validating NumPy path.

    The kernel reads each instance once, checking its finiteness as it reads it, and
    answers when every input is a float64 array with the whole batch shape or none (a
    value shared by the batch) and every instance has a finite, non-zero load; anything
    else (other layouts or types, a NaN, a zero load, a bad shape) is the NumPy path's
    to compute or to name.
    """
    if _theta_batch is None or not isinstance(biases, (list, tuple)):
        return None
    if not isinstance(jacobians, (list, tuple)) or len(biases) != 2 or len(jacobians) != 2:
        return None
    given = [*biases, *jacobians, wrench] + ([] if internal is None else [internal])
    arrays = [a for a in given if type(a) is np.ndarray]
    tails = _TAILS[: len(arrays)]
    if len(arrays) != len(given) or any(a.ndim < t for a, t in zip(arrays, tails, strict=True)):
        return None
    shapes = [a.shape[: a.ndim - t] for a, t in zip(arrays, tails, strict=True)]
    batch = max(shapes, key=len)
    if not batch or any(s and s != batch for s in shapes):
        return None
    flat = [
        a.reshape(-1, *a.shape[len(batch) :]) if s else a
        for a, s in zip(arrays, shapes, strict=True)
    ]
    out = np.empty(math.prod(batch))
    pending = _theta_batch(
        flat[:2], flat[2:4], flat[4], flat[5] if internal is not None else None, offsets,
        clamp, out,
    )  # fmt: skip
    return out.reshape(batch) if pending == 0 else None


@dataclass(frozen=True)
class OptimalSplit:
    """The energy-optimal two-arm split (eq 31 with eq 37's θ).

    Attributes:
        theta: θ actually used (clamped to [0, 1] when asked), float or ``(...)``.
        theta_unclamped: eq 37's stationary point.
        wrenches: ``(..., 2, 6)`` [N, N m], what the object exerts on each end-effector.
        torques: ``[τ_1, τ_2]``, each ``(..., n_k)`` [N m] (eq 32, 33).
        energy: ``Σ_k τ_kᵀ Q_k τ_k`` [N² m²], float or ``(...)``.
    """

    theta: float | FloatArray
    theta_unclamped: float | FloatArray
    wrenches: FloatArray
    torques: list[FloatArray]
    energy: float | FloatArray


def optimal_split(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    internal: ArrayLike | None = None,
    *,
    clamp: bool = True,
    weights: WeightsArg = None,
    offsets: ArrayLike | None = None,
) -> OptimalSplit:
    """:func:`optimal_theta` with everything it implies: θ, wrenches, torques, energy.

    The arguments are those of :func:`optimal_theta`.
    """
    clamp = flag(clamp, "clamp")
    x = _validate(biases, jacobians, wrench, internal, weights, offsets)
    unclamped = _solve(x)
    theta = np.clip(unclamped, 0.0, 1.0) if clamp else unclamped
    wrenches = split(x.wrench, theta, x.internal, offsets)
    torques = joint_torques(x.b, x.j, wrenches)
    energy = sum(
        vecdot(t, weighted(None if x.weights is None else x.weights[k], t))
        for k, t in enumerate(torques)
    )
    energy_out: float | FloatArray = float(energy) if np.ndim(energy) == 0 else np.asarray(energy)
    return OptimalSplit(
        _result(theta, False), _result(unclamped, False), wrenches, torques, energy_out
    )


def even_split_residual(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    internal: ArrayLike | None = None,
    *,
    weights: WeightsArg = None,
    offsets: ArrayLike | None = None,
) -> float | FloatArray:
    """The true eq 39: ``a_1ᵀQ_1 τ_1(½) − a_2ᵀQ_2 τ_2(½)``, zero exactly when θ* = ½.

    ``a_k = J_kᵀ W_k⁻¹ F_o`` and ``τ_k(½)`` are the torques of the even split. For
    ``offsets=None`` and no weights it reads ``F_oᵀ (J_1 τ_1 − J_2 τ_2)``: the component
    along ``F_o`` of the paper's printed condition ``J_1 T_1 = J_2 T_2``. The unclamped
    optimum is ``θ* = ½ + residual / (a_1ᵀQ_1 a_1 + a_2ᵀQ_2 a_2)``.
    """
    x = _validate(biases, jacobians, wrench, internal, weights, offsets)
    with np.errstate(all="ignore"):
        num, den, _ = _chunked_terms(x)
        residual = num - 0.5 * den
    if not np.isfinite(residual).all():
        raise InputError("the inputs are too large: the terms of eq 37 overflow")
    return float(residual) if residual.ndim == 0 else np.asarray(residual)
