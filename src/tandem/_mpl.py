"""The one place where tandem picks a matplotlib backend.

tandem draws figures without a window by default (a CLI run, CI, a dask worker), so
matplotlib is imported only here and only when a figure is drawn. The rule:

- if ``matplotlib.pyplot`` is already imported, its backend is the user's choice and is
  kept, whatever is asked;
- otherwise the non-interactive ``Agg`` backend is chosen when ``headless`` is asked, or
  when ``headless`` is None and there is no display: on Linux and the BSDs neither
  ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is set (macOS and Windows always have one). A
  backend set through ``MPLBACKEND`` is kept unless ``headless`` is asked.

Every module that draws (:mod:`tandem.present.plots`, the stability limits figure) calls
:func:`pyplot` instead of importing matplotlib itself, and :func:`set_span` to set an
axis' limits (a one-sample run's time axis has none to set).
"""

from __future__ import annotations

import math
import os
import sys
from types import ModuleType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["has_display", "pyplot", "set_span"]

HEADLESS_BACKEND = "Agg"


def has_display() -> bool:
    """Whether an interactive window could open on this machine."""
    if sys.platform in ("darwin", "win32", "cygwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def pyplot(*, headless: bool | None = None) -> ModuleType:
    """``matplotlib.pyplot``, with the backend chosen by the rule of this module.

    Args:
        headless: True to draw without a window (files only), False to leave matplotlib's
            own choice, None to decide from :func:`has_display` and ``MPLBACKEND``.
    """
    if "matplotlib.pyplot" not in sys.modules:
        import matplotlib

        user_choice = bool(os.environ.get("MPLBACKEND"))
        if headless or (headless is None and not user_choice and not has_display()):
            matplotlib.use(HEADLESS_BACKEND)
    import matplotlib.pyplot as plt

    return plt


def set_span(ax: Axes, low: float, high: float, *, axis: str = "x") -> None:
    """Set ``axis``' limits to ``[low, high]`` when that is a span (finite, low < high).

    A run of one sample has ``t[0] == t[-1]``, and identical limits make matplotlib warn
    ("makes transformation singular") and widen them itself: then its own autoscaling
    is left to choose, without the warning.
    """
    low, high = float(low), float(high)
    if math.isfinite(low) and math.isfinite(high) and low < high:
        (ax.set_xlim if axis == "x" else ax.set_ylim)(low, high)
