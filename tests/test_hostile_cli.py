"""The CLI's own options and environment: every refusal is one line ``error: …``, exit 2.

Click's usage errors (an unknown command or option, a missing argument, a value out of
an option's range) come through tandem's group as one line instead of Click's usage
text; ``--log-dt`` is checked before the run; ``MUJOCO_GL`` is checked before any command.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tandem.cli import app

ROOT = Path(__file__).resolve().parents[1]
POINT = str(ROOT / "scenarios" / "point1d.toml")


def _one_line(args: list[str], env: dict[str, str] | None = None) -> str:
    result = CliRunner().invoke(app, args, env=env)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "Usage:" not in result.output and "Traceback" not in result.output
    return lines[0]


@pytest.mark.parametrize(
    "args, named",
    [
        (["bench", "--duration", "1"], "--duration"),
        (["bench", "--duration", "many"], "--duration"),
        (["frobnicate"], "frobnicate"),
        (["distribute"], "FILE"),
        (["simulate"], "FILE"),
        (["simulate", POINT, "--bogus"], "--bogus"),
        (["--bogus"], "--bogus"),
        (["sweep", POINT, "--workers"], "--workers"),
    ],
)
def test_click_usage_errors_are_one_line(args: list[str], named: str) -> None:
    line = _one_line(args)
    assert named in line and "--help" in line


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e300", "-0.01", "0", "1e-300"])
def test_log_dt_out_of_range_is_one_line(value: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    line = _one_line(["simulate", POINT, "--out", str(out), "--log-dt", value])
    assert line.startswith("error: --log-dt") and "control_dt" in line
    assert not out.exists()


def test_log_dt_within_the_run_is_accepted() -> None:
    from tandem.cli.common import log_stride

    assert log_stride(0.01, 0.001, 10.0) == 10
    assert log_stride(10.0, 0.001, 10.0) == 10_000
    assert log_stride(None, 0.001, 10.0) == 1


@pytest.mark.parametrize("value", ["bogus", "EGL2", "x" * 200])
def test_a_bad_mujoco_gl_is_one_line_naming_it(value: str, tmp_path: Path) -> None:
    line = _one_line(["simulate", POINT, "--out", str(tmp_path / "o")], env={"MUJOCO_GL": value})
    assert line.startswith("error: MUJOCO_GL=") and "egl" in line


@pytest.mark.parametrize("value", ["egl", "osmesa", "glfw", "EGL", "disable"])
def test_mujoco_gl_values_mujoco_knows_pass(value: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from tandem.cli.common import check_environment

    monkeypatch.setenv("MUJOCO_GL", value)
    check_environment()


def test_help_still_prints_with_a_bad_mujoco_gl() -> None:
    result = CliRunner().invoke(app, ["simulate", "--help"], env={"MUJOCO_GL": "bogus"})
    assert result.exit_code == 0 and "Usage:" in result.output


def test_console_script_usage_error_is_one_line() -> None:
    done = subprocess.run(
        [sys.executable, "-c", "from tandem.cli import main; main()", "bench", "--duration", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("error: tandem bench:")
