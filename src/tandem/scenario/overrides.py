"""``--set key=value``: override scenario keys by their dotted names, and write TOML back.

A key is the dotted name the scenario's error messages use: ``leader.kp``, ``duration``,
``arms[1].model`` (an entry of an array of tables, counted from 0). A value is read as a
TOML value (``200``, ``[0.1, 0.0]``, ``true``, ``"ur5"``); anything that is not valid
TOML is taken as a bare string (``arms[1].model=ur5``). The overridden scenario is then
validated exactly as a file is (:func:`tandem.scenario.read_scenario`), so an unknown key
gets its "did you mean" and a bad value its one line naming the key; those messages are
prefixed with the ``--set`` they came from.

:func:`toml_text` writes a scenario's data back as TOML (the ``scenario.toml`` of a
results folder when keys were overridden).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from tandem._data import TomlValue
from tandem.errors import ScenarioError

__all__ = ["Override", "apply_overrides", "parse_override", "toml_text"]

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(0|[1-9][0-9]*)\])?$")


@dataclass(frozen=True)
class Override:
    """One ``--set``: the dotted key, its path (names and list indices) and the value."""

    text: str
    key: str
    path: tuple[str | int, ...]
    value: TomlValue


def _bad(text: str, message: str, key: str | None = None) -> ScenarioError:
    return ScenarioError(f"--set {text}: {message}", key=key)


def parse_override(text: str) -> Override:
    """Read one ``key=value``. Raises :class:`ScenarioError` (a missing ``=``, a key that
    is not a dotted name)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep:
        raise _bad(text, "needs key=value, for example --set leader.kp=200")
    if not key:
        raise _bad(text, "has no key before '=': give a dotted key such as leader.kp")
    path: list[str | int] = []
    for part in key.split("."):
        match = _PART.match(part.strip())
        if match is None:
            raise _bad(
                text,
                f"{key!r} is not a dotted scenario key (names such as leader.kp, arms[0].model)",
                key,
            )
        path.append(match.group(1))
        if match.group(2) is not None:
            path.append(int(match.group(2)))
    raw = raw.strip()
    if not raw:
        raise _bad(text, f"has no value after '=': give one, e.g. {key}=1.0", key)
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word: a string (model names, paths)
    return Override(text, key, tuple(path), value)


def _assign(data: dict[str, Any], override: Override) -> None:
    node: TomlValue = data
    *parents, last = override.path
    walked = ""
    for step, part in enumerate(parents):
        walked = _walked(walked, part)
        following = override.path[step + 1]
        child = _child(node, part, override, walked)
        if child is None:  # a table the file leaves out ([disturbance], [solver], ...)
            if isinstance(following, int):
                raise _bad(
                    override.text, f"the scenario has no list {walked} to index", override.key
                )
            child = node[part] = {}
        if isinstance(following, int) and not isinstance(child, list):
            raise _bad(override.text, f"{walked} is not a list of tables", override.key)
        if isinstance(following, str) and not isinstance(child, dict):
            raise _bad(override.text, f"{walked} holds a value, not a table", override.key)
        node = child
    if isinstance(last, int) and (not isinstance(node, list) or last >= len(node)):
        raise _bad(override.text, f"the scenario has no entry {last} of {walked}", override.key)
    node[last] = override.value


def _walked(walked: str, part: str | int) -> str:
    return (
        f"{walked}[{part}]" if isinstance(part, int) else (f"{walked}.{part}" if walked else part)
    )


def _child(node: TomlValue, part: str | int, override: Override, walked: str) -> TomlValue:
    if isinstance(part, int):
        if part >= len(node):
            raise _bad(override.text, f"the scenario has no entry {walked}", override.key)
        return node[part]
    return node.get(part)


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """``data`` (a scenario's TOML data) with each ``key=value`` applied, in order.

    Unknown keys are left for the scenario's validation to name (with its "did you mean").

    Raises:
        ScenarioError: a malformed ``--set``, or one that indexes what is no list.
    """
    out = json.loads(json.dumps(data, default=str))  # a deep copy of plain TOML data
    for text in overrides:
        _assign(out, parse_override(text))
    return out


# --- TOML out ----------------------------------------------------------------------------


def _scalar(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return _basic_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_scalar(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_name(k)} = {_scalar(v)}" for k, v in value.items()) + " }"
    raise ScenarioError(f"no TOML form for {value!r:.60}")


def _basic_string(text: str) -> str:
    """A TOML basic string: quotes and backslashes escaped, and every control character
    (U+0000–U+001F and U+007F, which TOML forbids raw) as ``\\uXXXX``."""
    body = text.replace("\\", "\\\\").replace('"', '\\"')
    body = re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\u{ord(m.group()):04x}", body)
    return f'"{body}"'


def _name(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _basic_string(key)


def _is_tables(value: object) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _table(lines: list[str], prefix: str, table: Mapping[str, Any], header: str) -> None:
    plain = [(k, v) for k, v in table.items() if not isinstance(v, dict) and not _is_tables(v)]
    if header:
        lines += ["", header]
    lines += [f"{_name(k)} = {_scalar(v)}" for k, v in plain]
    for key, value in table.items():
        name = f"{prefix}{_name(key)}"
        if isinstance(value, dict):
            _table(lines, f"{name}.", value, f"[{name}]")
        elif _is_tables(value):
            for entry in value:
                _table(lines, f"{name}.", entry, f"[[{name}]]")


def toml_text(data: Mapping[str, Any], *, comment: str = "") -> str:
    """``data`` as TOML text that :mod:`tomllib` reads back to ``data`` (tables as
    ``[name]``, lists of tables as ``[[name]]``), after an optional ``# comment``."""
    lines = [f"# {line}" for line in comment.splitlines()]
    _table(lines, "", data, "")
    return "\n".join(lines).lstrip("\n") + "\n"
