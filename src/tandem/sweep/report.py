"""The end of a sweep: ``runs.csv``, the maps, and the sweep's ``summary.json``.

The maps' numbers are computed here (plots never compute physics); the figures are
:mod:`tandem.present.sweep`'s:

- convergence time over ``leader.kp`` × ``follower.kf`` (when both are swept): for each
  cell the longest :func:`~tandem.sweep.tasks.convergence_time` over the other keys
  (NaN when some run did not converge);
- stable and unstable region over ``sensor_delay`` × ``sensor.stiffness``: a run
  *converged* (the certificate's convergence checks), stayed *bounded* (V ended below
  V0 without diverging), or *grew*; with the analytic delay margin τ*(k_s) of
  :func:`tandem.stability.limits.delay_margin` for the base scenario's 1-D point model;
- θ* and the energy saving over two arms' placements (``[sweep.placement]``);
- the success map of a MuJoCo sweep (:mod:`tandem.sweep.success`): passed / runs per
  cell of its first two grid axes (panels: the third), the worst tracking figure over its
  tolerance as a colour, and the failure kind.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.sweep.spec import SweepError, SweepSpec
from tandem.sweep.store import Store

__all__ = ["MARKS", "delay_margin_curve", "finish", "grid_map", "run_marks"]

CONVERGENCE_FIGURE = "map_convergence_kp_kf.png"
STABILITY_FIGURE = "map_stability_delay_ks.png"
PLACEMENT_FIGURE = "map_placement_theta.png"
SUCCESS_FIGURE = "map_success.png"
CONVERGED, BOUNDED, GREW = 0.0, 1.0, 2.0


def _grid_values(spec: SweepSpec, key: str) -> list[float] | None:
    for axis in spec.grid:
        if axis.key == key and all(isinstance(v, int | float) for v in axis.values):
            return sorted({float(v) for v in axis.values})
    return None


def grid_map(
    records: list[dict[str, Any]],
    x_key: str,
    y_key: str,
    xs: list[float],
    ys: list[float],
    value: Callable[[dict[str, Any]], float | None],
) -> FloatArray:
    """``(len(ys), len(xs))``: the worst (largest) ``value(record)`` per cell, NaN where a
    run gave None."""
    out = np.full((len(ys), len(xs)), -math.inf)
    col = {v: i for i, v in enumerate(xs)}
    row = {v: i for i, v in enumerate(ys)}
    for record in records:
        point = record["point"]
        i, j = row[float(point[y_key])], col[float(point[x_key])]
        got = value(record)
        out[i, j] = math.nan if got is None or math.isnan(out[i, j]) else max(out[i, j], got)
    out[np.isneginf(out)] = math.nan
    return out


MARKS = ("did not pass", "failed", "invalid")
"""The runs a map marks on its cells, besides its colour: an ``ok`` run whose summary
did not pass, a run whose simulation failed, a run whose scenario was invalid."""


def run_marks(
    records: list[dict[str, Any]], x_key: str, y_key: str
) -> dict[str, tuple[list[tuple[float, float]], int]]:
    """For each of :data:`MARKS`, the cells ``(x, y)`` holding such a run and the number
    of those runs, so that a map shows every run, not only the ones its colour encodes."""
    cells: dict[str, dict[tuple[float, float], None]] = {name: {} for name in MARKS}
    counts = dict.fromkeys(MARKS, 0)
    for record in records:
        status = record.get("status")
        if status == "ok":
            if record.get("summary", {}).get("passed") is True:
                continue
            name = "did not pass"
        else:
            name = "failed" if status == "failed" else "invalid"
        point = record["point"]
        cells[name][(float(point[x_key]), float(point[y_key]))] = None
        counts[name] += 1
    return {name: (list(cells[name]), counts[name]) for name in MARKS}


def _stability_class(record: dict[str, Any]) -> float:
    summary = record.get("summary", {})
    if record.get("status") != "ok" or summary.get("diverged"):
        return GREW
    if summary.get("converged"):
        return CONVERGED
    v0, v_end = summary.get("V0"), summary.get("V_final")
    if v0 is None or v_end is None:
        return GREW
    return BOUNDED if v_end <= v0 else GREW


def delay_margin_curve(spec: SweepSpec, stiffness: FloatArray) -> FloatArray | None:
    """τ*(k_s) [s] of the base scenario's loop (eqs 7–8 with a delayed force reading), or
    None when the base is not a 1-D point model with scalar gains."""
    from tandem.stability.limits import LinearLoop, delay_margin

    base = spec.base
    try:
        arms, lead, fol = base["arms"], base["leader"], base["follower"]
        if arms.get("model") != "point" or arms.get("dof") != 1:
            return None
        m1, m2, kp, kv, kf = (
            arms["leader_mass"], arms["follower_mass"], lead["kp"], lead["kv"], fol["kf"]
        )  # fmt: skip
        numbers = [m1, m2, kp, kv, kf]
        damping = fol.get("damping", 0.0)
        if not all(isinstance(v, int | float) for v in [*numbers, damping]):
            return None
        return np.array(
            [
                delay_margin(LinearLoop(m1, m2, kp, kv, kf, float(ks), damping)).delay
                for ks in stiffness
            ]
        )
    except (KeyError, TypeError, ValueError):
        return None


def _maps(spec: SweepSpec, store: Store, records: list[dict[str, Any]]) -> list[str]:
    from tandem.present import sweep as plots_sweep

    figures = []
    ok = [r for r in records if r.get("point")]
    kps, kfs = _grid_values(spec, "leader.kp"), _grid_values(spec, "follower.kf")
    if kps and kfs:
        times = grid_map(
            ok, "leader.kp", "follower.kf", kps, kfs, lambda r: r.get("convergence_time")
        )
        path = store.folder / CONVERGENCE_FIGURE
        marks = run_marks(ok, "leader.kp", "follower.kf")
        plots_sweep.plot_convergence_map(np.array(kps), np.array(kfs), times, path, marks=marks)
        figures.append(path.name)
    delays, stiffs = _grid_values(spec, "sensor_delay"), _grid_values(spec, "sensor.stiffness")
    if delays and stiffs:
        classes = grid_map(ok, "sensor.stiffness", "sensor_delay", stiffs, delays, _stability_class)
        fine = np.geomspace(min(stiffs), max(stiffs), 60) if min(stiffs) > 0 else np.array(stiffs)
        margin = delay_margin_curve(spec, fine)
        path = store.folder / STABILITY_FIGURE
        plots_sweep.plot_stability_map(
            np.array(stiffs),
            np.array(delays),
            classes,
            path,
            margin=(fine, margin) if margin is not None else None,
            marks=run_marks(ok, "sensor.stiffness", "sensor_delay"),
        )
        figures.append(path.name)
    if spec.placement is not None:
        from tandem.sweep.placement import placement_map

        found = placement_map(spec.placement)
        path = store.folder / PLACEMENT_FIGURE
        plots_sweep.plot_placement_map(found, path)
        figures.append(path.name)
    from tandem.sweep.success import success_map

    success = success_map(spec, ok)
    if success is not None:
        path = store.folder / SUCCESS_FIGURE
        plots_sweep.plot_success_map(success, path)
        figures.append(path.name)
    return figures


def finish(
    spec: SweepSpec,
    store: Store,
    done: dict[str, dict[str, Any]],
    order: list[str],
    *,
    computed: int,
    resumed: int,
    times: tuple[float, float],
    bad_records: int = 0,
) -> dict[str, Any]:
    """Write ``runs.csv``, the maps and ``summary.json``; return the summary.

    ``times`` is ``(start, compute_time)``: the sweep's start (``time.perf_counter``)
    and the seconds from the first task submitted to the last record written; the
    summary's ``wall_time`` runs from the start to the end of this function (the
    cluster's start-up, the computation, the table and the maps), its
    ``runs_per_second`` is the runs computed over ``compute_time``; ``bad_records``
    counts the records on disk that were unsound or off the plan (their runs done again).

    Raises:
        SweepError: a run of the sweep has no record (after writing what there is).
    """
    unique = list(dict.fromkeys(order))
    records = [done[k] for k in unique if k in done]
    missing = len(unique) - len(records)
    store.write_table(records)
    figures = _maps(spec, store, records) if not missing else []
    status = [r.get("status") for r in records]
    passed = sum(1 for r in records if r.get("summary", {}).get("passed") is True)
    summary = {
        "sweep_id": spec.sweep_id,
        "keys": list(spec.keys),
        "runs": len(unique),
        "points": len(order),
        "duplicates": len(order) - len(unique),
        "recorded": len(records),
        "missing": missing,
        "ok": status.count("ok"),
        "invalid": status.count("invalid"),
        "failed": status.count("failed"),
        "passed": passed,
        "not_passed": status.count("ok") - passed,
        "computed": computed,
        "resumed": resumed,
        "bad_records": bad_records,
        "wall_time": 0.0,
        "compute_time": times[1],
        "runs_per_second": computed / times[1] if computed and times[1] > 0 else None,
        "figures": figures,
    }
    summary["wall_time"] = time.perf_counter() - times[0]
    store.write_summary(summary)
    if missing:
        raise SweepError(f"{missing} runs of the sweep have no record; run the sweep again")
    return summary
