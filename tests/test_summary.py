"""The typed summary (tandem.results.summary) and docs/summary.md are one truth.

The docs' table says, for every key, which kinds of run write it (engine), whether every
such run does (present) and its unit; each kind's model must have exactly those fields,
required exactly where the docs say "always", with the same units. Real summaries of
each engine (short runs) must validate against their model, and a summary that does not
fit is a one-line ResultsError naming the key.
"""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel

from tandem.errors import ResultsError
from tandem.results import Results
from tandem.results.summary import (
    KINDS,
    MujocoSummary,
    PaperSummary,
    TeamSummary,
    model_for,
    parse_summary,
    unit_of,
)
from tandem.scenario.overrides import apply_overrides, toml_text
from tandem.sim import parse_scenario, run_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
PRESENT = {"always", "certified", "folder", "video", "friction"}


def _cells(line: str) -> list[str]:
    """A table row's cells (a ``\\|`` inside a cell is no border)."""
    return [cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def _documented() -> dict[str, dict[str, tuple[bool, str]]]:
    """Per kind of run: each documented key (dotted) -> (always present, unit)."""
    out: dict[str, dict[str, tuple[bool, str]]] = {kind: {} for kind in KINDS}
    for line in (ROOT / "docs" / "summary.md").read_text().splitlines():
        if not line.startswith("| `"):
            continue
        cells = _cells(line)
        assert len(cells) == 5, f"a row of docs/summary.md without 5 cells: {line}"
        keys = re.findall(r"`([^`]+)`", cells[0])
        engines = [e.strip() for e in cells[1].split(",")]
        kinds = list(KINDS) if engines == ["all"] else engines
        assert set(kinds) <= set(KINDS), f"unknown engine in {line}"
        assert cells[2] in PRESENT, f"unknown 'present' in {line}"
        units = [u.strip() for u in cells[4].split(",")]
        if len(units) != len(keys):
            units = [cells[4]] * len(keys)
        for kind in kinds:
            for key, unit in zip(keys, units, strict=True):
                assert key not in out[kind], f"{key} documented twice for {kind}"
                out[kind][key] = (cells[2] == "always", unit)
    return out


def _fields(model: type[BaseModel], prefix: str = "") -> dict[str, tuple[bool, str]]:
    """The model's fields (nested models' too, dotted) -> (required, unit)."""
    out: dict[str, tuple[bool, str]] = {}
    for name, field in model.model_fields.items():
        out[prefix + name] = (field.is_required(), unit_of(model, name))
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            out |= _fields(annotation, f"{prefix}{name}.")
    return out


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_each_model_has_exactly_the_documented_keys_with_their_units(kind: str) -> None:
    documented, fields = _documented()[kind], _fields(KINDS[kind])
    assert sorted(set(documented) - set(fields)) == [], f"documented, not in {kind}'s model"
    assert sorted(set(fields) - set(documented)) == [], f"in {kind}'s model, not documented"
    for key, (always, unit) in documented.items():
        assert fields[key] == (always, unit), f"{kind}: {key}: docs {always, unit}"


def test_every_description_ends_with_its_unit() -> None:
    for model in KINDS.values():
        for name, (_, unit) in _fields(model).items():
            owner: type[BaseModel] = model
            for part in name.split(".")[:-1]:
                owner = owner.model_fields[part].annotation  # type: ignore[assignment]
            description = owner.model_fields[name.split(".")[-1]].description or ""
            assert description.endswith(f" [{unit}]") == bool(unit), (model, name)


# --- real summaries ----------------------------------------------------------------------


def _run(name: str, overrides: list[str]) -> Results:
    data = tomllib.loads((SCENARIOS / f"{name}.toml").read_text())
    text = toml_text(apply_overrides(data, overrides))
    return run_scenario(parse_scenario(text, source=SCENARIOS))


@pytest.mark.parametrize(
    ("name", "overrides", "model"),
    [
        ("point1d", ["duration=2.0"], PaperSummary),
        ("unproven_kf", ["duration=1.0"], PaperSummary),  # nothing certified
        ("three_point_arms", ["duration=0.5"], TeamSummary),
        ("three_point_arms", ["duration=0.2", "arms[1].kf=-1.5", "unproven=true"], TeamSummary),
        ("beam_carry", ["duration=3.5", "video=false"], MujocoSummary),
    ],
)
def test_a_real_summary_of_each_engine_validates(
    name: str, overrides: list[str], model: type[BaseModel]
) -> None:
    results = _run(name, overrides)
    typed = results.typed_summary
    assert type(typed) is model
    assert typed.model_dump(exclude_unset=True) == results.summary  # nothing lost or added
    assert typed.passed is results.passed


def test_a_folder_the_cli_writes_validates_with_its_folder_keys(tmp_path: Path) -> None:
    from tandem.runs import run_into
    from tandem.sim import build

    text = toml_text(
        apply_overrides(tomllib.loads((SCENARIOS / "point1d.toml").read_text()), ["duration=1"])
    )
    run_into(build(parse_scenario(text, source=SCENARIOS)), text, tmp_path / "run", stride=2)
    typed = Results.load(tmp_path / "run").typed_summary
    assert isinstance(typed, PaperSummary)
    assert typed.timeseries_stride == 2 and typed.tandem_version


# --- summaries that do not fit -------------------------------------------------------------


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    """A summary as the paper engine writes it (one short run for the module)."""
    return _run("point1d", ["duration=0.5"]).summary


@pytest.fixture
def summary(recorded: dict[str, Any]) -> dict[str, Any]:
    """A fresh copy of :func:`recorded`, to be spoilt."""
    copy: dict[str, Any] = json.loads(json.dumps(recorded))
    return copy


@pytest.mark.parametrize(
    ("change", "key", "problem"),
    [
        ({"bogus": 1}, "bogus", "not a key of docs/summary.md"),
        ({"t_end": "1.0"}, "t_end", "valid number"),
        ({"passed": 1}, "passed", "valid boolean"),
        ({"samples": 2.5}, "samples", "valid integer"),
        ({"axes": "x"}, "axes", "valid list"),
    ],
)
def test_a_summary_that_does_not_fit_is_one_line_naming_the_key(
    change: dict[str, Any], key: str, problem: str, summary: dict[str, Any]
) -> None:
    summary |= change
    with pytest.raises(ResultsError) as info:
        parse_summary(summary, source="summary.json")
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"summary.json: {key}: ")
    assert problem in message


def test_a_missing_key_and_a_nested_one_are_named(summary: dict[str, Any]) -> None:
    parse_summary(summary)
    del summary["t_end"]
    with pytest.raises(ResultsError, match="t_end: missing"):
        parse_summary(summary)
    summary["t_end"] = 0.5
    summary["scenario"]["dof"] = "1"
    with pytest.raises(ResultsError, match=r"scenario\.dof: "):
        parse_summary(summary)


@pytest.mark.parametrize("scenario", [None, {}, {"engine": "frobnicate"}, "paper", [1]])
def test_a_summary_that_names_no_engine_is_refused(scenario: Any) -> None:
    with pytest.raises(ResultsError, match=r"scenario\.engine"):
        model_for({"scenario": scenario})


def test_a_summary_that_is_not_a_mapping_is_refused() -> None:
    with pytest.raises(ResultsError, match="mapping"):
        parse_summary([1, 2])  # type: ignore[arg-type]


def test_the_engine_and_the_keys_pick_the_model() -> None:
    assert model_for({"scenario": {"engine": "mujoco"}}) is MujocoSummary
    assert model_for({"scenario": {"engine": "paper"}}) is PaperSummary
    assert model_for({"scenario": {"engine": "paper"}, "arms": 3}) is TeamSummary
