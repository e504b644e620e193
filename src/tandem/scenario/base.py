"""What every scenario schema shares: strict, frozen sections with typed, described keys,
the file's folder, and the one way a check names the key it refuses.

The shapes and ranges of the values are declared here once, as annotated types the
schemas of every engine use (:data:`Finite`, :data:`Positive`, :data:`NonNegative`,
:data:`Angle`, :data:`Vector3`, ...); :mod:`tandem.scenario.read` turns a value outside
them into one line naming its dotted key. Every whole scenario is also walked for
numbers outside the float range tandem computes in (:func:`magnitude_problem`), as part
of its validation.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator
from pydantic_core import PydanticCustomError

from tandem.errors import ScenarioError, TandemError, UnknownFrameError

__all__ = [
    "MAX_ANGLE",
    "MAX_MAGNITUDE",
    "MIN_MAGNITUDE",
    "Angle",
    "Finite",
    "FiniteMatrix",
    "FiniteVector",
    "NonNegative",
    "Positive",
    "Positive3",
    "ScenarioFile",
    "Section",
    "Vector3",
    "Vector6",
    "bad_key",
    "field",
    "keyed",
    "magnitude_problem",
]

MAX_MAGNITUDE = 1e30
"""The largest magnitude of a physical number in a scenario [SI units]: the energies
multiply up to four such numbers (½ k_p e², ½ ẋᵀ D ẋ, k_f k_s Δx): bounded by 1e30 each,
they stay within float64's 1.8e308, so no step of the run overflows."""

MIN_MAGNITUDE = 1e-30
"""The smallest non-zero magnitude of a number the loop inverts (a mass of eq 2, an
inertia, a stiffness: k_s⁻¹ sets the follower's rest point): below it, the inverse
leaves the float range. Other small numbers (a gain, a target, a force) are harmless."""

MAX_ANGLE = 1000.0
"""[rad] the largest magnitude of an angle in a scenario (about 160 turns): any
orientation is within a turn, and far beyond it a float resolves the angle ever worse."""

Finite = Annotated[float, Field(allow_inf_nan=False)]
"""A finite number."""
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
"""A finite number > 0 (a duration, a step, a mass, a stiffness, a gain)."""
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
"""A finite number ≥ 0 (a damping, an armature, a delay; 0 turns it off)."""
Angle = Annotated[float, Field(ge=-MAX_ANGLE, le=MAX_ANGLE, allow_inf_nan=False)]
"""An angle [rad], finite and of magnitude at most :data:`MAX_ANGLE`."""
FiniteVector = list[Finite]
"""A list of finite numbers (its length is the engine's to check: it is the task's)."""
FiniteMatrix = list[list[Finite]]
"""A matrix as a list of rows of finite numbers."""
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
"""Exactly 3 finite numbers (a point, a displacement, a base position)."""
Vector6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]
"""Exactly 6 finite numbers (a wrench: force, then torque)."""
Positive3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]
"""Exactly 3 finite numbers > 0 (a box's full extents, principal moments of inertia)."""


def field(expected: str, default: object = ..., *, why: str | None = None) -> Any:
    """A key whose ``description`` is the form its value must have (used in messages);
    ``why`` is the reason of its range, said when a value is outside it."""
    if why is None:
        return Field(default, description=expected)
    return Field(default, description=expected, json_schema_extra={"why": why})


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

    def file_path(self, name: str) -> Path:
        """The file a scenario names (a URDF, a mesh), as an absolute path: ``~``
        expanded, and a relative name taken from the scenario's folder (:attr:`source`;
        the working folder for text read without one). Absolute, so that what a run
        writes (``scene.xml``) names the same file from any folder."""
        path = Path(name).expanduser()
        if not path.is_absolute():
            path = Path(self._source if self._source is not None else Path.cwd()) / path
        return path.absolute()

    @model_validator(mode="after")
    def _in_float_range(self) -> ScenarioFile:
        edge = magnitude_problem(self.model_dump(warnings=False))
        if edge is not None:  # read.py names the key in ctx
            key, message = edge
            raise PydanticCustomError("float_range", "{message}", {"key": key, "message": message})
        return self


# --- the float-range walk ------------------------------------------------------------

_INVERTED = ("mass", "stiffness", "inertia")
"""The keys whose names end so are inverted by the loops (bounded below, too)."""

_NOT_PHYSICAL = frozenset(
    {"solver", "certificate", "wall_budget", "duration", "control_dt", "physics_dt"}
)
"""Top-level keys the walk leaves out: tolerances and the time grid have their own bounds."""


def _numbers(value: object, key: str) -> list[tuple[str, float]]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [(key, float(value))]
    if isinstance(value, dict):
        return [
            pair
            for name, item in value.items()
            for pair in _numbers(item, f"{key}.{name}" if key else str(name))
        ]
    if isinstance(value, list | tuple):
        pairs = []
        for index, item in enumerate(value):
            # an entry of [[arms]] is named arms[k]; an entry of a vector, key[k] too
            pairs += _numbers(item, f"{key}[{index}]")
        return pairs
    return []


def magnitude_problem(data: dict[str, object]) -> tuple[str, str] | None:
    """``(key, sentence)`` for the first physical number of a scenario outside
    [:data:`MIN_MAGNITUDE`, :data:`MAX_MAGNITUDE`] (zero allowed), else None.
    ``data`` is the scenario as a dict (``model_dump()``); the solver's and the
    certificate's tolerances and the time grid have their own bounds."""
    for name, value in data.items():
        if name in _NOT_PHYSICAL:
            continue
        for key, number in _numbers(value, name):
            size = abs(number)
            if size == 0.0 or not math.isfinite(size):  # non-finite: the shape checks say so
                continue
            inverted = key.split(".")[-1].split("[")[0].endswith(_INVERTED)
            if size > MAX_MAGNITUDE or (inverted and size < MIN_MAGNITUDE):
                bound = (
                    f"0 or between {MIN_MAGNITUDE:g} and {MAX_MAGNITUDE:g}"
                    if inverted
                    else f"at most {MAX_MAGNITUDE:g}"
                )
                return key, (
                    f"{number:g} is outside the float range tandem computes in: it must be "
                    f"{bound} in magnitude (SI units), so that V and the forces cannot overflow"
                )
    return None


def bad_key(key: str, message: str) -> ScenarioError:
    """The error for a bad value of ``key``: one line, ``key: message`` (a message of
    several lines, such as MuJoCo's, is joined with "; ")."""
    lines = [line.strip() for line in message.splitlines() if line.strip()]
    return ScenarioError(f"{key}: {'; '.join(lines)}", key=key)


@contextmanager
def keyed(key: str) -> Iterator[None]:
    """Turn any tandem error (or ValueError) raised inside into a ScenarioError naming
    ``key`` (a message that starts with the key's own name is not repeated; one that
    starts with a key inside it, ``object.mass: ...`` under ``object``, names that key)."""
    try:
        yield
    except ScenarioError:
        raise
    except (TandemError, ValueError) as exc:
        message = str(exc)
        if message.startswith(key + " "):
            message = message[len(key) + 1 :]
        inner, colon, rest = message.partition(": ")
        if colon and inner.startswith((key + ".", key + "[")) and " " not in inner:
            raise bad_key(inner, rest) from None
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
