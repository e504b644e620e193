"""What a dask worker runs: one chunk of a sweep's runs, into one record per run.

A record is a JSON-able dict::

    {"key": run_key, "point": {swept key: value}, "status": "ok" | "invalid" | "failed",
     "summary": {the summary's scalar keys}, "failures": [...], "convergence_time": s,
     "error": message or None}

``summary`` holds the scalar keys of the ``summary.json`` that ``tandem simulate`` writes
for the same run (the point model through :func:`tandem.sim.paper.batch.run_batch`, anything
else one run at a time); ``status`` is ``"invalid"`` when the run's scenario is bad (for
instance a grid point with k_f ≤ −1) and ``"failed"`` when its simulation failed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray
from tandem.errors import ScenarioError, TandemError
from tandem.scenario import Scenario
from tandem.sweep.spec import SweepSpec, run_key

__all__ = ["convergence_time", "run_chunk", "scalar_summary"]


def scalar_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """The scalar entries of a run's summary (bools, numbers, None), in their order."""
    return {
        k: (v.item() if isinstance(v, np.generic) else v)
        for k, v in summary.items()
        if v is None or isinstance(v, bool | int | float | np.generic)
    }


def convergence_time(
    t: FloatArray,
    e1: FloatArray,
    e2: FloatArray,
    ef: FloatArray,
    *,
    position_tol: float,
    force_tol: float,
) -> float | None:
    """The first sample time from which |e1|, |e2| ≤ ``position_tol`` [m] and |e_f| ≤
    ``force_tol`` [N] hold to the end of the run [s] (eqs 9–11), or None if they do not
    hold at the last sample. The certificate's tolerances, so a run that converges in
    this sense within its settling window also passes the convergence checks."""
    if t.shape[0] == 0:
        return None
    outside = (
        (np.linalg.norm(e1, axis=1) > position_tol)
        | (np.linalg.norm(e2, axis=1) > position_tol)
        | (np.linalg.norm(ef, axis=1) > force_tol)
        | ~np.isfinite(e1).all(axis=1)
    )
    if outside[-1]:
        return None
    if not outside.any():
        return float(t[0])
    last = int(np.nonzero(outside)[0][-1])
    return float(t[last + 1])


def _record(
    key: str,
    point: dict[str, Any],
    status: str,
    *,
    summary: dict[str, Any] | None = None,
    failures: list[str] | None = None,
    convergence_time: float | None = None,
    error: str | None = None,
) -> dict[str, Any]:
    return {
        "key": key,
        "point": point,
        "status": status,
        "summary": {} if summary is None else summary,
        "failures": [] if failures is None else failures,
        "convergence_time": convergence_time,
        "error": error,
    }


def _converged_at(
    scenario: Scenario, t: FloatArray, e1: ArrayLike, e2: ArrayLike, ef: ArrayLike
) -> float | None:
    cert = scenario.certificate
    return convergence_time(
        t,
        np.asarray(e1),
        np.asarray(e2),
        np.asarray(ef),
        position_tol=cert.position_tol,
        force_tol=cert.force_tol,
    )


def _single(setup: Any) -> tuple[dict[str, Any], float | None]:
    """One run that cannot be batched: ``(summary, convergence time)`` (the convergence
    time of a run that logs the two-arm errors e1, e2 and e_f of eqs 9–11; None for runs
    that do not)."""
    from tandem.sim import run_setup

    results = run_setup(setup)
    if not all(results.has(name) for name in ("e1", "e2", "ef")):
        return results.summary, None
    at = _converged_at(
        setup.scenario, results.t, results.vector("e1"), results.vector("e2"), results.vector("ef")
    )
    return results.summary, at


def run_chunk(spec: SweepSpec, points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Run ``points`` of ``spec``; one record per point (see the module docstring)."""
    from tandem.sim.paper.batch import batchable, run_batch
    from tandem.sim.paper.setup import Setup

    records: list[dict[str, Any] | None] = [None] * len(points)
    batched: list[tuple[int, str, Setup]] = []
    singles: list[tuple[int, str, Any]] = []
    for i, point in enumerate(points):
        data = spec.scenario_data(point)
        key = run_key(data)
        try:
            setup = spec.parse(data)
        except ScenarioError as exc:
            records[i] = _record(key, point, "invalid", error=str(exc))
            continue
        if batchable(setup) is None:
            batched.append((i, key, setup))
        else:
            singles.append((i, key, setup))
    if batched:
        runs = run_batch([setup for _, _, setup in batched])
        for (i, key, setup), run in zip(batched, runs, strict=True):
            trajectory, team = run.trajectory, setup.team
            at = _converged_at(
                setup.scenario,
                trajectory.t,
                trajectory.x1 - team.leader.target,
                trajectory.x2 - team.follower_target,
                trajectory.fc - team.desired_force,
            )
            records[i] = _ok(key, points[i], run.summary, at)
    for i, key, setup in singles:
        try:
            summary, at = _single(setup)
        except ScenarioError as exc:
            records[i] = _record(key, points[i], "invalid", error=str(exc))
            continue
        except TandemError as exc:
            records[i] = _record(key, points[i], "failed", error=f"the run failed: {exc}")
            continue
        records[i] = _ok(key, points[i], summary, at)
    return [r for r in records if r is not None]


def _ok(
    key: str, point: dict[str, Any], summary: dict[str, Any], at: float | None
) -> dict[str, Any]:
    failures = [str(f) for f in summary.get("failures") or []]
    finite = None if at is None or not math.isfinite(at) else at
    return _record(
        key,
        point,
        "ok",
        summary=scalar_summary(summary),
        failures=failures,
        convergence_time=finite,
    )
