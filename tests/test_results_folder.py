"""After a run, its folder holds exactly that run's files, or says it is not finished:
for every engine and every option, and when a signal stops the run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import OutOfTimeError
from tandem.results import (
    GITIGNORE_TEXT,
    INCOMPLETE_FILE,
    SCENE_FILE,
    Recording,
    Results,
    verdict_of,
    write_atomically,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def _simulate(name: str, out: Path, *sets: str, video: bool | None = None) -> int:
    args = ["simulate", str(SCENARIOS / name), "--out", str(out), "-q"]
    for item in sets:
        args += ["--set", item]
    if video is not None:
        args.append("--video" if video else "--no-video")
    return CliRunner().invoke(app, args).exit_code


def _names(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_an_older_runs_files_go_when_another_engine_reuses_the_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    for name in (SCENE_FILE, "video.mp4", "video.gif", "report.html", "timeseries.csv"):
        (out / name).write_text("an older run's\n")
    (out / ".gitignore").write_text(GITIGNORE_TEXT)
    (out / "notes.txt").write_text("the user's own file\n")
    assert _simulate("point1d.toml", out, "duration=1.0") in (0, 1)  # a complete folder
    names = _names(out)
    assert SCENE_FILE not in names and "video.mp4" not in names and "video.gif" not in names
    assert ".gitignore" not in names
    assert "notes.txt" in names  # not tandem's: kept
    assert {"summary.json", "timeseries.csv", "report.html", "scenario.toml"} <= names
    assert (out / "report.html").read_text() != "an older run's\n"


def test_a_users_gitignore_is_kept(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / ".gitignore").write_text("*.png\n")
    assert _simulate("point1d.toml", out, "duration=1.0") in (0, 1)  # a complete folder
    assert (out / ".gitignore").read_text() == "*.png\n"


def test_a_write_with_owned_names_removes_only_those(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "a.txt").write_text("old")
    (out / "b.txt").write_text("old")
    (out / "figures").mkdir()
    (out / "figures" / "old.png").write_text("old")

    def writer(folder: Path) -> None:
        (folder / "summary.json").write_text("{}\n")

    write_atomically(out, writer, owned=("a.txt",))
    assert _names(out) == {"b.txt", "summary.json"}  # figures/ and a.txt were the run's


def _recording() -> Recording:
    import mujoco

    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><camera name="overview" pos="0 -1 0.5"/>'
        '<body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>'
    )
    return Recording(model=model, frames=[np.r_[0, 0, 0, 1, 0, 0, 0.0]] * 3, fps=30.0)


def test_results_video_past_its_deadline_leaves_no_file(tmp_path: Path) -> None:
    results = Results({"t": [0.0, 1.0]}, {"passed": True}, recording=_recording())
    with pytest.raises(OutOfTimeError, match="out of time after 0 of 3 frames"):
        results.write_video(tmp_path, deadline=time.perf_counter() - 1.0)
    assert not list(tmp_path.iterdir())


def test_a_video_that_outlasts_the_wall_budget_stops_the_run(tmp_path: Path) -> None:
    from tandem import runs

    results = Results(
        {"t": [0.0, 1.0]}, {"passed": True, "failures": [], "incomplete": False},
        recording=_recording(),
    )  # fmt: skip
    runs._video(results, tmp_path, time.perf_counter() - 1.0, 40.0)
    summary = results.summary
    assert summary["incomplete"] is True and summary["passed"] is False
    assert "wall-clock budget of 40 s ran out while rendering the video" in summary["stop_reason"]
    assert "video" not in summary and verdict_of(summary) == "stopped"
    assert not list(tmp_path.iterdir())


def _tandem_processes(marker: str) -> list[int]:
    """The processes whose command line names ``marker`` (tandem's and its children)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if marker in command:
            found.append(int(entry.name))
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc for child processes")
def test_sigterm_leaves_no_temporary_folder_and_no_child(tmp_path: Path) -> None:
    """SIGTERM during the video's encoding (a MuJoCo run): exit 143, the folder marked
    incomplete, no hidden temporary folder beside it, no encoder left running."""
    out = tmp_path / "killed"
    command = [
        sys.executable, "-m", "tandem.cli", "simulate", str(SCENARIOS / "beam_carry.toml"),
        "--out", str(out), "-q", "--set", "duration=3.2", "--video",
    ]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and process.poll() is None:
        children = [p for p in _tandem_processes(str(tmp_path)) if p != process.pid]
        if children:  # ffmpeg writes into the temporary folder beside out
            break
        time.sleep(0.05)
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 143, err.decode()
    assert "SIGTERM stopped the run" in err.decode()
    assert (out / INCOMPLETE_FILE).is_file() and not (out / "summary.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["killed"]
    time.sleep(0.5)
    assert _tandem_processes(str(tmp_path)) == []


TETRAHEDRON = """v 0 0 0
v 0.1 0 0
v 0 0.1 0
v 0 0 0.1
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
"""
"""A mesh file (Wavefront OBJ, which MuJoCo reads): a tetrahedron of 0.1 m."""


def test_scene_xml_names_its_mesh_so_it_loads_from_any_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A mesh named relative to the scenario's folder is written into scene.xml as an
    absolute path: plain MuJoCo compiles the saved scene from another folder."""
    import tomllib

    import mujoco

    from tandem.scenario.overrides import apply_overrides, toml_text
    from tandem.sim import build, load_scenario

    folder = tmp_path / "cell"
    folder.mkdir()
    (folder / "shape.obj").write_text(TETRAHEDRON)
    data = tomllib.loads((SCENARIOS / "beam_carry.toml").read_text())
    data = apply_overrides(data, ['object.mesh="shape.obj"', "video=false"])
    (folder / "s.toml").write_text(toml_text(data))
    monkeypatch.chdir(tmp_path)
    setup = build(load_scenario(Path("cell") / "s.toml"))  # a relative file, a relative mesh
    xml = setup.scene.xml
    assert str(folder / "shape.obj") in xml
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    model = mujoco.MjModel.from_xml_string(xml)
    assert model.nmesh >= 1
