"""The axes of a sweep's ``[sweep.grid]`` and ``[sweep.random]`` tables, read and checked.

A grid axis is a list of values or ``{ start, stop, num[, log] }``; a random axis is
``{ low, high[, log] }``. Each is checked before its values are made: ``num`` at most
:data:`MAX_AXIS_POINTS`, and a width (``stop − start``, ``high − low``) that is a float.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tandem._data import TomlValue
from tandem.errors import ScenarioError

__all__ = ["MAX_AXIS_POINTS", "Axis", "bad", "grid_axis", "random_axis", "spaced"]

MAX_AXIS_POINTS = 100_000
"""The most values of one ``{ start, stop, num }`` grid axis (checked before they are made)."""


@dataclass(frozen=True)
class Axis:
    """One swept key: listed grid values, or a random distribution (``low``..``high``)."""

    key: str
    values: tuple[TomlValue, ...] = ()
    low: float = math.nan
    high: float = math.nan
    log: bool = False

    @property
    def random(self) -> bool:
        return not self.values


def bad(key: str, message: str) -> ScenarioError:
    """The one-line error of the sweep file's ``key``."""
    return ScenarioError(f"{key}: {message}", key=key)


def _number(value: object, label: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise bad(label, f"must be a finite number, got {value!r:.60}")
    return float(value)


def _span(low: float, high: float, label: str, first: str, last: str) -> None:
    """The axis's width is a float (±1.7e308 each way is not: its width overflows)."""
    if not math.isfinite(high - low):
        raise bad(
            label,
            f"{last} − {first} overflows float64 ({low:g} to {high:g}); give an axis at "
            "most 1.7e308 wide",
        )


def spaced(
    spec: dict[str, object], label: str, *, most: int = MAX_AXIS_POINTS, log_ok: bool = True
) -> tuple[float, ...]:
    """The values of ``{ start, stop, num[, log] }``: ``num`` (at most ``most``) evenly
    or log-spaced, each checked before any is made."""
    allowed = {"start", "stop", "num", "log"} if log_ok else {"start", "stop", "num"}
    if set(spec) - allowed or not {"start", "stop", "num"} <= set(spec):
        form = "{ start, stop, num[, log] }" if log_ok else "{ start, stop, num }"
        raise bad(label, f"must be a list of values or {form}" if log_ok else f"must be {form}")
    start, stop = (
        _number(spec["start"], label + ".start"),
        _number(spec["stop"], label + ".stop"),
    )
    num = spec["num"]
    if isinstance(num, bool) or not isinstance(num, int) or not 0 <= num <= most:
        raise bad(label + ".num", f"must be a whole number in 1..{most:,}, got {num!r:.60}")
    _span(start, stop, label, "start", "stop")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise bad(label + ".log", "must be true or false")
    if log and (start <= 0 or stop <= 0):
        raise bad(label, "a log-spaced axis needs start > 0 and stop > 0")
    points = np.geomspace(start, stop, num) if log else np.linspace(start, stop, num)
    return tuple(float(v) for v in points)


def grid_axis(key: str, spec: object, label: str) -> Axis:
    if isinstance(spec, list):
        values = tuple(spec)
    elif isinstance(spec, dict):
        values = spaced(spec, label)
    else:
        raise bad(label, f"must be a list of values or {{ start, stop, num }}, got {spec!r:.60}")
    if not values:
        raise bad(label, "is an empty grid: give at least one value")
    return Axis(key, values)


def random_axis(key: str, spec: object, label: str) -> Axis:
    if (
        not isinstance(spec, dict)
        or set(spec) - {"low", "high", "log"}
        or not {
            "low",
            "high",
        }
        <= set(spec)
    ):
        raise bad(label, "must be { low, high[, log] }")
    low, high = _number(spec["low"], label + ".low"), _number(spec["high"], label + ".high")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise bad(label + ".log", "must be true or false")
    if not low < high:
        raise bad(label, f"needs low < high, got {low} and {high}")
    _span(low, high, label, "low", "high")
    if log and low <= 0:
        raise bad(label, "a log-uniform axis needs low > 0")
    return Axis(key, (), low, high, log)
