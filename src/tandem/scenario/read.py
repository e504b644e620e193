"""Reading scenario files: TOML text to validated data, each problem one line naming its key.

The engine is the file's ``engine`` key: ``"paper"`` reads as
:class:`~tandem.scenario.paper.Scenario`, ``"mujoco"`` as
:class:`~tandem.scenario.mujoco.MujocoScenario`. Pydantic's first problem becomes a
:class:`~tandem.errors.ScenarioError` whose ``key`` is the dotted key (``arms[0].base``),
with a "did you mean" for an unknown key.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from tandem._files import parse, read_text
from tandem.errors import ScenarioError
from tandem.scenario.mujoco import MujocoScenario
from tandem.scenario.paper import Scenario, TeamScenario, paper_schema

__all__ = ["MAX_SCENARIO_BYTES", "read_scenario", "read_scenario_file"]

MAX_SCENARIO_BYTES = 1 << 20
"""The largest scenario file read (1 MiB): a scenario is a page of keys; anything larger
(or endless, like ``/dev/zero``) is refused after reading at most this much."""


def read_scenario_file(path: str | Path) -> tuple[str, Path]:
    """The text of a scenario file and its folder. Raises :class:`ScenarioError`."""
    file = Path(path)
    text = read_text(file, limit=MAX_SCENARIO_BYTES, what="scenario file", error=ScenarioError)
    return text, file.parent


def read_scenario(
    text: str, *, source: str | Path | None = None, filename: str = "<scenario>"
) -> Scenario | TeamScenario | MujocoScenario:
    """TOML text as validated scenario data (schema checks only; the engines check the rest)."""
    data = parse(text, name=filename, kind="toml", error=ScenarioError)
    root = schema_of(data)
    try:
        parsed = root.model_validate(data)
    except ValidationError as exc:
        raise _from_pydantic(exc, root) from None
    except RecursionError:
        raise ScenarioError(f"{filename}: nested too deeply to be a scenario") from None
    parsed._source = None if source is None else str(source)
    assert isinstance(parsed, (Scenario, TeamScenario, MujocoScenario))
    return parsed


def schema_of(data: dict[str, Any]) -> type[Scenario] | type[TeamScenario] | type[MujocoScenario]:
    """The schema a scenario's TOML data is read with: :class:`MujocoScenario` for
    ``engine = "mujoco"``, else the paper engine's (:func:`paper_schema`)."""
    return MujocoScenario if data.get("engine") == "mujoco" else paper_schema(data)


_TYPE_ERRORS = frozenset(
    {"float_type", "int_type", "bool_type", "string_type", "list_type", "dict_type",
     "model_type", "model_attributes_type", "int_from_float", "literal_error", "none_required"}
)  # fmt: skip
"""Pydantic's errors that say a value has the wrong type (in a union: the other branches)."""

_BOUNDS = {
    "greater_than": ("gt", ">"),
    "greater_than_equal": ("ge", "≥"),
    "less_than": ("lt", "<"),
    "less_than_equal": ("le", "≤"),
}
_NUMBER_ERRORS = frozenset({"finite_number", *_BOUNDS})
"""Errors about one number's value: their key names its entry (``object.size[1]``)."""


