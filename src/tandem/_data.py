"""Names for plain data whose shape is known only at run time.

What :mod:`tomllib` and :mod:`json` read is nested tables, arrays and scalars that the
code narrows with ``isinstance`` where it uses them. These aliases are ``Any`` by name,
so that a signature says which data it takes instead of a bare ``Any``.
"""

from __future__ import annotations

from typing import Any, TypeAlias

__all__ = ["JsonValue", "TomlValue"]

# A value of parsed TOML (tomllib.loads): a table, an array or a scalar, narrowed where used.
TomlValue: TypeAlias = Any
# A value of JSON data (json.loads, or what json.dumps writes), narrowed where used.
JsonValue: TypeAlias = Any
