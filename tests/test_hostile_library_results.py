"""The library's error contract for a results folder read back: Results.load.

A folder tampered with, or not a results folder at all, is one ResultsError (a
TandemError) with a one-line message naming the file, within bounded memory and time:
never a RecursionError, MemoryError, UnicodeDecodeError or a NumPy warning.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tandem.errors import ResultsError, TandemError
from tandem.results import INCOMPLETE_FILE, SUMMARY_FILE, TIMESERIES_FILE, Recording, Results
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


# --- Results' own arguments: each violation the probe found ---------------------------------

T5 = np.linspace(0.0, 1.0, 5)


def _results() -> Results:
    return Results.from_signals({"t": T5, "x1": np.ones((5, 2))}, SUMMARY)


def _one_line_results_error(call: Callable[[], Any], *names: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ResultsError) as info:
            call()
    message = str(info.value)
    assert message and "\n" not in message, message
    assert all(name in message for name in names), message


@pytest.mark.parametrize("digits", [1j, "x", None, True, [], np.ones(3), 0, 18, 2.5, math.nan])
def test_digits_that_are_no_whole_number_in_1_to_17_are_refused(
    tmp_path: Path, digits: Any
) -> None:
    _one_line_results_error(lambda: _results().write(tmp_path, digits=digits), "digits")
    _one_line_results_error(lambda: _results().save(tmp_path / "s", digits=digits), "digits")
    assert not (tmp_path / "s").exists() and not list(tmp_path.glob(".s.*"))


@pytest.mark.parametrize("stride", [2**63, 10**30, 6, 5])
def test_a_stride_beyond_the_samples_keeps_the_first_and_the_last(stride: int) -> None:
    thinned = _results().every(stride)
    assert thinned.t.tolist() == [0.0, 1.0]


@pytest.mark.parametrize("directory", [None, 1.0, object(), "", b"x", ["x"]])
def test_a_folder_that_is_no_path_is_refused(directory: Any) -> None:
    _one_line_results_error(lambda: _results().save(directory), "directory")
    _one_line_results_error(lambda: Results.load(directory), "directory")
    _one_line_results_error(lambda: _results().write(directory), "directory")


@pytest.mark.parametrize("name", [None, 1.0, 5, ("x",), object()])
def test_a_name_that_is_no_string_is_a_key_error(name: Any) -> None:
    with pytest.raises(KeyError):
        _results()[name]
    assert not _results().has(name)
    with pytest.raises(KeyError):
        _results().vector(name)


@pytest.mark.parametrize("value", [math.nan, 1j, "x", None, True, np.ones(3), object(), [1.0]])
def test_columns_signals_and_files_that_are_no_mapping_are_refused(value: Any) -> None:
    if value is not None:
        _one_line_results_error(lambda: Results(value), "columns")
        _one_line_results_error(lambda: Results.from_signals(value), "signals")
        _one_line_results_error(lambda: Results.from_signals({"t": T5}, files=value), "files")
    recording: Any = "x" if value is None else value
    _one_line_results_error(
        lambda: Results.from_signals({"t": T5}, recording=recording), "recording"
    )


@pytest.mark.parametrize("fps", [math.nan, math.inf, 0, -1.0, "x", None, True, 1j, np.ones(2)])
def test_a_recording_with_a_bad_frame_rate_is_refused(fps: Any) -> None:
    _one_line_results_error(lambda: Recording(object(), [np.zeros(3)], fps), "fps")


def test_a_recording_without_a_model_or_frames_is_refused() -> None:
    _one_line_results_error(lambda: Recording(None, [np.zeros(3)], 30.0), "model")
    frames: Any = "frames"
    _one_line_results_error(lambda: Recording(object(), frames, 30.0), "frames")


def test_a_million_columns_are_checked_in_linear_time() -> None:
    # two signals writing the same CSV columns were found with list.count: quadratic
    signals = {"t": [0.0], **{f"s{k}": [0.0] for k in range(200_000)}}
    assert len(Results.from_signals(signals).signals) == 200_001


def test_docs_limits_names_the_caps_with_their_values() -> None:
    from tandem.results import reading

    page = (Path(__file__).resolve().parents[1] / "docs" / "limits.md").read_text()
    for name, value, written, text in [
        ("MAX_SUMMARY_BYTES", reading.MAX_SUMMARY_BYTES, 64 << 20, "64 MiB"),
        ("MAX_TIMESERIES_BYTES", reading.MAX_TIMESERIES_BYTES, 2 << 30, "2 GiB"),
        ("MAX_SUMMARY_DEPTH", reading.MAX_SUMMARY_DEPTH, 32, "32 levels"),
    ]:
        assert f"`{name}`" in page and text in page, name
        assert value == written, f"{name} changed: update docs/limits.md"
