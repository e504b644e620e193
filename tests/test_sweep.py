"""tandem.sweep: the [sweep] table, the store, resuming, the CLI and its bad inputs."""

from __future__ import annotations

import csv
import json
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tandem.errors import ScenarioError
from tandem.sim import parse_scenario, run_scenario
from tandem.sweep import (
    OutputConflictError,
    TooManyRunsError,
    parse_sweep,
    run_key,
    run_sweep,
    scenario_text,
)
from tandem.sweep.store import RECORDS

BASE = """
engine = "paper"
duration = 2.0
control_dt = 0.001
[arms]
model = "point"
dof = 1
leader_mass = 2.0
follower_mass = 3.0
[leader]
kp = 100.0
kv = 20.0
target = [0.2]
[follower]
kf = 0.5
desired_force = [10.0]
[sensor]
stiffness = 1000.0
length = 0.5
[initial]
leader = [0.0]
follower = [0.5]
[disturbance]
leader = [0.0]
"""


def sweep_text(grid: str, extra: str = "") -> str:
    return BASE + "[sweep]\nbatch = 4\n" + extra + "[sweep.grid]\n" + grid


GRID = '"leader.kp" = [50.0, 200.0]\n"follower.kf" = { start = 0.0, stop = 2.0, num = 3 }\n'


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    """An in-process dask client (threads): fast to start, real scheduling."""
    from distributed import Client

    with Client(
        processes=False, n_workers=1, threads_per_worker=1, dashboard_address="127.0.0.1:0"
    ) as c:
        yield c


RANDOM = '[sweep.random]\nsamples = 2\n"sensor.stiffness" = { low = 1e2, high = 1e4, log = true }\n'


def test_grid_and_random_points() -> None:
    spec = parse_sweep(sweep_text(GRID, RANDOM))
    assert spec.keys == ("leader.kp", "follower.kf", "sensor.stiffness")
    points = list(spec.points())
    assert spec.count == len(points) == 12
    assert [p["follower.kf"] for p in points[:6:2]] == [0.0, 1.0, 2.0]
    assert all(100.0 <= p["sensor.stiffness"] <= 1e4 for p in points)
    assert list(parse_sweep(sweep_text(GRID, "seed = 0\n" + RANDOM)).points()) == points
    assert list(parse_sweep(sweep_text(GRID, "seed = 1\n" + RANDOM)).points()) != points


def test_indexed_key_and_run_key() -> None:
    spec = parse_sweep(sweep_text('"disturbance.leader[0]" = [-5.0, 5.0]\n'))
    data = spec.scenario_data({"disturbance.leader[0]": 5.0})
    assert data["disturbance"]["leader"] == [5.0]
    assert spec.base["disturbance"]["leader"] == [0.0]  # the base is not changed
    assert run_key(data) == run_key(json.loads(json.dumps(data)))
    assert run_key(data) != run_key(spec.scenario_data({"disturbance.leader[0]": -5.0}))


def test_scenario_text_round_trips() -> None:
    spec = parse_sweep(sweep_text(GRID))
    data = spec.scenario_data({"leader.kp": 50.0, "follower.kf": 1.0})
    import tomllib

    assert tomllib.loads(scenario_text(data)) == data


# --- bad input: each its own test ------------------------------------------------------


def test_unknown_key() -> None:
    with pytest.raises(ScenarioError, match="unknown scenario key") as info:
        parse_sweep(sweep_text('"leader.kpp" = [1.0, 2.0]\n'))
    assert info.value.key == "sweep.grid.leader.kpp"
    assert "kp, kv, target" in str(info.value)


def test_unknown_list_entry() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_sweep(sweep_text('"initial.leader[3]" = [1.0]\n'))
    assert info.value.key == "sweep.grid.initial.leader[3]"


@pytest.mark.parametrize("axis", ["[]", "{ start = 1.0, stop = 2.0, num = 0 }"])
def test_empty_grid(axis: str) -> None:
    with pytest.raises(ScenarioError, match="empty grid") as info:
        parse_sweep(sweep_text(f'"leader.kp" = {axis}\n'))
    assert info.value.key == "sweep.grid.leader.kp"


def test_no_swept_key() -> None:
    with pytest.raises(ScenarioError, match="empty grid"):
        parse_sweep(sweep_text(""))


def test_bad_base_scenario() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_sweep(sweep_text(GRID).replace("kv = 20.0", "kv = -1.0"))
    assert info.value.key == "leader.kv"


def test_too_many_runs_without_yes(tmp_path: Path) -> None:
    axes = "".join(
        '"initial.leader[0]" = { start = 0.0, stop = 0.1, num = 1000 }\n' for _ in range(1)
    )
    axes += '"leader.kp" = { start = 10.0, stop = 100.0, num = 1000 }\n'
    axes += '"follower.kf" = { start = 0.0, stop = 1.0, num = 1000 }\n'
    spec = parse_sweep(sweep_text(axes))
    assert spec.count == 10**9
    with pytest.raises(TooManyRunsError, match=r"1,000,000,000 runs.*would take about") as info:
        run_sweep(spec, tmp_path / "out", workers=2)
    assert info.value.seconds > 0
    assert not (tmp_path / "out").exists()  # nothing started, nothing written


