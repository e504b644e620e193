"""When a ``paper`` run stops early (growth, the wall clock), and what its results then say.

One home for both paper engines (two arms, :mod:`tandem.sim.paper.loop`; N arms and an
object, :mod:`tandem.sim.star.loop`) and the batched runs (:mod:`tandem.sim.paper.batch`):

* **divergence is growth**: the run stops when an entry of the state grows past
  ``Solver.divergence_limit`` times the run's own scale (:func:`run_scale`: the largest
  of 1, the initial state's entries and the set points), so a run that starts fast and
  decays has not diverged; :func:`grew` says which entry grew, from what;
* **the wall-clock budget**: the run stops when ``Solver.wall_budget`` runs out
  (:func:`out_of_time`), its samples so far kept;
* :class:`Watch` is the terminal event that watches both, :func:`solve_watched` the
  integration under it, and :func:`stop_summary` the summary's fields that say whether
  and why a run stopped (``diverged``, ``incomplete``, ``stop_reason``; the verdict is
  then ``diverged`` or ``stopped``, :func:`tandem.results.verdict_of`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from tandem._checks import FloatArray
from tandem.errors import SimulationError

if TYPE_CHECKING:
    from tandem.sim.paper.loop import Solver

__all__ = ["Watch", "grew", "out_of_time", "run_scale", "solve_watched", "stop_summary"]

Stop = tuple[float, FloatArray]
"""Where a run stopped: the event's time [s] and the state there."""


def run_scale(y0: FloatArray, *set_points: ArrayLike) -> float:
    """The run's own scale: the largest of 1, the initial state's entries and the set
    points (the divergence check measures growth from it)."""
    points = [np.abs(np.asarray(p, dtype=float)) for p in (y0, *set_points)]
    return max(1.0, *(float(p.max()) for p in points if p.size))


class Watch:
    """The terminal event of a run: the state grew past ``limit`` (divergence), or the
    wall-clock budget ran out. Once out of time it is ``t_ok − t``, with ``t_ok`` the last
    time it was evaluated in time: the event's root is then the last step's start, so
    the samples up to there are kept."""

    def __init__(self, limit: float, wall_budget: float) -> None:
        self.limit = limit
        self.budget = wall_budget
        self.deadline = time.perf_counter() + wall_budget
        self.out_of_time = False
        self.t_ok = -math.inf
        self.terminal = True

    def check_clock(self) -> bool:
        """True (and latched) once the wall-clock budget has run out."""
        if not self.out_of_time and time.perf_counter() > self.deadline:
            self.out_of_time = True
        return self.out_of_time

    def __call__(self, t: float, y: FloatArray) -> float:
        if self.check_clock():
            return min(self.t_ok - t, 0.0)
        self.t_ok = max(self.t_ok, t)
        size = float(np.abs(y).max())
        return self.limit - size if math.isfinite(size) else -1.0


def solve_watched(
    rhs: Callable[[float, FloatArray], FloatArray],
    span: tuple[float, float],
    y0: FloatArray,
    solver: Solver,
    watch: Watch,
    *,
    t_eval: FloatArray | None = None,
    where: str = "",
) -> tuple[Any, Stop | None]:
    """``solve_ivp`` under ``watch``: the solution, and where the run stopped (None when
    it reached the end of ``span``). ``where`` goes into the message of a failure.

    Raises:
        SimulationError: the integrator failed.
    """
    sol = solve_ivp(
        rhs, span, y0, method=solver.method, t_eval=t_eval, rtol=solver.rtol,
        atol=solver.atol, events=watch,
    )  # fmt: skip
    if sol.status == -1:
        raise SimulationError(f"the integrator failed{where}: {sol.message}")
    if sol.status != 1:
        return sol, None
    return sol, (float(sol.t_events[0][0]), np.asarray(sol.y_events[0][0], dtype=float))


def grew(
    y0: FloatArray, y_beyond: FloatArray, limit: float, t_last: float, name: Callable[[int], str]
) -> str:
    """One sentence: which entry of the state grew past ``limit`` (in ``y_beyond``, the
    first state beyond it), from what, and where the run stopped (its last sample).
    ``name(index)`` says what the state's entry ``index`` is ("the leader's velocity 0")."""
    index = int(np.argmax(np.nan_to_num(np.abs(y_beyond), nan=np.inf)))
    return (
        f"the state diverged: {name(index)} grew from {float(abs(y0[index])):.3g} past "
        f"{limit:.3g} (the divergence limit times the run's scale); the run stopped at "
        f"t = {t_last:.6g} s"
    )


def out_of_time(t_last: float, budget: float) -> str:
    """The stop reason of a run whose wall-clock budget ran out."""
    return f"stopped at t = {t_last:.6g} s: the wall-clock budget of {budget:g} s ran out"


def stop_summary(
    diverged: bool, stop_reason: str | None, wall_budget: float
) -> dict[str, bool | str | float | None]:
    """The summary's fields that say whether and why the run stopped early: an
    ``incomplete`` run (diverged or out of time) has a ``stop_reason``, and cannot pass."""
    return {
        "diverged": diverged,
        "incomplete": stop_reason is not None,
        "stop_reason": stop_reason,
        "wall_budget": wall_budget,
    }
