"""The library's error contract for a results folder read back: Results.load.

A folder tampered with, or not a results folder at all, is one ResultsError (a
TandemError) with a one-line message naming the file, within bounded memory and time:
never a RecursionError, MemoryError, UnicodeDecodeError or a NumPy warning.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tandem.errors import ResultsError, TandemError
from tandem.results import INCOMPLETE_FILE, SUMMARY_FILE, TIMESERIES_FILE, Results
from tandem.results.reading import MAX_SUMMARY_DEPTH, MAX_TIMESERIES_BYTES

SUMMARY = {"passed": True, "failures": [], "V0": 1.0}


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A valid results folder (saved and loadable)."""
    out = tmp_path / "run"
    Results.from_signals({"t": np.linspace(0, 1, 5), "x1": np.ones((5, 2))}, SUMMARY).save(out)
    Results.load(out)
    return out


def _refused(folder: Path, name: str) -> str:
    """The one-line ResultsError that loading ``folder`` raises, naming ``name``."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ResultsError) as info:
            Results.load(folder)
    message = str(info.value)
    assert isinstance(info.value, TandemError)
    assert message and "\n" not in message, message
    assert name in message, message
    return message


@pytest.mark.parametrize("depth", [MAX_SUMMARY_DEPTH + 1, 5_000, 100_000])
@pytest.mark.parametrize("bracket", ["[]", "{}"])
def test_a_summary_nested_deeply_is_refused_naming_the_file(
    folder: Path, depth: int, bracket: str
) -> None:
    inner = '"x": ' if bracket == "{}" else ""
    text = (bracket[0] + inner) * depth + "1" + bracket[1] * depth
    (folder / SUMMARY_FILE).write_text('{"passed": true, "deep": ' + text + "}")
    assert "nested" in _refused(folder, SUMMARY_FILE)


def test_a_huge_timeseries_is_refused_before_it_is_read(folder: Path) -> None:
    path = folder / TIMESERIES_FILE
    with path.open("r+b") as handle:  # sparse: no disk, no memory
        handle.truncate(MAX_TIMESERIES_BYTES + 1)
    assert "MiB" in _refused(folder, TIMESERIES_FILE)


def test_a_timeseries_larger_than_the_free_memory_allows_is_refused(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tandem.results.reading as reading

    monkeypatch.setattr(reading, "available_memory", lambda: 100)
    assert "more than" in _refused(folder, TIMESERIES_FILE)


@pytest.mark.parametrize(
    ("name", "content"),
    [
        (SUMMARY_FILE, b"\xff\xfe not utf-8"),
        (SUMMARY_FILE, b"[1, 2]"),
        (SUMMARY_FILE, b"null"),
        (SUMMARY_FILE, b'{"passed": tru'),
        (SUMMARY_FILE, b'{"x": ' + b"9" * 5000 + b"}"),
        (SUMMARY_FILE, b'{"x": NaN, "y": 1j}'),
        (TIMESERIES_FILE, b"t,x1_0\n0,1\n1\n"),
        (TIMESERIES_FILE, b"t,x1_0\n0,a\n"),
        (TIMESERIES_FILE, b"\xff\xfe\n"),
        (TIMESERIES_FILE, b"t,t\n0,1\n"),
    ],
    ids=["not-utf8", "a-list", "null", "torn", "5000-digits", "not-json", "ragged",
         "a-letter", "csv-not-utf8", "repeated-column"],
)  # fmt: skip
def test_a_tampered_file_is_one_line_naming_it(folder: Path, name: str, content: bytes) -> None:
    (folder / name).write_bytes(content)
    _refused(folder, name)


@pytest.mark.parametrize("name", [SUMMARY_FILE, TIMESERIES_FILE])
def test_a_missing_file_or_a_folder_in_its_place_names_it(folder: Path, name: str) -> None:
    (folder / name).unlink()
    _refused(folder, name)
    (folder / name).mkdir()
    assert "regular file" in _refused(folder, name)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
@pytest.mark.parametrize("name", [SUMMARY_FILE, TIMESERIES_FILE])
def test_an_endless_file_in_a_folder_is_refused(folder: Path, name: str) -> None:
    (folder / name).unlink()
    (folder / name).symlink_to("/dev/zero")
    assert "regular file" in _refused(folder, name)


def test_a_fifo_in_place_of_the_summary_is_refused_without_blocking(folder: Path) -> None:
    (folder / SUMMARY_FILE).unlink()
    os.mkfifo(folder / SUMMARY_FILE)
    assert "regular file" in _refused(folder, SUMMARY_FILE)


def test_an_incomplete_folder_is_refused(folder: Path) -> None:
    (folder / INCOMPLETE_FILE).write_text("interrupted\n")
    assert "incomplete" in _refused(folder, INCOMPLETE_FILE)


def test_an_empty_timeseries_reads_as_no_samples(folder: Path) -> None:
    (folder / TIMESERIES_FILE).write_text("t,x1_0,x1_1\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = Results.load(folder)
    assert loaded.t.shape == (0,) and loaded.vector("x1").shape == (0, 2)


def test_a_loaded_summary_that_fits_no_model_is_a_results_error_on_typed_access(
    folder: Path,
) -> None:
    summary: dict[str, Any] = json.loads((folder / SUMMARY_FILE).read_text())
    loaded = Results.load(folder)
    assert loaded.summary == summary
    with pytest.raises(ResultsError, match=r"scenario\.engine"):
        loaded.typed_summary  # noqa: B018
