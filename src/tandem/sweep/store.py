"""A sweep's folder: its manifest, one record per run, and the tables made from them.

``DIR/sweep.json`` names the sweep (:attr:`~tandem.sweep.spec.SweepSpec.sweep_id`); a
folder that holds another sweep, or anything else, is refused, so results are never
mixed. ``DIR/records.jsonl`` gets one line per finished run, appended and flushed to disk
as the results arrive; a sweep that starts again reads it and runs only what is missing
(a line cut short by a crash is dropped and its run done again, and so is a line
that is no sound record: the sweep says how many). ``runs.csv`` and
``summary.json`` are written from the records at the end, each run once.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tandem._files import read_text
from tandem.errors import InputError
from tandem.sweep.spec import OutputConflictError, SweepSpec

__all__ = ["MANIFEST", "MAX_RECORD_BYTES", "RECORDS", "RUNS_CSV", "SUMMARY", "Store"]

MANIFEST = "sweep.json"
RECORDS = "records.jsonl"
RUNS_CSV = "runs.csv"
SUMMARY = "summary.json"
EXTRA_COLUMNS = ("convergence_time", "status", "run_key", "error")
MAX_RECORD_BYTES = 1 << 20
"""The longest line of ``records.jsonl`` (and ``sweep.json``) read; a record is ~1 KiB."""


class Store:
    """The folder of one sweep (see the module docstring)."""

    def __init__(self, out: str | Path, spec: SweepSpec) -> None:
        self.folder = Path(out)
        self.spec = spec
        self._records = self.folder / RECORDS
        self.bad: list[str] = []
        """What :meth:`done` found wrong in ``records.jsonl`` (``line N: …``), one each,
        leaving out a bad line whose run has a sound record further on."""
        try:
            self._open()
        except OSError as exc:  # not a folder on the way, no permission, a full disk
            raise OutputConflictError(
                f"--out {self.folder}: cannot be used ({exc.strerror or exc}); give a folder "
                "you can write"
            ) from None

    def _open(self) -> None:
        """Check ``--out`` (see the module docstring) and write the manifest of a new one."""
        spec, manifest = self.spec, self.folder / MANIFEST
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputConflictError(f"--out {self.folder}: is a file, not a folder")
        if manifest.is_file():
            try:
                text = read_text(manifest, limit=MAX_RECORD_BYTES, what="sweep manifest")
                held = json.loads(text).get("sweep_id")
            except (InputError, ValueError, AttributeError, RecursionError):
                held = None
            if held != spec.sweep_id:
                raise OutputConflictError(
                    f"--out {self.folder}: holds the results of a different sweep "
                    f"({held}, this one is {spec.sweep_id}); choose another folder, results "
                    "are never mixed"
                )
        elif self.folder.is_dir() and any(self.folder.iterdir()):
            raise OutputConflictError(
                f"--out {self.folder}: is not empty and holds no sweep ({MANIFEST} is "
                "missing); choose an empty or new folder"
            )
        else:
            self.folder.mkdir(parents=True, exist_ok=True)
            text = json.dumps(
                {"sweep_id": spec.sweep_id, "keys": list(spec.keys), "runs": spec.count},
                indent=2,
            )
            manifest.write_text(text + "\n", encoding="utf-8")
        if self._records.exists() and not self._records.is_file():
            raise OutputConflictError(
                f"--out {self.folder}: {RECORDS} is not a file (a folder?), so no record can "
                "be added; move it away and run the sweep again"
            )

    def done(self) -> dict[str, dict[str, Any]]:
        """The records on disk by run key (the last sound one of any repeat: a run done
        again after a bad record follows it).

        A line that is no sound record (not UTF-8, not JSON, a field of the wrong form,
        longer than :data:`MAX_RECORD_BYTES`) is skipped and listed in :attr:`bad`, so
        that its run is done again; a torn last line is cut off so that the next append
        starts a fresh line. The file is read line by line, never whole.
        """
        out: dict[str, dict[str, Any]] = {}
        bad: list[tuple[str, str | None]] = []  # (what is wrong, the line's key if any)
        self.bad = []
        if not self._records.is_file():
            return out
        good = 0  # the end of the last whole line
        with self._records.open("rb") as handle:
            for number, line in enumerate(
                iter(lambda: handle.readline(MAX_RECORD_BYTES + 1), b""), 1
            ):
                if not line.endswith(b"\n"):
                    if len(line) <= MAX_RECORD_BYTES:
                        break  # a torn last line
                    bad.append((f"line {number}: longer than {MAX_RECORD_BYTES >> 20} MiB", None))
                    while line and not line.endswith(b"\n"):  # skip to its end
                        line = handle.readline(MAX_RECORD_BYTES + 1)
                    if not line:
                        break
                    good = handle.tell()
                    continue
                good = handle.tell()
                record, problem = _record(line)
                if record is None:
                    bad.append((f"line {number}: {problem}", _key_of(line)))
                else:
                    out[record["key"]] = record
        if good < self._records.stat().st_size:
            with self._records.open("r+b") as handle:
                handle.truncate(good)
        self.bad = [what for what, key in bad if key is None or key not in out]  # not redone
        return out

    def discard(self) -> None:
        """Remove the folder this store made, while it holds no record (only the
        manifest): a sweep refused before its first run leaves nothing behind."""
        if self._records.exists():
            return
        (self.folder / MANIFEST).unlink(missing_ok=True)
        with contextlib.suppress(OSError):  # something else is in it now: leave it
            self.folder.rmdir()

    def append(self, records: Iterable[dict[str, Any]]) -> None:
        """Append records and flush them to disk (one line each)."""
        text = "".join(json.dumps(r, allow_nan=True) + "\n" for r in records)
        with self._records.open("a", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())

    def write_table(self, ordered: list[dict[str, Any]]) -> Path:
        """``runs.csv``: the swept keys, the summary's scalar keys, then
        :data:`EXTRA_COLUMNS`; one row per record, in the sweep's order."""
        names: dict[str, None] = {}
        for record in ordered:
            for name in record.get("summary", {}):
                names.setdefault(name, None)
        keys = list(self.spec.keys)
        columns = keys + [n for n in names if n not in keys] + list(EXTRA_COLUMNS)
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(columns)
        for record in ordered:
            summary = record.get("summary", {})
            point = record.get("point", {})
            row = [_cell(point.get(k)) for k in keys]
            row += [_cell(summary.get(n)) for n in columns[len(keys) : -len(EXTRA_COLUMNS)]]
            row += [
                _cell(record.get("convergence_time")),
                record.get("status", ""),
                record.get("key", ""),
                record.get("error") or "",
            ]
            writer.writerow(row)
        path = self.folder / RUNS_CSV
        path.write_text(buffer.getvalue(), encoding="utf-8")
        return path

    def write_summary(self, summary: dict[str, Any]) -> Path:
        path = self.folder / SUMMARY
        path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        return path


