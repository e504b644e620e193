"""The command line's output: a progress bar that appears only when it helps, and tables.

* :class:`ProgressBar` shows the simulated time against the run's duration on stderr
  (rich), then what the run writes after its loop (figures, video, report), but only on
  a terminal, not with ``--quiet``, and only once the run has taken longer than
  :data:`SHOW_AFTER` seconds: a short run prints nothing extra.
* :func:`print_table` prints rows as a rich table (plain text when not a terminal).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable
from types import TracebackType
from typing import Any

__all__ = ["SHOW_AFTER", "ProgressBar", "print_table"]

SHOW_AFTER = 1.0  # [s] of wall time before a bar appears


class ProgressBar:
    """A context manager whose instance is the engines' ``progress(t)`` observer.

    Args:
        duration: the run's simulated length [s].
        label: what the bar says.
        enabled: False for ``--quiet``; the bar is also off when stderr is no terminal.
    """

    def __init__(self, duration: float, label: str, *, enabled: bool = True) -> None:
        self.duration = max(float(duration), 1e-12)
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self._start = time.perf_counter()
        self._progress: Any = None
        self._task: Any = None
        self.shown = False

    def __enter__(self) -> ProgressBar:
        self._start = time.perf_counter()
        return self

    def __call__(self, t: float) -> None:
        """Report the simulated time ``t`` [s]."""
        if self._ready():
            self._progress.update(self._task, completed=min(float(t), self.duration))

    def phase(self, what: str) -> None:
        """Say what the run does after its loop (``"figures"``, ``"video"``, ...): the bar
        then reads "label: what" (shown under the same rules as the time)."""
        if self._ready():
            self._progress.update(self._task, description=f"{self.label}: {what}")

    def _ready(self) -> bool:
        """Whether the bar is shown, opening it once the run has taken long enough."""
        if not self.enabled:
            return False
        if self._progress is None:
            if time.perf_counter() - self._start < SHOW_AFTER:
                return False
            self._open()
        return True

    def _open(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed:.2f} / {task.total:g} s simulated"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self._task = self._progress.add_task(self.label, total=self.duration)
        self._progress.start()
        self.shown = True

    def close(self) -> None:
        """Remove the bar (it is transient: nothing stays on the terminal)."""
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


def print_table(title: str, columns: Iterable[str], rows: Iterable[Iterable[Any]]) -> None:
    """Print a table on stdout: rich boxes on a terminal, aligned plain text otherwise."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, title_justify="left", show_edge=False, pad_edge=False)
    for column in columns:
        table.add_column(column)
    for row in rows:
        table.add_row(*(str(cell) for cell in row))
    Console(highlight=False, soft_wrap=False).print(table)
