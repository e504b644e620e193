"""The full constrained load distribution: every wrench component free, ``W F = F_o``.

Where the paper fixes the form of the partition (eq 31) and optimises θ alone, this
module optimises all ``6N`` wrench components,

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

What remains is a small dense QP in ``y`` (:class:`~tandem.load.problem.DistributionProblem`)
with ``τ = c − G y``, ``c_k = B_k − J_kᵀ (W⁺F_o)_k`` and ``G_k = J_kᵀ Z_k``:
``H = GᵀQG``, ``g = −GᵀQc``, and the torque limits are ``c − τ_max ≤ G y ≤ c + τ_max``.
DAQP solves it through its own API (qpsolvers is the declared solver layer; any of its
solvers can be named instead).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import daqp
import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, vector
from tandem._native import kernel
from tandem.errors import InputError, NonFiniteError, SingularityError
from tandem.load._inputs import arm_arrays, arm_weights, unchecked_arm_arrays
from tandem.load.grasp import Geometry, geometry
from tandem.load.limits import friction_cones
from tandem.load.limits import internal_bounds as parse_internal_bounds
from tandem.load.limits import torque_limits as parse_torque_limits
from tandem.load.problem import DistributionProblem, infeasible, violations

__all__ = ["Distribution", "distribute"]

_concat = np.concatenate
_solve_daqp = daqp.solve
_SHAPE6 = (6,)
_F64 = np.dtype(np.float64)
_DAQP_INFEASIBLE = -1
_DAQP_NONCONVEX = -5
_distribute2 = kernel("distribute2")
_distribute2_finish = kernel("distribute2_finish")
_clock = time.perf_counter


@dataclass(eq=False, slots=True)
class Distribution:
    """The result of :func:`distribute` (qpsolvers-style: check ``found``).

    Attributes:
        wrenches: ``(N, 6)`` [N, N m], what the object exerts on each end-effector,
            world-aligned at the grasp points; ``W F = F_o``.
        torques: ``[τ_1, …, τ_N]`` [N m] (eq 32, 33).
        energy: ``Σ_k τ_kᵀ Q_k τ_k`` [N² m²].
        found: whether the solver reported an optimum (NaN wrenches otherwise).
        solve_time: seconds spent in the solver (the whole call takes a few µs more).
        solver: ``"daqp"``, a qpsolvers name, or ``"closed form"`` when there was no
            constraint to solve for.
        problem: the QP that was solved.
        multipliers: the solver's dual values, one per constraint row (None if unknown).
    """

    wrenches: FloatArray
    torques: list[FloatArray]
    energy: float
    found: bool
    solve_time: float
    solver: str
    problem: DistributionProblem = field(repr=False)
    multipliers: FloatArray | None = field(default=None, repr=False)

    @property
    def internal(self) -> FloatArray:
        """The internal wrench of each arm, ``(I − W⁺W) F`` as ``(N, 6)``."""
        return self.wrenches - self.problem.particular

    @property
    def active(self) -> tuple[str, ...]:
        """The labels of the constraints active at the optimum (nonzero multipliers)."""
        if self.multipliers is None:
            return ()
        labels = self.problem.labels
        return tuple(labels[i] for i in np.flatnonzero(self.multipliers))


def _arms(
    biases: Any, jacobians: Any, wrench: Any
) -> tuple[Sequence[FloatArray], Sequence[FloatArray], FloatArray, bool]:
    """Biases, Jacobians and ``F_o``; the last item says whether finiteness is checked."""
    fast = unchecked_arm_arrays(biases, jacobians)
    if (
        fast is not None
        and type(wrench) is np.ndarray
        and wrench.dtype is _F64
        and wrench.shape == _SHAPE6
    ):
        return fast[0], fast[1], wrench, False
    bs, js = arm_arrays(biases, jacobians, batch=False)
    return bs, js, vector(wrench, 6, "wrench"), True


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


_SEGMENTS: dict[tuple[int, ...], tuple[tuple[str, int, int], ...]] = {}


def _torque_segments(sizes: tuple[int, ...]) -> tuple[tuple[str, int, int], ...]:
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


def distribute(
    biases: Any,
    jacobians: Any,
    wrench: ArrayLike,
    *,
    torque_limits: Any,
    internal_bounds: Any = None,
    friction: Any = None,
    weights: Any = None,
    offsets: ArrayLike | None = None,
    solver: str = "daqp",
) -> Distribution:
    """The energy-optimal distribution of ``F_o`` over N ≥ 2 arms, under limits.

    Args:
        biases: ``B_k`` ``(n_k,)`` [N m], one per arm.
        jacobians: ``J_k`` ``(6, n_k)``, world-aligned at the end-effectors.
        wrench: ``F_o`` ``(6,)`` [N, N m], the object's wrench on the arms at its
            reference point.
        torque_limits: per arm, ``|τ_k| ≤ limit``: an array ``(n_k,)`` [N m] (inf for a
            free joint), a scalar, an object with an ``effort_limit`` attribute (an
            :class:`~tandem.robots.ArmModel`, whose URDF gives the limits), or None for
            an unlimited arm. None for the whole argument means no torque limits.
        internal_bounds: ``(lower, upper)``, each broadcastable to ``(N, 6)`` (±inf or
            None for no bound), on each arm's internal wrench ``(I − W⁺W) F``,
            world-aligned at its grasp point [N, N m]: e.g. a minimum grip along the line
            between two grasps, or a ceiling on the squeeze.
        friction: per arm a :class:`~tandem.load.limits.FrictionCone` or None.
        weights: per arm an SPD ``(n_k, n_k)`` matrix or positive scalar ``Q_k``; None
            for ``Σ |τ_k|²``.
        offsets: ``(N, 3)`` grasp points relative to the reference point, world frame
            [m] (eq 29); None for ``W = [I6 …]``.
        solver: ``"daqp"`` (the default, called directly) or a name in
            ``qpsolvers.available_solvers``.

    Returns:
        The :class:`Distribution`. With no constraint at all it is the closed form
        ``y = −H⁻¹ g`` and no solver runs.

    Raises:
        InfeasibleDistribution: no distribution meets the constraints; ``violated``
            names the limit broken most, e.g. ``"torque_limits[0][3]"``, and
            ``problem`` is the QP.
        SingularityError: the optimum is not unique (some internal wrench changes no
            torque: the Jacobians are singular along it).
        ShapeError, NonFiniteError, InputError: bad inputs.
    """
    if (
        _distribute2 is not None
        and solver == "daqp"
        and offsets is None
        and weights is None
        and internal_bounds is None
        and friction is None
    ):
        fast = _two_arms(biases, jacobians, wrench, torque_limits)
        if fast is not None:
            return fast
    bs, js, f_o, checked = _arms(biases, jacobians, wrench)
    arms = len(bs)
    geo = geometry(offsets, arms)
    sizes = tuple([b.shape[0] for b in bs])
    qs = None if weights is None else arm_weights(weights, sizes, batch=False)
    limits = None if torque_limits is None else parse_torque_limits(torque_limits, sizes)
    bounds = None if internal_bounds is None else parse_internal_bounds(internal_bounds, arms)
    cones = friction_cones(friction, arms)
    if solver != "daqp":
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise InputError(
                f"unknown solver {solver!r}; available: {', '.join(qpsolvers.available_solvers)}"
            )

    c, g_rows, q_block, hessian, gradient, share = _objective(geo, bs, js, f_o, qs, sizes)
    offset = float(c @ (c if q_block is None else q_block @ c))
    if not math.isfinite(offset):  # every NaN or inf of B, J or F_o reaches c
        if not checked:
            arm_arrays(biases, jacobians, batch=False)
            vector(wrench, 6, "wrench")
        raise NonFiniteError("the inputs are too large: the distribution QP overflows")
    if cones or bounds is not None or (limits is not None and limits[1] is None):
        a_mat, lower, upper, segments, components = _constraints(
            geo, f_o, c, g_rows, sizes, limits, bounds, cones
        )
    elif limits is not None and limits[1] is not None:
        # the common case: torque limits on every arm and nothing else
        joined = limits[1]
        a_mat, lower, upper = g_rows, c - joined, c + joined
        segments, components = _torque_segments(sizes), ()
    else:
        a_mat = lower = upper = None
        segments, components = (), ()
    problem = DistributionProblem(
        hessian,
        gradient,
        np.zeros((0, gradient.shape[0])) if a_mat is None else a_mat,
        _NO_BOUNDS if lower is None else lower,
        _NO_BOUNDS if upper is None else upper,
        f_o.copy(),
        geo.pseudo_inverse,
        geo.basis,
        offset,
        segments,
        components,
    )

    # --- solve ----------------------------------------------------------------------
    multipliers = None
    found = True
    if a_mat is None:
        name = "closed form"
        t0 = time.perf_counter()
        y = _closed_form(hessian, gradient)
        solve_time = time.perf_counter() - t0
    elif solver == "daqp":
        name = "daqp"
        y, found, solve_time, multipliers = _daqp(problem)
    else:
        name = solver
        y, found, solve_time = _solve_qpsolvers(problem, solver)
    if not found:
        y = np.full(gradient.shape[0], np.nan)

    # --- the result -----------------------------------------------------------------
    tau = c - g_rows @ y
    energy = float(tau @ tau) if q_block is None else float(tau @ q_block @ tau)
    internal = (geo.basis @ y).reshape(arms, 6)
    if share is not None:  # offsets=None: every arm's part of W⁺F_o is F_o / N
        wrenches = internal + share
        torques = [tau[: sizes[0]], tau[sizes[0] :]] if arms == 2 else _split(tau, sizes)
    else:
        wrenches = internal + problem.particular
        torques = _split(tau, sizes)
    return Distribution(wrenches, torques, energy, found, solve_time, name, problem, multipliers)


_NO_BOUNDS = np.zeros(0)
_empty = np.empty


def _two_arms(biases: Any, jacobians: Any, wrench: Any, torque_limits: Any) -> Distribution | None:
    """:func:`distribute` for the common case, assembled in C; None for any other case.

    Two arms, ``W = [I6 I6]``, no weights, torque limits on both arms (arrays or
    ArmModels) and nothing else. It builds the same QP as the general path
    (``F_1 = F_o/2 + y``, ``F_2 = F_o/2 − y``; see :func:`_objective` and
    :func:`_constraints`). Whatever does not fit the kernels exactly (other types, other
    layouts, non-finite values, negative limits) returns None, and the general path
    validates it and raises the proper error.
    """
    assert _distribute2 is not None and _distribute2_finish is not None
    try:
        b1, b2 = biases
        j1, j2 = jacobians
        l1, l2 = torque_limits
        l1 = getattr(l1, "effort_limit", l1)
        l2 = getattr(l2, "effort_limit", l2)
        n = b1.shape[0] + b2.shape[0]
    except (AttributeError, TypeError, ValueError, IndexError):
        return None
    c, g_rows, hessian, gradient = _empty(n), _empty((n, 6)), _empty((6, 6)), _empty(6)
    lower, upper = _empty(n), _empty(n)
    offset = _distribute2(
        b1, b2, j1, j2, wrench, l1, l2, c, g_rows, hessian, gradient, lower, upper
    )
    if offset is None:
        return None
    geo = geometry(None, 2)
    sizes = (b1.shape[0], b2.shape[0])
    problem = DistributionProblem(
        hessian, gradient, g_rows, lower, upper, wrench.copy(), geo.pseudo_inverse, geo.basis,
        offset, _torque_segments(sizes),
    )  # fmt: skip
    y, found, solve_time, multipliers = _daqp(problem)
    if not found:
        y = np.full(6, np.nan)
    tau, wrenches = _empty(n), _empty((2, 6))
    energy = _distribute2_finish(c, g_rows, y, wrench, tau, wrenches)
    if energy is None:  # pragma: no cover - the layouts were checked above
        return None
    torques = [tau[: sizes[0]], tau[sizes[0] :]]
    return Distribution(wrenches, torques, energy, found, solve_time, "daqp", problem, multipliers)


def _daqp(problem: DistributionProblem) -> tuple[FloatArray, bool, float, FloatArray | None]:
    """``(y, found, solve_time, multipliers)`` from DAQP, raising on infeasibility.

    DAQP answers "infeasible" (−1) and "not convex" (−5) definitively. Its other failures
    (an over-determined initial active set (−6), as with equal lower and upper bounds,
    cycling, the iteration limit) say nothing about the problem, so quadprog, through
    qpsolvers, settles those cases: it finds the optimum or names the broken limit.
    """
    t0 = _clock()
    y, _, exitflag, info = _solve_daqp(
        problem.hessian, problem.gradient, problem.constraints, problem.upper, problem.lower,
        eps_prox=0,
    )  # fmt: skip
    solve_time = _clock() - t0
    if exitflag > 0:
        return y, True, solve_time, info["lam"]
    if exitflag == _DAQP_INFEASIBLE:
        raise infeasible(problem)
    if exitflag == _DAQP_NONCONVEX:
        raise _singular()
    y, found, more_time = _solve_qpsolvers(problem, "quadprog")
    return y, found, solve_time + more_time, None


def _split(tau: FloatArray, sizes: Sequence[int]) -> list[FloatArray]:
    return np.split(tau, np.cumsum(sizes[:-1]))


def _objective(
    geo: Geometry,
    bs: Sequence[FloatArray],
    js: Sequence[FloatArray],
    f_o: FloatArray,
    qs: Sequence[FloatArray] | None,
    sizes: tuple[int, ...],
) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray, FloatArray, FloatArray | None]:
    """``(c, G, Q, H, g, share)``: ``τ = c − G y``, ``H = GᵀQG``, ``g = −GᵀQc``.

    ``Q`` is None for identities; ``share`` is ``F_o / N``, every arm's part of
    ``W⁺F_o``, when ``offsets=None`` (None otherwise).
    """
    share = None
    if geo.offsets is None:
        # every arm's part of W⁺F_o is F_o / N: one product for all arms
        share = f_o * (1.0 / geo.arms)
        jt = _concat([j.T for j in js])
        c = _concat(bs) - jt @ share
        signs = _star_signs(geo.arms, sizes)
        g_rows = jt * signs if geo.arms == 2 else np.tile(jt, (1, geo.arms - 1)) * signs
    else:
        particular = (geo.pseudo_inverse @ f_o).reshape(geo.arms, 6)
        c = _concat([b - p @ j for b, p, j in zip(bs, particular, js, strict=True)])
        g_rows = _concat([j.T @ geo.basis[6 * k : 6 * k + 6] for k, j in enumerate(js)])
    if qs is None:
        return c, g_rows, None, g_rows.T @ g_rows, -(c @ g_rows), share
    q_block = _block_diagonal(qs)
    return c, g_rows, q_block, g_rows.T @ q_block @ g_rows, -((q_block @ c) @ g_rows), share


def _constraints(
    geo: Geometry,
    f_o: FloatArray,
    c: FloatArray,
    g_rows: FloatArray,
    sizes: Sequence[int],
    limits: tuple[list[FloatArray | None], FloatArray | None] | None,
    bounds: tuple[FloatArray, FloatArray] | None,
    cones: list[tuple[int, FloatArray, FloatArray, FloatArray]],
) -> tuple[
    FloatArray | None,
    FloatArray | None,
    FloatArray | None,
    tuple[tuple[str, int, int], ...],
    tuple[int, ...],
]:
    """``(A, lower, upper, segments, internal components)`` of every constraint row."""
    segments: list[tuple[str, int, int]] = []
    mats: list[FloatArray] = []
    lows: list[FloatArray] = []
    highs: list[FloatArray] = []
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
        low, high = (b.reshape(-1) for b in bounds)
        bounded = np.flatnonzero(np.isfinite(low) | np.isfinite(high))
        if bounded.size:
            components = tuple(int(i) for i in bounded)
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
        return None, None, None, (), ()
    return _concat(mats), _concat(lows), _concat(highs), tuple(segments), components


def _closed_form(hessian: FloatArray, gradient: FloatArray) -> FloatArray:
    """``y = −H⁻¹ g``, the unconstrained optimum; a singular ``H`` is refused."""
    try:
        chol = np.linalg.cholesky(hessian)
    except np.linalg.LinAlgError:
        raise _singular() from None
    if float(np.min(np.diag(chol))) ** 2 <= 1e-12 * float(np.max(np.diag(hessian))):
        raise _singular()
    return np.linalg.solve(chol.T, np.linalg.solve(chol, -gradient))


def _singular() -> SingularityError:
    return SingularityError(
        "the distribution is not unique: some internal wrench changes no joint torque (the "
        "Jacobians are singular along it), so the QP's Hessian is singular"
    )


def _solve_qpsolvers(problem: DistributionProblem, solver: str) -> tuple[FloatArray, bool, float]:
    """Solve through :func:`qpsolvers.solve_problem`; raise if the problem is infeasible."""
    import qpsolvers

    try:
        np.linalg.cholesky(problem.hessian)
    except np.linalg.LinAlgError:
        raise _singular() from None
    t0 = time.perf_counter()
    solution = qpsolvers.solve_problem(problem.to_qpsolvers(), solver=solver)
    solve_time = time.perf_counter() - t0
    if solution.found and solution.x is not None:
        return np.asarray(solution.x, dtype=np.float64), True, solve_time
    broken = violations(problem)
    if broken:
        raise infeasible(problem, broken)
    return np.full(problem.gradient.shape[0], np.nan), False, solve_time
