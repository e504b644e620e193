"""The command line: tandem simulate and tandem demo."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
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


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """One ``tandem simulate`` of SHORT into a fresh --out folder, for the tests that only
    read the result and the folder: the CliRunner result and the folder."""
    tmp_path = tmp_path_factory.mktemp("short")
    out = tmp_path / "out"
    return runner.invoke(app, ["simulate", str(_write(tmp_path, SHORT)), "--out", str(out)]), out


def test_simulate_writes_the_results(short_run: tuple[Any, Path]) -> None:
    result, out = short_run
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


def test_demo_runs_and_reports(demo_run: tuple[Any, Path]) -> None:
    result, out = demo_run  # `tandem demo --out DIR`, run once (tests/conftest.py)
    assert result.exit_code == 0, result.output
    assert "certificate PASSED" in result.output
    assert str(out) in result.output
    assert (out / "figures" / "lyapunov.png").is_file()
    assert (out / "report.html").is_file() and (out / ".gitignore").read_text() == "*\n"
    assert json.loads((out / "summary.json").read_text())["passed"] is True


def test_packaged_demo_is_the_repository_demo() -> None:
    assert demo_scenario_text() == (ROOT / "scenarios" / "offset_beam_carry.toml").read_text()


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


def test_results_are_readable_by_others(short_run: tuple[Any, Path]) -> None:
    result, out = short_run
    assert _completed(result), result.output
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


# --- issue 10: each bad input of the list gets one line and exit 2 ------------------------------

PAPER = ROOT / "scenarios" / "point1d.toml"
PLANAR = ROOT / "scenarios" / "demo.toml"


def _one_line_exit_2(args: list[str], *expected: str) -> str:
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "Traceback" not in result.output
    for part in expected:
        assert part in lines[0], lines[0]
    return lines[0]


def test_bad_input_unknown_key_suggests(tmp_path: Path) -> None:
    text = SHORT.replace("kp = 100.0", "kpp = 100.0")
    assert text != SHORT
    _one_line_exit_2(
        ["simulate", str(_write(tmp_path, text)), "-o", str(tmp_path / "o")],
        "leader.kpp", "did you mean 'kp'",
    )  # fmt: skip


def test_bad_input_wrong_type(tmp_path: Path) -> None:
    text, _ = bad_text("kp-string")
    _one_line_exit_2(
        ["simulate", str(_write(tmp_path, text)), "-o", str(tmp_path / "o")], "leader.kp", "stiff"
    )


@pytest.mark.parametrize(
    ("key", "value"),
    [("leader.kp", "-1.0"), ("sensor.stiffness", "0.0"), ("arms.leader_mass", "-2.0"),
     ("control_dt", "0.0"), ("leader.kv", "0")],
)  # fmt: skip
def test_bad_input_negative_or_zero(key: str, value: str, tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--set", f"{key}={value}"], key
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_bad_input_not_finite(value: str, tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--set", f"leader.kp={value}"],
        "leader.kp", "finite",
    )  # fmt: skip


def test_bad_input_unknown_robot_lists_the_known(tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PLANAR), "-o", str(tmp_path / "o"), "--set", "arms.model=robotx"],
        "arms.model", "robotx", "panda", "ur5",
    )  # fmt: skip


def test_bad_input_urdf_without_the_frame(tmp_path: Path) -> None:
    from tandem.robots import planar2

    urdf = planar2.urdf_path()
    _one_line_exit_2(
        ["simulate", str(PLANAR), "-o", str(tmp_path / "o"), "--set", f'arms.model="{urdf}"',
         "--set", "arms.ee_frame=nope"],
        "arms.ee_frame", "no frame 'nope'", "'ee'",
    )  # fmt: skip


def test_bad_input_unreachable_target(tmp_path: Path) -> None:
    """The mujoco engine's grasp poses are checked by inverse kinematics before a run."""
    _one_line_exit_2(
        ["simulate", str(ROOT / "scenarios" / "beam_carry.toml"), "-o", str(tmp_path / "o"),
         "--set", "object.position=[3.0, 0.0, 0.45]"],
        "not reachable",
    )  # fmt: skip
    assert not (tmp_path / "o").exists()


