"""The checks of :class:`tandem.results.Results`' own arguments (folders, mappings, digits,
a recording), each a :class:`~tandem.errors.ResultsError` on one line naming the argument.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tandem._checks import shown
from tandem.errors import ResultsError

__all__ = ["as_folder", "as_mapping", "check_recording", "digit_count"]


def as_folder(directory: object, name: str = "directory") -> Path:
    """``directory`` as a path: a ``str`` (not empty) or an ``os.PathLike``."""
    if (isinstance(directory, str) and directory) or isinstance(directory, os.PathLike):
        return Path(directory)
    raise ResultsError(
        f"{name} must be a folder's path (a str or Path), got {shown(directory, 60)}"
    )


def as_mapping(value: object, name: str) -> Mapping[Any, Any]:
    """``value`` when it is a mapping (a dict)."""
    if not isinstance(value, Mapping):
        raise ResultsError(f"{name} must be a mapping (a dict) of names, got {shown(value, 60)}")
    return value


def digit_count(digits: object) -> int:
    """Significant digits: a whole number from 1 to 17 (not a bool)."""
    if (
        isinstance(digits, bool)
        or not isinstance(digits, int | np.integer)
        or not 1 <= digits <= 17
    ):
        raise ResultsError(f"digits must be a whole number from 1 to 17, got {shown(digits, 60)}")
    return int(digits)


def check_recording(model: object, frames: object, fps: object) -> None:
    """A recording's parts: a model, a sequence of frames, a frame rate > 0 [1/s]."""
    if model is None:
        raise ResultsError("a recording needs the compiled model its frames are drawn with")
    if isinstance(frames, str | bytes | Mapping) or not hasattr(frames, "__len__"):
        raise ResultsError(f"a recording's frames must be a sequence, got {shown(frames, 60)}")
    if (
        isinstance(fps, bool)
        or not isinstance(fps, int | float | np.integer | np.floating)
        or not math.isfinite(fps)
        or not fps > 0
    ):
        raise ResultsError(f"a recording's fps must be a finite number > 0, got {shown(fps, 60)}")
