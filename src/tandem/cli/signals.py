"""SIGTERM as Ctrl-C: a run stopped by ``kill`` cleans up as an interrupted one.

Python's default SIGTERM ends the process at once, without running ``finally`` blocks:
the temporary folder of a results write stays behind, and a video encoder outlives
tandem. Inside :func:`signals_interrupt`, SIGTERM raises :class:`Terminated` (a
``KeyboardInterrupt``), so the same clean-up runs as for Ctrl-C and the folder is
marked incomplete.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["Terminated", "signals_interrupt"]


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM."""

    signal_number = int(signal.SIGTERM)


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Terminated


@contextmanager
def signals_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` while the block runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
