"""One Results for every engine: a folder that ``tandem simulate`` writes, of each engine,
loads back into the same signals and summary, and plots its figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import ResultsError
from tandem.results import SCENE_FILE, Results

ROOT = Path(__file__).resolve().parents[1]
RUNS = {
    "paper": ("point1d.toml", ["duration=2.0"]),
    "star": ("three_point_arms.toml", ["duration=0.5"]),
}


@pytest.fixture(scope="module", params=sorted([*RUNS, "mujoco"]))
def folder(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    if request.param == "mujoco":  # the session's `tandem demo` folder (tests/conftest.py):
        # scenarios/beam_carry.toml through the writer of `tandem simulate`, run once
        result, out = request.getfixturevalue("demo_run")
        assert result.exit_code in (0, 1), result.output
        return out
    name, sets = RUNS[request.param]
    out = tmp_path_factory.mktemp(request.param) / "run"
    args = ["simulate", str(ROOT / "scenarios" / name), "--out", str(out), "-q"]
    for item in sets:
        args += ["--set", item]
    result = CliRunner().invoke(app, args)
    assert result.exit_code in (0, 1), result.output  # passed or failed: a complete folder
    return out


def test_a_folder_of_each_engine_loads_and_plots(folder: Path) -> None:
    results = Results.load(folder)
    figures = results.plot()
    assert isinstance(figures, dict) and figures
    written = {path.stem for path in (folder / "figures").glob("*.png")}
    assert set(figures) == written  # the figures the run wrote are the ones it plots
    import matplotlib.pyplot as plt

    for fig in figures.values():
        assert fig.axes and any(ax.lines or ax.collections for ax in fig.axes)
        plt.close(fig)


def test_a_loaded_folder_holds_what_was_written(folder: Path) -> None:
    results = Results.load(folder)
    again = Results.load(folder)
    assert results.summary == again.summary and results.summary["passed"] in (True, False)
    for name, array in results.signals.items():
        np.testing.assert_array_equal(array, again.signals[name])
    scene = folder / SCENE_FILE
    assert (SCENE_FILE in results.files) == scene.exists()
    if scene.exists():
        assert results.files[SCENE_FILE] == scene.read_text(encoding="utf-8")


def test_results_saved_again_plot_the_same_figures(folder: Path, tmp_path: Path) -> None:
    results = Results.load(folder)
    copy = results.save(tmp_path / "copy", figures=True)
    assert {p.name for p in (copy / "figures").glob("*.png")} == {
        p.name for p in (folder / "figures").glob("*.png")
    }
    assert Results.load(copy).files == results.files


def test_results_no_figure_draws_are_refused() -> None:
    results = Results({"t": [0.0, 1.0], "x_0": [0.0, 1.0]}, {"passed": True})
    with pytest.raises(ResultsError, match="no figures"):
        results.plot()


def test_an_incomplete_folder_does_not_load(folder: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    (copy / "INCOMPLETE").write_text("interrupted\n")
    with pytest.raises(ResultsError, match="incomplete"):
        Results.load(copy)


def test_a_run_file_must_have_a_plain_name() -> None:
    for name in ("../scene.xml", "summary.json", "", "a/b.xml"):
        with pytest.raises(ResultsError, match="plain file name"):
            Results({"t": [0.0]}, {}, files={name: "<mujoco/>"})


def test_per_arm_stacks_each_arms_signal_in_code_order(folder: Path) -> None:
    results = Results.load(folder)
    for name in ("F", "q", "tau", "shares", "theta"):
        try:
            stacked = results.per_arm(name)
        except KeyError:
            continue
        for arm in range(stacked.shape[1]):
            column = (
                results.signals[name][:, arm]
                if name == "shares"
                else results.signals.get(
                    f"{name}{arm + 1}", results.signals.get(f"{name}_{arm + 1}")
                )
            )
            np.testing.assert_array_equal(stacked[:, arm], column)
    with pytest.raises(KeyError, match="no arm has the signal"):
        results.per_arm("no_such_signal")
