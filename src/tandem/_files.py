"""Reading the files tandem reads (scenarios, sweeps, problems): bounded, in one line each.

Every text file goes through :func:`read_text` and :func:`parse`:

- :func:`read_text` reads at most ``limit + 1`` bytes, so ``/dev/zero``, a FIFO that never
  ends or a 2 GiB file is refused after a bounded read, never loaded whole;
- :func:`parse` reads TOML or JSON after a scan of the text (a regular expression, no
  recursion) for nesting deeper than :data:`MAX_DEPTH` and digit runs longer than
  :data:`MAX_DIGITS`, and then walks the data (a loop with its own stack) for the same
  depth made by dotted keys, integers beyond 64 bits and, where the reader wants no
  dates, TOML dates and times.

Each problem is the ``error`` class given (:class:`~tandem.errors.ScenarioError` or
:class:`~tandem.errors.InputError`), one line naming the file and the line or key.
"""

from __future__ import annotations

import datetime
import json
import os
import re
import select
import stat
import sys
import tomllib
from pathlib import Path
from typing import Any, BinaryIO, Literal

from tandem.errors import InputError, ScenarioError

__all__ = [
    "FIFO_SECONDS",
    "MAX_DEPTH",
    "MAX_DIGITS",
    "MAX_INTEGER",
    "MAX_TEXT_BYTES",
    "parse",
    "read_text",
]

MAX_TEXT_BYTES = 1 << 20
"""The largest sweep or problem file read (1 MiB, as a scenario file): a page of keys."""
FIFO_SECONDS = 5.0
"""[s] how long a FIFO is waited for before it is refused as one nobody writes to."""
MAX_DEPTH = 64
"""The deepest nesting of tables and arrays read (a scenario uses 3 or 4 levels)."""
MAX_DIGITS = 100
"""The longest run of digits outside a string (a float64 holds 17 significant digits)."""
MAX_INTEGER = 2**64
"""The largest integer magnitude read (a seed is at most 2**63 - 1)."""

_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"(?:[^"\\\n]|\\.)*+"|'[^'\n]*+')"""
_BRACKETS_AND_DIGITS = rf"|(?P<bracket>[\[\]{{}}])|(?P<digits>[0-9][0-9_]{{{MAX_DIGITS},}})"
_TOML_TOKENS = re.compile(
    # a dotted key of more than MAX_DEPTH parts (tomllib takes time quadratic in them)
    rf"(?P<dotted>(?<![A-Za-z0-9_-]){_KEY_PART}(?:[ \t]*+\.[ \t]*+{_KEY_PART}){{{MAX_DEPTH},}})"
    r'|"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*'
    + _BRACKETS_AND_DIGITS,
    re.DOTALL,
)
_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"' + _BRACKETS_AND_DIGITS)
_OPEN, _CLOSE = frozenset("[{"), frozenset("]}")


def read_text(
    path: str | Path, *, limit: int, what: str, error: type[InputError] = InputError
) -> str:
    """The text of ``path`` (``"-"``: standard input), read as UTF-8 (a byte-order mark is
    no error) and at most ``limit`` bytes long.

    Raises:
        error: no such file, a folder, unreadable, not UTF-8, or longer than ``limit``.
    """
    name = "<stdin>" if str(path) == "-" else str(path)
    try:
        if str(path) == "-":
            data = sys.stdin.buffer.read(limit + 1)
        else:
            with _opened(Path(path), name, what, error) as handle:
                data = handle.read(limit + 1)
        if len(data) > limit:
            raise error(
                f"{name}: larger than {_size(limit)}, the most a {what} may be (is this the "
                "right file?)"
            )
        return data.decode("utf-8-sig")
    except FileNotFoundError:
        raise error(f"{name}: no such {what}") from None
    except IsADirectoryError:
        raise error(f"{name}: is a folder, not a {what}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{name}: not UTF-8 text (byte {exc.start}), so no {what}") from None
    except OSError as exc:
        raise error(f"{name}: cannot read the {what}: {exc.strerror or exc}") from None


