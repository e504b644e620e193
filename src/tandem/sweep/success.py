"""The success map of a MuJoCo sweep: per cell, how many carries passed, the worst
tracking figure, and what failed.

The map's cells are the values of the sweep's first two grid axes of numbers (x, then
y) and its panels the values of the third, when there is one with at most
:data:`MAX_PANELS` values; every other swept key (a seed, a random axis, a listed
vector) lies within a cell, whose figures are the worst over its runs. For each run:

- *passed*: the carry's verdict (``summary.passed``);
- the worst tracking figure, as a ratio to its tolerance (≤ 1: within it): the largest of
  ``max_follower_force_error_ratio`` (already a ratio) and each figure of
  :data:`TRACKING_FIGURES` over the run's own ``[tracking]`` tolerance (the scenario's
  value, or its default); NaN when the run has no carry to track;
- its failure kinds: each failure string of the verdict named by :data:`FAILURE_KINDS`
  (a run that failed or was invalid is that kind itself).

A cell's kind is the one most of its failing runs share (ties: the graver, the first in
:data:`KINDS`).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.sweep.spec import SweepSpec

__all__ = [
    "FAILURE_KINDS",
    "KINDS",
    "MAX_PANELS",
    "TRACKING_FIGURES",
    "SuccessMap",
    "failure_kinds",
    "success_map",
    "worst_tracking_ratio",
]

MAX_PANELS = 8
"""The most values a third grid axis may have to be the map's panels (else it lies
within the cells, with the axes after it)."""

TRACKING_FIGURES = (
    ("max_follower_moment_error", "follower_moment"),
    ("max_internal_wrench_force_error", "internal_force"),
    ("max_internal_wrench_moment_error", "internal_moment"),
    ("max_path_error", "path"),
    ("max_held_force_jump", "jump_force"),
    ("max_held_moment_jump", "jump_moment"),
)
"""The run summary's tracking figures and the ``[tracking]`` tolerance each is held to."""

FAILURE_KINDS = (
    ("final object error", "final position"),
    ("force error after settling", "final force"),
    ("V rose", "V rose in hold"),
    ("no final hold", "V rose in hold"),
    ("V̇ above its certificate", "V̇ above its certificate"),
    ("the optimal split cost more", "energy"),
    ("object path error", "path"),
    ("follower force error", "follower force"),
    ("follower moment error", "follower moment"),
    ("true internal force", "internal force"),
    ("true internal moment", "internal moment"),
    ("held wrench's (F_d with its blend) force jump", "force jump"),
    ("held wrench's (F_d with its blend) moment jump", "moment jump"),
)
"""How a verdict's failure string begins, and the kind it is; the end state's and the
certificates' failures first, then the tracking's in motion."""

KINDS = (
    "invalid",
    "run failed",
    "stopped",
    *dict.fromkeys(kind for _, kind in FAILURE_KINDS),
    "other",
)
"""Every failure kind, the gravest first: a cell's kind is its runs' most common, ties
going to the graver."""


def failure_kinds(record: dict[str, Any]) -> list[str]:
    """The failure kinds of one run (empty when it passed), each once, in :data:`KINDS`
    order: a verdict's failures by :data:`FAILURE_KINDS`; ``"stopped"`` for an incomplete
    run's; ``"other"`` for a failure string of no known kind; ``"run failed"`` and
    ``"invalid"`` for a run whose simulation failed or whose scenario was invalid."""
    status = record.get("status")
    if status != "ok":
        return ["invalid" if status == "invalid" else "run failed"]
    summary = record.get("summary", {})
    if summary.get("passed") is True:
        return []
    found: set[str] = set()
    for failure in record.get("failures") or []:
        text = str(failure)
        kind = next((k for start, k in FAILURE_KINDS if text.startswith(start)), None)
        found.add(kind or ("stopped" if summary.get("incomplete") else "other"))
    if not found:  # not passed, and no failure said why
        found.add("stopped" if summary.get("incomplete") else "other")
    return [k for k in KINDS if k in found]


def worst_tracking_ratio(record: dict[str, Any], tolerances: dict[str, float]) -> float:
    """The run's worst tracking figure over its tolerance (see the module docstring); NaN
    for a run with no figure (it failed, or had no carry to track). A figure beyond a
    zero tolerance is ``inf``."""
    summary = record.get("summary", {}) if record.get("status") == "ok" else {}
    ratios = []
    first = summary.get("max_follower_force_error_ratio")
    if isinstance(first, int | float) and not isinstance(first, bool):
        ratios.append(float(first))
    for name, tolerance in TRACKING_FIGURES:
        value = summary.get(name)
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue
        limit = tolerances[tolerance]
        ratios.append(value / limit if limit > 0 else (math.inf if value > 0 else 0.0))
    return max(ratios) if ratios else math.nan


