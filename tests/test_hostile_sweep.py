"""Hostile sweeps: axes too large or too wide, dates, a huge lazy plan, worker counts, a
scheduler address that is no scheduler, and records tampered with between two runs.

Each is refused in one line (exit 2 from the CLI), or, for a bad record, its run is done
again and the sweep says so; never a traceback.
"""

from __future__ import annotations

import itertools
import json
import socket
import struct
import threading
import tracemalloc
import warnings
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import ScenarioError
from tandem.sweep import (
    OutputConflictError,
    SchedulerError,
    SweepOptionError,
    parse_sweep,
    run_sweep,
    worker_count,
)
from tandem.sweep.engine import _probe
from tandem.sweep.spec import MAX_AXIS_POINTS, MAX_RUNS
from tandem.sweep.store import RECORDS

ROOT = Path(__file__).resolve().parents[1]
BASE = (
    (ROOT / "scenarios" / "point1d.toml")
    .read_text(encoding="utf-8")
    .replace("duration = 10.0", "duration = 1.0")
)
GRID = '[sweep]\nbatch = 2\n[sweep.grid]\n"leader.kp" = [50.0, 100.0, 200.0]\n'


def _sweep(table: str) -> str:
    return BASE + "\n" + table + "\n"


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    """An in-process dask cluster on loopback TCP (so its address can be probed)."""
    from distributed import Client

    with Client(
        processes=False,
        n_workers=1,
        threads_per_worker=1,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    ) as c:
        yield c


def _one_line(args: list[str]) -> str:
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    return lines[0]


# --- the sweep file ------------------------------------------------------------------------


@pytest.mark.parametrize("num", [10**9, MAX_AXIS_POINTS + 1, -1])
def test_an_axis_count_is_capped_before_it_is_made(num: int) -> None:
    table = f'[sweep.grid]\n"leader.kp" = {{ start = 1.0, stop = 2.0, num = {num} }}'
    with pytest.raises(ScenarioError, match=r"leader\.kp\.num: must be a whole number") as info:
        parse_sweep(_sweep(table))
    assert info.value.key == "sweep.grid.leader.kp.num"


def test_the_total_runs_are_capped_axis_by_axis() -> None:
    axes = "".join(
        f'"{key}" = {{ start = 1.0, stop = 2.0, num = 1000 }}\n'
        for key in ("leader.kp", "leader.kv", "follower.kf", "sensor.stiffness")
    )
    with pytest.raises(ScenarioError, match=f"more than {MAX_RUNS:,} runs") as info:
        parse_sweep(_sweep("[sweep.grid]\n" + axes))
    assert info.value.key == "sweep.grid.sensor.stiffness"


@pytest.mark.parametrize(
    "table, key",
    [
        ('[sweep.random]\nsamples = 3\n"leader.kp" = { low = -1.7e308, high = 1.7e308 }',
         "sweep.random.leader.kp"),
        ('[sweep.grid]\n"leader.kp" = { start = -1.7e308, stop = 1.7e308, num = 3 }',
         "sweep.grid.leader.kp"),
    ],
)  # fmt: skip
def test_an_axis_whose_width_overflows_is_refused_without_a_warning(table: str, key: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError, match="overflows float64") as info:
            parse_sweep(_sweep(table))
    assert info.value.key == key


@pytest.mark.parametrize(
    "table, key",
    [
        ('[sweep.grid]\n"leader.kp" = [1979-05-27]', "sweep.grid.leader.kp[0]"),
        ('[sweep]\nseed = 1979-05-27T07:32:00\n[sweep.grid]\n"leader.kp" = [1.0]', "sweep.seed"),
        ('[sweep.grid]\n"leader.kp" = [1.0, 07:32:00]', "sweep.grid.leader.kp[1]"),
    ],
)
def test_a_toml_date_is_refused_naming_its_key(table: str, key: str) -> None:
    with pytest.raises(ScenarioError, match="a TOML date or time") as info:
        parse_sweep(_sweep(table))
    assert info.value.key == key


