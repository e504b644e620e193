"""Hostile values in ``mujoco`` scenario files: each is refused by ``tandem simulate`` in
one line ``error: <key>: ...`` on stderr naming the key, exit 2, with no traceback and no
warning, and no results folder. The shapes and ranges are the schema's
(:mod:`tandem.scenario.base`), the same for every engine; the float-range walk is part of
reading any scenario; the time-grid and k_f rules have one home each."""

from __future__ import annotations

import copy
import math
import re
import tomllib
import warnings
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import GainError, InputError, ModelError, ScenarioError
from tandem.scenario import MujocoScenario
from tandem.scenario.overrides import toml_text
from tandem.scenario.read import read_scenario
from tandem.sim import parse_scenario
from tandem.sim.common.timing import MAX_SAMPLES, check_grid, sample_times, whole_multiple

ROOT = Path(__file__).resolve().parents[1]
BEAM = (ROOT / "scenarios" / "beam_carry.toml").read_text().replace("video = true", "video = false")
POINT = (ROOT / "scenarios" / "point1d.toml").read_text()
STAR = (ROOT / "scenarios" / "three_point_arms.toml").read_text()


def _arm(k: int, old: str, new: str, text: str = BEAM) -> str:
    """``text`` with ``old`` replaced by ``new`` in its ``k``-th ``[[arms]]`` entry."""
    parts = text.split("[[arms]]")
    assert old in parts[k + 1], old
    parts[k + 1] = parts[k + 1].replace(old, new, 1)
    return "[[arms]]".join(parts)


