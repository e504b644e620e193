"""The columns of ``timeseries.csv``: a signal's labels (``x1`` → ``x1_0, x1_1, …``), the
names a column may have, the arrays a signal may hold, and a run's extra text files."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, shown
from tandem.errors import ResultsError, ShapeError
from tandem.results.folder import FIGURES_DIR, INCOMPLETE_FILE, SUMMARY_FILE, TIMESERIES_FILE

__all__ = [
    "check_label",
    "checked_files",
    "column",
    "labels_of",
    "numbers",
    "signal",
    "split_label",
]

_LABEL = re.compile(r"^(.+)_(0|[1-9][0-9]*)$")
_FORBIDDEN = re.compile(r'[,"\x00-\x1f\x7f]')


def split_label(name: str) -> tuple[str | None, int]:
    """``"x1_3"`` → ``("x1", 3)``; a name without an index → ``(None, -1)``."""
    match = _LABEL.match(name)
    return (match.group(1), int(match.group(2))) if match else (None, -1)


def labels_of(name: str, array: FloatArray) -> tuple[str, ...]:
    if array.ndim == 1:
        return (name,)
    return tuple(f"{name}_{k}" for k in range(array.shape[1]))


def checked_files(files: Mapping[str, str] | None) -> dict[str, str]:
    """The run's text files by name: plain names (no folder), not the folder's own."""
    out: dict[str, str] = {}
    for name, text in (files or {}).items():
        if (
            not isinstance(name, str)
            or not name
            or Path(name).name != name
            or name in (TIMESERIES_FILE, SUMMARY_FILE, INCOMPLETE_FILE, FIGURES_DIR)
        ):
            raise ResultsError(f"a results file needs a plain file name of its own, got {name!r}")
        if not isinstance(text, str):
            raise ResultsError(f"the results file {name!r} must be text, got {shown(text, 60)}")
        out[name] = text
    return out


def check_label(label: str) -> None:
    """A CSV column name that :meth:`Results.load` reads back as written."""
    if not isinstance(label, str) or not label or label != label.strip():
        raise ResultsError(
            f"signal names must be non-empty strings without surrounding spaces, got {shown(label)}"
        )
    if _FORBIDDEN.search(label):
        raise ResultsError(
            f"the column name {label!r} holds a comma, a quote or a control character, "
            "which timeseries.csv cannot hold"
        )


def numbers(value: ArrayLike, name: str) -> FloatArray:
    """A signal's values as a fresh float array (numbers only, as :func:`as_array`)."""
    try:
        return np.array(as_array(value, f"signal {name!r}"), dtype=float)
    except ShapeError as exc:
        raise ResultsError(str(exc)) from None


def column(value: ArrayLike, name: str) -> FloatArray:
    arr = numbers(value, name)
    if arr.ndim != 1:
        raise ResultsError(f"the column {name!r} must be 1-D, got shape {arr.shape}")
    return arr


def signal(value: ArrayLike, name: str, samples: int) -> FloatArray:
    arr = numbers(value, name)
    if arr.ndim not in (1, 2) or arr.shape[0] != samples:
        raise ResultsError(
            f"every signal must be (T,) or (T, n) with T = {samples}, the length of 't'; "
            f"{name!r} has shape {arr.shape}"
        )
    return arr
