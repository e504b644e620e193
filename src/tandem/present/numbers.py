"""Numbers as a person reads them: four significant digits, a unit, no ``-0``."""

from __future__ import annotations

__all__ = ["quantity"]

DIGITS = 4


def quantity(value: object, unit: str = "") -> str:
    """``value`` with :data:`DIGITS` significant digits and ``unit`` (``"1.234 J"``); a
    zero of either sign is ``0``, a missing number (None) ``n/a``; anything that is not a
    number as ``str`` gives it."""
    if value is None:
        return "n/a"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    number = 0 if value == 0 else value  # -0.0 and a float zero read as 0
    text = f"{number:.{DIGITS}g}" if isinstance(number, float) else str(number)
    return f"{text} {unit}" if unit else text