@pytest.mark.parametrize(
    "table",
    [
        '[sweep.grid]\n"leader.kp" = { start = 1.0, stop = 2.0, num = 1000000000 }',
        '[sweep.random]\nsamples = 3\n"leader.kp" = { low = -1.7e308, high = 1.7e308 }',
        '[sweep.grid]\n"leader.kp" = [1979-05-27]',
        '[sweep.grid]\n"leader.kp" = ' + "[" * 50_000 + "]" * 50_000,
    ],
)
def test_cli_refuses_a_hostile_sweep_file_in_one_line(table: str, tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text(_sweep(table))
    _one_line(["sweep", str(path), "--out", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()


# --- the plan is lazy --------------------------------------------------------------------


def _huge() -> str:
    return _sweep(
        "[sweep]\nbatch = 8\n[sweep.random]\nsamples = 10000000\n"
        '"leader.kv" = { low = 5.0, high = 50.0 }\n"sensor.stiffness" = { low = 1e2, high = 1e4, '
        "log = true }"
    )


def test_ten_million_draws_are_made_a_block_at_a_time() -> None:
    spec = parse_sweep(_huge())
    assert spec.count == 10_000_000
    tracemalloc.start()
    try:
        first = list(itertools.islice(spec.points(), 10_000))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20e6  # 10 million rows of two draws would be 160 MB
    assert len({p["leader.kv"] for p in first}) == 10_000
    assert all(5.0 <= p["leader.kv"] <= 50.0 for p in first)


def test_the_draws_are_those_of_one_generator_axis_after_axis() -> None:
    import numpy as np

    spec = parse_sweep(_huge().replace("10000000", "5000"))
    rng = np.random.default_rng(spec.seed)
    kv = rng.uniform(5.0, 50.0, 5000)
    ks = np.exp(rng.uniform(np.log(1e2), np.log(1e4), 5000))
    points = list(spec.points())
    assert [p["leader.kv"] for p in points] == kv.tolist()
    assert [p["sensor.stiffness"] for p in points] == ks.tolist()


def test_a_sweep_of_ten_million_runs_records_before_planning_them_all(
    tmp_path: Path, client: Any
) -> None:
    spec = parse_sweep(_huge())
    out = tmp_path / "out"

    def stop(recorded: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, yes=True, client=client, on_records=stop)
    lines = (out / RECORDS).read_text().splitlines()
    assert len(lines) == spec.batch  # the first chunk, recorded
    assert json.loads(lines[0])["status"] == "ok"


# --- workers -----------------------------------------------------------------------------


@pytest.mark.parametrize("workers", [0, -1, 2.5, True])
def test_a_worker_count_below_one_is_refused(workers: Any) -> None:
    with pytest.raises(SweepOptionError, match="--workers"):
        worker_count(workers)


def test_a_worker_count_above_the_cores_is_capped_with_a_note() -> None:
    import os

    cores = os.cpu_count() or 1
    notes: list[str] = []
    assert worker_count(1000, note=notes.append) == cores
    assert "--workers 1000" in notes[0] and "--oversubscribe" in notes[0]
    assert worker_count(1000, oversubscribe=True, note=notes.append) == 4 * cores
    assert worker_count(1) == 1 and worker_count(None) == cores


@pytest.mark.parametrize("workers", ["0", "-1", "many"])
def test_cli_workers_is_one_line(workers: str, tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text(_sweep(GRID))
    line = _one_line(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", workers])
    assert "--workers" in line


# --- the scheduler -----------------------------------------------------------------------


class _Quiet(BaseHTTPRequestHandler):
    def do_GET(self) -> None:
        self.send_response(200)
        self.end_headers()

    def log_message(self, *args: Any) -> None:
        pass


def _serve(reply: bytes | None) -> tuple[str, threading.Event]:
    """A loopback server that sends ``reply`` on each connection (None: an HTTP server)."""
    if reply is None:
        server = HTTPServer(("127.0.0.1", 0), _Quiet)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        return f"tcp://127.0.0.1:{server.server_address[1]}", threading.Event()
    listener = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            connection, _ = listener.accept()
            with connection:
                try:
                    connection.sendall(reply)
                    connection.recv(1024)
                except OSError:  # the probe hung up: what it should do
                    pass

    threading.Thread(target=serve, daemon=True).start()
    return f"tcp://127.0.0.1:{listener.getsockname()[1]}", stop


@pytest.mark.parametrize(
    "reply",
    [
        None,  # HTTP: waits for a request, sends nothing
        struct.pack("<Q", 3 << 60) + b"HTTP/1.0 400 Bad Request\r\n",  # 3 EiB of frame
        struct.pack("<Q", 16) + b"\xff" * 16,  # a small frame of garbage
    ],
)
def test_a_scheduler_that_is_no_scheduler_is_one_line(reply: bytes | None) -> None:
    address, stop = _serve(reply)
    try:
        with pytest.raises(SchedulerError, match=f"--scheduler {address}: cannot reach") as info:
            _probe(address)
    finally:
        stop.set()
    assert "\n" not in str(info.value)


def test_a_real_scheduler_passes_the_probe(client: Any) -> None:
    _probe(client.scheduler.address)


def test_a_scheduler_address_that_is_no_address_is_one_line() -> None:
    with pytest.raises(SchedulerError, match="not an address"):
        _probe("tcp://127.0.0.1:notaport")


def test_cli_scheduler_at_an_http_server_is_one_line(tmp_path: Path) -> None:
    address, _ = _serve(None)
    path = tmp_path / "sweep.toml"
    path.write_text(_sweep(GRID))
    line = _one_line(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler", address])
    assert "--scheduler" in line
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_a_scheduler_that_fails_after_the_probe_leaves_no_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tandem.sweep import engine

    def unreachable(scheduler: str | None, workers: int) -> None:
        raise SchedulerError("--scheduler tcp://x:1: cannot reach a dask scheduler")

    monkeypatch.setattr(engine, "_probe", lambda scheduler: None)
    monkeypatch.setattr(engine, "_connect", unreachable)
    with pytest.raises(SchedulerError):
        run_sweep(parse_sweep(_sweep(GRID)), tmp_path / "out", scheduler="tcp://x:1")
    assert not (tmp_path / "out").exists()


# --- records tampered with ----------------------------------------------------------------


def _tamper(lines: list[str]) -> list[bytes]:
    """Five bad records for five runs (each line's own run), and one good."""
    records = [json.loads(line) for line in lines]
    bad = [
        b"\xff\xfe not UTF-8 " + records[0]["key"].encode(),
        json.dumps({**records[1], "summary": None}).encode(),
        json.dumps({**records[2], "summary": [1, 2]}).encode(),
        json.dumps({**records[3], "point": "leader.kp=50"}).encode(),
        json.dumps({**records[4], "point": {"leader.kp": 12345.0, "follower.kf": 0.5}}).encode(),
    ]
    return [*bad, lines[5].encode()]


def test_tampered_records_are_run_again_and_said_so(tmp_path: Path, client: Any) -> None:
    grid = '[sweep]\nbatch = 2\n[sweep.grid]\n"leader.kp" = [50.0, 100.0, 200.0]\n'
    spec = parse_sweep(_sweep(grid + '"follower.kf" = [0.5, 1.0]\n'))
    out = tmp_path / "out"
    first = run_sweep(spec, out, client=client)
    assert first["runs"] == first["computed"] == 6
    lines = (out / RECORDS).read_text().splitlines()
    (out / RECORDS).write_bytes(b"\n".join(_tamper(lines)) + b"\n")
    notes: list[str] = []
    again = run_sweep(spec, out, client=client, on_note=notes.append)
    assert again["computed"] == 5 and again["resumed"] == 1 and again["bad_records"] == 5
    assert again["ok"] == 6 and again["missing"] == 0
    assert len(notes) == 2 and "done again" in notes[0] and "done again" in notes[1]
    assert "4 bad records" in notes[0] and "line 1: not UTF-8" in notes[0]  # read back
    assert "1 bad record " in notes[1] and "not the plan's" in notes[1]  # met in the plan
    notes.clear()
    third = run_sweep(spec, out, client=client, on_note=notes.append)
    assert third["computed"] == 0 and third["resumed"] == 6  # the runs done again are found
    assert third["bad_records"] == 1  # the keyless line; the others have sound records now


def test_records_that_are_a_folder_are_one_line(tmp_path: Path, client: Any) -> None:
    spec = parse_sweep(_sweep(GRID))
    out = tmp_path / "out"
    run_sweep(spec, out, client=client)
    (out / RECORDS).unlink()
    (out / RECORDS).mkdir()
    with pytest.raises(OutputConflictError, match=f"{RECORDS} is not a file"):
        run_sweep(spec, out, client=client)


def test_a_record_line_that_never_ends_is_skipped(tmp_path: Path, client: Any) -> None:
    spec = parse_sweep(_sweep(GRID))
    out = tmp_path / "out"
    run_sweep(spec, out, client=client)
    with (out / RECORDS).open("ab") as handle:
        handle.write(b"[" * (3 << 20) + b"\n")
    notes: list[str] = []
    again = run_sweep(spec, out, client=client, on_note=notes.append)
    assert again["computed"] == 0 and again["bad_records"] == 1
    assert "longer than 1 MiB" in notes[0]


# --- the maps draw every run --------------------------------------------------------------


def test_the_convergence_map_marks_every_run_that_did_not_pass(tmp_path: Path, client: Any) -> None:
    from tandem.sweep.report import run_marks

    grid = '[sweep]\nbatch = 4\n[sweep.grid]\n"leader.kp" = [50.0, 200.0]\n'
    spec = parse_sweep(_sweep(grid + '"follower.kf" = [-2.0, 0.5, 1.0]\n'))
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        summary = run_sweep(spec, out, client=client)
    records = [json.loads(line) for line in (out / RECORDS).read_text().splitlines()]
    marks = run_marks(records, "leader.kp", "follower.kf")
    marked = sum(count for _, count in marks.values())
    assert marked == summary["runs"] - summary["passed"] and summary["invalid"] == 2
    assert sorted(marks["invalid"][0]) == [(50.0, -2.0), (200.0, -2.0)]
    assert (out / "map_convergence_kp_kf.png").stat().st_size > 0


def test_a_huge_mujoco_sweep_is_refused_from_an_estimate_not_a_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tandem.sweep import TooManyRunsError, engine

    def no_run(*args: Any) -> None:
        raise AssertionError("a run was timed")

    monkeypatch.setattr(engine, "run_chunk", no_run)
    text = (ROOT / "scenarios" / "beam_carry.toml").read_text(encoding="utf-8") + (
        '\n[sweep.grid]\n"sensor.stiffness" = { start = 1000.0, stop = 2000.0, num = 2000 }\n'
        '"object.mass" = { start = 1.0, stop = 2.0, num = 100 }\n'
    )
    spec = parse_sweep(text, source=ROOT / "scenarios")
    with pytest.raises(TooManyRunsError, match="200,000 runs") as info:
        run_sweep(spec, tmp_path / "out", workers=1)
    assert info.value.seconds > 200_000 * 0.1  # a carry of seconds at 60 µs a step
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "change, problem",
    [
        ({"summary": {"V0": "big"}}, "V0 is not a number"),
        ({"summary": {"passed": [True]}}, "not a scalar"),
        ({"status": "fine"}, "status"),
        ({"key": 7}, "key"),
        ({"convergence_time": "soon"}, "convergence_time"),
        ({"failures": None}, "failures"),
    ],
)
def test_each_field_of_a_record_is_checked(change: dict[str, Any], problem: str) -> None:
    from tandem.sweep.store import _record

    good = {
        "key": "0123456789abcdef", "point": {"leader.kp": 50.0}, "status": "ok",
        "summary": {"passed": True, "V0": 1.0, "engine": "paper"}, "failures": [],
        "convergence_time": None, "error": None,
    }  # fmt: skip
    assert _record(json.dumps(good).encode() + b"\n") == (good, "")
    record, said = _record(json.dumps({**good, **change}).encode() + b"\n")
    assert record is None and problem in said


@pytest.mark.parametrize(
    "line, key",
    [
        ("follower_x = { start = 0.8, stop = 1.2, num = 1000000000 }", "follower_x.num"),
        ("follower_x = { start = -1.7e308, stop = 1.7e308, num = 3 }", "follower_x"),
        ("object_mass = 1e308", "object_mass"),
        ("internal = [1e308, 0.0, 0.0, 0.0, 0.0, 0.0]", "internal"),
        ("follower_x = { start = 0.8, stop = 1.2, num = 3, log = true }", "follower_x"),
    ],
)
def test_a_hostile_placement_table_is_refused_before_the_runs(line: str, key: str) -> None:
    axes = {
        "follower_x": "follower_x = { start = 0.8, stop = 1.2, num = 3 }",
        "follower_y": "follower_y = { start = -0.3, stop = 0.3, num = 3 }",
    }
    name = line.split(" ")[0]
    rows = [line, *(text for axis, text in axes.items() if axis != name)]
    table = "[sweep.placement]\n" + "\n".join(rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError) as info:
            parse_sweep(_sweep(GRID + table))
    assert info.value.key == f"sweep.placement.{key}"


def test_an_out_folder_that_cannot_be_made_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("mine")
    path = tmp_path / "sweep.toml"
    path.write_text(_sweep(GRID))
    line = _one_line(["sweep", str(path), "--out", str(tmp_path / "file" / "out")])
    assert "--out" in line and "cannot be used" in line
