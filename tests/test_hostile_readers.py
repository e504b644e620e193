"""Hostile files for every reader: one reader (tandem._files) caps size, nesting and digits.

Each case is refused with one line naming the file, as a ScenarioError (scenario and
sweep files) or an InputError (``tandem distribute``'s problem files), and the CLI exits
2 with one ``error: …`` line and nothing else.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tandem._files import MAX_DEPTH, MAX_DIGITS, parse, read_text
from tandem.cli import app
from tandem.cli.distribute import read_instance, solve_instance
from tandem.errors import InputError, ScenarioError
from tandem.scenario.read import read_scenario, read_scenario_file
from tandem.sweep import load_sweep, parse_sweep

ROOT = Path(__file__).resolve().parents[1]
MATRICES = {
    "wrench": [0.0, 0.0, -9.81, 0.0, 0.0, 0.0],
    "biases": [[0.0, 0.0], [0.0, 0.0]],
    "jacobians": [
        [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]],
        [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]],
    ],
}


def _one_line(args: list[str], input: str | None = None) -> str:
    result = CliRunner().invoke(app, args, input=input)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "Traceback" not in result.output
    return lines[0]


# --- the floor ---------------------------------------------------------------------------


def test_an_endless_file_is_read_only_up_to_the_cap() -> None:
    with pytest.raises(InputError, match="larger than 1 KiB"):
        read_text("/dev/zero", limit=1024, what="problem file")


def test_a_fifo_is_read_up_to_the_cap(tmp_path: Path) -> None:
    fifo = tmp_path / "endless"
    os.mkfifo(fifo)
    stop = threading.Event()

    def write() -> None:
        with fifo.open("wb") as handle:
            try:
                while not stop.is_set():
                    handle.write(b"x" * 65536)
            except BrokenPipeError:
                pass

    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    try:
        with pytest.raises(ScenarioError, match="larger than 64 KiB"):
            read_text(fifo, limit=65536, what="sweep file", error=ScenarioError)
    finally:
        stop.set()
    writer.join(timeout=5)


def test_a_fifo_nobody_writes_to_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tandem import _files

    monkeypatch.setattr(_files, "FIFO_SECONDS", 0.2)
    fifo = tmp_path / "silent"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="a FIFO that nobody wrote to"):
        read_text(fifo, limit=1024, what="problem file")


def test_a_fifo_that_is_written_is_read(tmp_path: Path) -> None:
    fifo = tmp_path / "fed"
    os.mkfifo(fifo)

    def write() -> None:
        with fifo.open("w") as handle:
            handle.write("a = 1\n")

    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    assert read_text(fifo, limit=1024, what="problem file") == "a = 1\n"
    writer.join(timeout=5)


@pytest.mark.parametrize("kind", ["toml", "json"])
@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 50_000, 100_000])
def test_deep_nesting_is_refused_without_recursion(kind: str, depth: int) -> None:
    inner = "[" * depth + "]" * depth
    text = f"a = {inner}" if kind == "toml" else f'{{"a": {inner}}}'
    with pytest.raises(InputError, match=r"f: line 1: nested too deeply"):
        parse(text, name="f", kind=kind)  # type: ignore[arg-type]


def test_nesting_within_the_cap_is_read() -> None:
    depth = MAX_DEPTH - 1
    assert parse("a = " + "[" * depth + "]" * depth, name="f", kind="toml")["a"]


@pytest.mark.parametrize(
    "text",
    [
        ".".join(["a"] * 50_000) + " = 1",
        "[" + ".".join(['"a"'] * 50_000) + "]",
    ],
)
def test_a_dotted_key_that_nests_deeply_is_refused_at_once(text: str) -> None:
    with pytest.raises(InputError, match="dotted key of more than"):
        parse(text, name="f", kind="toml")


def test_nesting_made_by_dotted_keys_is_counted() -> None:
    table = ".".join(["a"] * 40)
    text = f"[{table}]\n" + ".".join(["b"] * 40) + " = 1\n"
    with pytest.raises(InputError, match=r"f: a\.a\..*: nested too deeply"):
        parse(text, name="f", kind="toml")


@pytest.mark.parametrize("kind", ["toml", "json"])
def test_a_number_of_thousands_of_digits_is_refused(kind: str) -> None:
    number = "7" * 5000
    text = f"x = 1\ny = {number}" if kind == "toml" else f'{{"x": 1,\n"y": {number}}}'
    with pytest.raises(InputError, match=f"line 2: a number of more than {MAX_DIGITS} digits"):
        parse(text, name="f", kind=kind)  # type: ignore[arg-type]


def test_a_huge_hexadecimal_integer_names_its_key() -> None:
    with pytest.raises(InputError, match=r"f: a\.b: an integer beyond 2\*\*64"):
        parse("[a]\nb = 0x" + "f" * 5000, name="f", kind="toml")


def test_brackets_and_digits_inside_strings_and_comments_are_text() -> None:
    text = (
        's = "' + "[" * 200 + '"\n'
        "t = '''" + "{" * 200 + "'''\n"
        "u = 1 # " + "[" * 200 + "9" * 200 + "\n"
        'v = "' + "9" * 300 + '"\n'
    )
    data = parse(text, name="f", kind="toml")
    assert data["u"] == 1 and len(data["v"]) == 300


def test_dates_are_refused_where_asked_naming_the_key() -> None:
    text = '[sweep.grid]\n"leader.kp" = [1979-05-27]\n'
    with pytest.raises(ScenarioError, match=r"sweep\.grid\.leader\.kp\[0\]: a TOML date") as info:
        parse(text, name="f", kind="toml", error=ScenarioError, dates=False)
    assert info.value.key == "sweep.grid.leader.kp[0]"


# --- scenario files -----------------------------------------------------------------------


def test_scenario_reader_uses_the_floor(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="larger than 1 MiB"):
        read_scenario_file("/dev/zero")
    with pytest.raises(ScenarioError, match="nested too deeply"):
        read_scenario("engine = " + "[" * 50_000 + "]" * 50_000)
    with pytest.raises(ScenarioError, match="more than 100 digits"):
        read_scenario("duration = " + "1" * 5000)


# --- sweep files ---------------------------------------------------------------------------


def test_sweep_reader_caps_size(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="larger than 1 MiB"):
        load_sweep("/dev/zero")
    big = tmp_path / "big.toml"
    with big.open("wb") as handle:  # sparse: 2 GiB on paper, nothing on disk
        handle.truncate(2 << 30)
    with pytest.raises(ScenarioError, match="larger than 1 MiB"):
        load_sweep(big)
    with pytest.raises(ScenarioError, match="is a folder"):
        load_sweep(tmp_path)


def test_sweep_reader_caps_nesting() -> None:
    point = (ROOT / "scenarios" / "point1d.toml").read_text()
    text = point + '\n[sweep.grid]\n"leader.kp" = ' + "[" * 50_000 + "]" * 50_000 + "\n"
    with pytest.raises(ScenarioError, match="nested too deeply"):
        parse_sweep(text)


# --- problem files -----------------------------------------------------------------------


def test_problem_reader_caps_size() -> None:
    with pytest.raises(InputError, match="larger than"):
        read_instance("/dev/zero")


@pytest.mark.parametrize("kind", ["toml", "json"])
def test_problem_reader_caps_nesting(kind: str, tmp_path: Path) -> None:
    inner = "[" * 100_000 + "]" * 100_000
    text = f"wrench = {inner}" if kind == "toml" else f'{{"wrench": {inner}}}'
    path = tmp_path / f"deep.{kind}"
    path.write_text(text)
    with pytest.raises(InputError, match="nested too deeply"):
        read_instance(str(path))


def test_problem_reader_caps_digits(tmp_path: Path) -> None:
    path = tmp_path / "digits.json"
    path.write_text(json.dumps(MATRICES).replace("-9.81", "9" * 5000))
    with pytest.raises(InputError, match="more than 100 digits"):
        read_instance(str(path))


def test_a_huge_wrench_is_refused_without_a_warning() -> None:
    data = {**MATRICES, "wrench": [1e308, 0.0, -1e308, 0.0, 0.0, 1e308]}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="wrench"):
            solve_instance(data)


def test_distribute_prints_zero_not_round_off(tmp_path: Path) -> None:
    q = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]  # the Panda's last joint carries no load
    data = {"robots": ["panda", "panda"], "q": [q, q], "wrench": [0, 0, -98.1, 0, 0, 0]}
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    result = CliRunner().invoke(app, ["distribute", str(path)])
    assert result.exit_code == 0, result.output
    assert "e-1" not in result.output and "e-2" not in result.output
    solved = solve_instance(read_instance(str(path)))
    for values in [*solved["wrenches"], *solved["torques"]]:
        assert all(v == 0.0 or abs(v) > 1e-9 for v in values)


@pytest.mark.parametrize(
    "args",
    [
        ["distribute", "/dev/zero"],
        ["sweep", "/dev/zero"],
        ["simulate", "/dev/zero"],
    ],
)
def test_cli_refuses_endless_files_in_one_line(args: list[str], tmp_path: Path) -> None:
    line = _one_line([*args, "--out", str(tmp_path / "out")] if args[0] != "distribute" else args)
    assert "/dev/zero" in line and "larger than" in line


def test_cli_distribute_deep_stdin_is_one_line() -> None:
    line = _one_line(["distribute", "-"], input='{"wrench": ' + "[" * 100_000 + "]" * 100_000)
    assert line.startswith("error: <stdin>: line 1: nested too deeply")


def test_console_script_distribute_dev_zero_is_one_line() -> None:
    code = "from tandem.cli import main; main()"
    done = subprocess.run(
        [sys.executable, "-c", code, "distribute", "/dev/zero"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("error: /dev/zero")


def test_the_limits_page_names_the_readers_and_sweeps_limits() -> None:
    from tandem import _files
    from tandem.cli import distribute
    from tandem.sweep import engine, spec, store

    page = (ROOT / "docs" / "limits.md").read_text()
    pairs = {
        "MAX_DEPTH": (_files.MAX_DEPTH, 64, "64 levels"),
        "MAX_DIGITS": (_files.MAX_DIGITS, 100, "100 in a row"),
        "MAX_INTEGER": (_files.MAX_INTEGER, 2**64, "2**64"),
        "MAX_PROBLEM_BYTES": (distribute.MAX_PROBLEM_BYTES, 1 << 20, "1 MiB"),
        "MAX_RECORD_BYTES": (store.MAX_RECORD_BYTES, 1 << 20, "1 MiB"),
        "MAX_AXIS_POINTS": (spec.MAX_AXIS_POINTS, 100_000, "100,000"),
        "MAX_RUNS": (spec.MAX_RUNS, 10**10, "10¹⁰"),
        "WINDOW": (engine.WINDOW, 4, "4 chunks per worker"),
        "OVERSUBSCRIBE": (engine.OVERSUBSCRIBE, 4, "4 per core"),
        "MAX_HANDSHAKE_BYTES": (engine.MAX_HANDSHAKE_BYTES, 1 << 20, "1 MiB"),
        "HANDSHAKE_TIMEOUT": (engine.HANDSHAKE_TIMEOUT, 2.0, "2 s"),
    }
    for name, (value, written, text) in pairs.items():
        assert name in page and text in page, name
        assert value == written, f"{name} changed: update docs/limits.md"
    assert distribute.MAX_MAGNITUDE == 1e30


def test_a_date_in_a_problem_file_names_its_key(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text('robots = ["panda", 1979-05-27]\nwrench = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]\n')
    with pytest.raises(InputError, match=r"robots\[1\]: a TOML date"):
        read_instance(str(path))
