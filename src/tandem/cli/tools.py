"""The ``tandem`` commands that run no scenario into a folder: ``distribute``, ``verify``,
``bench`` and ``robots`` (registered on the app by :mod:`tandem.cli`)."""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from numpy.typing import ArrayLike

from tandem._data import JsonValue
from tandem.cli.common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, Json, Quiet, emit, fail
from tandem.errors import (
    InfeasibleDistribution,
    InputError,
    ModelError,
    ScenarioError,
    SingularityError,
)

__all__ = ["bench", "distribute", "robots", "verify"]

BUDGET_US = 1000.0  # [µs]: one period of the 1 kHz control loop


def _vector(values: ArrayLike) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in np.asarray(values, dtype=float).ravel()) + "]"


def distribute(
    file: Annotated[
        str,
        typer.Argument(
            metavar="FILE|-", help="The instance, JSON or TOML ('-' reads standard input)."
        ),
    ],
    as_json: Json = False,
) -> None:
    """Solve one load-distribution instance: θ* (eq 37), the wrenches (eq 31), the torques
    (eqs 32, 33) and the energy. Give biases and jacobians, or robots and q; the wrench;
    optional internal, offsets, theta, torque_limits (docs/cli.md)."""
    from tandem.cli.console import print_table
    from tandem.cli.distribute import read_instance, solve_instance

    try:
        solved = solve_instance(read_instance(file))
    except (InputError, ModelError) as exc:
        raise fail(str(exc), EXIT_BAD_INPUT) from None
    except SingularityError as exc:
        raise fail(f"jacobians: singular for this wrench: {exc}", EXIT_BAD_INPUT) from None
    except InfeasibleDistribution as exc:
        raise fail(f"torque_limits: no distribution meets them: {exc}", EXIT_FAILED) from None
    if as_json:
        emit(solved)
        return
    theta = solved["theta"]
    typer.echo(
        f"{solved['method']}: θ = {'n/a' if theta is None else f'{theta:.6g}'}; energy "
        f"Σ|τ|² = {solved['energy']:.6g} N² m² (even split: {solved['energy_even']:.6g})"
    )
    rows = [
        (f"arm {k + 1}", _vector(w[:3]), _vector(w[3:]), _vector(t))
        for k, (w, t) in enumerate(zip(solved["wrenches"], solved["torques"], strict=True))
    ]
    print_table("", ("", "force F_k [N]", "torque [N m]", "joint torques τ_k [N m]"), rows)


def verify(
    file: Annotated[
        Path | None,
        typer.Argument(metavar="FILE", help="A scenario whose certificate to check too."),
    ] = None,
    as_json: Json = False,
    quiet: Quiet = False,
) -> None:
    """Run the symbolic proof (eq 14 → 15 → 20, sympy: two arms and the N-arm object, at
    rest and tracking a moving reference) and, with FILE, the scenario's numerical
    certificate; print each step. Exit 0 when every step holds, 1 otherwise."""
    from tandem.present.report import certificate_steps
    from tandem.results import verdict_of
    from tandem.stability import derive

    status = _status("proving eq 14 → eq 20 with sympy", enabled=not (quiet or as_json))
    with status:
        report = derive(verbose=False)
    steps = [
        {"case": section.title, "step": f"{s.equation}: {s.claim}", "holds": s.holds,
         "residual": s.residual}
        for section in report.sections
        for s in section.steps
    ]  # fmt: skip
    out: dict[str, Any] = {"proof": {"holds": report.holds, "steps": steps}}
    ok = report.holds
    if file is not None:
        summary = _certify(file, quiet=quiet or as_json)
        checks = [
            {"step": c.name, "holds": c.passed, "detail": c.detail}
            for c in certificate_steps(summary)
        ]
        verdict = verdict_of(summary)
        out["certificate"] = {"scenario": str(file), "verdict": verdict, "steps": checks}
        ok = ok and verdict == "passed"
    code = EXIT_OK if ok else EXIT_FAILED
    if as_json:
        emit({**out, "exit_code": code})
        raise typer.Exit(code)
    for section in report.sections:
        typer.echo(f"symbolic proof, {section.title} ({', '.join(section.derivations)}):")
        for step in section.steps:
            typer.echo(f"  {'✓' if step.holds else '✗'} {step.equation}: {step.claim}")
    if "certificate" in out:
        cert = out["certificate"]
        typer.echo(f"numerical certificate of {file}:")
        for check in cert["steps"]:
            typer.echo(f"  {'✓' if check['holds'] else '✗'} {check['step']}: {check['detail']}")
    if file is None:
        what = "the proof " + ("holds" if ok else "does not hold")
    else:
        what = "the proof and the certificate " + ("hold" if ok else "do not all hold")
    typer.echo(f"{'PASSED' if ok else 'FAILED'}: {what}")
    raise typer.Exit(code)


