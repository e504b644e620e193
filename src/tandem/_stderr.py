"""What a C library prints on the process's standard error, caught instead of shown.

urdfdom (under Pinocchio's URDF reader) reports a malformed element with its own lines on
file descriptor 2 and carries on; tandem turns them into its one-line error instead.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["CapturedText", "captured_stderr"]

MAX_CAPTURED = 64 * 1024
"""At most this many bytes of the caught output are kept."""


class CapturedText:
    """The text caught by :func:`captured_stderr` (complete once its block has ended)."""

    text: str = ""

    @property
    def lines(self) -> list[str]:
        """The non-empty lines, stripped."""
        return [line.strip() for line in self.text.splitlines() if line.strip()]


@contextmanager
def captured_stderr() -> Iterator[CapturedText]:
    """Catch what is written on file descriptor 2 (C and C++ code included) while the
    block runs; the caught text is in the yielded object's ``text`` afterwards."""
    caught = CapturedText()
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no file descriptor 2 to redirect: nothing to catch
        yield caught
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield caught
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            caught.text = sink.read(MAX_CAPTURED).decode("utf-8", errors="replace")
