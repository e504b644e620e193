"""The ``tandem`` command line: a thin layer over scenarios, the engines, results and load.

Commands (docs/cli.md has them all, with examples):

* ``tandem demo`` runs the off-centre beam carry into ``./tandem-demo/``;
* ``tandem simulate FILE --out DIR [--set key=value ...]`` runs a scenario file;
* ``tandem sweep FILE --out DIR`` runs a parameter sweep (docs/sweep.md);
* ``tandem distribute FILE|-`` solves one load-distribution instance (eq 31, 37);
* ``tandem verify [FILE]`` runs the symbolic proof (eq 14 → 20) and a scenario's certificate;
* ``tandem bench`` times the 1 kHz controller step; ``tandem robots`` lists the models;
* ``tandem --version``.

Exit status: 0 the run completed and passed its own criteria; 1 it failed them, diverged,
or was stopped (``wall_budget``); 2 bad input (one line ``error: …`` naming the key, the value
and what is allowed); 130 interrupted (Ctrl-C; 143 for SIGTERM; the results folder is
marked incomplete).
``--json`` prints the results as one JSON object on stdout instead of text.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from tandem._files import MAX_TEXT_BYTES, parse, read_text
from tandem.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    Command,
    Group,
    Json,
    Quiet,
    emit,
    fail,
    log_stride,
)
from tandem.cli.demo import demo_scenario_text
from tandem.cli.tools import bench, distribute, robots, verify
from tandem.errors import InputError, ModelError, ResultsError, ScenarioError, TandemError

if TYPE_CHECKING:  # tandem.runs is imported when a command runs
    from tandem.runs import RunOutcome

__all__ = ["app", "demo_scenario_text", "main"]

EXIT_BAD_FILE = EXIT_BAD_INPUT  # the older name

app = typer.Typer(
    cls=Group,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Two robot arms holding one object: leader/follower position-force control "
    "(Kim, Jeon, Kim) with a Lyapunov certificate and energy-optimal load sharing.",
)
_fail, _emit = fail, emit


# --- scenarios into results folders ----------------------------------------------------------


def _scenario(file: Path | None, text: str | None, sets: list[str]) -> tuple[Any, str, str]:
    """The checked scenario's setup (:func:`tandem.sim.build`), its text as run (after
    ``--set``) and its name for messages."""
    if file is not None:  # the file's own caps first, before the (slower) imports
        try:
            text = read_text(file, limit=MAX_TEXT_BYTES, what="scenario file", error=ScenarioError)
            parse(text, name=str(file), kind="toml", error=ScenarioError)
        except ScenarioError as exc:
            raise _fail(str(exc), EXIT_BAD_INPUT) from None
    from tandem.scenario.overrides import apply_overrides, parse_override, toml_text
    from tandem.scenario.read import read_scenario
    from tandem.sim import build

    def checked(text: str, *, source: Path | None, filename: str) -> Any:
        return build(read_scenario(text, source=source, filename=filename))

    folder: Path | None = None
    name = "the demo" if file is None else str(file)
    try:
        if file is not None:
            folder = file.parent  # the text was read above
        assert text is not None
        text = _without_sweep(text, name)
        if not sets:
            return checked(text, source=folder, filename=name), text, name
        data = parse(text, name=name, kind="toml", error=ScenarioError)  # bounded, one line
        keys = {parse_override(item).key: item for item in sets}
        note = f"{name} as run, with --set " + " --set ".join(sets)
        text = toml_text(apply_overrides(data, sets), comment=note)
        try:
            return checked(text, source=folder, filename=name), text, name
        except ScenarioError as exc:
            where = next((v for k, v in keys.items() if exc.key and exc.key.startswith(k)), None)
            if where is None:
                raise
            raise ScenarioError(f"--set {where}: {exc}", key=exc.key) from None
    except ScenarioError as exc:
        raise _fail(str(exc), EXIT_BAD_INPUT) from None


def _without_sweep(text: str, name: str) -> str:
    """A sweep file's base scenario (its ``[sweep]`` table left out, which ``tandem
    simulate`` says on stderr); any other text as it is."""
    from tandem.scenario.overrides import toml_text

    try:
        data = parse(text, name=name, kind="toml", error=ScenarioError)
    except ScenarioError:
        return text  # the reader says what is wrong with it
    if "sweep" not in data:
        return text
    del data["sweep"]
    _note(f"{name} is a sweep file: running its base scenario, without [sweep]")
    return toml_text(data, comment=f"{name} without its [sweep] table: the sweep's base scenario")


def _execute(
    setup: Any, text: str, out: Path, *, quiet: bool, video: bool | None,
    stride: int, ignored_by_git: bool = False,
) -> RunOutcome:  # fmt: skip
    """Run into ``out`` with a progress bar; Ctrl-C (exit 130) or SIGTERM (exit 143)
    marks the folder incomplete and leaves no temporary folder or child process."""
    from tandem.cli.console import ProgressBar
    from tandem.cli.signals import Terminated, signals_interrupt
    from tandem.results import mark_incomplete, unwritable
    from tandem.runs import run_into

    problem = unwritable(out)
    if problem is not None:  # say so before a long run, not after it
        raise _fail(f"--out {out}: {problem}; give a folder you can write", EXIT_BAD_INPUT)
    scenario = setup.scenario
    label = str(scenario.name or scenario.engine)
    try:
        with signals_interrupt(), ProgressBar(scenario.duration, label, enabled=not quiet) as bar:
            return run_into(
                setup, text, out, progress=bar, video=video, stride=stride,
                ignored_by_git=ignored_by_git, phase=bar.phase,
            )  # fmt: skip
    except KeyboardInterrupt as exc:
        killed = isinstance(exc, Terminated)
        what = "SIGTERM" if killed else "Ctrl-C"
        mark_incomplete(out, f"interrupted by {what} before the run finished")
        typer.echo(
            f"INTERRUPTED: {what} stopped the run; {out}/ is marked incomplete "
            "(it has an INCOMPLETE file and no summary.json)",
            err=True,
        )
        code = 128 + Terminated.signal_number if killed else EXIT_INTERRUPTED
        raise typer.Exit(code) from None
    except (ScenarioError, InputError, ModelError) as exc:
        raise _fail(str(exc), EXIT_BAD_INPUT) from None
    except ResultsError as exc:
        raise _fail(str(exc), EXIT_FAILED) from None
    except TandemError as exc:
        mark_incomplete(out, f"the run failed: {exc}")
        raise _fail(f"the run failed: {exc}; {out}/ is marked incomplete", EXIT_FAILED) from None


_WORDS = {
    "passed": "the run completed and met its criteria",
    "failed": "the run completed but failed its criteria",
    "diverged": "the run diverged and stopped, so it failed",
    "stopped": "the run stopped early, so it failed",
}
_SHOWN = (
    ("t_end", "s"), ("wall_time", "s"), ("realtime_factor", ""), ("V0", "J"), ("V_final", "J"),
    ("max_Vdot", "W"), ("final_position_error", "m"), ("final_force_error", "N"),
    ("mass_estimate", "kg"), ("final_object_error", "m"), ("energy_ratio_optimal_vs_even", ""),
    ("theta_final", ""),
)  # fmt: skip


def _verdict_line(outcome: RunOutcome, source: str) -> str:
    summary = outcome.summary
    reasons = "; ".join(str(f) for f in summary.get("failures") or [])
    line = f"{outcome.verdict.upper()}: {source}: {_WORDS[outcome.verdict]}"
    if reasons and outcome.verdict != "passed":
        line += f" ({reasons})"
    partial = "partial results" if outcome.verdict in ("diverged", "stopped") else "results"
    return f"{line}; {partial} in {outcome.folder}/"


def _finish_run(outcome: RunOutcome, source: str, *, as_json: bool, quiet: bool) -> int:
    from tandem.cli.console import print_table
    from tandem.present.numbers import quantity

    code = EXIT_OK if outcome.verdict == "passed" else EXIT_FAILED
    if as_json:
        _emit(
            {
                "verdict": outcome.verdict, "exit_code": code, "folder": str(outcome.folder),
                "report": str(outcome.report), "figures": [str(p) for p in outcome.figures],
                "video": None if outcome.video is None else str(outcome.video),
                "summary": outcome.summary,
            }
        )  # fmt: skip
        return code
    typer.echo(_verdict_line(outcome, source))
    if not quiet:
        rows = [
            (key, quantity(outcome.summary[key], unit))
            for key, unit in _SHOWN
            if isinstance(outcome.summary.get(key), int | float)
        ]
        print_table("summary (every key: docs/summary.md)", ("key", "value"), rows)
        typer.echo(f"  report: {outcome.report}")
        typer.echo("  figures: " + ", ".join(str(p) for p in outcome.figures))
        if outcome.video is not None:
            typer.echo(f"  video: {outcome.video}")
    return code


Sets = Annotated[
    list[str] | None,
    typer.Option(
        "--set", metavar="KEY=VALUE",
        help="Override a scenario key by its dotted name (leader.kp=200, arms[1].model=ur5); "
        "repeatable.",
    ),
]  # fmt: skip
LogDt = Annotated[
    float | None,
    typer.Option(
        "--log-dt", metavar="SECONDS",
        help="Write timeseries.csv every SECONDS (a multiple of control_dt) instead of every "
        "control period; the summary and figures still use every sample.",
    ),
]  # fmt: skip
Video = Annotated[
    bool | None,
    typer.Option("--video/--no-video", help="Render the video (mujoco; default: the scenario's)."),
]


@app.command(cls=Command)
def simulate(
    file: Annotated[Path, typer.Argument(metavar="FILE", help="The scenario file (TOML).")],
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="The results folder.")
    ] = Path("tandem-out"),
    sets: Sets = None,
    log_dt: LogDt = None,
    video: Video = None,
    as_json: Json = False,
    quiet: Quiet = False,
) -> None:
    """Run a scenario file into a results folder: summary.json, timeseries.csv,
    scenario.toml, figures/, report.html. Exit 0 passed, 1 failed or diverged, 2 bad input."""
    setup, text, source = _scenario(file, None, sets or [])
    stride = log_stride(log_dt, setup.scenario.control_dt, setup.scenario.duration)
    outcome = _execute(setup, text, out, quiet=quiet or as_json, video=video, stride=stride)
    raise typer.Exit(_finish_run(outcome, source, as_json=as_json, quiet=quiet))


@app.command(cls=Command)
def demo(
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="The results folder.")
    ] = Path("tandem-demo"),
    video: Video = None,
    as_json: Json = False,
    quiet: Quiet = False,
) -> None:
    """Run the demo: two Pandas carry a beam held off-centre in MuJoCo (about 15 s), where
    the optimal split saves joint-torque energy. It writes the results,
    figures, video and report.html into --out, a folder git ignores."""
    try:
        text = demo_scenario_text()
    except OSError as exc:
        raise _fail(
            f"the demo scenario is missing from the installation: {exc}", EXIT_FAILED
        ) from None
    setup, text, _ = _scenario(None, text, [])
    outcome = _execute(
        setup, text, out, quiet=quiet or as_json, video=video, stride=1, ignored_by_git=True
    )
    if as_json or quiet:
        raise typer.Exit(_finish_run(outcome, "tandem demo", as_json=as_json, quiet=True))
    s = outcome.summary
    typer.echo(f"tandem demo: {s['scenario'].get('description') or 'the beam carry'}")
    code = _finish_run(outcome, "tandem demo", as_json=False, quiet=False)
    if outcome.verdict == "passed":
        typer.echo(
            f"  certificate PASSED: the load was identified as {s['mass_estimate']:.4g} kg "
            f"(true {s['true_object_mass']:g} kg); V fell from {s['V0']:.4g} J to "
            f"{s['V_final']:.3g} J during the final hold; the optimal split needed "
            f"{s['energy_ratio_optimal_vs_even']:.3g} of the even split's energy"
        )
    else:
        typer.echo("  certificate FAILED: " + "; ".join(s.get("failures") or ["(no reason)"]))
    typer.echo(f"  open {outcome.report} in a browser to see it all")
    raise typer.Exit(code)


@app.command(cls=Command)
def sweep(
    file: Annotated[Path, typer.Argument(metavar="FILE", help="A scenario file with [sweep].")],
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="The sweep's folder.")
    ] = Path("tandem-sweep"),
    scheduler: Annotated[
        str | None,
        typer.Option(metavar="ADDRESS", help="A dask scheduler address (default: a local one)."),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(metavar="N", help="Local worker processes (default and most: the CPU cores)."),
    ] = None,
    oversubscribe: Annotated[
        bool,
        typer.Option(
            "--oversubscribe", help="Allow --workers up to 4 per CPU core (default: 1 per core)."
        ),
    ] = False,
    yes: Annotated[bool, typer.Option("--yes", help="Run a sweep of any size.")] = False,
    as_json: Json = False,
) -> None:
    """Run a parameter sweep on dask: runs.csv, the maps and summary.json into --out
    (exit 2 on a bad file, --out or scheduler; see docs/sweep.md)."""
    try:  # the file's own caps first, before the sweep's (slower) imports
        text = read_text(file, limit=MAX_TEXT_BYTES, what="sweep file", error=ScenarioError)
        parse(text, name=str(file), kind="toml", error=ScenarioError, dates=False)
    except ScenarioError as exc:
        raise _fail(str(exc), EXIT_BAD_FILE) from None
    from tandem.cli.signals import Terminated, signals_interrupt
    from tandem.sweep import SweepError, parse_sweep, run_sweep

    try:
        with signals_interrupt():
            summary = run_sweep(
                parse_sweep(text, source=file.parent, filename=str(file)), out,
                scheduler=scheduler, workers=workers, oversubscribe=oversubscribe, yes=yes,
                on_note=_note,
            )  # fmt: skip
    except KeyboardInterrupt as exc:  # the records so far are flushed; the cluster is closed
        killed = isinstance(exc, Terminated)
        what = "SIGTERM" if killed else "Ctrl-C"
        typer.echo(
            f"INTERRUPTED: {what} stopped the sweep; the runs recorded in {out}/ are kept "
            "(run the same command again to do only the rest)",
            err=True,
        )
        raise typer.Exit(128 + Terminated.signal_number if killed else EXIT_INTERRUPTED) from None
    except (ScenarioError, SweepError) as exc:
        code = EXIT_FAILED if type(exc) is SweepError else EXIT_BAD_FILE
        raise _fail(str(exc), code) from None
    if as_json:
        _emit(summary)
        return
    typer.echo(
        f"{file}: {summary['runs']} runs ({summary['computed']} now, {summary['resumed']} "
        f"before; {summary['passed']} passed, {summary['invalid']} invalid, "
        f"{summary['failed']} failed) in {summary['wall_time']:.3g} s; results in {out}/"
    )


def _note(message: str) -> None:
    typer.echo("note: " + " ".join(message.split()), err=True)


for _command in (distribute, verify, bench, robots):
    app.command(cls=Command)(_command)


def _version(value: bool) -> None:
    if value:
        from tandem._version import __version__

        typer.echo(f"tandem {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """tandem: leader/follower control of two arms holding one object."""


def main() -> None:
    """The console script ``tandem``."""
    app(prog_name="tandem")


if __name__ == "__main__":  # pragma: no cover
    main()
