"""Results: columns and summary, save/load round trip, atomic writes, figures."""

from __future__ import annotations

import ast
import importlib
import json
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem import _mpl
from tandem.errors import ResultsError
from tandem.results import SUMMARY_FILE, TIMESERIES_FILE, Results, write_atomically
from tandem.sim import parse_scenario, run_scenario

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
    for name, column in results.columns.items():  # CSV_DIGITS = 10 significant digits
        np.testing.assert_allclose(back[name], column, rtol=5e-10, atol=0.0)
    assert back.summary == results.summary
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary left behind
    exact = Results.load(results.save(tmp_path / "exact", digits=17))
    for name, column in results.columns.items():
        np.testing.assert_array_equal(exact[name], column)  # %.17g is exact


def test_csv_numbers_have_at_most_10_digits_and_torques_are_exact(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 7)
    res = Results.from_signals(
        {"t": t, "V": np.pi * (1.0 + t), "tau1": np.full((7, 2), np.e)}, {"passed": True}
    )
    res.save(tmp_path)
    rows = (tmp_path / TIMESERIES_FILE).read_text().splitlines()
    assert rows[0] == "t,V,tau1_0,tau1_1"
    for row in rows[1:]:
        cells = row.split(",")
        for cell in cells[:2]:
            assert len(cell.replace("-", "").replace(".", "").split("e")[0].lstrip("0")) <= 10
        assert float(cells[2]) == np.e  # a replay through scene.xml needs the torques exact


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


@pytest.mark.parametrize("samples", [1, 2])
@pytest.mark.parametrize("lyapunov", ["finite", "nan"])
def test_a_run_of_one_or_two_samples_is_drawn_without_warnings(
    results: Results, samples: int, lyapunov: str, tmp_path: Path
) -> None:
    # a run stopped at its first sample with no V drew its time axis from t[0] to t[0]:
    # matplotlib warned "identical low and high xlims" (now _mpl.set_span leaves it alone)
    signals = {name: array[:samples].copy() for name, array in results.signals.items()}
    if lyapunov == "nan":
        signals["V"][:] = np.nan
    short = Results.from_signals(signals, results.summary)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = short.plot(tmp_path)
    assert len(paths) == 4


def test_set_span_sets_only_a_span() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _mpl.set_span(ax, 3.0, 3.0)
        _mpl.set_span(ax, 0.0, np.inf, axis="y")
        before = ax.get_xlim()
        _mpl.set_span(ax, 0.25, 0.5)
    assert before != (0.25, 0.5) and ax.get_xlim() == (0.25, 0.5)
    plt.close(fig)


def test_plot_functions_take_an_axes(results: Results) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tandem.present import plots

    _, ax = plt.subplots()
    for draw in (plots.plot_lyapunov, plots.plot_vdot, plots.plot_forces, plots.plot_positions,
                 plots.plot_position_errors, plots.plot_force_errors):  # fmt: skip
        assert draw(results, ax) is ax
        assert draw(results) is not None  # a new figure without an axes
    plt.close("all")


# --- labelled arrays ----------------------------------------------------------------------


def test_vectors_are_arrays_with_labels(results: Results) -> None:
    x1 = results.signals["x1"]
    assert x1.shape == (results.t.shape[0], 1)
    assert results.labels["x1"] == ("x1_0",)
    assert results.labels["V"] == ("V",)
    np.testing.assert_array_equal(results["x1"], x1)
    np.testing.assert_array_equal(results["x1_0"], x1[:, 0])
    assert results.vector("x1") is x1


def test_from_signals_flattens_only_for_the_csv(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 5)
    q = np.arange(15.0).reshape(5, 3)
    res = Results.from_signals({"t": t, "V": t**2, "q1": q}, {"passed": True})
    assert list(res.columns) == ["t", "V", "q1_0", "q1_1", "q1_2"]
    res.save(tmp_path)
    header = (tmp_path / TIMESERIES_FILE).read_text().splitlines()[0]
    assert header == "t,V,q1_0,q1_1,q1_2"
    back = Results.load(tmp_path)
    assert list(back.signals) == ["t", "V", "q1"]
    np.testing.assert_array_equal(back.vector("q1"), q)
    assert back.passed


def test_flat_columns_group_into_vectors() -> None:
    t = np.zeros(3)
    res = Results({"t": t, "a_0": t, "a_1": t + 1, "b_1": t, "c": t, "c_0": t, "obj_x": t})
    assert res.signals["a"].shape == (3, 2)
    assert {"b_1", "c", "c_0", "obj_x"} <= set(res.signals)  # no b_0, or c itself is taken
    assert list(res.columns) == ["t", "a_0", "a_1", "b_1", "c", "c_0", "obj_x"]


