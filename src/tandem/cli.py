"""The ``tandem`` command line: a thin layer over scenarios, the engine and results.

* ``tandem simulate FILE --out DIR`` runs a scenario file and writes
  ``DIR/timeseries.csv``, ``DIR/summary.json`` and the figures (PNG). Exit status 0 when
  the run completed (``summary.json``'s ``passed`` carries the certificate's verdict), 2
  on a bad scenario file (one line naming the bad key), 1 when the simulation failed.
* ``tandem demo [--out DIR]`` runs the demo scenario into ``./tandem-demo/`` and prints
  a short summary.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path
from typing import Annotated, Any

import typer

from tandem.errors import ScenarioError, TandemError

__all__ = ["app", "demo_scenario_text", "main"]

EXIT_OK = 0
EXIT_FAILED = 1  # the run could not be completed
EXIT_BAD_FILE = 2  # the scenario file is bad (as for a usage error)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Two robot arms holding one object: leader/follower position-force control "
    "(Kim, Jeon, Kim) with a Lyapunov certificate.",
)


def _fail(message: str, code: int) -> typer.Exit:
    """Print one line ``error: …`` on stderr and return the exit to raise."""
    typer.echo("error: " + " ".join(message.split()), err=True)
    return typer.Exit(code)


def _run(scenario_path: Path | None, text: str | None, out: Path) -> dict[str, Any]:
    """Load, run and save a scenario (from a file or from text); returns its summary."""
    from tandem.results import unwritable
    from tandem.scenario import load_scenario, parse_scenario
    from tandem.scenario_mujoco import MujocoScenario

    try:
        if scenario_path is not None:
            scenario = load_scenario(scenario_path)
        else:
            assert text is not None
            scenario = parse_scenario(text, filename="demo.toml")
    except ScenarioError as exc:
        raise _fail(str(exc), EXIT_BAD_FILE) from None
    problem = unwritable(out)
    if problem is not None:  # say so before a long run, not after it
        raise _fail(f"--out {out}: {problem}", EXIT_BAD_FILE)
    try:
        if isinstance(scenario, MujocoScenario):
            from tandem.sim.mujoco.run import run_carry, save_carry

            run = run_carry(scenario)
            save_carry(run, out, video=scenario.video)
            return run.summary
        from tandem.sim.runner import run_scenario

        results = run_scenario(scenario)
    except ScenarioError as exc:
        raise _fail(str(exc), EXIT_BAD_FILE) from None
    except TandemError as exc:
        raise _fail(f"the run failed: {exc}", EXIT_FAILED) from None
    try:
        results.save(out, figures=True)
    except TandemError as exc:
        raise _fail(str(exc), EXIT_FAILED) from None
    return results.summary


@app.command()
def simulate(
    file: Annotated[Path, typer.Argument(help="the scenario file (TOML)", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="the folder for the results")] = Path(
        "tandem-out"
    ),
) -> None:
    """Run a scenario file and write timeseries.csv, summary.json and figures into --out."""
    summary = _run(file, None, out)
    verdict = "passed" if summary.get("passed") else "failed"
    typer.echo(f"{file}: run completed, certificate {verdict}; results in {out}/")


def demo_scenario_text() -> str:
    """The text of the demo scenario, the beam carry (shipped in the package as
    ``tandem/_demo/beam_carry.toml``)."""
    resource = importlib.resources.files("tandem") / "_demo" / "beam_carry.toml"
    return resource.read_text(encoding="utf-8")


@app.command()
def demo(
    out: Annotated[Path, typer.Option("--out", "-o", help="the folder for the results")] = Path(
        "tandem-demo"
    ),
) -> None:
    """Run the demo (two Pandas carry a beam in MuJoCo) and say what happened."""
    try:
        text = demo_scenario_text()
    except OSError as exc:
        raise _fail(
            f"the demo scenario is missing from the installation: {exc}", EXIT_FAILED
        ) from None
    summary = _run(None, text, out)
    info = summary["scenario"]
    typer.echo(f"tandem demo: {info.get('description') or info.get('name') or 'the demo scenario'}")
    typer.echo(
        f"  ran {summary['t_end']:g} s of the '{info['engine']}' engine in "
        f"{summary['wall_time']:.3g} s (real-time factor {summary['realtime_factor']:.3g}), "
        f"control period {summary['control_dt']:g} s, physics step {summary['physics_dt']:g} s"
    )
    typer.echo(
        f"  load identified: {summary['mass_estimate']:.4g} kg (true "
        f"{summary['true_object_mass']:g} kg); final object error "
        f"{summary['final_object_error'] * 1e3:.3g} mm; force error after settling "
        f"{summary['final_force_error']:.3g} N; energy, optimal θ vs even split: "
        f"{summary['energy_ratio_optimal_vs_even']:.4g}"
    )
    if summary.get("passed"):
        typer.echo(
            f"  certificate PASSED: V fell from {summary['V0']:.4g} J to "
            f"{summary['V_final']:.3g} J during the final hold without rising"
        )
    else:
        typer.echo("  certificate FAILED: " + "; ".join(summary.get("failures") or ["(no reason)"]))
    names = ", ".join(p.name for p in sorted(out.glob("*.png")))
    video = summary.get("video")
    typer.echo(
        f"  results: {out}/summary.json, {out}/timeseries.csv, {out}/scene.xml; "
        f"figures: {names}" + (f"; video: {out}/{video}" if video else "")
    )


@app.command()
def sweep(
    file: Annotated[Path, typer.Argument(help="a scenario file with a [sweep] table")],
    out: Annotated[Path, typer.Option("--out", "-o", help="the sweep's folder")] = Path(
        "tandem-sweep"
    ),
    scheduler: Annotated[
        str | None, typer.Option(help="a dask scheduler address (default: a local cluster)")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(min=1, help="local worker processes (default: the CPUs)")
    ] = None,
    yes: Annotated[bool, typer.Option("--yes", help="run a sweep of any size")] = False,
) -> None:
    """Run a parameter sweep on dask: runs.csv, the maps and summary.json into --out
    (exit 2 on a bad file, --out or scheduler; see docs/sweep.md)."""
    from tandem.sweep import SweepError, load_sweep, run_sweep

    try:
        summary = run_sweep(load_sweep(file), out, scheduler=scheduler, workers=workers, yes=yes)
    except (ScenarioError, SweepError) as exc:
        code = EXIT_FAILED if type(exc) is SweepError else EXIT_BAD_FILE
        raise _fail(str(exc), code) from None
    typer.echo(
        f"{file}: {summary['runs']} runs ({summary['computed']} now, {summary['resumed']} "
        f"before; {summary['passed']} passed, {summary['invalid']} invalid, "
        f"{summary['failed']} failed) in {summary['wall_time']:.3g} s; results in {out}/"
    )


@app.callback()
def _root() -> None:
    """tandem: leader/follower control of two arms holding one object."""


def main() -> None:
    """The console script ``tandem``."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