def _status(message: str, *, enabled: bool) -> Any:
    from contextlib import nullcontext

    if not (enabled and sys.stderr.isatty()):
        return nullcontext()
    from rich.console import Console

    return Console(stderr=True).status(message)


def _certify(file: Path, *, quiet: bool) -> dict[str, Any]:
    """Run the scenario in memory (no video, no folder) and return its summary."""
    from tandem.cli.console import ProgressBar
    from tandem.scenario import read_scenario_file
    from tandem.scenario.read import read_scenario
    from tandem.sim import build, run_setup

    try:
        text, folder = read_scenario_file(file)
        scenario = read_scenario(text, source=folder, filename=str(file))
        setup = build(scenario)
        with ProgressBar(scenario.duration, str(scenario.name or file), enabled=not quiet) as bar:
            return dict(run_setup(setup, progress=bar).summary)
    except (ScenarioError, InputError, ModelError) as exc:
        raise fail(str(exc), EXIT_BAD_INPUT) from None


def bench(
    duration: Annotated[
        float,
        typer.Option(
            min=3.5,
            max=60.0,
            metavar="SECONDS",
            help="Simulated seconds of the beam carry (its carry starts at 3 s).",
        ),
    ] = 5.0,
    as_json: Json = False,
    quiet: Quiet = False,
) -> None:
    """Time the carry controller's step (two 7-DOF Pandas, eq 37 and both laws) during a
    beam carry on this machine: P50, P99, P99.9 and the maximum against the 1 kHz budget.
    Exit 0 when P99.9 fits the budget, 1 otherwise."""
    from tandem.cli.console import ProgressBar
    from tandem.cli.demo import demo_scenario_text
    from tandem.scenario import MujocoScenario
    from tandem.scenario.overrides import apply_overrides, toml_text
    from tandem.scenario.read import read_scenario
    from tandem.sim.mujoco.run import run_carry_setup
    from tandem.sim.mujoco.setup import build_setup

    data = apply_overrides(
        tomllib.loads(demo_scenario_text()), ["video=false", f"duration={float(duration)!r}"]
    )
    scenario = read_scenario(toml_text(data), filename="offset_beam_carry.toml")
    assert isinstance(scenario, MujocoScenario)  # the demo file is a MuJoCo carry
    with ProgressBar(duration, "bench", enabled=not (quiet or as_json)) as bar:
        run = run_carry_setup(build_setup(scenario), progress=bar)
    carry = np.array([phase == "carry" for phase in run.log.phase])
    steps = np.asarray(run.log.controller_us, dtype=float)[carry]  # the full 1 kHz law
    steps = steps[np.isfinite(steps)]
    p50, p99, p999 = (float(np.percentile(steps, p)) for p in (50, 99, 99.9))
    figures = {"p50_us": p50, "p99_us": p99, "p99_9_us": p999, "max_us": float(steps.max())}
    fits = p999 <= BUDGET_US
    code = EXIT_OK if fits else EXIT_FAILED
    if as_json:
        emit(
            {"controller_step": figures, "steps": int(steps.size), "budget_us": BUDGET_US,
             "fits_budget": fits, "realtime_factor": run.summary.get("realtime_factor"),
             "exit_code": code}
        )  # fmt: skip
        raise typer.Exit(code)
    typer.echo(f"carry controller step, {steps.size} steps (1 kHz budget {BUDGET_US:g} µs):")
    for name, value in figures.items():
        label = name.removesuffix("_us").replace("_", ".").upper()
        share = 100.0 * value / BUDGET_US
        typer.echo(f"  {label:>6}: {value:8.1f} µs  ({share:.1f} % of the budget)")
    typer.echo(f"  real-time factor of the whole loop: {run.summary.get('realtime_factor'):.3g}")
    typer.echo(
        f"{'PASSED' if fits else 'FAILED'}: P99.9 {'fits' if fits else 'exceeds'} the budget"
    )
    raise typer.Exit(code)


def robots(as_json: Json = False) -> None:
    """List the shipped robot models: DOF, end-effector frame, torque limits."""
    from tandem.cli.console import print_table
    from tandem.robots import load
    from tandem.robots.catalog import ROBOTS

    rows: list[dict[str, JsonValue]] = []
    for name in sorted(ROBOTS):
        arm = load(name)
        rows.append(
            {"name": name, "dof": int(arm.nv), "ee_frame": arm.ee_frame,
             "torque_limits": [float(v) for v in arm.effort_limit],
             "joints": list(arm.joint_names)}
        )  # fmt: skip
    if as_json:
        emit(rows)
        return
    print_table(
        "robots (load(name), or model = name in a scenario)",
        ("name", "DOF", "end-effector frame", "torque limits [N m]"),
        [(r["name"], r["dof"], r["ee_frame"], _vector(r["torque_limits"])) for r in rows],
    )
