"""Building the distribution QP: every input validated once, into a DistributionProblem.

Where the paper fixes the form of the partition (eq 31) and optimises θ alone, the full
distribution optimises all ``6N`` wrench components,

    minimise   Σ_k τ_kᵀ Q_k τ_k,    τ_k = B_k − J_kᵀ F_k                   (eq 32, 33)
    subject to W F = F_o                                                   (eq 28/29)
               |τ_k| ≤ τ_max,k                 (joint torque limits)
               l ≤ F_int ≤ u                   (bounds on the internal wrench)
               f_k in a linearised friction cone (contact grasps)

The equality is eliminated exactly: ``F = W⁺F_o + Z y`` with ``Z`` the star basis of
null(W) (:func:`tandem.load.grasp.internal_basis`) and ``y`` the ``6(N−1)`` internal
coordinates. Because ``W⁺F_o`` has no internal part, the internal wrench of a
distribution, its orthogonal projection ``(I − W⁺W) F`` onto null(W), is exactly ``Z y``.
For two arms with ``offsets=None`` it is ``±(F_1 − F_2)/2``: eq 31's ``F_i`` at θ = ½.

What remains is a small dense QP in ``y`` with ``τ = c − G y``,
``c_k = B_k − J_kᵀ (W⁺F_o)_k`` and ``G_k = J_kᵀ Z_k``: ``H = GᵀQG``, ``g = −GᵀQc``, and
the torque limits are ``c − τ_max ≤ G y ≤ c + τ_max``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, TypeGuard

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, vector
from tandem._native import kernel
from tandem.load._inputs import (
    ArmArrays,
    PerArm,
    TorqueLimitsArg,
    WeightsArg,
    arm_arrays,
    arm_weights,
    too_large,
)
from tandem.load.grasp import Geometry, geometry
from tandem.load.limits import FrictionArg, InternalBoundsArg, friction_cones
from tandem.load.limits import internal_bounds as parse_internal_bounds
from tandem.load.limits import torque_limits as parse_torque_limits
from tandem.load.problem import DistributionProblem, Segments, trusted_problem

__all__ = ["build_distribution", "general_problem", "two_arm_problem"]

TERM_LIMIT = 1e150
"""The largest QP term (``|H|``, ``Σ cᵀQc``) the builder accepts: the solvers form
products of these, which would overflow. Larger terms are refused naming the input."""

_NO_ROWS = np.zeros(0)
_NO_CONSTRAINTS = np.zeros((0, 6))  # the rows of a two-arm problem without limits
_F64 = np.dtype(np.float64)
_distribute2 = kernel("distribute2")
_EQ28_PINV = geometry(None, 2).pseudo_inverse
_EQ28_BASIS = geometry(None, 2).basis


class _Objective(NamedTuple):
    """``τ = c − G y`` and the QP's objective ``½ yᵀHy + gᵀy`` (Q None for identities)."""

    torques_at_zero: FloatArray  # c
    torque_map: FloatArray  # G
    weight: FloatArray | None  # Q
    hessian: FloatArray  # H = GᵀQG
    gradient: FloatArray  # g = −GᵀQc
    energy_offset: float  # cᵀQc, the energy at y = 0
    peak: float  # the largest |H_ij| (H is positive semi-definite: its largest entry)


class _Rows(NamedTuple):
    """The constraint rows ``lower ≤ A y ≤ upper``, labelled by their segments."""

    matrix: FloatArray
    lower: FloatArray
    upper: FloatArray
    segments: Segments
    internal_components: tuple[int, ...] = ()


def build_distribution(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    *,
    torque_limits: TorqueLimitsArg,
    internal_bounds: InternalBoundsArg = None,
    friction: FrictionArg = None,
    weights: WeightsArg = None,
    offsets: ArrayLike | None = None,
) -> DistributionProblem:
    """The validated QP of the energy-optimal distribution of ``F_o`` over N ≥ 2 arms.

    The arguments are those of :func:`tandem.load.distribute` without ``solver``; solve
    the result with :func:`tandem.load.solve_distribution`.

    Raises:
        ShapeError, NonFiniteError, InputError: bad inputs, each naming its argument
            (a finite input so large that the QP overflows is named too).
    """
    if offsets is None and weights is None and internal_bounds is None and friction is None:
        fast = two_arm_problem(biases, jacobians, wrench, torque_limits)
        if fast is not None:
            return fast
    return general_problem(
        biases, jacobians, wrench, torque_limits, internal_bounds, friction, weights, offsets
    )