@dataclass(frozen=True)
class SuccessMap:
    """The success map's numbers (``(panels, len(y), len(x))`` arrays).

    Attributes:
        x_key, y_key: the swept keys along x and y; panel_key: the panels' (or None).
        x, y, panels: their values (``panels`` is ``[nan]`` without a panel key).
        runs, passed: the runs of each cell, and how many passed.
        worst_ratio: the worst tracking figure over its tolerance in each cell (NaN: no
            run of the cell had one).
        kind: the index into :data:`KINDS` of each cell's failure kind (−1: none failed).
        kind_counts: how many runs of the whole sweep have each kind.
        kinds: the kinds' names (:data:`KINDS`), which ``kind`` indexes.
    """

    x_key: str
    y_key: str
    panel_key: str | None
    x: FloatArray
    y: FloatArray
    panels: FloatArray
    runs: np.ndarray
    passed: np.ndarray
    worst_ratio: FloatArray
    kind: np.ndarray
    kind_counts: dict[str, int]
    kinds: tuple[str, ...] = KINDS


def _numeric_axes(spec: SweepSpec) -> list[tuple[str, list[float]]]:
    axes = []
    for axis in spec.grid:
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in axis.values):
            axes.append((axis.key, sorted({float(v) for v in axis.values})))
    return axes


def _tolerances(spec: SweepSpec, point: dict[str, Any]) -> dict[str, float]:
    """The run's ``[tracking]`` tolerances (its value of each, or the default)."""
    from tandem.scenario.mujoco import TrackingSection

    table = spec.scenario_data(point).get("tracking")
    given = table if isinstance(table, dict) else {}
    defaults = TrackingSection()
    out = {}
    for _, name in TRACKING_FIGURES:
        value = given.get(name)
        if not isinstance(value, int | float) or isinstance(value, bool):
            value = getattr(defaults, name)
        out[name] = float(value)
    return out


def success_map(spec: SweepSpec, records: list[dict[str, Any]]) -> SuccessMap | None:
    """The success map of a MuJoCo sweep's records, or None when the sweep is not one
    (another engine) or has fewer than two grid axes of numbers."""
    if spec.base.get("engine") != "mujoco":
        return None
    axes = _numeric_axes(spec)
    if len(axes) < 2:
        return None
    (x_key, xs), (y_key, ys) = axes[0], axes[1]
    panel_key, panels = None, [math.nan]
    if len(axes) > 2 and len(axes[2][1]) <= MAX_PANELS:
        panel_key, panels = axes[2]
    shape = (len(panels), len(ys), len(xs))
    runs, passed = np.zeros(shape, dtype=int), np.zeros(shape, dtype=int)
    worst = np.full(shape, math.nan)
    kinds: dict[tuple[int, int, int], Counter[str]] = {}
    totals: Counter[str] = Counter()
    col, row = {v: i for i, v in enumerate(xs)}, {v: i for i, v in enumerate(ys)}
    panel = {v: i for i, v in enumerate(panels)}
    for record in records:
        point = record["point"]
        cell = (
            panel[float(point[panel_key])] if panel_key else 0,
            row[float(point[y_key])],
            col[float(point[x_key])],
        )
        runs[cell] += 1
        ratio = worst_tracking_ratio(record, _tolerances(spec, point))
        if not math.isnan(ratio):
            worst[cell] = ratio if math.isnan(worst[cell]) else max(worst[cell], ratio)
        found = failure_kinds(record)
        if not found:
            passed[cell] += 1
        kinds.setdefault(cell, Counter()).update(found)
        totals.update(found)
    kind = np.full(shape, -1, dtype=int)
    for cell, counts in kinds.items():
        if counts:
            most = max(counts.values())
            kind[cell] = next(i for i, k in enumerate(KINDS) if counts.get(k) == most)
    return SuccessMap(
        x_key=x_key,
        y_key=y_key,
        panel_key=panel_key,
        x=np.array(xs),
        y=np.array(ys),
        panels=np.array(panels),
        runs=runs,
        passed=passed,
        worst_ratio=worst,
        kind=kind,
        kind_counts={k: totals[k] for k in KINDS if totals[k]},
    )
