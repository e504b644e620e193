"""The full constrained load distribution: build the QP, then solve it.

:func:`build_distribution` (in :mod:`tandem.load.build`) validates the inputs and
assembles the QP in the internal coordinates ``y`` (``F = W⁺F_o + Z y``), a
:class:`~tandem.load.problem.DistributionProblem`. :func:`solve_distribution` solves it
and returns a :class:`Distribution`. :func:`distribute` does both in one call. DAQP
solves through its own API (qpsolvers is the declared solver layer; any of its solvers
can be named instead).

**One failure channel: exceptions.** A :class:`Distribution` is always a solution
(``found`` is always True; the attribute is kept for qpsolvers-style code): every
failure raises a :class:`~tandem.errors.TandemError`, never a result with NaN.

* :class:`~tandem.errors.InfeasibleDistribution`: no distribution meets the limits.
  ``violated`` names the limit broken most (or, when the limits can only just be met
  and no solver finds the point, the one with the least margin); ``problem`` is the QP.
* :class:`~tandem.errors.SingularityError`: the optimum is not unique.
* :class:`~tandem.errors.InputError` and its subclasses: bad inputs, a solver that is
  not installed.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import daqp
import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, shown
from tandem._native import kernel
from tandem.errors import InputError, SingularityError
from tandem.load._inputs import PerArm, TorqueLimitsArg, WeightsArg
from tandem.load.build import general_problem, two_arm_problem
from tandem.load.limits import FrictionArg, InternalBoundsArg
from tandem.load.problem import DistributionProblem, infeasible, violations

__all__ = ["Distribution", "distribute", "solve_distribution"]

_DAQP_INFEASIBLE = -1
_DAQP_NONCONVEX = -5
_distribute2_finish = kernel("distribute2_finish")
# bound once: DAQP and the clock are called on every solve of a 1 kHz loop
_daqp_solve = daqp.solve
_clock = time.perf_counter


@dataclass(eq=False, slots=True)
class Distribution:
    """The result of :func:`solve_distribution` (and :func:`distribute`).

    Attributes:
        wrenches: ``(N, 6)`` [N, N m], what the object exerts on each end-effector,
            world-aligned at the grasp points; ``W F = F_o``.
        torques: ``[τ_1, …, τ_N]`` [N m] (eq 32, 33).
        energy: ``Σ_k τ_kᵀ Q_k τ_k`` [N² m²].
        found: always True: a failure raises instead (see the module docstring).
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


def distribute(
    biases: PerArm,
    jacobians: PerArm,
    wrench: ArrayLike,
    *,
    torque_limits: TorqueLimitsArg,
    internal_bounds: InternalBoundsArg = None,
    friction: FrictionArg = None,
    weights: WeightsArg = None,
    offsets: ArrayLike | None = None,
    solver: str = "daqp",
) -> Distribution:
    """The energy-optimal distribution of ``F_o`` over N ≥ 2 arms, under limits.

    ``solve_distribution(build_distribution(...), solver=solver)`` in one call.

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
        ShapeError, NonFiniteError, InputError: bad inputs, an unknown solver.
    """
    if type(solver) is not str or solver != "daqp":  # an array compares elementwise
        _check_solver(solver)  # before the work of building
    if internal_bounds is None and friction is None and weights is None and offsets is None:
        # the 1 kHz case, without the keyword hops of build_distribution (same problem)
        fast = two_arm_problem(biases, jacobians, wrench, torque_limits)
        if fast is not None and solver == "daqp" and torque_limits is not None:
            return _solve_daqp(fast)
        if fast is not None:  # without limits it has no rows: the closed form
            return _solve(fast, solver)
    problem = general_problem(
        biases, jacobians, wrench, torque_limits, internal_bounds, friction, weights, offsets
    )
    return _solve(problem, solver)


def solve_distribution(problem: DistributionProblem, *, solver: str = "daqp") -> Distribution:
    """Solve a :class:`~tandem.load.problem.DistributionProblem` (from
    :func:`~tandem.load.build_distribution`).

    Args:
        problem: the QP; it is not modified.
        solver: ``"daqp"`` (the default, called directly) or a name in
            ``qpsolvers.available_solvers``. A problem without constraint rows is solved
            in closed form, ``y = −H⁻¹ g``, whatever the solver.

    Returns:
        The :class:`Distribution` (``found`` is True: failures raise).

    Raises:
        InfeasibleDistribution: no distribution meets the constraints (``violated``,
            ``problem``).
        SingularityError: the optimum is not unique (a singular reduced Hessian).
        InputError: an unknown solver.
    """
    if type(solver) is not str or solver != "daqp":
        _check_solver(solver)
    return _solve(problem, solver)


def _solve(problem: DistributionProblem, solver: str) -> Distribution:
    """:func:`solve_distribution` for a solver name already checked."""
    if problem.constraints.shape[0] == 0:
        t0 = _clock()
        y = _closed_form(problem.hessian, problem.gradient)
        return _finish(problem, y, _clock() - t0, "closed form", None)
    if solver == "daqp":
        return _solve_daqp(problem)
    y, solve_time = _solve_qpsolvers(problem, solver)
    return _finish(problem, y, solve_time, solver, None)