def test_out_with_another_sweep(tmp_path: Path, client: Any) -> None:
    out = tmp_path / "out"
    run_sweep(parse_sweep(sweep_text('"leader.kp" = [50.0]\n')), out, client=client)
    before = (out / RECORDS).read_bytes()
    other = parse_sweep(sweep_text('"leader.kp" = [60.0]\n'))
    with pytest.raises(OutputConflictError, match="different sweep"):
        run_sweep(other, out, client=client)
    assert (out / RECORDS).read_bytes() == before


def test_out_not_empty(tmp_path: Path, client: Any) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutputConflictError, match="not empty"):
        run_sweep(parse_sweep(sweep_text('"leader.kp" = [50.0]\n')), tmp_path, client=client)


# --- runs, records, resuming -----------------------------------------------------------


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / RECORDS).read_text().splitlines()]


def test_resume_after_stop(tmp_path: Path, client: Any) -> None:
    """A sweep stopped after its first chunk continues without running anything twice."""
    spec = parse_sweep(sweep_text(GRID + '"sensor.stiffness" = [500.0, 2000.0]\n'))
    out = tmp_path / "out"

    def stop(recorded: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, client=client, on_records=stop)
    first = len(_records(out))
    assert 0 < first < spec.count
    with (out / RECORDS).open("a") as handle:
        handle.write('{"key": "torn')  # a line cut short by a crash
    summary = run_sweep(spec, out, client=client)
    keys = [r["key"] for r in _records(out)]
    assert len(keys) == len(set(keys)) == spec.count == summary["runs"]
    assert summary["resumed"] == first and summary["computed"] == spec.count - first
    again = run_sweep(spec, out, client=client)
    assert again["computed"] == 0 and again["resumed"] == spec.count


def test_runs_csv_matches_simulate(tmp_path: Path, client: Any) -> None:
    spec = parse_sweep(sweep_text(GRID, "").replace("num = 3", "num = 2"))
    out = tmp_path / "out"
    summary = run_sweep(spec, out, client=client)
    assert summary["runs"] == summary["ok"] == 4 and summary["runs_per_second"] > 0
    with (out / "runs.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    row = rows[-1]
    data = spec.scenario_data(
        {"leader.kp": float(row["leader.kp"]), "follower.kf": float(row["follower.kf"])}
    )
    reference = run_scenario(parse_scenario(scenario_text(data))).summary
    header = list(rows[0])
    assert header[:2] == ["leader.kp", "follower.kf"]
    for key in ("passed", "max_Vdot", "final_position_error", "V0", "settle_time", "t_end"):
        assert key in header
    assert row["passed"] == ("true" if reference["passed"] else "false")
    for key in ("V0", "V_final", "final_position_error", "max_rise", "vdot_mismatch"):
        assert float(row[key]) == pytest.approx(reference[key], rel=1e-6, abs=1e-7), key
    assert row["run_key"] == run_key(data)
    assert (out / "map_convergence_kp_kf.png").stat().st_size > 0


def test_invalid_points_are_recorded(tmp_path: Path, client: Any) -> None:
    spec = parse_sweep(sweep_text('"follower.kf" = [-2.0, 0.5]\n'))
    summary = run_sweep(spec, tmp_path / "out", client=client)
    assert summary["invalid"] == 1 and summary["ok"] == 1
    bad = next(r for r in _records(tmp_path / "out") if r["status"] == "invalid")
    assert "follower.kf" in bad["error"]


def test_stability_map(tmp_path: Path, client: Any) -> None:
    grid = '"sensor_delay" = [0.0, 0.01, 0.05]\n"sensor.stiffness" = [300.0, 3000.0]\n'
    text = sweep_text(grid).replace("control_dt = 0.001", "control_dt = 0.001\ndiscrete = true")
    summary = run_sweep(parse_sweep(text), tmp_path / "out", client=client)
    assert "map_stability_delay_ks.png" in summary["figures"]


# --- the CLI ---------------------------------------------------------------------------


def _cli(*args: str) -> Any:
    from typer.testing import CliRunner

    from tandem.cli import app

    return CliRunner().invoke(app, ["sweep", *args])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_cli_unreachable_scheduler(tmp_path: Path) -> None:
    file = tmp_path / "s.toml"
    file.write_text(sweep_text('"leader.kp" = [50.0]\n'))
    done = _cli(
        str(file), "--out", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{_free_port()}"
    )
    assert done.exit_code == 2
    lines = done.output.strip().splitlines()
    assert len(lines) == 1 and "cannot reach a dask scheduler" in lines[0]


def test_cli_too_many_runs(tmp_path: Path) -> None:
    file = tmp_path / "s.toml"
    axes = "".join(
        f'"{k}" = {{ start = 1.0, stop = 2.0, num = 1000 }}\n'
        for k in ("leader.kp", "leader.kv", "sensor.stiffness")
    )
    file.write_text(sweep_text(axes))
    done = _cli(str(file), "--out", str(tmp_path / "out"))
    assert done.exit_code == 2
    assert "1,000,000,000 runs" in done.output and "--yes" in done.output


def test_cli_bad_key(tmp_path: Path) -> None:
    file = tmp_path / "s.toml"
    file.write_text(sweep_text('"sensor.stifness" = [1.0]\n'))
    done = _cli(str(file), "--out", str(tmp_path / "out"))
    assert done.exit_code == 2 and "sweep.grid.sensor.stifness" in done.output


def test_cli_local_cluster(tmp_path: Path) -> None:
    """The default engine: a LocalCluster on loopback, one worker process."""
    file = tmp_path / "s.toml"
    file.write_text(sweep_text('"leader.kp" = [50.0, 100.0, 200.0]\n'))
    out = tmp_path / "out"
    done = _cli(str(file), "--out", str(out), "--workers", "1")
    assert done.exit_code == 0, done.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == summary["recorded"] == 3 and summary["missing"] == 0


# --- θ* over placements ----------------------------------------------------------------

PLACEMENT = {
    "model": "panda",
    "object_mass": 5.0,
    "follower_x": {"start": 0.9, "stop": 1.1, "num": 2},
    "follower_y": {"start": -0.1, "stop": 0.1, "num": 2},
}


@pytest.mark.parametrize("internal", [None, [0.0, 20.0, 0.0, 0.0, 0.0, 0.0]])
def test_placement_theta_is_the_minimum(internal: list[float] | None) -> None:
    """θ* of the batched eq 37 is in [0, 1] and beats the even split: saving ≥ 0."""
    import numpy as np

    from tandem.sweep import placement_map

    table = dict(PLACEMENT, **({} if internal is None else {"internal": internal}))
    found = placement_map(table)
    assert found.theta.shape == found.saving.shape == (2, 2)
    reached = np.isfinite(found.theta)
    assert reached.any() and found.internal == (internal is not None)
    assert np.all((found.theta[reached] >= 0) & (found.theta[reached] <= 1))
    assert np.all(found.saving[reached] >= -1e-12)


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ({**PLACEMENT, "mass": 1.0}, "sweep.placement.mass"),
        (
            {**PLACEMENT, "follower_x": {"start": 0.9, "stop": 1.0, "num": 0}},
            "sweep.placement.follower_x.num",
        ),
        ({**PLACEMENT, "object_mass": -1.0}, "sweep.placement.object_mass"),
        ({**PLACEMENT, "grasps": [[0.5, 0.0]]}, "sweep.placement.grasps"),
    ],
)
def test_placement_bad_keys(table: dict[str, Any], key: str) -> None:
    from tandem.sweep import placement_map

    with pytest.raises(ScenarioError) as info:
        placement_map(table)
    assert info.value.key == key