def _edit(old: str, new: str, text: str = BEAM) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def _refused(text: str, key: str, tmp_path: Path) -> str:
    """Run ``tandem simulate`` on ``text``: one line ``error: key: ...``, exit 2."""
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a stray warning fails the run, not just prints
        result = CliRunner().invoke(app, ["simulate", str(path), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"error: {key}: "), lines[0]
    assert "Traceback" not in result.output and not re.search(r"\w+Warning", result.output)
    assert not out.exists()
    return lines[0]


# --- tracebacks from MuJoCo scenario values -------------------------------------------


@pytest.mark.parametrize(
    ("new", "key"),
    [
        ("base = [0.0, 0.0]", "arms[0].base"),
        ("base = []", "arms[0].base"),
        ("", "arms[0].base"),  # none at all
        ("base = [0.0, 0.0, 0.0, 0.0]", "arms[0].base"),
    ],
    ids=["two-numbers", "empty", "missing", "four-numbers"],
)
def test_a_base_that_is_not_3_numbers_is_refused(new: str, key: str, tmp_path: Path) -> None:
    line = _refused(_arm(0, "base = [0.0, 0.0, 0.0]\n", new + "\n"), key, tmp_path)
    assert "3 numbers" in line or "missing" in line


@pytest.mark.parametrize("value", ["inf", "-inf", "1e300", "1e30"])
def test_a_yaw_out_of_range_is_refused(value: str, tmp_path: Path) -> None:
    line = _refused(_arm(0, "yaw = 0.0", f"yaw = {value}"), "arms[0].yaw", tmp_path)
    assert "finite" in line or "≤ 1000 rad" in line or "≥ -1000 rad" in line


def test_a_grasp_rpy_of_1e300_is_refused(tmp_path: Path) -> None:
    text = _arm(0, "yaw = 0.0", "yaw = 0.0\ngrasp_rpy = [1e300, 0.0, 0.0]")
    _refused(text, "arms[0].grasp_rpy[0]", tmp_path)
    text = _arm(0, "yaw = 0.0", "yaw = 0.0\ngrasp_rpy = [0.0, 0.0]")
    _refused(text, "arms[0].grasp_rpy", tmp_path)


def test_an_inertia_of_1e300_is_refused(tmp_path: Path) -> None:
    text = _edit("mass = 2.0                # [kg]", "mass = 2.0\ninertia = [1e300, 1e300, 1e300]")
    line = _refused(text, "object.inertia[0]", tmp_path)
    assert "float range" in line


def test_a_path_duration_of_1e_300_is_refused(tmp_path: Path) -> None:
    text = _edit("durations = [2.0, 4.0]", "durations = [1e-300, 4.0]")
    line = _refused(text, "path.durations[0]", tmp_path)
    assert "physics step" in line
    _refused(
        _edit("durations = [2.0, 4.0]", "durations = [2.0, 0.0]"), "path.durations[1]", tmp_path
    )


def test_an_identify_time_of_1e_300_is_refused(tmp_path: Path) -> None:
    text = _edit("identify_time = 1.0", "identify_time = 1e-300")
    line = _refused(text, "path.identify_time", tmp_path)
    assert "physics steps" in line


@pytest.mark.parametrize("value", ["0.0", "-5000.0", "nan"])
def test_a_sensor_stiffness_that_is_not_positive_is_refused(value: str, tmp_path: Path) -> None:
    text = _edit("stiffness = 5000.0  ", f"stiffness = {value}  ")
    _refused(text, "sensor.stiffness", tmp_path)


# --- errors that blamed the wrong key, or none -----------------------------------------


def test_a_nan_yaw_of_the_second_arm_names_its_yaw(tmp_path: Path) -> None:
    text = _arm(1, "yaw = 3.141592653589793", "yaw = nan")
    assert "must be finite" in _refused(text, "arms[1].yaw", tmp_path)


def test_a_control_period_too_long_for_the_hold_names_control_dt(tmp_path: Path) -> None:
    text = _edit("control_dt = 0.001 ", "control_dt = 0.5 ")
    line = _refused(text, "control_dt", tmp_path)
    assert "path.identify_time" in line


def test_a_physics_step_of_1e_300_names_physics_dt(tmp_path: Path) -> None:
    line = _refused(_edit("physics_dt = 0.001", "physics_dt = 1e-300"), "physics_dt", tmp_path)
    assert "physics steps per control period" in line


def test_a_sensor_stiffness_of_1e_300_names_it(tmp_path: Path) -> None:
    line = _refused(
        _edit("stiffness = 5000.0  ", "stiffness = 1e-300  "), "sensor.stiffness", tmp_path
    )
    assert "float range" in line
    text = _edit("torsional_stiffness = 100.0", "torsional_stiffness = 1e-300")
    _refused(text, "sensor.torsional_stiffness", tmp_path)


def test_an_internal_wrench_of_1e300_names_it(tmp_path: Path) -> None:
    text = BEAM + "\n[load]\ninternal_wrench = [1e300, 0, 0, 0, 0, 0]\n"
    _refused(text, "load.internal_wrench[0]", tmp_path)
    text = BEAM + "\n[load]\ninternal_wrench = [0, 0, 0]\n"
    _refused(text, "load.internal_wrench", tmp_path)


# --- stray output -----------------------------------------------------------------------


def test_an_object_size_of_1e200_is_refused_without_a_warning(tmp_path: Path) -> None:
    text = _edit("size = [0.6, 0.05, 0.05]", "size = [1e200, 0.05, 0.05]")
    _refused(text, "object.size[0]", tmp_path)
    _refused(
        _edit("size = [0.6, 0.05, 0.05]", "size = [0.6, -0.05, 0.05]"), "object.size[1]", tmp_path
    )


def _heavy_panda(folder: Path, mass: str) -> Path:
    """example-robot-data's Panda with its first moving link's mass set to ``mass``."""
    from tandem.robots import _urdf

    source = _urdf.example_robot_data_share() / "example-robot-data" / "robots"
    text = (source / "panda_description" / "urdf" / "panda.urdf").read_text()
    first = text.index('<link name="panda_link1"')
    at = text.index('<mass value="', first) + len('<mass value="')
    path = folder / "heavy_panda.urdf"
    path.write_text(text[:at] + mass + text[text.index('"', at) :], encoding="utf-8")
    return path


def test_a_urdf_link_mass_of_1e300_is_refused_at_the_model(tmp_path: Path) -> None:
    from tandem import robots

    path = _heavy_panda(tmp_path, "1e300")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ModelError, match="at most 1e"):
            robots.from_urdf(path, "panda_hand")
    text = BEAM.replace('model = "panda"', f'model = "{path}"\nee_frame = "panda_hand"')
    line = _refused(text, "arms[0].model", tmp_path)
    assert "mass 1e+300 kg" in line


