"""What a user sees of a run: a sweep file runs its base scenario, numbers read plainly."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tandem.cli import app
from tandem.present.numbers import quantity

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_on_a_sweep_file_runs_its_base_scenario(tmp_path: Path) -> None:
    out = tmp_path / "row"
    args = ["simulate", str(ROOT / "scenarios" / "sweep_gains.toml"), "--out", str(out), "-q"]
    result = CliRunner().invoke(app, [*args, "--set", "leader.kp=50", "--set", "duration=2.0"])
    assert result.exit_code in (0, 1), result.output
    assert "is a sweep file: running its base scenario, without [sweep]" in result.output
    ran = tomllib.loads((out / "scenario.toml").read_text())
    assert "sweep" not in ran and ran["leader"]["kp"] == 50 and ran["duration"] == 2.0
    base = tomllib.loads((ROOT / "scenarios" / "sweep_gains.toml").read_text())
    assert ran["follower"] == base["follower"] and ran["arms"] == base["arms"]


def test_a_sweep_files_bad_base_is_still_one_line(tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    text = (ROOT / "scenarios" / "sweep_gains.toml").read_text()
    path.write_text(text.replace("kv = 20.0", "kv = -20.0"))
    result = CliRunner().invoke(app, ["simulate", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "leader.kv" in errors[0], result.output


@pytest.mark.parametrize(
    ("value", "unit", "text"),
    [
        (-0.0, "W", "0 W"),
        (0.0, "W", "0 W"),
        (0, "", "0"),
        (-1.234567e-5, "m", "-1.235e-05 m"),
        (None, "J", "n/a"),
        (float("nan"), "J", "nan J"),
        (12, "", "12"),
        (True, "", "True"),
    ],
)
def test_numbers_read_plainly(value: object, unit: str, text: str) -> None:
    assert quantity(value, unit) == text


def test_verify_lists_every_case_of_the_proof() -> None:
    import json

    result = CliRunner().invoke(app, ["verify", "--json"])
    assert result.exit_code == 0, result.output
    steps = json.loads(result.output)["proof"]["steps"]
    cases = list(dict.fromkeys(step["case"] for step in steps))
    assert cases == [
        "two arms, at rest", "N-arm object, at rest", "two arms, tracking",
        "N-arm object, tracking",
    ]  # fmt: skip
    assert all(step["holds"] for step in steps)
    text = CliRunner().invoke(app, ["verify"]).output
    for case in cases:
        assert f"symbolic proof, {case} (" in text
    assert text.count("  ✓ ") == len(steps)
    assert text.rstrip().endswith("PASSED: the proof holds")


def test_a_sweep_leaves_dasks_config_whole(tmp_path: Path) -> None:
    """The sweep sets its cluster settings for its own run only: in a fresh process whose
    first sweep it is, distributed's defaults are still in dask's config after it."""
    import subprocess
    import sys

    base = (
        (ROOT / "scenarios" / "point1d.toml")
        .read_text()
        .replace("duration = 10.0", "duration = 0.5")
    )
    sweep = (
        base + '\n[sweep]\n[sweep.grid]\n"leader.kp" = { start = 50.0, stop = 100.0, num = 2 }\n'
    )
    path = tmp_path / "sweep.toml"
    path.write_text(sweep)
    code = (
        "from typer.testing import CliRunner; from tandem.cli import app; import dask; "
        f"r = CliRunner().invoke(app, ['sweep', {str(path)!r}, '--out', {str(tmp_path / 'o')!r}, "
        "'--workers', '1', '--yes']); assert r.exit_code in (0, 1), r.output; "
        "print(dask.config.get('distributed.comm.timeouts.connect'))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip()  # the default is there
