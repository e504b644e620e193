"""A run's results, whatever engine made it: the labelled arrays and summary
(:mod:`tandem.results.core`), and the folder they are written to, all or nothing
(:mod:`tandem.results.folder`)."""

from __future__ import annotations

from tandem.results.core import CSV_DIGITS, EXACT_PREFIXES, Recording, Results, json_value
from tandem.results.folder import (
    FIGURES_DIR,
    GITIGNORE_TEXT,
    INCOMPLETE_FILE,
    SCENE_FILE,
    SUMMARY_FILE,
    TIMESERIES_FILE,
    is_complete,
    mark_incomplete,
    unwritable,
    write_atomically,
)
from tandem.results.verdict import Verdict, verdict_of

__all__ = [
    "CSV_DIGITS",
    "EXACT_PREFIXES",
    "FIGURES_DIR",
    "GITIGNORE_TEXT",
    "INCOMPLETE_FILE",
    "SCENE_FILE",
    "SUMMARY_FILE",
    "TIMESERIES_FILE",
    "Recording",
    "Results",
    "Verdict",
    "is_complete",
    "json_value",
    "mark_incomplete",
    "unwritable",
    "verdict_of",
    "write_atomically",
]
