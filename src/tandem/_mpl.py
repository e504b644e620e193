"""The one place where tandem picks a matplotlib backend.

tandem draws figures without a window by default (a CLI run, CI, a dask worker), so
matplotlib is imported only here and only when a figure is drawn. The rule:

- if ``matplotlib.pyplot`` is already imported, its backend is the user's choice and is
  kept, whatever is asked;
- otherwise the non-interactive ``Agg`` backend is chosen when ``headless`` is asked, or
  when ``headless`` is None and there is no display: on Linux and the BSDs neither
  ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is set (macOS and Windows always have one). A
  backend set through ``MPLBACKEND`` is kept unless ``headless`` is asked.

Every module that draws (:mod:`tandem.plots`, the stability limits figure) calls
:func:`pyplot` instead of importing matplotlib itself.
"""

from __future__ import annotations

import os
import sys
from types import ModuleType

__all__ = ["has_display", "pyplot"]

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
