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
from collections.abc import Callable, Iterable
from pathlib import Path

from tandem.errors import ResultsError

__all__ = [
    "FIGURES_DIR",
    "GITIGNORE_TEXT",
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
GITIGNORE_TEXT = "*\n"
"""What ``tandem demo`` writes into its folder's ``.gitignore`` (removed with the rest
of an older run; a ``.gitignore`` of other text is the user's, and kept)."""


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


def write_atomically(
    directory: str | Path, writer: Callable[[Path], None], *, owned: Iterable[str] = ()
) -> Path:
    """Call ``writer(tmp)`` on a fresh temporary folder, then move its files to ``directory``.

    A writer that fails (or is interrupted) leaves ``directory`` as it was. A new
    ``directory`` appears in one rename. Into an existing one, the folder is first marked
    incomplete (:func:`mark_incomplete`: its old ``summary.json`` goes), the files of
    ``owned`` (the names a run of this kind may write) that the new run does not write
    are removed, as is tandem's own ``.gitignore``, each new file
    is moved with an atomic replace, ``summary.json`` last, and then the marker is
    removed: at every moment, a ``summary.json`` without ``INCOMPLETE`` beside it belongs
    to the files around it, and after the write the folder holds that run's files and
    none of an older run's (any other file is the user's, and kept).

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
        _remove_stale(target, {item.name for item in tmp.iterdir()}, owned)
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


def _remove_stale(target: Path, new: set[str], owned: Iterable[str]) -> None:
    """Remove the files of ``owned`` (and tandem's ``.gitignore``) that ``target`` holds
    from an older run and the new run does not write."""
    for name in {*owned, TIMESERIES_FILE, SUMMARY_FILE, SCENE_FILE, FIGURES_DIR}:
        old = target / name
        if name in new or not (old.exists() or old.is_symlink()):
            continue
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old)
        else:
            old.unlink()
    ignore = target / ".gitignore"
    if ".gitignore" not in new and ignore.is_file():
        try:
            text = ignore.read_text(encoding="utf-8")
        except (OSError, ValueError):
            return
        if text == GITIGNORE_TEXT:
            ignore.unlink()
