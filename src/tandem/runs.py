"""A scenario run into a complete results folder: what ``tandem simulate`` and ``tandem demo``
do, as a library call.

:func:`run_into` runs a built scenario with its engine (:func:`tandem.sim.run_setup`)
and writes its :class:`~tandem.results.Results`, in one atomic step
(:func:`tandem.results.write_atomically`; ``summary.json`` last):

- ``timeseries.csv`` (every ``stride``-th sample) and ``summary.json`` (the engine's
  summary plus ``tandem_version`` and ``timeseries_stride``; see docs/summary.md);
- ``scenario.toml``: the scenario as it was run (after ``--set``);
- ``figures/*.png``; ``scene.xml`` and the video (mujoco);
- ``report.html`` (:mod:`tandem.present.report`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tandem._version import __version__
from tandem.errors import OutOfTimeError
from tandem.present.report import REPORT_FILE
from tandem.present.video import VIDEO_FILES
from tandem.results import (
    FIGURES_DIR,
    GITIGNORE_TEXT,
    Results,
    Verdict,
    verdict_of,
    write_atomically,
)

__all__ = ["SCENARIO_FILE", "RunOutcome", "Verdict", "run_into", "verdict_of"]

SCENARIO_FILE = "scenario.toml"
RUN_FILES = (SCENARIO_FILE, REPORT_FILE, *VIDEO_FILES)
"""What a run writes beside its Results' own files: an older run's are replaced or removed."""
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


def run_into(
    setup: Any,
    scenario_text: str,
    out: str | Path,
    *,
    progress: Progress | None = None,
    video: bool | None = None,
    stride: int = 1,
    ignored_by_git: bool = False,
    phase: Callable[[str], None] | None = None,
) -> RunOutcome:
    """Run a built scenario and write its complete results folder ``out`` (see the module).

    Args:
        setup: a checked scenario's setup (:func:`tandem.sim.build`), of any engine.
        scenario_text: its TOML text, written as ``scenario.toml``.
        out: the results folder (created; files already in it are replaced).
        progress: called with the simulated time [s] as the run goes.
        video: render the video (a run that keeps a recording: mujoco); None: when the
            run kept one (the scenario's ``video`` key).
        stride: keep every ``stride``-th sample in ``timeseries.csv`` (the summary and
            the figures use every sample). A mujoco run so thinned cannot be replayed.
        ignored_by_git: also write a ``.gitignore`` that ignores the folder itself.
        phase: called with what is being done after the loop ("figures", "video", ...).

    The scenario's ``wall_budget`` covers the whole run: the loop stops when it runs out,
    and so does the video, which is then left out and the run marked incomplete
    (``stop_reason`` says so; the verdict is ``stopped``).

    Raises:
        TandemError: the run or the writing failed (``ResultsError``, ``SimulationError``).
    """
    from tandem.present.report import write_report
    from tandem.sim import run_setup

    folder = Path(out)
    deadline = time.perf_counter() + setup.scenario.wall_budget
    results = run_setup(setup, progress=progress)
    results.summary.update(tandem_version=__version__, timeseries_stride=stride)
    recorded = results.recording is not None and bool(results.recording.frames)
    wants_video = recorded and (video is None or video)
    say = phase or (lambda _: None)

    def writer(tmp: Path) -> None:
        say("figures")
        (tmp / FIGURES_DIR).mkdir()
        results.plot(tmp / FIGURES_DIR)
        if wants_video:
            say("video")
            _video(results, tmp, deadline, setup.scenario.wall_budget)
        say("results")
        results.every(stride).write(tmp)
        (tmp / SCENARIO_FILE).write_text(scenario_text, encoding="utf-8")
        if ignored_by_git:
            (tmp / ".gitignore").write_text(GITIGNORE_TEXT, encoding="utf-8")
        say("report")
        write_report(tmp, results, scenario_text, verdict=verdict_of(results.summary))

    write_atomically(folder, writer, owned=RUN_FILES)
    summary = results.summary
    name = summary.get("video")
    return RunOutcome(
        folder=folder,
        summary=summary,
        verdict=verdict_of(summary),
        figures=tuple(sorted((folder / FIGURES_DIR).glob("*.png"))),
        video=folder / name if name else None,
        report=folder / REPORT_FILE,
    )


def _video(results: Results, folder: Path, deadline: float, budget: float) -> None:
    """Render the video into ``folder`` and name it in the summary; when the run's
    wall-clock budget runs out first, leave it out and mark the run stopped."""
    try:
        results.summary["video"] = results.write_video(folder, deadline=deadline).name
    except OutOfTimeError as exc:
        reason = f"the wall-clock budget of {budget:g} s ran out while rendering the video ({exc})"
        summary = results.summary
        summary["incomplete"] = True
        summary["passed"] = False
        summary["stop_reason"] = summary.get("stop_reason") or reason
        summary["failures"] = [*summary.get("failures", []), reason]
