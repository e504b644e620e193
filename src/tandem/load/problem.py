"""The QP behind :func:`tandem.load.distribute`, kept for inspection and diagnosis.

In the internal coordinates ``y`` (``F = W⁺F_o + Z y``) the distribution problem is

    minimise ½ yᵀ H y + gᵀ y    subject to    lower ≤ A y ≤ upper

and its energy is ``2 (½ yᵀHy + gᵀy) + energy_offset``. When it has no solution,
:func:`violations` finds which constraints are to blame: an elastic LP allows every row a
slack and minimises their sum, and the rows left with a positive
slack are the ones that cannot all hold. Each slack is in its row's own unit (N m for a
torque limit, N or N m for an internal bound, N for a friction row).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray
from tandem.errors import InfeasibleDistribution
from tandem.load.limits import NO_BOUND

if TYPE_CHECKING:
    import qpsolvers

__all__ = ["DistributionProblem", "infeasible", "trusted_problem", "violations"]

Segments = tuple[tuple[str, int, int], ...]
"""The constraint rows' blocks in order, ``(kind, arm, count)``."""


@dataclass(kw_only=True, eq=False, slots=True)
class DistributionProblem:
    """The QP :func:`~tandem.load.distribute` solves, in the internal coordinates ``y``.

    Built by :func:`~tandem.load.build_distribution` (which validates every input),
    solved by :func:`~tandem.load.solve_distribution`. Constructed by keyword only.

    Attributes:
        hessian: ``H = GᵀQG`` ``(m, m)``, ``m = 6(N−1)``.
        gradient: ``g = −GᵀQc`` ``(m,)``.
        constraints: ``A`` ``(rows, m)``.
        lower, upper: ``(rows,)``; magnitudes of 1e30 mean "no bound".
        wrench: ``F_o`` ``(6,)`` [N, N m] (the problem's own copy).
        pseudo_inverse: ``W⁺`` ``(6N, 6)``; :attr:`particular` is ``W⁺ F_o``.
        basis: ``Z`` ``(6N, m)``, the star basis of null(W).
        energy_offset: ``Σ_k c_kᵀ Q_k c_k`` [N² m²], the energy at ``y = 0``.
        torques_at_zero: ``c`` ``(Σ n_k,)`` [N m], the stacked torques at ``y = 0``
            (eq 32, 33 with ``F = W⁺F_o``).
        torque_map: ``G`` ``(Σ n_k, m)``, so that ``τ = c − G y``.
        torque_weight: the block-diagonal ``Q`` ``(Σ n_k, Σ n_k)``, or None for ``Q = I``.
        sizes: the joint counts ``(n_1, …, n_N)``.
        segments: the row blocks in order, ``(kind, arm, count)``, kind ``"torque"``,
            ``"internal"`` or ``"friction"``; :attr:`labels` names every row.
        internal_components: for the ``"internal"`` rows, the flat index ``6 k + i`` of
            the bounded component i of arm k.
        even_share: True when ``W = [I6 I6]`` for two arms with ``Q = I`` (then
            ``W⁺F_o = [F_o/2; F_o/2]`` and the two-arm kernel finishes the solution).
    """

    hessian: FloatArray
    gradient: FloatArray
    constraints: FloatArray
    lower: FloatArray
    upper: FloatArray
    wrench: FloatArray
    pseudo_inverse: FloatArray
    basis: FloatArray
    energy_offset: float
    torques_at_zero: FloatArray
    torque_map: FloatArray
    torque_weight: FloatArray | None = None
    sizes: tuple[int, ...]
    segments: Segments
    internal_components: tuple[int, ...] = ()
    even_share: bool = False

    @property
    def particular(self) -> FloatArray:
        """``W⁺ F_o`` as ``(N, 6)``: the distribution at ``y = 0``, with no internal part."""
        return (self.pseudo_inverse @ self.wrench).reshape(-1, 6)

    @property
    def labels(self) -> tuple[str, ...]:
        """One name per constraint row, e.g. ``"torque_limits[0][3]"``."""
        out: list[str] = []
        internal = iter(self.internal_components)
        for kind, arm, count in self.segments:
            if kind == "torque":
                out += [f"torque_limits[{arm}][{j}]" for j in range(count)]
            elif kind == "internal":
                for flat in (next(internal) for _ in range(count)):
                    out.append(f"internal_bounds[{flat // 6}][{flat % 6}]")
            else:
                out += [f"friction[{arm}].facets[{j}]" for j in range(count - 1)]
                out.append(f"friction[{arm}].min_normal")
        return tuple(out)

    def wrenches(self, coordinates: ArrayLike) -> FloatArray:
        """``F = W⁺F_o + Z y`` as ``(N, 6)``."""
        y = np.asarray(coordinates, dtype=np.float64)
        particular = self.particular
        return particular + (self.basis @ y).reshape(particular.shape)

    def energy(self, coordinates: ArrayLike) -> float:
        """``Σ_k τ_kᵀ Q_k τ_k`` [N² m²] at ``y``."""
        y = np.asarray(coordinates, dtype=np.float64)
        return float(y @ self.hessian @ y + 2.0 * self.gradient @ y + self.energy_offset)

    def to_qpsolvers(self) -> qpsolvers.Problem:
        """The same QP as a :class:`qpsolvers.Problem`, in its ``G y ≤ h`` form."""
        import qpsolvers

        upper = self.upper < NO_BOUND
        lower = self.lower > -NO_BOUND
        g_mat = np.vstack([self.constraints[upper], -self.constraints[lower]])
        h = np.concatenate([self.upper[upper], -self.lower[lower]])
        if g_mat.shape[0] == 0:
            return qpsolvers.Problem(self.hessian, self.gradient)
        return qpsolvers.Problem(self.hessian, self.gradient, g_mat, h)


