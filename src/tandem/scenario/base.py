"""What every scenario schema shares: strict, frozen sections with typed, described keys,
the file's folder, and the one way a check names the key it refuses."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr

from tandem.errors import ScenarioError, TandemError, UnknownFrameError

__all__ = ["ScenarioFile", "Section", "bad_key", "field", "keyed"]


def field(expected: str, default: object = ...) -> Any:
    """A key whose ``description`` is the form its value must have (used in messages)."""
    return Field(default, description=expected)


class Section(BaseModel):
    """A table of a scenario file: unknown keys are errors, types are strict, values frozen."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class ScenarioFile(Section):
    """A whole scenario: a section that knows the folder it was read from."""

    # The file's folder, against which relative paths are resolved (set by the readers).
    _source: str | None = PrivateAttr(default=None)

    @property
    def source(self) -> str | None:
        """The folder relative paths (URDF, mesh) are resolved against (None: the cwd)."""
        return self._source


def bad_key(key: str, message: str) -> ScenarioError:
    """The error for a bad value of ``key``: one line, ``key: message``."""
    return ScenarioError(f"{key}: {message}", key=key)


@contextmanager
def keyed(key: str) -> Iterator[None]:
    """Turn any tandem error (or ValueError) raised inside into a ScenarioError naming
    ``key`` (a message that starts with the key's own name is not repeated)."""
    try:
        yield
    except ScenarioError:
        raise
    except (TandemError, ValueError) as exc:
        message = str(exc)
        if message.startswith(key + " "):
            message = message[len(key) + 1 :]
        raise bad_key(key, message) from None


@contextmanager
def keyed_urdf(model_key: str, frame_key: str) -> Iterator[None]:
    """:func:`keyed` for reading a URDF arm: an unknown end-effector frame names
    ``frame_key``; anything else about the file (too large, too many joints, malformed)
    names ``model_key``."""
    try:
        yield
    except ScenarioError:
        raise
    except UnknownFrameError as exc:
        raise bad_key(frame_key, str(exc)) from None
    except (TandemError, ValueError) as exc:
        raise bad_key(model_key, str(exc)) from None