def test_placement_figure(tmp_path: Path, client: Any) -> None:
    extra = (
        '[sweep.placement]\nmodel = "panda"\nobject_mass = 5.0\n'
        "follower_x = { start = 0.9, stop = 1.1, num = 2 }\n"
        "follower_y = { start = -0.1, stop = 0.1, num = 2 }\n"
    )
    summary = run_sweep(
        parse_sweep(sweep_text('"leader.kp" = [50.0]\n', extra)), tmp_path / "o", client=client
    )
    assert "map_placement_theta.png" in summary["figures"]


def test_a_sweep_over_an_n_arm_paper_file(tmp_path: Path, client: Any) -> None:
    """[[arms]] keys are swept by index, and each point runs on the N-arm paper engine
    (it went to the MuJoCo runner and failed)."""
    root = Path(__file__).resolve().parents[1]
    text = (root / "scenarios" / "three_point_arms.toml").read_text()
    text = text.replace("duration = 20.0", "duration = 1.0")
    spec = parse_sweep(text + '\n[sweep]\nbatch = 2\n[sweep.grid]\n"arms[1].kf" = [0.5, 1.5]\n')
    summary = run_sweep(spec, tmp_path / "out", client=client)
    assert summary["runs"] == summary["ok"] == 2
    records = sorted(_records(tmp_path / "out"), key=lambda r: r["point"]["arms[1].kf"])
    for record, kf in zip(records, (0.5, 1.5), strict=True):
        data = spec.scenario_data({"arms[1].kf": kf})
        reference = run_scenario(parse_scenario(scenario_text(data))).summary
        assert record["summary"]["V0"] == pytest.approx(reference["V0"], rel=1e-9)
        assert record["summary"]["passed"] == reference["passed"]


def test_an_n_arm_sweep_names_an_entry_it_does_not_have() -> None:
    root = Path(__file__).resolve().parents[1]
    text = (root / "scenarios" / "three_point_arms.toml").read_text()
    with pytest.raises(ScenarioError) as info:
        parse_sweep(text + '\n[sweep]\n[sweep.grid]\n"arms[5].kf" = [0.5]\n')
    assert info.value.key == "sweep.grid.arms[5].kf"
