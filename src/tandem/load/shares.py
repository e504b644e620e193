"""Energy-optimal shares for N arms: the master–slave extension the paper promises.

Each arm k carries a share ``θ_k`` of the object's wrench (eq 31 for N arms, see
:func:`tandem.load.split.split_shares`), so its torque is affine in its own share,
``τ_k = c_k − θ_k a_k`` with ``a_k = J_kᵀ W_k⁻¹ F_o`` and ``c_k = B_k − J_kᵀ F_int,k``.
The energy ``Σ_k τ_kᵀ Q_k τ_k`` is therefore separable,

    E(θ) = Σ_k (α_k θ_k² − 2 β_k θ_k + γ_k),   α_k = a_kᵀQ_k a_k,  β_k = a_kᵀQ_k c_k,

and minimising it on the simplex (``θ_k ≥ 0``, ``Σ θ_k = 1``) is a QP with a diagonal
Hessian. Its KKT conditions give ``θ_k = max(0, (β_k − ν)/α_k)`` with the multiplier ν
fixed by ``Σ θ_k = 1``; the sum is piecewise linear and decreasing in ν, so ν is found
exactly by sorting the breakpoints ``β_k`` (no iteration, no clamp). For two arms this is
eq 37 clamped to [0, 1].

An arm whose Jacobian annihilates its share (``α_k ≈ 0``) pays nothing for any share:
such arms take whatever the others leave (split evenly among them), and the multiplier is
then ν ≥ 0. A zero load gives equal shares.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, vector
from tandem.errors import SingularityError
from tandem.load._inputs import (
    PerArm,
    WeightsArg,
    arm_arrays,
    arm_weights,
    internal_wrenches,
    too_large,
    vecdot,
    weighted,
)
from tandem.load._zero import ZERO_RATIO, annihilated
from tandem.load.grasp import geometry

__all__ = ["optimal_shares", "simplex_shares"]


def simplex_shares(curvatures: ArrayLike, slopes: ArrayLike) -> FloatArray:
    """Exact minimiser of ``Σ_k (α_k θ_k² − 2 β_k θ_k)`` on the simplex.

    Args:
        curvatures: ``α_k ≥ 0``; arms with ``α_k = 0`` must have ``β_k = 0`` and absorb
            the share the others leave, evenly.
        slopes: ``β_k``.
    """
    alpha = np.asarray(curvatures, dtype=np.float64)
    beta = np.asarray(slopes, dtype=np.float64)
    if alpha.ndim == 1 and alpha.shape == beta.shape and alpha.size <= _SMALL:
        return np.array(_simplex_small(alpha.tolist(), beta.tolist()))
    return _simplex_numpy(alpha, beta)


def _simplex_numpy(alpha: FloatArray, beta: FloatArray) -> FloatArray:
    pos = alpha > 0.0
    free = ~pos
    theta = np.zeros(alpha.shape)
    if free.any() and (np.maximum(beta[pos], 0.0) / alpha[pos]).sum() <= 1.0:
        # ν = 0: the costed arms take their unconstrained optimum, the free arms the rest.
        theta[pos] = np.maximum(beta[pos], 0.0) / alpha[pos]
        theta[free] = (1.0 - theta[pos].sum()) / free.sum()
        return theta
    idx = np.flatnonzero(pos)
    order = idx[np.argsort(-beta[idx], kind="stable")]
    b_sorted = beta[order]
    inv = 1.0 / alpha[order]
    cum_inv = np.cumsum(inv)
    cum_t = np.cumsum(b_sorted * inv)
    # g at each breakpoint β_(m): Σ_{i≤m} (β_(i) − β_(m)) / α_(i); non-decreasing in m.
    g_at = cum_t - b_sorted * cum_inv
    m = int(np.searchsorted(g_at, 1.0, side="right"))  # active set: the top m arms
    nu = (cum_t[m - 1] - 1.0) / cum_inv[m - 1]
    active = order[:m]
    theta[active] = np.maximum((beta[active] - nu) / alpha[active], 0.0)
    # The active arm with the smallest curvature takes the remainder: its share is the
    # least well conditioned, and this makes Σ θ = 1 hold to rounding.
    stiff = active[np.argmin(alpha[active])]
    theta[stiff] = 0.0
    theta[stiff] = max(0.0, 1.0 - theta.sum())
    return theta


_SMALL = 16  # arms: below this the loop in plain floats beats NumPy's per-call cost


def _simplex_small(alpha: list[float], beta: list[float]) -> list[float]:
    """:func:`simplex_shares` for a few arms in plain floats (the same steps, for the
    1 kHz loop of an N-arm carry; the tests hold the two equal)."""
    count = len(alpha)
    pos = [k for k in range(count) if alpha[k] > 0.0]
    free = [k for k in range(count) if not alpha[k] > 0.0]
    theta = [0.0] * count
    if free and sum(max(beta[k], 0.0) / alpha[k] for k in pos) <= 1.0:
        for k in pos:
            theta[k] = max(beta[k], 0.0) / alpha[k]
        rest = (1.0 - sum(theta[k] for k in pos)) / len(free)
        for k in free:
            theta[k] = rest
        return theta
    order = sorted(pos, key=lambda k: -beta[k])  # stable, as argsort(kind="stable")
    cum_inv = cum_t = 0.0
    chosen, nu = 0, 0.0
    for m, k in enumerate(order):
        inv = 1.0 / alpha[k]
        cum_inv += inv
        cum_t += beta[k] * inv
        if cum_t - beta[k] * cum_inv <= 1.0:  # g at this breakpoint (non-decreasing)
            chosen, nu = m + 1, (cum_t - 1.0) / cum_inv
    active = order[:chosen]
    for k in active:
        theta[k] = max((beta[k] - nu) / alpha[k], 0.0)
    stiff = min(active, key=lambda k: alpha[k])
    theta[stiff] = 0.0
    theta[stiff] = max(0.0, 1.0 - sum(theta))
    return theta


def optimal_shares(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    internal: ArrayLike | None = None,
    *,
    weights: WeightsArg = None,
    offsets: ArrayLike | None = None,
) -> FloatArray:
    """Shares ``θ`` (N,) on the simplex that minimise ``Σ_k τ_kᵀ Q_k τ_k`` exactly.

    Args:
        biases: ``B_k`` ``(n_k,)`` [N m] for N ≥ 2 arms.
        jacobians: ``J_k`` ``(6, n_k)``, world-aligned.
        wrench: ``F_o`` ``(6,)`` [N, N m], the object's wrench on the arms.
        internal: the internal wrenches, ``(N−1, 6)`` for arms 0…N−2 at their grasp
            points (the last arm balances them), ``(N, 6)`` per arm in null(W), or for
            two arms eq 31's ``F_i`` ``(6,)``. None for zero.
        weights: one SPD ``(n_k, n_k)`` matrix (or positive scalar) per arm; None for
            ``Σ |τ_k|²``.
        offsets: ``(N, 3)`` grasp points [m] (eq 29); None for ``W = [I6 …]``.

    Returns:
        θ with ``θ_k ≥ 0`` and ``Σ θ_k = 1``. For two arms ``θ[0]`` equals
        :func:`~tandem.load.theta.optimal_theta`.

    Raises:
        SingularityError: ``F_o ≠ 0`` but every Jacobian annihilates it.
    """
    bs, js = arm_arrays(biases, jacobians, batch=False)
    arms = len(bs)
    f_o = vector(wrench, 6, "wrench")
    geo = geometry(offsets, arms)
    extra = internal_wrenches(internal, geo)
    qs = arm_weights(weights, [b.shape[0] for b in bs], batch=False)
    shifted = geo.shift(f_o)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
        a_k = [shifted[k] @ js[k] for k in range(arms)]
        c_k = [bs[k] if extra is None else bs[k] - extra[k] @ js[k] for k in range(arms)]
    # E is homogeneous in (a, c): when they are small, scale both so that the largest
    # entry is 1, and no square below underflows (tiny loads and biases keep their exact
    # shares); terms that overflow are refused below
    scale = max(float(np.abs(v).max()) if v.size else 0.0 for v in (*a_k, *c_k))
    unit = 1.0 / scale if 0.0 < scale < 1.0 else 1.0
    alpha = np.empty(arms)
    beta = np.empty(arms)
    gamma = np.empty(arms)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
        for k in range(arms):
            q = None if qs is None else qs[k]
            a, c = a_k[k] * unit, c_k[k] * unit
            qa = weighted(q, a)
            alpha[k] = vecdot(a, qa)
            beta[k] = vecdot(qa, c)
            gamma[k] = vecdot(c, weighted(q, c))
    if not (np.isfinite(alpha).all() and np.isfinite(beta).all() and np.isfinite(gamma).all()):
        named = [(f"biases[{k}]", b) for k, b in enumerate(bs)]
        named += [(f"jacobians[{k}]", j) for k, j in enumerate(js)] + [("wrench", f_o)]
        named += [(f"weights[{k}]", q) for k, q in enumerate(qs or [])]
        raise too_large("the energy's terms", named)
    threshold = ZERO_RATIO * gamma.sum()
    if not alpha.sum() > threshold:
        if annihilated(shifted, js, qs):
            raise SingularityError(
                "the shares are undetermined: every Jacobian annihilates the object wrench "
                "(J_kᵀ W_k⁻¹ F_o ≈ 0 for all arms), so no share changes any torque"
            )
        return np.full(arms, 1.0 / arms)
    negligible = alpha <= threshold / arms
    alpha[negligible] = 0.0
    beta[negligible] = 0.0
    return simplex_shares(alpha, beta)