def _opened(path: Path, name: str, what: str, error: type[InputError]) -> BinaryIO:
    """``path`` open for reading; a FIFO (or pipe) only once it has something to read,
    within :data:`FIFO_SECONDS` (opening one blocks until a writer comes, which may be
    never)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    try:
        if stat.S_ISFIFO(os.fstat(fd).st_mode):
            ready, _, _ = select.select([fd], [], [], FIFO_SECONDS)
            if not ready:
                raise error(f"{name}: a FIFO that nobody wrote to within {FIFO_SECONDS:g} s")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _size(limit: int) -> str:
    return f"{limit >> 20} MiB" if limit >= 1 << 20 else f"{limit >> 10} KiB"


def parse(
    text: str,
    *,
    name: str,
    kind: Literal["toml", "json"],
    error: type[InputError] = InputError,
    dates: bool = True,
) -> dict[str, Any]:
    """``text`` as TOML or JSON data (a table), within the caps of the module docstring.

    ``dates=False`` refuses TOML dates and times, naming their key.

    Raises:
        error: not valid TOML (JSON), or past a cap; one line naming ``name``.
    """
    _scan(text, name, kind, error)
    try:
        data = tomllib.loads(text) if kind == "toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise error(f"{name}: not valid {kind.upper()}: {exc}") from None
    except RecursionError:  # the scan counts what nests; this is its backstop
        raise error(f"{name}: nested too deeply (more than {MAX_DEPTH} levels)") from None
    except ValueError as exc:  # Python's own cap on the digits of an integer
        raise error(f"{name}: not valid {kind.upper()}: {exc}") from None
    if not isinstance(data, dict):
        raise error(f"{name}: must hold a table (an object) of keys")
    _walk(data, name, error, dates)
    return data


def _scan(text: str, name: str, kind: str, error: type[InputError]) -> None:
    """Nesting and digit runs, counted on the text before a recursive parser sees it."""
    depth = 0
    for match in (_TOML_TOKENS if kind == "toml" else _JSON_TOKENS).finditer(text):
        bracket = match.group("bracket")
        if bracket in _CLOSE:
            depth = max(0, depth - 1)
            continue
        if bracket in _OPEN:
            depth += 1
            if depth <= MAX_DEPTH:
                continue
            problem = f"nested too deeply (more than {MAX_DEPTH} levels of tables and arrays)"
        elif match.group("digits"):
            problem = f"a number of more than {MAX_DIGITS} digits"
        elif match.lastgroup == "dotted":
            problem = f"a dotted key of more than {MAX_DEPTH} parts"
        else:
            continue  # a string or a comment
        line = text.count("\n", 0, match.start()) + 1
        raise error(f"{name}: line {line}: {problem}")


def _walk(data: dict[str, Any], name: str, error: type[InputError], dates: bool) -> None:
    """The parsed data's depth (dotted keys nest too), integers and dates, with a stack."""
    stack: list[tuple[str, object, int]] = [("", data, 1)]
    while stack:
        key, value, depth = stack.pop()
        if isinstance(value, dict | list):
            if depth > MAX_DEPTH:
                raise _keyed(error, name, key, f"nested too deeply (more than {MAX_DEPTH} levels)")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            for part, item in items:
                child = f"{key}[{part}]" if isinstance(part, int) else _dotted(key, part)
                stack.append((child, item, depth + 1))
        elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INTEGER:
            raise _keyed(error, name, key, f"an integer beyond 2**64 ({value.bit_length()} bits)")
        elif not dates and isinstance(value, datetime.date | datetime.time):
            raise _keyed(
                error,
                name,
                key,
                f"a TOML date or time ({value}); give a number, a string or true/false",
            )


def _keyed(error: type[InputError], name: str, key: str, message: str) -> InputError:
    """``error`` for ``key`` of the file ``name`` (a ScenarioError keeps the key)."""
    if issubclass(error, ScenarioError):
        return error(f"{name}: {key}: {message}", key=key)
    return error(f"{name}: {key}: {message}")


def _dotted(key: str, part: str) -> str:
    return f"{key}.{part}" if key else part
