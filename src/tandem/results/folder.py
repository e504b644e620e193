"""A results folder on disk: its file names, and writing it all or nothing.

The layout of a folder that :class:`tandem.results.Results` writes and reads, and the
steps that keep it consistent when a run is written into it, fails or is interrupted:
the folder is complete only when it holds ``summary.json`` and no ``INCOMPLETE`` marker.
:mod:`tandem.results` re-exports every name here; import them from there.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from tandem.errors import ResultsError

__all__ = [
    "FIGURES_DIR",
    "INCOMPLETE_FILE",
    "SCENE_FILE",
    "SUMMARY_FILE",
    "TIMESERIES_FILE",
    "is_complete",
    "mark_incomplete",
    "unwritable",
    "write_atomically",
]

TIMESERIES_FILE = "timeseries.csv"
SUMMARY_FILE = "summary.json"
FIGURES_DIR = "figures"
SCENE_FILE = "scene.xml"
"""A MuJoCo run's scene as run (MJCF), beside its time series."""
INCOMPLETE_FILE = "INCOMPLETE"
"""A marker file: the folder is being written, or its run was interrupted (Ctrl-C)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def unwritable(directory: str | Path) -> str | None:
    """Why results cannot be written to ``directory``, or None when they can."""
    target = Path(directory)
    if target.exists() and not target.is_dir():
        return "exists and is not a folder"
    parent = target
    while not parent.exists():  # the nearest folder that exists must take new entries
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a folder"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{parent} is not writable"
    try:  # permissions do not tell everything (root, read-only mounts, /proc)
        tempfile.TemporaryDirectory(prefix=".tandem-probe.", dir=parent).cleanup()
    except OSError as exc:
        return f"{parent} is not writable ({exc.strerror or exc})"
    return None


def is_complete(directory: str | Path) -> bool:
    """Whether ``directory`` holds complete results: ``summary.json`` and no
    ``INCOMPLETE`` marker."""
    folder = Path(directory)
    return (folder / SUMMARY_FILE).is_file() and not (folder / INCOMPLETE_FILE).exists()


def mark_incomplete(directory: str | Path, reason: str) -> Path:
    """Mark ``directory`` incomplete: write ``INCOMPLETE`` (holding ``reason``) and remove
    a ``summary.json`` that would make it look complete. Returns the marker's path.

    Raises:
        ResultsError: the folder cannot be written.
    """
    folder = Path(directory)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        marker = folder / INCOMPLETE_FILE
        marker.write_text(
            f"{reason.strip()}\nThese results are incomplete: a results folder is complete only "
            f"when it holds {SUMMARY_FILE} and no {INCOMPLETE_FILE} file.\n",
            encoding="utf-8",
        )
        (folder / SUMMARY_FILE).unlink(missing_ok=True)
    except OSError as exc:
        raise ResultsError(f"cannot mark {folder} incomplete: {exc}") from exc
    return marker


def write_atomically(directory: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp)`` on a fresh temporary folder, then move its files to ``directory``.

    A writer that fails (or is interrupted) leaves ``directory`` as it was. A new
    ``directory`` appears in one rename. Into an existing one, the folder is first marked
    incomplete (:func:`mark_incomplete`: its old ``summary.json`` goes), each file is
    moved with an atomic replace, ``summary.json`` last, and then the marker is removed:
    at every moment, a ``summary.json`` without ``INCOMPLETE`` beside it belongs to the
    files around it.

    Raises:
        ResultsError: the folder cannot be created or written.
    """
    target = Path(directory)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists() and not target.is_dir():
            raise ResultsError(f"{target} exists and is not a directory")
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes 0700; the results are for everyone
    except OSError as exc:
        raise ResultsError(f"cannot write results to {target}: {exc}") from exc
    try:
        writer(tmp)
        (tmp / INCOMPLETE_FILE).unlink(missing_ok=True)
        if not target.exists():
            tmp.rename(target)
            return target
        mark_incomplete(target, "tandem is writing new results into this folder")
        items = sorted(tmp.iterdir(), key=lambda item: item.name == SUMMARY_FILE)
        for item in items:  # summary.json last
            destination = target / item.name
            if item.is_dir() and destination.is_dir():
                shutil.rmtree(destination)  # figures/ of an older run
            os.replace(item, destination)
        (target / INCOMPLETE_FILE).unlink(missing_ok=True)
    except OSError as exc:
        raise ResultsError(f"cannot write results to {target}: {exc}") from exc
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return target