def _from_pydantic(exc: ValidationError, root: type[BaseModel]) -> ScenarioError:
    """The first problem pydantic found, as a one-line ScenarioError naming its key."""
    errors = exc.errors()
    # An unknown key usually explains a "missing" one (a typo): report it first; within a
    # union (a number or a matrix), the branch whose type the value has.
    error = next(
        (e for e in errors if e["type"] == "extra_forbidden"),
        next((e for e in errors if e["type"] not in _TYPE_ERRORS), errors[0]),
    )
    loc = [str(part) for part in error["loc"]]
    if error["type"] == "extra_forbidden":
        key = _dotted(loc)
        parent = _model_at(root, loc[:-1])
        valid = ", ".join(parent.model_fields)
        where = f"[{_dotted(loc[:-1])}]" if len(loc) > 1 else "the top level"
        hint = difflib.get_close_matches(loc[-1], list(parent.model_fields), n=1)
        mean = f" (did you mean {hint[0]!r}?)" if hint else ""
        return ScenarioError(f"{key}: unknown key{mean}; the keys of {where} are: {valid}", key=key)
    ctx = error.get("ctx") or {}
    if error["type"] == "float_range":  # the walk of the whole scenario (base.py)
        return ScenarioError(f"{ctx['key']}: {ctx['message']}", key=str(ctx["key"]))
    key, info = _key_of(root, loc, entry=error["type"] in _NUMBER_ERRORS)
    expected = None if info is None else info.description
    if error["type"] == "missing":
        return ScenarioError(f"{key}: missing (a required key)", key=key)
    got = error.get("input")
    if error["type"] == "finite_number":
        return ScenarioError(f"{key}: must be finite, got {got!r}", key=key)
    if error["type"] in _BOUNDS:
        name, sign = _BOUNDS[error["type"]]
        unit = _unit(expected)
        extra = None if info is None else info.json_schema_extra
        why = extra.get("why") if isinstance(extra, dict) else None
        reason = f": {why}" if why else ""
        bound = float(ctx[name])
        if bound == 0.0 and name in ("gt", "ge"):  # the old words: no unit for a 0
            message = f"must be {'positive' if name == 'gt' else '≥ 0'}, got {got!r:.60}{reason}"
        else:
            message = f"must be {sign} {bound:g}{unit}, got {got!r:.60}{reason}"
        return ScenarioError(f"{key}: {message}", key=key)
    if error["type"] in ("literal_error",) or expected is None:
        msg = str(error["msg"])
        return ScenarioError(f"{key}: {msg[:1].lower()}{msg[1:]}", key=key)
    return ScenarioError(f"{key}: must be {expected}, got {got!r:.60}", key=key)


def _unit(expected: str | None) -> str:
    """`` s`` for a description ending in ``[s]`` (the unit of a bound in a message)."""
    if expected is None or not expected.endswith("]") or "[" not in expected:
        return ""
    return " " + expected[expected.rindex("[") + 1 : -1]


def _dotted(loc: list[str]) -> str:
    """``arms.0.base`` as ``arms[0].base``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if part.isdigit() else (f".{part}" if out else part)
    return out


def _nested(info_annotation: object) -> type[BaseModel] | None:
    """The model a field holds (directly, or as the items of a list)."""
    if isinstance(info_annotation, type) and issubclass(info_annotation, BaseModel):
        return info_annotation
    args = getattr(info_annotation, "__args__", ())
    if getattr(info_annotation, "__origin__", None) is list and args:
        item = args[0]
        if isinstance(item, type) and issubclass(item, BaseModel):
            return item
    return None


def _model_at(root: type[BaseModel], loc: list[str]) -> type[BaseModel]:
    model = root
    for part in loc:
        if part.isdigit():
            continue
        info = model.model_fields.get(part)
        nested = None if info is None else _nested(info.annotation)
        if nested is None:
            break
        model = nested
    return model


def _key_of(
    root: type[BaseModel], loc: list[str], *, entry: bool = False
) -> tuple[str, FieldInfo | None]:
    """The dotted key of a pydantic location (union tags dropped, the indices of
    ``[[arms]]`` kept: ``arms[1].grasp``) and the field it names; with ``entry``, the
    index of the entry inside the value too (``arms[1].grasp[0]``: the number refused)."""
    model: type[BaseModel] | None = root
    parts: list[str] = []
    info = None
    for part in loc:
        if part.isdigit() and parts:
            if model is not None or entry:
                parts.append(part)
            continue
        field = None if model is None else model.model_fields.get(part)
        if field is None:
            if model is None:  # a union's tag inside a leaf value (a matrix's rows)
                continue
            break
        parts.append(part)
        info = field
        model = _nested(field.annotation)
    return _dotted(parts) or _dotted(loc), info
