"""Reading a results folder's files, bounded: what :meth:`tandem.results.Results.load` reads
is checked for its size (and the free memory) before it is read, and a ``summary.json``
for its nesting, so that a hostile folder is one :class:`~tandem.errors.ResultsError`
naming the file, never a ``MemoryError`` or a ``RecursionError``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

from tandem._resources import MEMORY_FRACTION, available_memory
from tandem.errors import ResultsError

__all__ = [
    "MAX_SUMMARY_BYTES",
    "MAX_SUMMARY_DEPTH",
    "MAX_TIMESERIES_BYTES",
    "json_object",
    "one_line",
    "opened",
]

MAX_SUMMARY_BYTES = 64 << 20
"""The largest ``summary.json`` (and ``scene.xml``) read: 64 MiB."""
MAX_TIMESERIES_BYTES = 2 << 30
"""The largest ``timeseries.csv`` read: 2 GiB, and at most a quarter of
:data:`~tandem._resources.MEMORY_FRACTION` of the free memory (a number of two
characters, ``0,``, becomes 8 bytes)."""
MAX_SUMMARY_DEPTH = 32
"""The deepest nesting of objects and lists in a ``summary.json`` (a summary has 3)."""


def one_line(exc: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split()) or type(exc).__name__


def opened(path: Path, limit: int) -> IO[str]:
    """``path`` opened as UTF-8 text, once its size is checked against ``limit`` (for
    :data:`MAX_TIMESERIES_BYTES`, also against the free memory).

    Raises:
        ResultsError: not a regular file, or too large; OSError: it cannot be opened.
    """
    size = path.stat().st_size
    if not path.is_file():
        raise ResultsError(f"{path}: not a regular file")
    if limit == MAX_TIMESERIES_BYTES:
        limit = min(limit, int(MEMORY_FRACTION * available_memory()) // 4)
    if size > limit:
        raise ResultsError(
            f"{path}: {size / 2**20:.1f} MiB, more than the {limit / 2**20:.1f} MiB "
            "this reads (is this a results folder?)"
        )
    return path.open(encoding="utf-8-sig")


def json_object(path: Path) -> dict[str, Any]:
    """The JSON object in ``path``, bounded in size and depth.

    Raises:
        ResultsError: unreadable, too large, not JSON, nested too deeply, or no object.
    """
    deep = ResultsError(f"{path}: nested more than {MAX_SUMMARY_DEPTH} levels deep")
    try:
        with opened(path, MAX_SUMMARY_BYTES) as handle:
            data = json.loads(handle.read())
    except RecursionError:
        raise deep from None
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path}: cannot read it: {one_line(exc)}") from None
    stack: list[tuple[object, int]] = [(data, 1)]
    while stack:  # a loop, not a recursion: json_value and the models recurse later
        value, depth = stack.pop()
        if isinstance(value, dict):
            value = list(value.values())
        if isinstance(value, list):
            if depth > MAX_SUMMARY_DEPTH:
                raise deep
            stack.extend((item, depth + 1) for item in value)
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: must hold a JSON object")
    return data