def general_problem(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    torque_limits: TorqueLimitsArg,
    internal_bounds: InternalBoundsArg,
    friction: FrictionArg,
    weights: WeightsArg,
    offsets: ArrayLike | None,
) -> DistributionProblem:
    """:func:`build_distribution` in NumPy, for every case (the arguments in its order).

    Finiteness is tested once, on the QP's terms: every NaN or inf of ``B``, ``J`` or
    ``F_o`` reaches ``c`` or ``H``, which are tested anyway for a finite input so large
    that the solvers would overflow; the inputs are then named.
    """
    arms_in = arm_arrays(biases, jacobians, batch=False, finite=False)
    f_o = wrench if _is_wrench(wrench) else vector(wrench, 6, "wrench")
    arms = len(arms_in.biases)
    geo = geometry(offsets, arms)
    sizes = arms_in.sizes
    qs = None if weights is None else arm_weights(weights, sizes, batch=False)
    limits = None if torque_limits is None else parse_torque_limits(torque_limits, sizes)
    bounds = None if internal_bounds is None else parse_internal_bounds(internal_bounds, arms)
    cones = friction_cones(friction, arms)
    obj = _objective(geo, arms_in, f_o, qs, sizes)
    c, offset = obj.torques_at_zero, obj.energy_offset
    if not (offset < TERM_LIMIT and obj.peak < TERM_LIMIT):  # false for NaN and inf too
        arm_arrays(biases, jacobians, batch=False)  # a NaN or inf input is named first
        vector(f_o, 6, "wrench")
        named = [*arms_in.named(), ("wrench", f_o)]
        named += [] if qs is None else [(f"weights[{k}]", q) for k, q in enumerate(qs)]
        named += [] if geo.offsets is None else [("offsets", geo.offsets)]
        raise too_large("the distribution QP", named)
    if cones or bounds is not None or (limits is not None and limits[1] is None):
        rows = _constraints(geo, f_o, obj, sizes, limits, bounds, cones)
    elif limits is not None and limits[1] is not None:
        # the common case: torque limits on every arm and nothing else
        joined = limits[1]
        rows = _Rows(obj.torque_map, c - joined, c + joined, _torque_segments(sizes))
    else:
        rows = _Rows(np.zeros((0, obj.gradient.shape[0])), _NO_ROWS, _NO_ROWS, ())
    return trusted_problem(
        obj.hessian, obj.gradient, rows.matrix, rows.lower, rows.upper, f_o.copy(),
        geo.pseudo_inverse, geo.basis, offset, c, obj.torque_map, obj.weight, sizes,
        rows.segments, rows.internal_components,
        arms == 2 and geo.offsets is None and qs is None,
    )  # fmt: skip


def two_arm_problem(
    biases: PerArm, jacobians: PerArm, wrench: ArrayLike, torque_limits: TorqueLimitsArg
) -> DistributionProblem | None:
    """The common case's problem, assembled in C; None for any other case (and without
    the C kernels).

    Two arms, ``W = [I6 I6]``, no weights, torque limits on both arms (arrays or
    ArmModels) or none at all, and nothing else: ``F_1 = F_o/2 + y``, ``F_2 = F_o/2 − y``
    (the same QP as :func:`_objective` and :func:`_constraints` build). The kernel takes
    the pairs as given, checks the layouts (lists or tuples of two, C-contiguous float64
    of matching shapes), the limits (≥ 0, not NaN) and the finiteness and size of what it
    computes, and allocates the problem's arrays; it returns None otherwise, and then
    :func:`general_problem` validates the inputs and names the bad one.
    """
    if _distribute2 is None:
        return None
    built = _distribute2(biases, jacobians, wrench, torque_limits, np.empty)
    if built is None:
        return None
    hessian, gradient, g_rows, lower, upper, f_o, c, offset, sizes = built
    if lower is None:  # no torque limit: no constraint row
        return trusted_problem(
            hessian, gradient, _NO_CONSTRAINTS, _NO_ROWS, _NO_ROWS, f_o, _EQ28_PINV,
            _EQ28_BASIS, offset, c, g_rows, None, sizes, (), (), True,
        )  # fmt: skip
    return trusted_problem(
        hessian, gradient, g_rows, lower, upper, f_o, _EQ28_PINV, _EQ28_BASIS, offset,
        c, g_rows, None, sizes, _torque_segments(sizes), (), True,
    )  # fmt: skip


def _is_wrench(value: object) -> TypeGuard[FloatArray]:
    """Whether ``value`` is already a float64 array of shape (6,)."""
    return type(value) is np.ndarray and value.dtype is _F64 and value.shape == (6,)


_SIGNS: dict[tuple[int, ...], FloatArray] = {}


def _star_signs(arms: int, sizes: tuple[int, ...]) -> FloatArray:
    """``(Σ n_k, 6(N−1))`` signs with ``G = tile(Jᵀ) ⊙ signs`` for ``offsets=None``.

    In the star basis arm ``j < N−1`` moves with ``+y_j`` and the last arm with
    ``−Σ_j y_j``; ``Jᵀ`` stacks every ``J_kᵀ`` over one copy of the 6 columns, so ``G``
    is ``Jᵀ`` tiled over the N−1 column blocks with these signs (0 off arm j's block).
    """
    found = _SIGNS.get(sizes)
    if found is None:
        rows = []
        for k, n in enumerate(sizes):
            block = np.zeros((n, arms - 1))
            if k < arms - 1:
                block[:, k] = 1.0
            else:
                block[:, :] = -1.0
            rows.append(np.repeat(block, 6, axis=1))
        found = np.concatenate(rows)
        found.setflags(write=False)
        _SIGNS[sizes] = found
    return found


