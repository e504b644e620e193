"""Scenario files: parsing, consistency checks, one ScenarioError naming each bad key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tandem.errors import ScenarioError
from tandem.sim import build, load_scenario, parse_scenario, run_scenario

ROOT = Path(__file__).resolve().parents[1]
POINT = (ROOT / "scenarios" / "point1d.toml").read_text()
DEMO = (ROOT / "scenarios" / "demo.toml").read_text()


def edited(text: str, section: str, key: str, value: str | None) -> str:
    """``text`` with ``key`` of ``[section]`` ("" = top level) set to the TOML ``value``,
    or removed when ``value`` is None."""
    lines = text.splitlines()
    current, start, found = "", 0 if section == "" else None, None
    for index, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            current = stripped.strip("[]").strip()
            if current == section:
                start = index + 1
            continue
        if current == section and stripped.split("=")[0].strip() == key and "=" in stripped:
            found = index
            break
    if start is None:
        lines += [f"[{section}]"]
        start = len(lines)
    if found is not None:
        if value is None:
            del lines[found]
        else:
            lines[found] = f"{key} = {value}"
    elif value is not None:
        lines.insert(start, f"{key} = {value}")
    return "\n".join(lines) + "\n"


# (base text, section, key, new TOML value or None to delete, the key the error must name)
BAD_CASES = {
    "kp-negative": (POINT, "leader", "kp", "-100.0", "leader.kp"),
    "kp-string": (POINT, "leader", "kp", '"stiff"', "leader.kp"),
    "kp-unknown-key": (POINT, "leader", "kq", "100.0", "leader.kq"),
    "kv-zero": (POINT, "leader", "kv", "0.0", "leader.kv"),
    "target-missing": (POINT, "leader", "target", None, "leader.target"),
    "target-length": (POINT, "leader", "target", "[0.2, 0.1]", "leader.target"),
    "kf-minus-one": (POINT, "follower", "kf", "-1.0", "follower.kf"),
    "kf-bool": (POINT, "follower", "kf", "true", "follower.kf"),
    "desired-force-length": (
        POINT,
        "follower",
        "desired_force",
        "[1.0, 2.0]",
        "follower.desired_force",
    ),
    "damping-negative": (POINT, "follower", "damping", "-1.0", "follower.damping"),
    "stiffness-zero": (POINT, "sensor", "stiffness", "0.0", "sensor.stiffness"),
    "length-length": (POINT, "sensor", "length", "[0.5, 0.1]", "sensor.length"),
    "initial-leader-missing": (POINT, "initial", "leader", None, "initial.leader"),
    "initial-follower-string": (POINT, "initial", "follower", '"here"', "initial.follower"),
    "initial-q-on-point": (POINT, "initial", "q_leader", "[0.1]", "initial.q_leader"),
    "duration-negative": (POINT, "", "duration", "-1.0", "duration"),
    "control-dt-zero": (POINT, "", "control_dt", "0.0", "control_dt"),
    "control-dt-too-long": (POINT, "", "control_dt", "20.0", "control_dt"),
    "engine-unknown": (POINT, "", "engine", '"ode"', "engine"),
    "engine-missing": (POINT, "", "engine", None, "engine"),
    "top-level-typo": (POINT, "", "durration", "1.0", "durration"),
    "sensor-delay-continuous": (POINT, "", "sensor_delay", "0.002", "sensor_delay"),
    "model-unknown": (POINT, "arms", "model", '"robotx"', "arms.model"),
    "dof-too-large": (POINT, "arms", "dof", "7", "arms.dof"),
    "dof-float": (POINT, "arms", "dof", "1.5", "arms.dof"),
    "leader-mass-negative": (POINT, "arms", "leader_mass", "-2.0", "arms.leader_mass"),
    "follower-mass-shape": (
        POINT,
        "arms",
        "follower_mass",
        "[[3.0, 0.0], [0.0, 3.0]]",
        "arms.follower_mass",
    ),
    "follower-mass-missing": (POINT, "arms", "follower_mass", None, "arms.follower_mass"),
    "base-on-point": (POINT, "arms", "leader_base", "[0.0, 0.0, 0.0]", "arms.leader_base"),
    "solver-method": (POINT, "solver", "method", '"Euler"', "solver.method"),
    "solver-rtol-loose": (POINT, "solver", "rtol", "0.5", "solver.rtol"),
    "solver-rtol-below-limit": (POINT, "solver", "rtol", "1e-20", "solver.rtol"),
    "solver-atol-loose": (POINT, "solver", "atol", "0.1", "solver.atol"),
    "certificate-tolerance": (
        POINT,
        "certificate",
        "position_tol",
        "0.0",
        "certificate.position_tol",
    ),
    "planar2-mass": (DEMO, "arms", "leader_mass", "2.0", "arms.leader_mass"),
    "planar2-dof": (DEMO, "arms", "dof", "3", "arms.dof"),
    "planar2-unreachable": (DEMO, "initial", "leader", "[5.0, 5.0]", "initial.leader"),
    "planar2-base-length": (DEMO, "arms", "follower_base", "[1.2, 0.0]", "arms.follower_base"),
    "planar2-q-length": (DEMO, "initial", "q_follower", "[0.1, 0.2, 0.3]", "initial.q_follower"),
    "planar2-axes": (DEMO, "arms", "axes", '["x", "w"]', "arms.axes"),
    "axes-on-point": (POINT, "arms", "axes", '["x"]', "arms.axes"),
    "urdf-missing": (DEMO, "arms", "model", '"nowhere.urdf"', "arms.model"),
}


def bad_text(name: str) -> tuple[str, str]:
    """The scenario text of a bad case and the key its error must name."""
    base, section, key, value, expected = BAD_CASES[name]
    return edited(base, section, key, value), expected


def _sweep(path: Path) -> bool:
    """A sweep file: a scenario plus a [sweep] table (tandem sweep reads it, see test_sweep)."""
    return "\n[sweep" in "\n" + path.read_text()


def test_the_shipped_scenarios_parse() -> None:
    for path in sorted(p for p in (ROOT / "scenarios").glob("*.toml") if not _sweep(p)):
        scenario = load_scenario(path)
        assert scenario.engine in ("paper", "mujoco")


def test_issue_example_builds_the_right_team() -> None:
    setup = build(parse_scenario(POINT))
    assert setup.team.leader.target == pytest.approx([0.2])
    assert setup.team.follower_target == pytest.approx([0.71])
    assert setup.leader_state == pytest.approx([0.0, 0.0])
    assert setup.follower_state == pytest.approx([0.5, 0.0])


def _edits(text: str, changes: list[tuple[str, str, str]]) -> str:
    for section, key, value in changes:
        text = edited(text, section, key, value)
    return text


# the issue's example in two task dimensions
POINT_2D = _edits(
    POINT.replace("dof = 1", "dof = 2"),
    [
        ("leader", "target", "[0.2, 0.0]"),
        ("follower", "desired_force", "[10.0, 0.0]"),
        ("initial", "leader", "[0.0, 0.0]"),
        ("initial", "follower", "[0.5, 0.0]"),
    ],
)


def test_matrix_entries_and_vector_length() -> None:
    text = _edits(
        POINT_2D,
        [
            ("arms", "leader_mass", "[[2.0, 0.1], [0.1, 1.0]]"),
            ("leader", "kp", "[[100.0, 0.0], [0.0, 50.0]]"),
            ("follower", "kf", "[[0.5, 0.0], [0.0, 2.0]]"),
            ("sensor", "length", "[0.5, 0.05]"),
        ],
    )
    setup = build(parse_scenario(text))
    assert setup.team.leader.kp == pytest.approx(np.diag([100.0, 50.0]))
    assert setup.team.sensor.length_vector(2) == pytest.approx([0.5, 0.05])


def test_matrix_kf_must_keep_the_weight_spd() -> None:
    text = _edits(
        POINT_2D,
        [
            ("arms", "follower_mass", "[[3.0, 1.0], [1.0, 3.0]]"),
            ("follower", "kf", "[[0.5, 0.0], [0.0, 2.0]]"),
        ],
    )
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert info.value.key == "follower.kf"


def test_kf_below_minus_one_needs_unproven() -> None:
    text = edited(POINT, "follower", "kf", "-2.0")
    with pytest.raises(ScenarioError):
        parse_scenario(text)
    scenario = parse_scenario(edited(text, "follower", "unproven", "true"))
    assert build(scenario).team.follower.kf_scalar == pytest.approx(-2.0)


@pytest.mark.parametrize("name", sorted(BAD_CASES))
def test_each_bad_key_is_named(name: str) -> None:
    text, key = bad_text(name)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert info.value.key == key
    message = str(info.value)
    assert message.startswith(f"{key}: ")
    assert "\n" not in message


def test_unknown_key_lists_the_valid_ones() -> None:
    with pytest.raises(ScenarioError, match="kp, kv, target"):
        parse_scenario(edited(POINT, "leader", "kq", "1.0"))


def test_missing_and_bad_files() -> None:
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(ROOT / "no-such-file.toml")
    with pytest.raises(ScenarioError, match="not valid TOML") as info:
        parse_scenario("engine = ")
    assert info.value.key is None


def test_a_paper_file_is_not_a_mujoco_scenario() -> None:
    """engine = "mujoco" reads the mujoco schema (issue 7): the paper's [arms] table and
    point masses are refused, naming a key."""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(edited(POINT, "", "engine", '"mujoco"'))
    assert info.value.key is not None


def test_planar2_initial_positions_are_reached() -> None:
    setup = build(parse_scenario(DEMO))
    assert setup.axes == ("x", "z")
    assert setup.leader.ee_position(setup.leader_state[:2]) == pytest.approx([0.4, 0.3], abs=1e-9)
    assert setup.follower.ee_position(setup.follower_state[:2]) == pytest.approx(
        [0.7, 0.3], abs=1e-9
    )


def test_joint_angles_can_be_given_instead() -> None:
    text = edited(DEMO, "initial", "leader", None)
    text = edited(text, "initial", "q_leader", "[0.9, -1.2]")
    setup = build(parse_scenario(text))
    assert setup.leader_state[:2] == pytest.approx([0.9, -1.2])


def test_relative_urdf_path_is_resolved_against_the_file(tmp_path: Path) -> None:
    from tandem.robots import planar2

    (tmp_path / "arm.urdf").write_text(planar2.urdf_text())
    text = edited(DEMO, "arms", "model", '"arm.urdf"')
    text = edited(text, "arms", "ee_frame", '"ee"')
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(ScenarioError) as info:  # a URDF's task is x, y, z by default
        load_scenario(tmp_path / "s.toml")
    assert info.value.key == "leader.target"
    (tmp_path / "s.toml").write_text(edited(text, "arms", "axes", '["x", "z"]'))
    setup = build(load_scenario(tmp_path / "s.toml"))
    assert setup.axes == ("x", "z")
    assert setup.leader.ee_position(setup.leader_state[:2]) == pytest.approx([0.4, 0.3], abs=1e-9)


PAPER_SCENARIOS = sorted(
    p
    for p in (ROOT / "scenarios").glob("*.toml")
    if 'engine = "paper"' in p.read_text() and not _sweep(p)
)


@pytest.mark.slow
@pytest.mark.parametrize("path", PAPER_SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_run_in_short_form(path: Path) -> None:
    """Every shipped paper scenario runs (cut to 0.2 s here; `tandem simulate` runs it in
    full; the mujoco scenarios have their short forms in test_mujoco_engine.py)."""
    text = edited(path.read_text(), "", "duration", "0.2")
    results = run_scenario(parse_scenario(text, source=path.parent))
    assert results.t[-1] == pytest.approx(0.2)
    values = results["V"]
    if "unproven" not in text:
        assert np.diff(values).max() <= 1e-6 * values[0]


def test_an_endless_file_is_refused_after_a_bounded_read() -> None:
    from tandem.scenario.read import MAX_SCENARIO_BYTES

    with pytest.raises(ScenarioError, match="larger than"):
        load_scenario("/dev/zero")
    assert MAX_SCENARIO_BYTES == 1 << 20


def test_a_huge_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "big.toml"
    path.write_text("# " + "x" * (2 << 20))
    with pytest.raises(ScenarioError, match="larger than"):
        load_scenario(path)


def test_a_folder_is_not_a_scenario(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="folder"):
        load_scenario(tmp_path)


def test_deep_nesting_is_one_line() -> None:
    text = "engine = " + "[" * 5000 + "]" * 5000
    with pytest.raises(ScenarioError, match=r"nested too deeply|not valid TOML"):
        parse_scenario(text)


@pytest.mark.parametrize("target", ["[5.0, 5.0]", "[0.0, -3.0]"])
def test_an_unreachable_target_is_refused(target: str) -> None:
    text = DEMO.replace("target = [0.5, 0.35]", f"target = {target}")
    assert text != DEMO
    with pytest.raises(ScenarioError, match="out of the arm's reach") as info:
        parse_scenario(text)
    assert info.value.key == "leader.target"


# --- the schema's shapes and ranges (tandem.scenario.base), the same for every engine ---

STAR = (ROOT / "scenarios" / "three_point_arms.toml").read_text()
BEAM = (ROOT / "scenarios" / "beam_carry.toml").read_text()


def _in_arm(text: str, k: int, old: str, new: str) -> str:
    parts = text.split("[[arms]]")
    assert old in parts[k + 1], old
    parts[k + 1] = parts[k + 1].replace(old, new, 1)
    return "[[arms]]".join(parts)


RANGE_CASES = {
    "duration-inf": (edited(POINT, "", "duration", "inf"), "duration", "must be finite"),
    "duration-negative": (
        edited(POINT, "", "duration", "-1.0"),
        "duration",
        "must be positive, got -1.0",
    ),
    "delay-negative": (
        edited(POINT, "", "sensor_delay", "-0.001"),
        "sensor_delay",
        "must be ≥ 0, got -0.001",
    ),
    "kp-nan": (edited(POINT, "leader", "kp", "nan"), "leader.kp", "must be finite"),
    "matrix-entry-inf": (
        edited(POINT, "leader", "kp", "[[inf]]"),
        "leader.kp[0][0]",
        "must be finite",
    ),
    "target-entry-nan": (
        edited(POINT, "leader", "target", "[nan]"),
        "leader.target[0]",
        "must be finite",
    ),
    "null-damping-negative": (
        edited(DEMO, "arms", "null_damping", "-1.0"),
        "arms.null_damping",
        "must be ≥ 0, got -1.0",
    ),
    "base-two-numbers": (
        edited(DEMO, "arms", "leader_base", "[0.0, 0.0]"),
        "arms.leader_base",
        "3 numbers",
    ),
    "rtol-below-limit": (
        edited(POINT, "solver", "rtol", "1e-14"),
        "solver.rtol",
        "≥ 1e-13",
    ),
    "certificate-loose": (
        edited(POINT, "certificate", "force_tol", "2000.0"),
        "certificate.force_tol",
        "≤ 1000 N, got 2000.0: a looser tolerance",
    ),
    "star-rtol-below-limit": (  # the star's solver had no lower bound
        STAR + "\n[solver]\nrtol = 1e-14\n",
        "solver.rtol",
        "≥ 1e-13",
    ),
    "star-size-negative": (
        STAR.replace("size = [0.6, 0.6, 0.1]", "size = [-0.6, 0.6, 0.1]"),
        "object.size[0]",
        "must be positive, got -0.6",
    ),
    "star-yaw-nan": (
        _in_arm(STAR, 1, "stiffness = ", "yaw = nan\nstiffness = "),
        "arms[1].yaw",
        "must be finite",
    ),
    "star-dof": (STAR.replace("dof = 3", "dof = 9"), "dof", "must be ≤ 6"),
    "mujoco-armature": (
        _in_arm(BEAM, 0, "yaw = 0.0", "yaw = 0.0\narmature = -0.1"),
        "arms[0].armature",
        "must be ≥ 0, got -0.1",
    ),
    "mujoco-wrench-length": (
        BEAM + "\n[load]\ninternal_wrench = [1.0, 2.0]\n",
        "load.internal_wrench",
        "6 numbers",
    ),
}


@pytest.mark.parametrize("name", sorted(RANGE_CASES))
def test_the_schema_declares_each_value_s_range(name: str) -> None:
    from tandem.scenario import read_scenario

    text, key, fragment = RANGE_CASES[name]
    with pytest.raises(ScenarioError) as info:
        read_scenario(text)  # the schema alone: no engine is asked
    assert info.value.key == key, str(info.value)
    message = str(info.value)
    assert message.startswith(f"{key}: ") and "\n" not in message
    assert fragment in message, message


def test_the_annotated_types_hold_in_any_section() -> None:
    from typing import Annotated

    from pydantic import Field, ValidationError

    from tandem.scenario.base import (
        MAX_ANGLE,
        Angle,
        Finite,
        NonNegative,
        Positive,
        Positive3,
        Section,
        Vector3,
        Vector6,
    )

    class Probe(Section):
        finite: Finite = 0.0
        positive: Positive = 1.0
        nonnegative: NonNegative = 0.0
        angle: Angle = 0.0
        point: Vector3 = Field(default_factory=lambda: [0.0] * 3)
        wrench: Vector6 = Field(default_factory=lambda: [0.0] * 6)
        extents: Annotated[Positive3, "doc"] = Field(default_factory=lambda: [1.0] * 3)

    Probe(positive=1, nonnegative=0, angle=-MAX_ANGLE, point=[1, 2, 3])  # ints are numbers
    bads: list[dict[str, object]] = [
        {"finite": float("nan")},
        {"finite": float("inf")},
        {"positive": 0.0},
        {"positive": float("inf")},
        {"nonnegative": -1e-300},
        {"angle": MAX_ANGLE * 1.01},
        {"point": [0.0, 0.0]},
        {"point": [0.0, 0.0, float("nan")]},
        {"wrench": [0.0] * 7},
        {"extents": [1.0, 0.0, 1.0]},
        {"positive": True},
        {"finite": "1.0"},
    ]
    for bad in bads:
        with pytest.raises(ValidationError):
            Probe.model_validate(bad)


def test_the_float_range_walk_is_part_of_the_schema() -> None:
    import tomllib

    from pydantic import ValidationError

    from tandem.scenario import MujocoScenario, Scenario
    from tandem.scenario.base import magnitude_problem

    data = tomllib.loads(edited(POINT, "leader", "kp", "1e300"))
    with pytest.raises(ValidationError) as info:
        Scenario.model_validate(data)  # every way in, not only the TOML reader
    error = info.value.errors()[0]
    assert error["type"] == "float_range" and error["ctx"]["key"] == "leader.kp"
    beam = tomllib.loads(BEAM)
    beam["sensor"]["stiffness"] = 1e-300
    with pytest.raises(ValidationError, match="float range"):
        MujocoScenario.model_validate(beam)
    assert magnitude_problem({"duration": 1e300, "solver": {"rtol": 1e300}}) is None
    key, sentence = magnitude_problem({"object": {"mass": 1e-31}}) or ("", "")
    assert key == "object.mass" and "1e-30" in sentence


def test_a_key_inside_a_message_is_the_key_named() -> None:
    from tandem.errors import InputError
    from tandem.scenario.base import bad_key, keyed

    with pytest.raises(ScenarioError) as info, keyed("object"):
        raise InputError("object.mass: must exceed the grippers' mass")
    assert info.value.key == "object.mass"
    assert str(info.value) == "object.mass: must exceed the grippers' mass"
    error = bad_key("object", "Error: size 1 must be positive\nElement name 'object'")
    assert str(error) == "object: Error: size 1 must be positive; Element name 'object'"