def test_bad_input_duration_below_control_dt(tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--set", "duration=0.0005"],
        "control_dt", "duration",
    )  # fmt: skip


def test_bad_input_set_unknown_key(tmp_path: Path) -> None:
    line = _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--set", "leader.kpp=3"],
        "--set leader.kpp=3", "did you mean 'kp'",
    )  # fmt: skip
    assert "kp, kv, target" in line


def test_bad_input_set_bad_value(tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--set", "leader.kp=abc"],
        "--set leader.kp=abc", "leader.kp", "a number",
    )  # fmt: skip


def test_bad_input_set_without_equals(tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--set", "leader.kp"],
        "--set leader.kp", "key=value",
    )  # fmt: skip


def test_bad_input_out_not_writable(tmp_path: Path) -> None:
    _one_line_exit_2(["simulate", str(PAPER), "-o", "/proc/tandem-out"], "--out", "not writable")


def test_bad_input_log_dt_not_a_multiple(tmp_path: Path) -> None:
    _one_line_exit_2(
        ["simulate", str(PAPER), "-o", str(tmp_path / "o"), "--log-dt", "0.0015"], "--log-dt"
    )


# --- --set, --log-dt, --json, --quiet, exit codes ---------------------------------------------


def test_set_overrides_and_scenario_toml_is_what_ran(tmp_path: Path) -> None:
    import tomllib

    out = tmp_path / "o"
    result = runner.invoke(
        app, ["simulate", str(_write(tmp_path, SHORT)), "-o", str(out), "--set", "leader.kp=150",
              "--set", "duration=0.5", "--json"],
    )  # fmt: skip
    assert result.exit_code == 1, result.output
    reply = json.loads(result.output)
    assert reply["verdict"] == "failed" and reply["exit_code"] == 1
    ran = tomllib.loads((out / "scenario.toml").read_text())
    assert ran["leader"]["kp"] == 150 and ran["duration"] == 0.5
    summary = json.loads((out / "summary.json").read_text())
    assert summary["t_end"] == pytest.approx(0.5) and summary == reply["summary"]
    from tandem import __version__

    assert summary["tandem_version"] == __version__


def test_log_dt_thins_the_csv_only(tmp_path: Path) -> None:
    out = tmp_path / "o"
    result = runner.invoke(
        app, ["simulate", str(_write(tmp_path, SHORT)), "-o", str(out), "--log-dt", "0.01", "-q"]
    )
    assert result.exit_code == 1 and len(result.output.strip().splitlines()) == 1
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert table.shape[0] == 101 and table[-1, 0] == pytest.approx(1.0)
    assert json.loads((out / "summary.json").read_text())["timeseries_stride"] == 10


def test_a_passing_run_exits_0_and_says_passed(tmp_path: Path) -> None:
    text = POINT.replace("duration = 10.0", "duration = 4.0")
    result = runner.invoke(
        app, ["simulate", str(_write(tmp_path, text)), "-o", str(tmp_path / "o")]
    )
    assert result.exit_code == 0, result.output
    assert result.output.startswith("PASSED: ") and "met its criteria" in result.output


def test_a_diverging_run_exits_1_and_says_diverged(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["simulate", str(ROOT / "scenarios" / "unproven_kf.toml"), "-o", str(tmp_path / "o")]
    )
    assert result.exit_code == 1, result.output
    assert result.output.startswith("DIVERGED: ") and "partial results" in result.output
    assert (tmp_path / "o" / "summary.json").is_file()


def test_version() -> None:
    from tandem import __version__

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == f"tandem {__version__}"