def test_a_signal_that_is_not_over_the_samples_is_refused() -> None:
    with pytest.raises(ResultsError, match=r"'q1' has shape \(4, 2\)"):
        Results.from_signals({"t": np.zeros(3), "q1": np.zeros((4, 2))})


def test_a_signal_with_three_axes_is_refused() -> None:
    with pytest.raises(ResultsError, match="q1"):
        Results.from_signals({"t": np.zeros(3), "q1": np.zeros((3, 2, 2))})


def test_signals_that_write_the_same_column_are_refused() -> None:
    with pytest.raises(ResultsError, match="x_0"):
        Results.from_signals({"t": np.zeros(2), "x": np.zeros((2, 1)), "x_0": np.zeros(2)})


def test_a_signal_that_is_not_numbers_is_refused() -> None:
    with pytest.raises(ResultsError, match="numbers"):
        Results.from_signals({"t": np.zeros(2), "V": ["a", "b"]})


@pytest.mark.parametrize("name", ["a,b", 'say "hi"', "two\nlines", "tab\there", " V", "V ", ""])
def test_a_column_name_the_csv_cannot_hold_is_refused(name: str) -> None:
    with pytest.raises(ResultsError):
        Results({"t": np.zeros(2), name: np.zeros(2)})


def test_a_column_name_that_is_not_a_string_is_refused() -> None:
    with pytest.raises(ResultsError):
        Results({"t": np.zeros(2), 3: np.zeros(2)})  # type: ignore[dict-item]


_NAMES = st.text(
    st.characters(blacklist_categories=("Cc", "Cs", "Zl", "Zp"), blacklist_characters=',"'),
    min_size=1,
    max_size=12,
).filter(lambda name: name == name.strip() and name != "t")


@settings(max_examples=40, deadline=None)
@given(st.lists(_NAMES, min_size=1, max_size=6, unique=True), st.integers(1, 4))
def test_every_name_save_writes_load_reads_back(names: list[str], samples: int) -> None:
    """Any column name that Results accepts is written and read back exactly."""
    rng = np.random.default_rng(len(names) * samples)
    columns = {"t": np.arange(samples, dtype=float)}
    columns |= {name: rng.standard_normal(samples) for name in names}
    columns[names[0]][0] = np.nan  # non-finite numbers survive too
    res = Results(columns)
    with tempfile.TemporaryDirectory() as folder:
        back = Results.load(res.save(Path(folder) / "run", digits=17))
    assert list(back.columns) == list(res.columns)
    for name, column in res.columns.items():
        np.testing.assert_array_equal(back[name], column)  # 17 digits are exact


def test_a_run_with_no_samples_round_trips(tmp_path: Path) -> None:
    back = Results.load(Results({"t": np.zeros(0), "V": np.zeros(0)}).save(tmp_path))
    assert back.t.shape == (0,) and list(back.columns) == ["t", "V"]


def test_a_summary_that_is_not_an_object_is_refused(tmp_path: Path) -> None:
    Results({"t": np.zeros(2)}).save(tmp_path)
    (tmp_path / SUMMARY_FILE).write_text("[1, 2]")
    with pytest.raises(ResultsError, match="JSON object"):
        Results.load(tmp_path)


def test_a_csv_with_a_short_row_is_refused(tmp_path: Path) -> None:
    Results({"t": np.zeros(2), "V": np.ones(2)}).save(tmp_path)
    (tmp_path / TIMESERIES_FILE).write_text("t,V\n0,1\n1\n")
    with pytest.raises(ResultsError):
        Results.load(tmp_path)


# --- results are data, plots take results ---------------------------------------------------


def _imports(module: str) -> set[str]:
    source = Path(importlib.import_module(module).__file__ or "").read_text()
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module:
            found |= {node.module} | {f"{node.module}.{alias.name}" for alias in node.names}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return found


def test_results_do_not_import_the_plots() -> None:
    assert not {m for m in _imports("tandem.results") if "plots" in m}
    assert "tandem.results" in _imports("tandem.present.plots")
    code = (
        "import sys, tandem.results; "
        "print('tandem.present.plots' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_plot_functions_return_their_axes_or_a_new_one(results: Results) -> None:
    from matplotlib.axes import Axes

    from tandem.present import plots

    for draw in (plots.plot_lyapunov, plots.plot_vdot, plots.plot_forces, plots.plot_positions,
                 plots.plot_position_errors, plots.plot_force_errors):  # fmt: skip
        ax = draw(results)
        assert isinstance(ax, Axes) and ax.get_xlabel() == "t [s]"
    figures = results.plot()
    assert isinstance(figures, dict) and sorted(figures) == sorted(plots.FIGURES)
    _mpl.pyplot().close("all")


# --- the one backend selection ----------------------------------------------------------------


def _backend_in_a_fresh_process(env: dict[str, str], headless: str) -> str:
    code = f"from tandem import _mpl; print(_mpl.pyplot(headless={headless}).get_backend())"
    base = {
        k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")
    }
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=base | env
    )
    return out.stdout.strip().lower()