_new = object.__new__


def trusted_problem(
    hessian: FloatArray,
    gradient: FloatArray,
    constraints: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    wrench: FloatArray,
    pseudo_inverse: FloatArray,
    basis: FloatArray,
    energy_offset: float,
    torques_at_zero: FloatArray,
    torque_map: FloatArray,
    torque_weight: FloatArray | None,
    sizes: tuple[int, ...],
    segments: Segments,
    internal_components: tuple[int, ...],
    even_share: bool,
) -> DistributionProblem:
    """A :class:`DistributionProblem` from parts its builder has already checked.

    The builder's form of the keyword constructor (the same fields, in their order): it
    sets the slots directly, without the keyword call's cost on a 1 kHz path.
    """
    problem = _new(DistributionProblem)
    problem.hessian = hessian
    problem.gradient = gradient
    problem.constraints = constraints
    problem.lower = lower
    problem.upper = upper
    problem.wrench = wrench
    problem.pseudo_inverse = pseudo_inverse
    problem.basis = basis
    problem.energy_offset = energy_offset
    problem.torques_at_zero = torques_at_zero
    problem.torque_map = torque_map
    problem.torque_weight = torque_weight
    problem.sizes = sizes
    problem.segments = segments
    problem.internal_components = internal_components
    problem.even_share = even_share
    return problem


def _elastic(problem: DistributionProblem) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(y, slack, size)`` of the L1 elastic LP: every row may break by its slack."""
    from scipy.optimize import linprog

    a = problem.constraints
    rows, m = a.shape
    has_low = problem.lower > -NO_BOUND
    has_high = problem.upper < NO_BOUND
    eye = np.eye(rows)
    # variables [y, s_low, s_high]; A y + s_low ≥ lower and A y − s_high ≤ upper
    a_ub = np.vstack(
        [
            np.hstack([-a[has_low], -eye[has_low], np.zeros((int(has_low.sum()), rows))]),
            np.hstack([a[has_high], np.zeros((int(has_high.sum()), rows)), -eye[has_high]]),
        ]
    )
    b_ub = np.concatenate([-problem.lower[has_low], problem.upper[has_high]])
    cost = np.concatenate([np.zeros(m), np.ones(2 * rows)])
    bounds = [(None, None)] * m + [(0.0, None)] * (2 * rows)
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:  # pragma: no cover (the elastic LP is always feasible and bounded)
        raise InfeasibleDistribution(
            f"the elastic LP that locates the violated limits failed ({res.message}); "
            "the problem is too badly scaled to diagnose",
            problem=problem,
            violated=problem.labels[0] if problem.labels else None,
        )
    slack = res.x[m : m + rows] + res.x[m + rows :]
    size = np.maximum(
        np.where(has_low, np.abs(problem.lower), 0.0),
        np.where(has_high, np.abs(problem.upper), 0.0),
    )
    return res.x[:m], slack, size


def violations(problem: DistributionProblem) -> list[tuple[str, float]]:
    """The rows that cannot all hold, ``(label, violation)``, largest first.

    The violations are those of the distribution that minimises their sum (an L1
    elastic LP), each in its row's unit. Empty when the constraints are feasible.
    """
    if problem.constraints.shape[0] == 0:
        return []
    _, slack, size = _elastic(problem)
    bad = np.flatnonzero(slack > 1e-7 * (1.0 + size))
    labels = problem.labels
    order = bad[np.argsort(-slack[bad], kind="stable")]
    return [(labels[i], float(slack[i])) for i in order]


def tightest(problem: DistributionProblem) -> tuple[str, float]:
    """The row with the least margin at the elastic LP's point, ``(label, margin)``."""
    y, _, size = _elastic(problem)
    ay = problem.constraints @ y
    with np.errstate(invalid="ignore"):  # ±1e30 bounds give huge, finite margins
        margin = np.minimum(ay - problem.lower, problem.upper - ay) / (1.0 + size)
    i = int(np.argmin(margin))
    return problem.labels[i], float(min(ay[i] - problem.lower[i], problem.upper[i] - ay[i]))


def infeasible(
    problem: DistributionProblem, found: list[tuple[str, float]] | None = None
) -> InfeasibleDistribution:
    """The :class:`InfeasibleDistribution` for ``problem``, naming the violated limits.

    When the elastic LP finds every limit met (to 1e-7 of its size) although a solver
    declared the problem infeasible, the limits leave no room: the error then names the
    row with the least margin.
    """
    if found is None:
        found = violations(problem)
    if not found:
        label, margin = tightest(problem)
        return InfeasibleDistribution(
            "no solver found a distribution, and the constraints hold only at their "
            f"boundary: {label} is met with a margin of {margin:.3g} (torque limits in N m, "
            "internal bounds in N or N m, friction rows in N); relax it",
            problem=problem,
            violated=label,
        )
    listed = "; ".join(f"{label} by {amount:.3g}" for label, amount in found[:4])
    more = f" (and {len(found) - 4} more)" if len(found) > 4 else ""
    return InfeasibleDistribution(
        "no wrench distribution satisfies the constraints; the least violation breaks "
        f"{listed}{more} (torque limits in N m, internal bounds in N or N m, friction rows in N)",
        problem=problem,
        violated=found[0][0],
    )
