"""A scenario run into a complete results folder: what ``tandem simulate`` and ``tandem demo``
do, as a library call.

:func:`run_into` runs a checked scenario with its engine (``paper``:
:func:`tandem.sim.paper.run.run_scenario`; ``mujoco``: :func:`tandem.sim.mujoco.run.run_carry`)
and writes, in one atomic step (:func:`tandem.results.write_atomically`; ``summary.json``
last):

- ``timeseries.csv`` (every ``stride``-th sample) and ``summary.json`` (the engine's
  summary plus ``tandem_version`` and ``timeseries_stride``; see docs/summary.md);
- ``scenario.toml``: the scenario as it was run (after ``--set``);
- ``figures/*.png``; ``scene.xml`` and the video (mujoco);
- ``report.html`` (:mod:`tandem.present.report`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from tandem.results import FIGURES_DIR, SUMMARY_FILE, Results, json_value, write_atomically

if TYPE_CHECKING:  # tandem.scenario is imported when a run starts
    from tandem.scenario import MujocoScenario, Scenario, TeamScenario

    # What tandem.scenario.parse_scenario returns: a checked scenario of any engine.
    CheckedScenario = Scenario | TeamScenario | MujocoScenario

__all__ = ["SCENARIO_FILE", "RunOutcome", "Verdict", "run_into", "verdict_of"]

SCENARIO_FILE = "scenario.toml"
Verdict = Literal["passed", "failed", "diverged", "stopped"]
Progress = Callable[[float], None]


@dataclass(frozen=True)
class RunOutcome:
    """A finished run's folder and what is in it.

    Attributes:
        folder: the results folder.
        summary: ``summary.json`` as written.
        verdict: :func:`verdict_of` the summary.
        figures: the figure files.
        video: the video file, or None.
        report: ``report.html``.
    """

    folder: Path
    summary: dict[str, Any]
    verdict: Verdict
    figures: tuple[Path, ...]
    video: Path | None
    report: Path


def verdict_of(summary: dict[str, Any]) -> Verdict:
    """The run's verdict in one word: ``passed`` (completed and met its criteria),
    ``diverged`` (the state or the forces blew up and the run stopped), ``stopped`` (it
    stopped early for another reason, such as a wall-clock budget) or ``failed``."""
    if summary.get("diverged"):
        return "diverged"
    if summary.get("incomplete"):
        return "diverged" if "diverged" in str(summary.get("stop_reason")) else "stopped"
    return "passed" if summary.get("passed") is True else "failed"


def _finish(
    folder: Path, summary: dict[str, Any], scenario_text: str, extras: dict[str, Any]
) -> dict[str, Any]:
    """Add the folder's own keys to the summary, write scenario.toml, the report and,
    last, summary.json (inside the temporary folder of the atomic write)."""
    from tandem import __version__
    from tandem.present.report import write_report

    summary = json_value({**summary, "tandem_version": __version__, **extras})
    (folder / SCENARIO_FILE).write_text(scenario_text, encoding="utf-8")
    write_report(folder, summary, scenario_text)
    text = json.dumps(summary, indent=2, allow_nan=False)
    (folder / SUMMARY_FILE).write_text(text + "\n", encoding="utf-8")
    return summary


def run_into(
    scenario: CheckedScenario,
    scenario_text: str,
    out: str | Path,
    *,
    progress: Progress | None = None,
    video: bool | None = None,
    stride: int = 1,
    ignored_by_git: bool = False,
) -> RunOutcome:
    """Run ``scenario`` and write its complete results folder ``out`` (see the module).

    Args:
        scenario: a checked scenario (:func:`tandem.scenario.parse_scenario`).
        scenario_text: its TOML text, written as ``scenario.toml``.
        out: the results folder (created; files already in it are replaced).
        progress: called with the simulated time [s] as the run goes (engines that report).
        video: render the video (mujoco); None follows the scenario's ``video`` key.
        stride: keep every ``stride``-th sample in ``timeseries.csv`` (the summary and
            the figures use every sample). A mujoco run so thinned cannot be replayed.
        ignored_by_git: also write a ``.gitignore`` that ignores the folder itself.

    Raises:
        TandemError: the run or the writing failed (``ResultsError``, ``SimulationError``).
    """
    from tandem.scenario import MujocoScenario

    folder = Path(out)
    extras = {"timeseries_stride": stride}
    result: dict[str, Any] = {}

    if isinstance(scenario, MujocoScenario):
        from tandem.sim.mujoco.run import run_carry, save_carry

        run = run_carry(scenario, progress=progress)
        if stride > 1:
            run.columns = Results(run.columns).every(stride).columns
        wants_video = scenario.video if video is None else video

        def writer(tmp: Path) -> None:
            save_carry(run, tmp, video=wants_video)
            if ignored_by_git:
                (tmp / ".gitignore").write_text("*\n", encoding="utf-8")
            result["summary"] = _finish(tmp, run.summary, scenario_text, extras)

    else:
        from tandem.sim.paper.run import run_scenario

        results = run_scenario(scenario, progress=progress)

        def writer(tmp: Path) -> None:
            (tmp / FIGURES_DIR).mkdir()
            results.plot(tmp / FIGURES_DIR)
            results.every(stride).write(tmp)
            if ignored_by_git:
                (tmp / ".gitignore").write_text("*\n", encoding="utf-8")
            result["summary"] = _finish(tmp, results.summary, scenario_text, extras)

    write_atomically(folder, writer)
    summary = result["summary"]
    name = summary.get("video")
    return RunOutcome(
        folder=folder,
        summary=summary,
        verdict=verdict_of(summary),
        figures=tuple(sorted((folder / FIGURES_DIR).glob("*.png"))),
        video=folder / name if name else None,
        report=folder / "report.html",
    )