def test_no_display_means_agg() -> None:
    assert _backend_in_a_fresh_process({}, "None") == "agg"


def test_headless_asked_means_agg_even_with_a_backend_set() -> None:
    assert _backend_in_a_fresh_process({"MPLBACKEND": "svg"}, "True") == "agg"


def test_a_backend_the_user_set_is_kept() -> None:
    assert _backend_in_a_fresh_process({"MPLBACKEND": "svg"}, "None") == "svg"


def test_an_imported_pyplot_keeps_its_backend() -> None:
    code = (
        "import matplotlib; matplotlib.use('svg'); import matplotlib.pyplot; "
        "from tandem import _mpl; print(_mpl.pyplot(headless=True).get_backend())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().lower() == "svg"


def test_has_display_reads_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not _mpl.has_display()
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert _mpl.has_display()


# --- figures that tell the story ------------------------------------------------------------


def _figure_results(v: np.ndarray, summary: dict[str, object] | None = None) -> Results:
    t = np.linspace(0.0, 1.0, v.size)
    one = np.zeros((v.size, 1))
    return Results.from_signals(
        {"t": t, "V": v, "V_pred": v - 0.5 * t, "Vdot": np.gradient(v, t), "Vdot_pred": -t,
         "x1": one, "x2": one + 0.1, "Fc": one, "e1": one, "e2": one, "ef": one},
        summary or {},
    )  # fmt: skip


def test_v_spanning_decades_is_drawn_on_a_log_scale() -> None:
    from tandem.present import plots

    t = np.linspace(0.0, 1.0, 50)
    log_ax = plots.plot_lyapunov(_figure_results(2.0 * np.exp(-12.0 * t)))
    assert log_ax.get_yscale() == "log"
    assert any("where > 0" in text.get_text() for text in log_ax.get_legend().get_texts())
    assert plots.plot_lyapunov(_figure_results(2.0 - t)).get_yscale() == "linear"
    _mpl.pyplot().close("all")


def test_a_failed_rise_check_marks_the_rise() -> None:
    from tandem.present import plots

    t = np.linspace(0.0, 1.0, 50)
    v = 2.0 - t + 0.3 * np.exp(-((t - 0.6) ** 2) / 0.005)
    ax = plots.plot_lyapunov(_figure_results(v, {"V_nonincreasing": False}))
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert any(label.startswith("V rose") for label in labels)
    clean = plots.plot_lyapunov(_figure_results(2.0 - t, {"V_nonincreasing": True}))
    assert not any("rose" in text.get_text() for text in clean.get_legend().get_texts())
    _mpl.pyplot().close("all")


def test_one_dimensional_legends_have_no_index() -> None:
    from tandem.present import plots

    res = _figure_results(np.linspace(2.0, 1.0, 20), {"axes": ["0"]})
    labels = [text.get_text() for text in plots.plot_positions(res).get_legend().get_texts()]
    assert labels == ["x1", "x2"]
    styles = {line.get_label(): line.get_linestyle() for line in plots.plot_positions(res).lines}
    assert styles["x1"] != styles["x2"]  # coinciding curves stay visible
    forces = [text.get_text() for text in plots.plot_forces(res).get_legend().get_texts()]
    assert forces == ["F_c", "F_d"]
    _mpl.pyplot().close("all")


def test_summary_is_moved_last_and_the_marker_goes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Into an existing folder: the old summary goes first, the new one comes last."""
    from tandem.results import INCOMPLETE_FILE, is_complete

    target = tmp_path / "run"
    Results({"t": np.zeros(2)}).save(target)
    assert is_complete(target)
    moves: list[tuple[str, bool]] = []
    real_replace = os.replace

    def replace(src: object, dst: object) -> None:
        moves.append((Path(str(dst)).name, (target / SUMMARY_FILE).exists()))
        real_replace(src, dst)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "replace", replace)
    Results({"t": np.ones(3), "V": np.ones(3)}, {"passed": True}).save(target, figures=False)
    assert moves[-1][0] == SUMMARY_FILE
    assert not any(present for _, present in moves)  # no old summary beside new files
    assert is_complete(target) and not (target / INCOMPLETE_FILE).exists()


def test_mark_incomplete_removes_the_summary(tmp_path: Path) -> None:
    from tandem.results import INCOMPLETE_FILE, is_complete, mark_incomplete

    Results({"t": np.zeros(2)}).save(tmp_path)
    mark_incomplete(tmp_path, "interrupted")
    assert not is_complete(tmp_path) and not (tmp_path / SUMMARY_FILE).exists()
    assert "interrupted" in (tmp_path / INCOMPLETE_FILE).read_text()
