"""The command line: tandem simulate and tandem demo."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tandem.cli import app, demo_scenario_text
from test_scenario import BAD_CASES, POINT, bad_text, edited

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
SHORT = POINT.replace("duration = 10.0", "duration = 1.0")
SHORT_FAILS = 1  # 1 s is too short for the errors to converge: the run completes and fails


def _completed(result: object) -> bool:
    """The run completed (its verdict is failed, as for every SHORT run), no traceback."""
    output = result.output  # type: ignore[attr-defined]
    return result.exit_code == SHORT_FAILS and output.startswith("FAILED: ")  # type: ignore[attr-defined]


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_simulate_writes_the_results(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, SHORT)), "--out", str(out)])
    assert _completed(result), result.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["figures", "report.html", "scenario.toml", "summary.json", "timeseries.csv"]
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "errors.png",
        "forces.png",
        "lyapunov.png",
        "positions.png",
    ]
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    for column in ("t", "V", "Vdot", "x1_0", "x2_0", "Fc_0"):
        assert column in header
    summary = json.loads((out / "summary.json").read_text())
    for key in ("passed", "V0", "V_final", "max_Vdot", "final_position_error", "final_force_error"):
        assert key in summary
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert table.shape == (1001, len(header))


def test_simulate_exits_1_when_the_certificate_fails(tmp_path: Path) -> None:
    """A completed run that fails its criteria exits 1 (issue 10; it used to exit 0), and
    the printed line says so; summary.json carries the verdict (here: not converged)."""
    text = SHORT.replace("duration = 1.0", "duration = 0.2")
    out = tmp_path / "out"
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, text)), "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert result.output.startswith("FAILED: ")
    assert "completed but failed its criteria" in result.output.splitlines()[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] is False
    assert summary["failures"]


def test_simulate_an_unproven_gain_completes_and_fails(tmp_path: Path) -> None:
    text = edited(edited(SHORT, "follower", "kf", "-2.0"), "follower", "unproven", "true")
    out = tmp_path / "out"
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, text)), "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert result.output.startswith("FAILED: ")  # kf = −2 diverges only after 2.4 s
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] is False and summary["V0"] is None


@pytest.mark.parametrize("name", sorted(BAD_CASES))
def test_bad_key_exits_2_with_one_line(name: str, tmp_path: Path) -> None:
    text, key = bad_text(name)
    out = tmp_path / "out"
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, text)), "--out", str(out)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].startswith(f"error: {key}: ")
    assert not out.exists()  # nothing half-written


def test_mujoco_engine_exits_2_clearly(tmp_path: Path) -> None:
    text = edited(SHORT, "", "engine", '"mujoco"')
    result = runner.invoke(
        app, ["simulate", str(_write(tmp_path, text)), "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1  # the mujoco schema refuses the paper file's keys, naming one
    assert lines[0].startswith("error: ")


def test_missing_file_and_bad_toml_exit_2(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["simulate", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    assert len(result.output.strip().splitlines()) == 1
    result = runner.invoke(
        app, ["simulate", str(_write(tmp_path, "engine = ")), "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    assert "not valid TOML" in result.output


def test_demo_runs_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = runner.invoke(app, ["demo", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "certificate PASSED" in result.output
    assert str(out) in result.output
    assert (out / "figures" / "lyapunov.png").is_file()
    assert (out / "report.html").is_file() and (out / ".gitignore").read_text() == "*\n"
    assert json.loads((out / "summary.json").read_text())["passed"] is True


def test_packaged_demo_is_the_repository_demo() -> None:
    assert demo_scenario_text() == (ROOT / "scenarios" / "beam_carry.toml").read_text()


def test_console_script_entry_point(tmp_path: Path) -> None:
    """`python -m tandem.cli` is the same program as the `tandem` console script."""
    path = _write(tmp_path, edited(SHORT, "leader", "kp", "-1.0"))
    proc = subprocess.run(
        [sys.executable, "-m", "tandem.cli", "simulate", str(path), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: leader.kp: must be positive, got -1.0"
    assert proc.stdout == ""


def test_an_out_path_that_is_a_file_exits_2_before_running(tmp_path: Path) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("keep me")
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, SHORT)), "--out", str(blocker)])
    assert result.exit_code == 2
    assert "--out" in result.output and "not a folder" in result.output
    assert blocker.read_text() == "keep me"


def test_results_are_readable_by_others(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert _completed(
        runner.invoke(app, ["simulate", str(_write(tmp_path, SHORT)), "--out", str(out)])
    )
    assert out.stat().st_mode & 0o055  # mkdtemp's 0700 is not kept


def test_a_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + SHORT.encode())
    result = runner.invoke(app, ["simulate", str(path), "--out", str(tmp_path / "out")])
    assert _completed(result), result.output


def test_an_unproven_matrix_kf_runs_and_certifies_nothing(tmp_path: Path) -> None:
    text = """
engine = "paper"
duration = 0.5
control_dt = 0.001
[arms]
model = "point"
dof = 2
leader_mass = 2.0
follower_mass = [[3.0, 0.5], [0.5, 2.0]]
[leader]
kp = 100.0
kv = 20.0
target = [0.2, 0.0]
[follower]
kf = [[1.0, 0.5], [0.0, 1.0]]
desired_force = [10.0, 0.0]
unproven = true
[sensor]
stiffness = 1000.0
length = [0.5, 0.0]
[initial]
leader = [0.0, 0.0]
follower = [0.5, 0.0]
"""
    out = tmp_path / "out"
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, text)), "--out", str(out)])
    assert result.exit_code == 1, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] is False and "nothing to certify" in summary["failures"][0]
