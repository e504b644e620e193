"""Nothing but tandem's own line reaches the user: urdfdom's and MuJoCo's messages are
caught, and MuJoCo writes no log file into the user's folder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from tandem._stderr import captured_stderr
from tandem.errors import ModelError
from tandem.robots import from_urdf
from tandem.sim.mujoco.messages import mujoco_messages

ROOT = Path(__file__).resolve().parents[1]
URDF = """<robot name="r"><link name="base"/>
<link name="l1"><inertial><mass value="{mass}"/><origin xyz="0 0 0.1"/>
<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
<limit effort="10" velocity="1" lower="-3" upper="3"/></joint></robot>
"""


def _urdf(tmp_path: Path, mass: str) -> Path:
    path = tmp_path / "arm.urdf"
    path.write_text(URDF.format(mass=mass))
    return path


@pytest.mark.parametrize("mass", ["nan", "heavy", "1e999x"])
def test_a_malformed_urdf_is_one_model_error_with_urdfdoms_reason(
    tmp_path: Path, mass: str, capfd: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ModelError, match=r"is malformed: Inertial: mass \[.*\] is not a float"):
        from_urdf(_urdf(tmp_path, mass), ee_frame="l1")
    assert capfd.readouterr().err == ""  # urdfdom's own lines were caught


def test_a_wellformed_urdf_reads_silently(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    arm = from_urdf(_urdf(tmp_path, "1.5"), ee_frame="l1")
    assert arm.nv == 1
    assert capfd.readouterr().err == ""


def test_the_cli_names_the_model_key_in_one_line(tmp_path: Path) -> None:
    text = (ROOT / "scenarios" / "panda.toml").read_text()
    urdf = _urdf(tmp_path, "nan")
    text = text.replace('model = "panda"', f'model = "{urdf}"\nee_frame = "l1"')
    path = tmp_path / "s.toml"
    path.write_text(text)
    command = [
        sys.executable,
        "-m",
        "tandem.cli",
        "simulate",
        str(path),
        "--out",
        str(tmp_path / "o"),
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: arms.model"), done.stderr
    assert "not a float" in lines[0]


def test_captured_stderr_catches_c_level_output_and_restores_it(
    capfd: pytest.CaptureFixture[str],
) -> None:
    with captured_stderr() as caught:
        os.write(2, b"Error: from C\n")
    os.write(2, b"after\n")
    assert caught.lines == ["Error: from C"]
    assert capfd.readouterr().err == "after\n"


def _unstable_step() -> None:
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>'
    )
    data = mujoco.MjData(model)
    data.qvel[:] = np.inf
    mujoco.mj_step(model, data)


def test_mujocos_warnings_are_kept_from_the_folder_and_the_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    with mujoco_messages() as messages:
        _unstable_step()
    assert messages and "unstable" in messages[0]
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert capfd.readouterr().err == ""
    assert mujoco.get_mju_user_warning() is None  # the handler is put back


def test_an_unstable_carry_writes_no_log_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A MuJoCo run whose object is thrown at an absurd speed goes unstable at once: the
    run says so in its summary, and MuJoCo writes nothing into the working folder."""
    from tandem.scenario.overrides import apply_overrides, toml_text
    from tandem.scenario.read import read_scenario
    from tandem.sim import run_scenario

    monkeypatch.chdir(tmp_path)
    import tomllib

    data = tomllib.loads((ROOT / "scenarios" / "beam_carry.toml").read_text())
    data = apply_overrides(data, ["video=false", "duration=3.5"])
    scenario = read_scenario(toml_text(data), source=ROOT / "scenarios")
    from tandem.sim.mujoco import run as carry

    original = carry.Plant

    class Kicked(original):  # type: ignore[misc, valid-type]
        def step(self, torques, substeps):  # type: ignore[no-untyped-def]
            self.data.qvel[:] = 1e300
            return super().step(torques, substeps)

    monkeypatch.setattr(carry, "Plant", Kicked)
    summary = run_scenario(scenario).summary
    assert summary["incomplete"] and "diverged" in str(summary["stop_reason"])
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_a_bad_arm_mesh_is_named_under_that_arms_model(tmp_path: Path) -> None:
    """MuJoCo names the mesh it cannot read; the scene's compile error then names the arm
    whose URDF holds it, not the object."""
    import re as regex

    from tandem.robots import load
    from tandem.scenario.overrides import apply_overrides, toml_text
    from tandem.scenario.read import read_scenario
    from tandem.sim.mujoco.setup import _scene_key

    panda = load("panda")
    meshes = regex.findall(r'filename="([^"]+\.stl)"', panda.urdf_xml)
    bad = tmp_path / "bad.stl"
    bad.write_text("solid x\nnot an stl\n")
    xml = panda.urdf_xml.replace(meshes[3], str(bad))
    with pytest.raises(ValueError) as caught:
        mujoco.MjModel.from_xml_string(xml)
    message = str(caught.value)
    assert str(bad) in message
    import tomllib

    data = tomllib.loads((ROOT / "scenarios" / "beam_carry.toml").read_text())
    scenario = read_scenario(toml_text(apply_overrides(data, ["video=false"])))
    assert _scene_key(message, scenario, [panda, panda]) == "object"  # no arm holds bad.stl
    fake = type("Arm", (), {"urdf_xml": xml})()
    assert _scene_key(message, scenario, [panda, fake]) == "arms[1].model"  # type: ignore[list-item]
    assert _scene_key("Error: cannot read 'beam.stl'", scenario, [panda, panda]) == "object"
