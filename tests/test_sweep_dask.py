"""tandem sweep on a real dask cluster: a `dask scheduler` and two `dask worker`
processes on 127.0.0.1; point-model runs and MuJoCo carries through it, and one worker
killed in the middle of a sweep."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tandem.sweep import parse_sweep, run_sweep
from tandem.sweep.store import RECORDS
from test_sweep import sweep_text

pytestmark = pytest.mark.skipif(
    shutil.which("dask") is None,
    reason="the `dask` command (dask scheduler, dask worker) is not installed on PATH",
)
START_TIMEOUT = 60.0  # [s] for the scheduler and workers to come up


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def cluster() -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    from distributed import Client

    address = f"tcp://127.0.0.1:{_free_port()}"
    port = address.rsplit(":", 1)[1]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen(
        ["dask", "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], **quiet
    )
    workers = [
        subprocess.Popen(
            [
                "dask",
                "worker",
                address,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
            ],
            **quiet,
        )
        for _ in range(2)
    ]
    try:
        with Client(address, timeout=START_TIMEOUT) as client:
            client.wait_for_workers(2, timeout=START_TIMEOUT)
        yield address, workers
    finally:
        for process in [*workers, scheduler]:
            if process.poll() is None:
                process.terminate()
        for process in [*workers, scheduler]:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()


def _keys(out: Path) -> list[str]:
    return [json.loads(line)["key"] for line in (out / RECORDS).read_text().splitlines()]


GRID = (
    '"leader.kp" = { start = 20.0, stop = 400.0, num = 6 }\n"follower.kf" = [0.0, 1.0, 2.0, 3.0]\n'
)


def test_sweep_through_scheduler(cluster: tuple[str, Any], tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from tandem.cli import app

    address, _ = cluster
    file = tmp_path / "s.toml"
    file.write_text(sweep_text(GRID))
    out = tmp_path / "out"
    done = CliRunner().invoke(app, ["sweep", str(file), "--out", str(out), "--scheduler", address])
    assert done.exit_code == 0, done.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == summary["ok"] == 24 and summary["missing"] == 0
    keys = _keys(out)
    assert len(keys) == len(set(keys)) == 24


def test_mujoco_sweep_through_scheduler(cluster: tuple[str, Any], tmp_path: Path) -> None:
    """Four MuJoCo carries of scenarios/robustness_beam.toml on the `dask worker`s."""
    from test_robustness_sweep import _small

    address, _ = cluster
    grid = '"object.mass" = [1.0, 3.0]\n"model_error.link_mass" = [0.0, 0.01]\n'
    spec = _small("[sweep.grid]\n" + grid)
    out = tmp_path / "out"
    summary = run_sweep(spec, out, scheduler=address)
    assert summary["runs"] == summary["ok"] == summary["recorded"] == 4
    keys = _keys(out)
    assert len(keys) == len(set(keys)) == 4
    records = [json.loads(line) for line in (out / RECORDS).read_text().splitlines()]
    for record in records:  # each is the carry of its point
        mass = record["point"]["object.mass"]
        assert record["summary"]["true_object_mass"] == mass
        assert record["summary"]["mass_estimate"] == pytest.approx(mass, rel=0.02)
    assert summary["figures"] == ["map_success.png"]


def test_worker_killed_mid_sweep(
    cluster: tuple[str, list[subprocess.Popen[bytes]]], tmp_path: Path
) -> None:
    """Kill one worker after the first chunk: the sweep completes, every run once."""
    from distributed import Client

    address, workers = cluster
    spec = parse_sweep(
        sweep_text(GRID.replace("num = 6", "num = 12")).replace("duration = 2.0", "duration = 10.0")
    )
    out = tmp_path / "out"
    killed: list[int] = []

    def kill_one(recorded: int) -> None:
        if not killed and recorded < spec.count:
            os.kill(workers[0].pid, signal.SIGKILL)
            workers[0].wait(timeout=10)
            killed.append(recorded)

    with Client(address, timeout=START_TIMEOUT) as client:
        summary = run_sweep(spec, out, client=client, on_records=kill_one)
        assert len(client.scheduler_info()["workers"]) == 1  # the scheduler lost one
    assert killed and killed[0] < spec.count  # it died in the middle
    keys = _keys(out)
    assert len(keys) == len(set(keys)) == spec.count == summary["recorded"] == summary["ok"]