def _solve_daqp(problem: DistributionProblem) -> Distribution:
    """The problem (with constraint rows) solved by DAQP, raising on infeasibility.

    DAQP answers "infeasible" (−1) and "not convex" (−5) definitively, but the first
    only when the elastic LP agrees. Its other failures (an over-determined initial
    active set (−6), as with equal lower and upper bounds, cycling, the iteration limit)
    say nothing about the problem, so quadprog, through qpsolvers, settles those cases:
    it finds the optimum or the failure is named.
    """
    t0 = _clock()
    y, _, exitflag, info = _daqp_solve(
        problem.hessian, problem.gradient, problem.constraints, problem.upper, problem.lower,
        eps_prox=0,
    )  # fmt: skip
    solve_time = _clock() - t0
    if exitflag > 0:
        out = _distribution(problem, y, solve_time, "daqp", info["lam"])
        return _finish(problem, y, solve_time, "daqp", None) if out is None else out
    if exitflag == _DAQP_NONCONVEX:
        raise _singular()
    if exitflag == _DAQP_INFEASIBLE:
        broken = violations(problem)
        if broken:
            raise infeasible(problem, broken)
    y, more_time = _solve_qpsolvers(problem, "quadprog")
    return _finish(problem, y, solve_time + more_time, "daqp", None)


def _finish(
    problem: DistributionProblem,
    y: FloatArray,
    solve_time: float,
    solver: str,
    multipliers: FloatArray | None,
) -> Distribution:
    """The :class:`Distribution` at ``y``; when it is not finite (a solver's numerical
    failure), DAQP's answer is settled by quadprog and any other is infeasible."""
    out = _distribution(problem, y, solve_time, solver, multipliers)
    if out is None and solver == "daqp":  # DAQP claimed an optimum that is not finite
        y, more_time = _solve_qpsolvers(problem, "quadprog")
        out = _distribution(problem, y, solve_time + more_time, "quadprog", None)
    if out is None:
        raise infeasible(problem)
    return out


def _distribution(
    problem: DistributionProblem,
    y: FloatArray,
    solve_time: float,
    solver: str,
    multipliers: FloatArray | None,
) -> Distribution | None:
    """Torques (``τ = c − G y``), wrenches (``W⁺F_o + Z y``) and energy at ``y``.

    None when any of them is not finite (a solver's numerical failure).
    """
    if problem.even_share and _distribute2_finish is not None:
        done = _distribute2_finish(
            problem.torques_at_zero, problem.torque_map, y, problem.wrench, problem.sizes, np.empty
        )
        if done is not None:  # else not its layout, or not finite: decided below
            energy, tau1, tau2, wrenches = done
            return Distribution(
                wrenches, [tau1, tau2], energy, True, solve_time, solver, problem, multipliers
            )
    c, sizes = problem.torques_at_zero, problem.sizes
    with np.errstate(over="ignore", invalid="ignore"):  # a non-finite y: None, below
        tau = c - problem.torque_map @ y
        weight = problem.torque_weight
        energy = float(tau @ tau) if weight is None else float(tau @ weight @ tau)
        wrenches = problem.wrenches(y)
    if energy - energy != 0.0 or not np.isfinite(wrenches).all():  # NaN or inf
        return None
    torques = _split(tau, sizes)
    return Distribution(wrenches, torques, energy, True, solve_time, solver, problem, multipliers)


def _check_solver(solver: str) -> None:
    import qpsolvers

    if not isinstance(solver, str) or solver not in qpsolvers.available_solvers:
        raise InputError(
            f"unknown solver {shown(solver)}; available: {', '.join(qpsolvers.available_solvers)}"
        )


def _split(tau: FloatArray, sizes: Sequence[int]) -> list[FloatArray]:
    """``τ`` cut into the arms' torques (views), ``sizes`` joints each."""
    out = []
    start = 0
    for n in sizes:
        out.append(tau[start : start + n])
        start += n
    return out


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


def _solve_qpsolvers(problem: DistributionProblem, solver: str) -> tuple[FloatArray, float]:
    """``(y, solve_time)`` through :func:`qpsolvers.solve_problem`, or a tandem error.

    A failed solve (or one that raises qpsolvers' own errors) is settled by the elastic
    LP: the violated limits, or the limit with the least margin.
    """
    import qpsolvers

    try:
        np.linalg.cholesky(problem.hessian)
    except np.linalg.LinAlgError:
        raise _singular() from None
    t0 = _clock()
    try:
        solution = qpsolvers.solve_problem(problem.to_qpsolvers(), solver=solver)
    except (qpsolvers.ProblemError, qpsolvers.SolverError, ValueError):
        solution = None  # e.g. quadprog's "constraints are inconsistent"
    solve_time = _clock() - t0
    if solution is not None and solution.found and solution.x is not None:
        y = np.asarray(solution.x, dtype=np.float64)
        if np.isfinite(y).all():
            return y, solve_time
    raise infeasible(problem)