# --- one home per rule -------------------------------------------------------------------


def test_the_float_range_walk_is_part_of_reading_every_schema() -> None:
    for text, key in [
        (_edit("kf = 0.5", "kf = 1e300"), "follower.kf"),  # mujoco
        (POINT.replace("kp = 100.0", "kp = 1e300"), "leader.kp"),  # paper, two arms
        (STAR.replace("stiffness = ", "stiffness = 1e-300 #", 1), "arms[0].stiffness"),  # star
    ]:
        with pytest.raises(ScenarioError) as info:
            read_scenario(text)  # the schema alone, no engine
        assert info.value.key == key and "float range" in str(info.value)


def test_the_follower_gain_rule_has_one_home() -> None:
    # the carry's k_f refusal is the rule of tandem.control.gains (GainError's sentence)
    with pytest.raises(ScenarioError, match=r"^follower\.kf: must be > -1, got -1.5: eq 14"):
        parse_scenario(_edit("kf = 0.5", "kf = -1.5"))
    from tandem.stability.limits import payload_offset

    with pytest.raises(GainError, match="kf must be > -1"):
        payload_offset(100.0, -1.0, 1000.0, [1.0], [1.0])


def test_the_time_grid_rules_have_one_home() -> None:
    assert whole_multiple(0.003, 0.001) == 3
    assert whole_multiple(3.0, 1.0) == 3 and whole_multiple(3.0 + 1e-12, 1.0) == 3
    for value, base in [(0.0025, 0.001), (math.nan, 0.001), (math.inf, 0.001), (1.0, 0.0)]:
        assert whole_multiple(value, base) is None
    assert whole_multiple(1e300, 1e-300) is None  # the ratio overflows: not a multiple
    with pytest.raises(InputError, match=f"MAX_SAMPLES = {MAX_SAMPLES}"):
        check_grid(10.0, 1e-8)
    with pytest.raises(InputError, match=f"MAX_SAMPLES = {MAX_SAMPLES}"):
        sample_times(10.0, 1e-8)
    # the paper engine refuses it with the same rule, naming control_dt
    with pytest.raises(ScenarioError, match="MAX_SAMPLES") as info:
        parse_scenario(POINT.replace("control_dt = 0.001", "control_dt = 1e-9"))
    assert info.value.key == "control_dt"
    # the MuJoCo engine's control period on the physics step: the same rule
    with pytest.raises(ScenarioError, match="whole multiple of physics_dt") as info:
        parse_scenario(_edit("physics_dt = 0.001", "physics_dt = 0.0007"))
    assert info.value.key == "control_dt"


def test_a_valid_carry_is_still_built() -> None:
    scenario = parse_scenario(BEAM)
    assert isinstance(scenario, MujocoScenario)
    assert scenario.arms[1].yaw == pytest.approx(math.pi)
    assert scenario.path.durations == [2.0, 4.0]


# --- any value at any numeric key of a carry --------------------------------------------

_BEAM_DATA = tomllib.loads(BEAM)


def _numeric_paths(value: object, prefix: tuple[object, ...] = ()) -> list[tuple[object, ...]]:
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _numeric_paths(v, (*prefix, k))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _numeric_paths(v, (*prefix, i))]
    return [prefix] if isinstance(value, int | float) and not isinstance(value, bool) else []


@settings(max_examples=15, deadline=None)
@given(
    path=st.sampled_from(_numeric_paths(_BEAM_DATA)),
    value=st.one_of(
        st.sampled_from([0.0, -1.0, math.nan, math.inf, -math.inf]),
        st.integers(-320, 308).map(lambda e: 10.0**e),
        st.integers(-308, 308).map(lambda e: -(10.0**e)),
    ),
)
def test_any_value_at_a_numeric_key_is_accepted_or_refused_in_one_line(
    path: tuple[object, ...], value: float
) -> None:
    data = copy.deepcopy(_BEAM_DATA)
    node: Any = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            parse_scenario(toml_text(data))
        except ScenarioError as exc:
            assert "\n" not in str(exc) and exc.key is not None, str(exc)