_FIELDS: dict[str, tuple[type | tuple[type, ...], str]] = {
    "key": (str, "a run key"),
    "point": (dict, "a table of swept values"),
    "status": (str, '"ok", "invalid" or "failed"'),
    "summary": (dict, "a table of the summary's scalars"),
    "failures": (list, "a list"),
    "convergence_time": ((int, float, type(None)), "a number or null"),
    "error": ((str, type(None)), "a string or null"),
}
_STATUSES = ("ok", "invalid", "failed")
_NUMBERS = ("V0", "V_final")


def _record(line: bytes) -> tuple[dict[str, Any] | None, str]:
    """``(record, "")`` for a sound line of ``records.jsonl``, else ``(None, problem)``."""
    if not line.strip():
        return None, "empty"
    try:
        record = json.loads(line.decode("utf-8"))
    except UnicodeDecodeError:
        return None, "not UTF-8 text"
    except (ValueError, RecursionError):
        return None, "not JSON"
    if not isinstance(record, dict):
        return None, "not a record (a JSON object)"
    for name, (kind, form) in _FIELDS.items():
        value = record.get(name)
        if isinstance(value, bool) or not isinstance(value, kind):
            return None, f"its {name} is not {form}"
    if record["status"] not in _STATUSES:
        return None, f"its status is not {_FIELDS['status'][1]}"
    summary = record["summary"]
    if not all(v is None or isinstance(v, bool | int | float | str) for v in summary.values()):
        return None, "its summary holds a value that is not a scalar"
    for name in _NUMBERS:  # what the maps compare
        value = summary.get(name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            return None, f"its summary's {name} is not a number"
    return record, ""


def _key_of(line: bytes) -> str | None:
    """The run key of a line that is no sound record, when it has one."""
    try:
        key = json.loads(line.decode("utf-8")).get("key")
    except (ValueError, RecursionError, AttributeError):
        return None
    return key if isinstance(key, str) else None


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, list | dict):
        return json.dumps(value)
    return str(value)
