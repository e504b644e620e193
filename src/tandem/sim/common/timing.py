"""The time grid of a run: one home for its rules (positive steps, a step no longer than
the run, at most :data:`MAX_SAMPLES` samples, a period that is a whole multiple of
another, the samples).

Every engine (:func:`check_scenario_grid`, :func:`on_grid`), the CLI's ``--log-dt`` and
the loops call these, with the same relative tolerance :data:`GRID_RTOL` for "a whole
multiple" and "on the grid".
"""

from __future__ import annotations

import math

import numpy as np

from tandem._checks import FloatArray, positive
from tandem.errors import InputError
from tandem.scenario.base import bad_key, keyed

__all__ = [
    "GRID_RTOL",
    "MAX_SAMPLES",
    "check_grid",
    "check_scenario_grid",
    "on_grid",
    "sample_times",
    "whole_multiple",
]

GRID_RTOL = 1e-9
"""Relative tolerance of "a whole multiple" and of "on the grid" (floating-point steps)."""
MAX_SAMPLES = 10_000_000
"""The most samples of a run's time grid: a cap that holds even when the free memory is
large (the paper engines keep every sample; docs/limits.md)."""


def check_grid(
    duration: float,
    step: float,
    *,
    duration_name: str = "duration",
    step_name: str = "control_dt",
    capped: bool = True,
) -> tuple[float, float]:
    """``(duration, step)`` [s], both finite and > 0, the step no longer than the run and,
    when ``capped``, at most :data:`MAX_SAMPLES` steps in it.

    Raises :class:`~tandem.errors.InputError` naming the argument.
    """
    duration = positive(duration, duration_name)
    step = positive(step, step_name)
    if step > duration:
        raise InputError(f"{step_name} must not exceed {duration_name} ({duration} s), got {step}")
    if capped and duration / step > MAX_SAMPLES:
        raise InputError(
            f"{step_name} gives {duration / step:.3g} samples over {duration_name} = "
            f"{duration:g} s, more than MAX_SAMPLES = {MAX_SAMPLES}; use a larger {step_name}"
        )
    return duration, step


def whole_multiple(value: float, base: float) -> int | None:
    """``k`` when ``value`` = ``k · base`` (k ≥ 0, to :data:`GRID_RTOL`), else None (also
    for a value or a base that is not a finite number, or a base ≤ 0)."""
    if not (math.isfinite(value) and math.isfinite(base) and base > 0.0):
        return None
    ratio = value / base
    if not math.isfinite(ratio):
        return None
    count = round(ratio)
    if count < 0 or abs(count * base - value) > GRID_RTOL * max(abs(value), base):
        return None
    return int(count)


def check_scenario_grid(
    duration: float, control_dt: float, *, physics_dt: float | None = None, capped: bool = True
) -> int:
    """The time grid of a scenario, each problem a ScenarioError naming its key:
    ``control_dt`` within ``duration`` (:func:`check_grid`) and, given ``physics_dt``, a
    whole multiple of it. Returns the physics steps per control period (1 without)."""
    with keyed("control_dt"):
        check_grid(duration, control_dt, capped=capped)
    if physics_dt is None:
        return 1
    return on_grid("control_dt", control_dt, physics_dt, "physics_dt")


def on_grid(key: str, value: float, base: float, base_key: str) -> int:
    """``value`` [s] as a whole number ≥ 1 of periods ``base`` [s]; else a ScenarioError
    naming ``key`` (``base_key`` names the period in the message)."""
    count = whole_multiple(value, base)
    if not count:
        raise bad_key(
            key,
            f"must be a whole multiple of {base_key} ({base:g} s), got {value:g} "
            f"({value / base:.6g} periods of {base_key})",
        )
    return count


def sample_times(duration: float, control_dt: float) -> FloatArray:
    """``0, dt, 2 dt, …`` up to ``duration`` [s] (``duration`` itself appended if off-grid)."""
    duration, control_dt = check_grid(duration, control_dt)
    n = math.floor(duration / control_dt + GRID_RTOL)
    grid = control_dt * np.arange(n + 1)
    if duration - grid[-1] > GRID_RTOL * duration:
        grid = np.append(grid, duration)
    return np.minimum(grid, duration)
