"""MuJoCo's own warnings, kept from the user's terminal and folder.

MuJoCo's default warning handler prints each warning and appends it to
``MUJOCO_LOG.TXT`` in the current folder. A run instead counts MuJoCo's warnings in the
plant (``MjData.warning``: a bad state stops the run, named in its ``stop_reason``), so
inside :func:`mujoco_messages` the handler only keeps the messages.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import mujoco

__all__ = ["mujoco_messages"]

MAX_MESSAGES = 100
"""At most this many warnings are kept (a run that goes unstable repeats them)."""


@contextmanager
def mujoco_messages() -> Iterator[list[str]]:
    """MuJoCo's warnings during the block, in a list (nothing printed, no log file)."""
    messages: list[str] = []

    def keep(message: str) -> None:
        if len(messages) < MAX_MESSAGES:
            messages.append(str(message).strip())

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(keep)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)
