"""Results: columns and summary, save/load round trip, atomic writes, figures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tandem.errors import ResultsError
from tandem.results import SUMMARY_FILE, TIMESERIES_FILE, Results, write_atomically
from tandem.scenario import parse_scenario
from tandem.sim.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]
POINT = (
    (ROOT / "scenarios" / "point1d.toml").read_text().replace("duration = 10.0", "duration = 2.0")
)

REQUIRED_SUMMARY = (
    "passed",
    "V0",
    "V_final",
    "max_Vdot",
    "final_position_error",
    "final_force_error",
)


@pytest.fixture(scope="module")
def results() -> Results:
    return run_scenario(parse_scenario(POINT))


def test_columns_and_summary(results: Results) -> None:
    for name in ("t", "V", "Vdot", "V_pred", "Vdot_pred", "x1_0", "x2_0", "Fc_0", "e1_0", "ef_0"):
        assert name in results.columns
    assert results.t[1] - results.t[0] == pytest.approx(1e-3)
    assert results.t[-1] == pytest.approx(2.0)
    for key in REQUIRED_SUMMARY:
        assert key in results.summary
    assert results.passed is bool(results.summary["passed"])
    assert results.summary["V0"] == pytest.approx(results["V"][0])
    assert results.vector("x1").shape == (results.t.shape[0], 1)


def test_v_pred_follows_v_on_a_proven_run(results: Results) -> None:
    assert np.abs(results["V_pred"] - results["V"]).max() < 1e-4 * results["V"][0]


def test_save_and_load_round_trip(results: Results, tmp_path: Path) -> None:
    folder = results.save(tmp_path / "run")
    assert (folder / TIMESERIES_FILE).is_file() and (folder / SUMMARY_FILE).is_file()
    back = Results.load(folder)
    assert list(back.columns) == list(results.columns)
    for name, column in results.columns.items():
        np.testing.assert_array_equal(back[name], column)  # %.17g is exact
    assert back.summary == results.summary
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary left behind


def test_summary_is_strict_json_with_null_for_non_finite(tmp_path: Path) -> None:
    res = Results(
        {"t": np.array([0.0, 1.0]), "V": np.array([np.nan, 1.0])}, {"V0": np.nan, "n": np.int64(3)}
    )
    res.save(tmp_path)
    data = json.loads((tmp_path / SUMMARY_FILE).read_text())
    assert data == {"V0": None, "n": 3}


def test_failed_writer_leaves_nothing(tmp_path: Path) -> None:
    def broken(folder: Path) -> None:
        (folder / "half.csv").write_text("t\n0\n")
        raise RuntimeError("the disk is full")

    with pytest.raises(RuntimeError):
        write_atomically(tmp_path / "out", broken)
    assert list(tmp_path.iterdir()) == []


def test_existing_folder_gets_its_files_replaced(results: Results, tmp_path: Path) -> None:
    (tmp_path / SUMMARY_FILE).write_text("old")
    (tmp_path / "notes.txt").write_text("kept")
    results.save(tmp_path)
    assert json.loads((tmp_path / SUMMARY_FILE).read_text()) == results.summary
    assert (tmp_path / "notes.txt").read_text() == "kept"


def test_bad_columns_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ResultsError):
        Results({"t": np.zeros(3), "V": np.zeros(2)})
    with pytest.raises(ResultsError):
        Results({"V": np.zeros(2)})
    with pytest.raises(ResultsError):
        Results.load(tmp_path)


def test_figures_are_written(results: Results, tmp_path: Path) -> None:
    paths = results.plot(tmp_path)
    assert sorted(p.name for p in paths) == [
        "errors.png",
        "forces.png",
        "lyapunov.png",
        "positions.png",
    ]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_functions_take_an_axes(results: Results) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tandem import plots

    _, ax = plt.subplots()
    for draw in (plots.plot_lyapunov, plots.plot_vdot, plots.plot_forces, plots.plot_positions,
                 plots.plot_position_errors, plots.plot_force_errors):  # fmt: skip
        assert draw(results, ax) is ax
        assert draw(results) is not None  # a new figure without an axes
    plt.close("all")
