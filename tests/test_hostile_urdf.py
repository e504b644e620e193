"""Hostile URDF files (issue 11, kind 1): a long chain is refused before Pinocchio reads
it, in one line naming the file and the limit, and so are a huge file, a file that is
not text and one nested too deeply. Pinocchio's work area holds nv×nv×nv tensors (a
500-joint chain took 12 GB), so the degrees of freedom are capped (``MAX_DOF``); the
joints of any type are capped too (``MAX_URDF_JOINTS``), since Pinocchio's reader
recurses along a chain and crashes near 4000 joints in a row."""

from __future__ import annotations

import re
from pathlib import Path

import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tandem import robots
from tandem.cli import app
from tandem.errors import ModelError, ModelNotFoundError
from tandem.robots import _urdf

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
_INERTIAL = (
    '<inertial><origin xyz="0 0 0.05"/><mass value="1"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def chain(kinds: list[str], *, extra: str = "") -> str:
    """A serial chain: one joint of each given type, each link 1 kg, 10 cm apart."""
    parts = ['<robot name="chain">', f'<link name="l0">{_INERTIAL}</link>']
    for i, kind in enumerate(kinds, start=1):
        limit = '<limit lower="-3" upper="3" effort="10" velocity="1"/>'
        parts.append(f'<link name="l{i}">{_INERTIAL}{extra if i == 1 else ""}</link>')
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 {i % 2} {1 - i % 2}"/>{limit}</joint>'
        )
    return "\n".join([*parts, "</robot>"])


def _write(folder: Path, text: str, name: str = "chain.urdf") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def _refused(path: Path, ee_frame: str = "l1", **kwargs: object) -> str:
    with pytest.raises(ModelError) as info:
        robots.from_urdf(path, ee_frame, **kwargs)
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.fixture
def no_pinocchio(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if Pinocchio is asked to read the model (a refusal comes first)."""

    def read(_xml: str) -> None:
        raise AssertionError("Pinocchio read a URDF that should have been refused")

    monkeypatch.setattr(pin, "buildModelFromXML", read)


# --- the degrees of freedom ----------------------------------------------------------


def test_a_chain_one_joint_past_max_dof_is_refused_naming_the_file_and_the_limit(
    tmp_path: Path, no_pinocchio: None
) -> None:
    path = _write(tmp_path, chain(["revolute"] * (_urdf.MAX_DOF + 1)))
    message = _refused(path)
    assert str(path.resolve()) in message
    assert f"{_urdf.MAX_DOF + 1} degrees of freedom" in message
    assert f"at most {_urdf.MAX_DOF} (MAX_DOF" in message


def test_the_500_joint_chain_of_the_issue_is_refused(tmp_path: Path, no_pinocchio: None) -> None:
    path = _write(tmp_path, chain(["revolute"] * 500))
    assert "500 degrees of freedom" in _refused(path)


@settings(max_examples=15, deadline=None)
@given(
    kinds=st.lists(
        st.sampled_from(["revolute", "prismatic", "continuous", "fixed", "floating", "planar"]),
        min_size=1,
        max_size=12,
    ),
    cap=st.integers(1, 20),
)
def test_a_model_is_built_exactly_when_its_degrees_of_freedom_fit_the_cap(
    kinds: list[str], cap: int, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Revolute, prismatic and continuous joints count 1, planar 3, floating 6, fixed 0,
    and the count is Pinocchio's nv."""
    path = _write(tmp_path_factory.mktemp("urdf"), chain(kinds))
    dof = sum({"fixed": 0, "planar": 3, "floating": 6}.get(kind, 1) for kind in kinds)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_urdf, "MAX_DOF", cap)
        if dof > cap:
            assert f"{dof} degrees of freedom" in _refused(path)
        elif dof == 0:
            assert "no moving joint" in _refused(path)
        else:
            assert robots.from_urdf(path, f"l{len(kinds)}").nv == dof


def test_locked_joints_do_not_count(tmp_path: Path) -> None:
    path = _write(tmp_path, chain(["revolute"] * 6))
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_urdf, "MAX_DOF", 4)
        assert "6 degrees of freedom" in _refused(path)
        arm = robots.from_urdf(path, "l6", locked_joints=["j1", "j2"])
    assert arm.nv == 4


# --- the joints of any type, the file's size, its text -------------------------------