def test_help_has_no_placeholders() -> None:
    for command in ("simulate", "demo", "distribute", "verify", "bench", "robots", "sweep"):
        text = runner.invoke(app, [command, "--help"]).output
        assert "{" not in text and "<bool>" not in text and "<path>" not in text, text


def test_progress_is_silent_when_not_a_terminal(tmp_path: Path) -> None:
    """No bar in a pipe (CliRunner's output is no terminal): the output is the verdict."""
    result = runner.invoke(
        app, ["simulate", str(_write(tmp_path, SHORT)), "-o", str(tmp_path / "o"), "-q"]
    )
    assert result.output.count("\n") == 1 and "simulated" not in result.output


def test_progress_bar_reports_simulated_time(monkeypatch: pytest.MonkeyPatch) -> None:
    from tandem.cli import console as _console

    monkeypatch.setattr(_console, "SHOW_AFTER", 0.0)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    with _console.ProgressBar(2.0, "run") as bar:
        bar(1.0)
        assert bar.shown
    with _console.ProgressBar(2.0, "run", enabled=False) as quiet:
        quiet(1.0)
        assert not quiet.shown


def test_ctrl_c_leaves_the_folder_marked_incomplete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tandem import runs

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # an older run's: no longer the folder's
    monkeypatch.setattr(runs, "run_into", interrupted)
    result = runner.invoke(app, ["simulate", str(_write(tmp_path, SHORT)), "-o", str(out)])
    assert result.exit_code == 130
    assert (out / "INCOMPLETE").is_file() and not (out / "summary.json").exists()
    assert "marked incomplete" in result.output


# --- distribute, verify, bench, robots ---------------------------------------------------------

_PANDA_Q = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]
_INSTANCE = {"robots": ["panda", "panda"], "q": [_PANDA_Q, _PANDA_Q],
             "wrench": [0.0, 0.0, -98.1, 0.0, 0.0, 0.0]}  # fmt: skip


def test_distribute_robots_from_json_on_stdin() -> None:
    from tandem import optimal_theta
    from tandem.robots import load

    result = runner.invoke(app, ["distribute", "-", "--json"], input=json.dumps(_INSTANCE))
    assert result.exit_code == 0, result.output
    reply = json.loads(result.output)
    arm = load("panda")
    terms = arm.control_terms(np.array(_PANDA_Q), np.zeros(7))
    theta = optimal_theta((terms.bias,) * 2, (terms.jacobian,) * 2, np.array(_INSTANCE["wrench"]))
    assert reply["theta"] == pytest.approx(float(theta))
    assert np.sum(reply["wrenches"], axis=0) == pytest.approx(_INSTANCE["wrench"])
    assert reply["energy"] <= reply["energy_even"] + 1e-9


def test_distribute_matrices_from_toml(tmp_path: Path) -> None:
    jac = np.eye(6).tolist()
    text = (
        "wrench = [0.0, 0.0, -10.0, 0.0, 0.0, 0.0]\n"
        f"biases = [{[0.0] * 6}, {[0.0] * 6}]\njacobians = [{jac}, {jac}]\n"
    )
    result = runner.invoke(app, ["distribute", str(_write(tmp_path, text, "d.toml"))])
    assert result.exit_code == 0, result.output
    assert "θ = 0.5" in result.output and "arm 2" in result.output


def _distribute_fails(tmp_path: Path, data: dict[str, object], *expected: str) -> None:
    path = _write(tmp_path, json.dumps(data), "d.json")
    _one_line_exit_2(["distribute", str(path)], *expected)


def test_distribute_theta_outside_0_1(tmp_path: Path) -> None:
    _distribute_fails(tmp_path, {**_INSTANCE, "theta": 1.5}, "theta", "[0, 1]", "1.5")


def test_distribute_singular_jacobian(tmp_path: Path) -> None:
    zero = np.zeros((6, 7)).tolist()
    data = {"wrench": _INSTANCE["wrench"], "biases": [[0.0] * 7] * 2, "jacobians": [zero, zero]}
    _distribute_fails(tmp_path, data, "jacobians", "singular")