_SEGMENTS: dict[tuple[int, ...], Segments] = {}


def _torque_segments(sizes: tuple[int, ...]) -> Segments:
    """The row blocks of torque limits on every arm (cached per arm sizes)."""
    found = _SEGMENTS.get(sizes)
    if found is None:
        found = _SEGMENTS[sizes] = tuple(("torque", k, n) for k, n in enumerate(sizes))
    return found


def _block_diagonal(blocks: Sequence[FloatArray]) -> FloatArray:
    size = sum(b.shape[0] for b in blocks)
    out = np.zeros((size, size))
    start = 0
    for b in blocks:
        n = b.shape[0]
        out[start : start + n, start : start + n] = b
        start += n
    return out


@np.errstate(all="ignore")  # an overflow is refused by the caller, naming the input
def _objective(
    geo: Geometry,
    arms: ArmArrays,
    f_o: FloatArray,
    qs: Sequence[FloatArray] | None,
    sizes: tuple[int, ...],
) -> _Objective:
    """``τ = c − G y``, ``H = GᵀQG``, ``g = −GᵀQc`` and the sizes of the terms."""
    bs, js = arms.biases, arms.jacobians
    if geo.offsets is None:
        # every arm's part of W⁺F_o is F_o / N: one product for all arms
        share = f_o * (1.0 / geo.arms)
        jt = np.concatenate([j.T for j in js])
        c = np.concatenate(bs) - jt @ share
        signs = _star_signs(geo.arms, sizes)
        g_rows = jt * signs if geo.arms == 2 else np.tile(jt, (1, geo.arms - 1)) * signs
    else:
        particular = (geo.pseudo_inverse @ f_o).reshape(geo.arms, 6)
        c = np.concatenate([b - p @ j for b, p, j in zip(bs, particular, js, strict=True)])
        g_rows = np.concatenate([j.T @ geo.basis[6 * k : 6 * k + 6] for k, j in enumerate(js)])
    if qs is None:
        hessian = g_rows.T @ g_rows
        return _Objective(
            c, g_rows, None, hessian, -(c @ g_rows), float(c @ c), float(hessian.max())
        )
    q_block = _block_diagonal(qs)
    hessian = g_rows.T @ q_block @ g_rows
    qc = q_block @ c
    return _Objective(
        c, g_rows, q_block, hessian, -(qc @ g_rows), float(c @ qc), float(hessian.max())
    )


def _constraints(
    geo: Geometry,
    f_o: FloatArray,
    obj: _Objective,
    sizes: Sequence[int],
    limits: tuple[list[FloatArray | None], FloatArray | None] | None,
    bounds: tuple[FloatArray, FloatArray] | None,
    cones: list[tuple[int, FloatArray, FloatArray, FloatArray]],
) -> _Rows:
    """Every constraint row: torque limits, internal bounds, friction cones, in order."""
    segments: list[tuple[str, int, int]] = []
    mats: list[FloatArray] = []
    lows: list[FloatArray] = []
    highs: list[FloatArray] = []
    c, g_rows = obj.torques_at_zero, obj.torque_map
    if limits is not None:
        start = 0
        for k, (lim_k, n) in enumerate(zip(limits[0], sizes, strict=True)):
            if lim_k is not None:  # c − τ_max ≤ G y ≤ c + τ_max
                segments.append(("torque", k, n))
                mats.append(g_rows[start : start + n])
                lows.append(c[start : start + n] - lim_k)
                highs.append(c[start : start + n] + lim_k)
            start += n
    components: tuple[int, ...] = ()
    if bounds is not None:  # the internal wrench is exactly Z y
        low, high = bounds[0].reshape(-1), bounds[1].reshape(-1)
        bounded = np.flatnonzero(np.isfinite(low) | np.isfinite(high))
        if bounded.size:
            components = tuple(bounded.tolist())
            segments.append(("internal", -1, int(bounded.size)))
            mats.append(geo.basis[bounded])
            lows.append(low[bounded])
            highs.append(high[bounded])
    if cones:
        particular = (geo.pseudo_inverse @ f_o).reshape(geo.arms, 6)
    for k, d, low_k, high_k in cones:  # on the force f_k = (W⁺F_o)_k + Z_k y
        shift = d @ particular[k, :3]
        segments.append(("friction", k, d.shape[0]))
        mats.append(d @ geo.basis[6 * k : 6 * k + 3])
        lows.append(low_k - shift)
        highs.append(high_k - shift)
    if not mats:
        return _Rows(np.zeros((0, g_rows.shape[1])), _NO_ROWS, _NO_ROWS, ())
    return _Rows(
        np.concatenate(mats),
        np.concatenate(lows),
        np.concatenate(highs),
        tuple(segments),
        components,
    )
