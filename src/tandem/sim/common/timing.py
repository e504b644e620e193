"""The time grid of a run: one home for its rules (positive steps, a step no longer than
the run, a period that is a whole multiple of another, the samples).

Every engine and the scenario checks call these, with the same relative tolerance
:data:`GRID_RTOL` for "a whole multiple" and "on the grid".
"""

from __future__ import annotations

import math

import numpy as np

from tandem._checks import FloatArray, positive
from tandem.errors import InputError

__all__ = ["GRID_RTOL", "MAX_SAMPLES", "check_grid", "sample_times", "whole_multiple"]

GRID_RTOL = 1e-9
"""Relative tolerance of "a whole multiple" and of "on the grid" (floating-point steps)."""
MAX_SAMPLES = 10_000_000
"""The most samples of a run's time grid: a cap that holds even when the free memory is
large (the paper engine keeps every sample; docs/limits.md)."""


def check_grid(
    duration: float, step: float, *, duration_name: str = "duration", step_name: str = "control_dt"
) -> tuple[float, float]:
    """``(duration, step)`` [s], both finite and > 0, the step no longer than the run.

    Raises :class:`~tandem.errors.InputError` naming the argument.
    """
    duration = positive(duration, duration_name)
    step = positive(step, step_name)
    if step > duration:
        raise InputError(f"{step_name} must not exceed {duration_name} ({duration} s), got {step}")
    return duration, step


def whole_multiple(value: float, base: float) -> int | None:
    """``k`` when ``value`` = ``k · base`` (k ≥ 0, to :data:`GRID_RTOL`), else None."""
    count = round(value / base)
    if count < 0 or abs(count * base - value) > GRID_RTOL * max(abs(value), base):
        return None
    return int(count)


def sample_times(duration: float, control_dt: float) -> FloatArray:
    """``0, dt, 2 dt, …`` up to ``duration`` [s] (``duration`` itself appended if off-grid)."""
    duration, control_dt = check_grid(duration, control_dt)
    n = math.floor(duration / control_dt + GRID_RTOL)
    if n > MAX_SAMPLES:  # the bound sim/paper/setup.py applies to duration / control_dt
        raise InputError(
            f"duration = {duration:g} s at control_dt = {control_dt:g} s gives {n:.3g} "
            f"steps, more than MAX_SAMPLES = {MAX_SAMPLES}; use a larger control_dt"
        )
    grid = control_dt * np.arange(n + 1)
    if duration - grid[-1] > GRID_RTOL * duration:
        grid = np.append(grid, duration)
    return np.minimum(grid, duration)
