"""A sweep's folder: its manifest, one record per run, and the tables made from them.

``DIR/sweep.json`` names the sweep (:attr:`~tandem.sweep.spec.SweepSpec.sweep_id`); a
folder that holds another sweep, or anything else, is refused, so results are never
mixed. ``DIR/records.jsonl`` gets one line per finished run, appended and flushed to disk
as the results arrive; a sweep that starts again reads it and runs only what is missing
(a line cut short by a crash is dropped and its run done again). ``runs.csv`` and
``summary.json`` are written from the records at the end, each run once.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tandem.sweep.spec import OutputConflictError, SweepSpec

__all__ = ["MANIFEST", "RECORDS", "RUNS_CSV", "SUMMARY", "Store"]

MANIFEST = "sweep.json"
RECORDS = "records.jsonl"
RUNS_CSV = "runs.csv"
SUMMARY = "summary.json"
EXTRA_COLUMNS = ("convergence_time", "status", "run_key", "error")


class Store:
    """The folder of one sweep (see the module docstring)."""

    def __init__(self, out: str | Path, spec: SweepSpec) -> None:
        self.folder = Path(out)
        self.spec = spec
        manifest = self.folder / MANIFEST
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputConflictError(f"--out {self.folder}: is a file, not a folder")
        if manifest.is_file():
            try:
                held = json.loads(manifest.read_text(encoding="utf-8")).get("sweep_id")
            except (OSError, ValueError, AttributeError):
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
        self._records = self.folder / RECORDS

    def done(self) -> dict[str, dict[str, Any]]:
        """The records on disk by run key (the first of any repeat); a torn last line is
        cut off so that the next append starts a fresh line."""
        out: dict[str, dict[str, Any]] = {}
        if not self._records.is_file():
            return out
        raw = self._records.read_bytes()
        good = raw.rfind(b"\n") + 1
        if good < len(raw):
            with self._records.open("r+b") as handle:
                handle.truncate(good)
        for line in raw[:good].decode("utf-8").splitlines():
            try:
                record = json.loads(line)
            except ValueError:
                continue
            if isinstance(record, dict) and "key" in record:
                out.setdefault(str(record["key"]), record)
        return out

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