def test_distribute_shapes_disagree(tmp_path: Path) -> None:
    data = {"wrench": _INSTANCE["wrench"], "biases": [[0.0] * 7] * 2,
            "jacobians": [np.zeros((6, 7)).tolist(), np.zeros((6, 6)).tolist()]}  # fmt: skip
    _distribute_fails(tmp_path, data, "jacobians[1]", "6 × 7")


def test_distribute_missing_file_and_bad_text(tmp_path: Path) -> None:
    _one_line_exit_2(["distribute", str(tmp_path / "nope.json")], "no such file")
    _one_line_exit_2(["distribute", str(_write(tmp_path, "wrench = ", "d.toml"))], "not valid")
    _distribute_fails(tmp_path, {**_INSTANCE, "wrenh": [0.0]}, "wrenh", "did you mean 'wrench'")


def test_robots_lists_the_models() -> None:
    rows = json.loads(runner.invoke(app, ["robots", "--json"]).output)
    by_name = {row["name"]: row for row in rows}
    assert by_name["panda"]["dof"] == 7 and by_name["panda"]["ee_frame"] == "panda_hand"
    assert by_name["ur5"]["torque_limits"][0] == pytest.approx(150.0)
    text = runner.invoke(app, ["robots"]).output
    assert "planar2" in text and "panda_hand" in text


@pytest.mark.slow
def test_verify_prints_each_step_and_certifies_a_scenario(tmp_path: Path) -> None:
    text = POINT.replace("duration = 10.0", "duration = 4.0")
    result = runner.invoke(app, ["verify", str(_write(tmp_path, text)), "--json"])
    assert result.exit_code == 0, result.output
    reply = json.loads(result.output)
    assert reply["proof"]["holds"] and len(reply["proof"]["steps"]) >= 5
    assert reply["certificate"]["verdict"] == "passed"
    assert all(step["holds"] for step in reply["certificate"]["steps"])


def test_bench_reports_percentiles_against_the_budget() -> None:
    result = runner.invoke(app, ["bench", "--duration", "3.5", "--json"])
    assert result.exit_code in (0, 1), result.output
    reply = json.loads(result.output)
    step = reply["controller_step"]
    assert 0 < step["p50_us"] <= step["p99_us"] <= step["p99_9_us"] <= step["max_us"]
    assert reply["budget_us"] == 1000.0 and reply["exit_code"] == result.exit_code


# --- tandem.scenario.overrides ---------------------------------------------------------

_SCALARS = st.one_of(
    st.booleans(), st.integers(-(10**6), 10**6), st.floats(allow_nan=False, width=64),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=8),
)  # fmt: skip
_KEYS = st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True)
_TABLE = st.dictionaries(_KEYS, st.one_of(_SCALARS, st.lists(_SCALARS, max_size=3)), max_size=4)


@settings(max_examples=60, deadline=None)
@given(
    st.dictionaries(
        _KEYS, st.one_of(_SCALARS, _TABLE, st.lists(_TABLE, min_size=1, max_size=2)), max_size=5
    )
)
def test_toml_text_reads_back_to_its_data(data: dict[str, object]) -> None:
    import tomllib

    from tandem.scenario.overrides import toml_text

    assert tomllib.loads(toml_text(data, comment="two\nlines")) == data


def test_overrides_set_nested_and_indexed_keys() -> None:
    from tandem.scenario.overrides import apply_overrides

    data = {"leader": {"kp": 1.0}, "arms": [{"model": "panda"}, {"model": "panda"}]}
    out = apply_overrides(data, ["leader.kp=2", "arms[1].model=ur5", "solver.rtol=1e-8"])
    assert out == {"leader": {"kp": 2}, "arms": [{"model": "panda"}, {"model": "ur5"}],
                   "solver": {"rtol": 1e-8}}  # fmt: skip
    assert data["leader"] == {"kp": 1.0}  # the input is not changed