def test_a_chain_past_max_urdf_joints_is_refused_even_when_all_are_fixed(
    tmp_path: Path, no_pinocchio: None
) -> None:
    path = _write(tmp_path, chain(["revolute"] + ["fixed"] * _urdf.MAX_URDF_JOINTS))
    message = _refused(path)
    assert str(path.resolve()) in message
    assert f"{_urdf.MAX_URDF_JOINTS + 1} joints" in message and "MAX_URDF_JOINTS" in message


def test_a_file_larger_than_max_urdf_bytes_is_refused_before_it_is_parsed(
    tmp_path: Path, no_pinocchio: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    text = chain(["revolute"], extra=f"<!-- {'x' * 2000} -->")
    monkeypatch.setattr(_urdf, "MAX_URDF_BYTES", len(text.encode()) - 1)
    message = _refused(_write(tmp_path, text))
    assert "chain.urdf" in message and "MAX_URDF_BYTES" in message


def test_a_huge_sparse_file_is_refused_after_reading_at_most_the_limit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "huge.urdf"
    with path.open("wb") as handle:
        handle.truncate(1 << 40)  # 1 TiB of zeros, no disk used
    sizes: list[int] = []
    real_open = Path.open

    def spy(self: Path, *args: object, **kwargs: object):  # type: ignore[no-untyped-def]
        handle = real_open(self, *args, **kwargs)  # type: ignore[call-overload]
        real_read = handle.read
        handle.read = lambda n=-1: sizes.append(n) or real_read(n)  # type: ignore[method-assign]
        return handle

    monkeypatch.setattr(Path, "open", spy)
    assert "MAX_URDF_BYTES" in _refused(path)
    assert sizes == [_urdf.MAX_URDF_BYTES + 1]


def test_a_file_that_is_not_utf8_text_is_a_model_error(tmp_path: Path) -> None:
    path = tmp_path / "binary.urdf"
    path.write_bytes(b"<robot name='x'>\xff\xfe</robot>")
    assert "not UTF-8" in _refused(path)


def test_a_folder_named_like_a_urdf_is_not_found(tmp_path: Path) -> None:
    (tmp_path / "dir.urdf").mkdir()
    with pytest.raises(ModelNotFoundError):
        robots.from_urdf(tmp_path / "dir.urdf", "l1")


def test_a_urdf_nested_too_deeply_is_a_model_error(tmp_path: Path) -> None:
    deep = "<a>" * 100_000 + "</a>" * 100_000
    path = _write(tmp_path, chain(["revolute"], extra=deep))
    assert "nested too deeply" in _refused(path)


def test_the_named_robots_fit_the_limits() -> None:
    for name in robots.ROBOTS:
        assert robots.load(name).nv <= _urdf.MAX_DOF


# --- the CLI -------------------------------------------------------------------------


def test_the_cli_refuses_a_scenario_with_a_too_long_chain_in_one_line(tmp_path: Path) -> None:
    path = _write(tmp_path, chain(["revolute"] * 500))
    text = (SCENARIOS / "demo.toml").read_text(encoding="utf-8")
    text = text.replace('model = "planar2"', f'model = "{path}"\nee_frame = "l500"')
    scenario = tmp_path / "long.toml"
    scenario.write_text(re.sub(r"(?m)^duration = .*$", "duration = 0.1", text), encoding="utf-8")
    result = CliRunner().invoke(app, ["simulate", str(scenario), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "500 degrees of freedom" in lines[0] and "MAX_DOF" in lines[0]
    assert "arms.model" in lines[0]  # the file is the problem, not its end-effector frame


# --- docs/limits.md ------------------------------------------------------------------


def test_the_limits_page_names_the_urdf_limits() -> None:
    page = (Path(__file__).resolve().parents[1] / "docs" / "limits.md").read_text()
    pairs = {
        "MAX_URDF_BYTES": (_urdf.MAX_URDF_BYTES, 8 << 20, "8 MiB"),
        "MAX_URDF_JOINTS": (_urdf.MAX_URDF_JOINTS, 1000, "1000"),
        "MAX_DOF": (_urdf.MAX_DOF, 128, "128"),
    }
    for name, (value, written, text) in pairs.items():
        assert name in page and text in page, name
        assert value == written, f"{name} changed: update docs/limits.md"
