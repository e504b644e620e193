"""The ``[sweep]`` table of a scenario file: which keys vary, over which values.

A sweep file is a scenario plus a ``[sweep]`` table; every run is the scenario with
some keys replaced. Keys are the scenario's own dotted names (``leader.kp``,
``sensor.stiffness``, ``sensor_delay``, ``arms.follower_mass``), with ``[i]`` for one
entry of a list (``arms.follower_base[0]``, ``disturbance.leader[0]``: the force of a
payload the gravity compensation leaves out)::

    [sweep]
    seed = 0                 # optional: the random samples' seed
    batch = 64               # optional: runs per task
    [sweep.grid]             # the Cartesian product of these axes
    "leader.kp" = [50.0, 100.0, 200.0]                        # listed values
    "follower.kf" = { start = 0.0, stop = 2.0, num = 21 }       # evenly spaced
    "sensor.stiffness" = { start = 1e2, stop = 1e5, num = 31, log = true }
    [sweep.random]           # `samples` seeded draws, each combined with every grid point
    samples = 100
    "leader.kv" = { low = 5.0, high = 50.0 }                  # uniform (log = true: log-uniform)

Each run is keyed by :func:`run_key`, a hash of its complete scenario, so that a sweep can
stop and continue without running anything twice.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from tandem._data import TomlValue
from tandem._files import MAX_TEXT_BYTES, parse, read_text
from tandem.errors import InputError, ScenarioError, TandemError
from tandem.scenario import Scenario, read_scenario
from tandem.scenario.read import schema_of
from tandem.sim import build, parse_scenario
from tandem.sweep.axes import MAX_AXIS_POINTS, Axis, grid_axis, random_axis
from tandem.sweep.axes import bad as _bad

__all__ = [
    "MAX_AXIS_POINTS",
    "MAX_RUNS",
    "Axis",
    "OutputConflictError",
    "SchedulerError",
    "SweepError",
    "SweepOptionError",
    "SweepSpec",
    "TooManyRunsError",
    "load_sweep",
    "parse_sweep",
    "run_key",
    "scenario_text",
]

MAX_SAMPLES = 10_000_000
MAX_RUNS = 10_000_000_000
"""The most runs of a sweep (the grid's size times the samples), checked axis by axis as
they are read: 1e10 runs of a millisecond take 4 months on a thousand cores."""
_DRAW_BLOCK = 4096  # random draws made at a time while the plan is walked
_KEY = re.compile(r"^[a-z_][a-z0-9_]*(\[\d+\])?(\.[a-z_][a-z0-9_]*(\[\d+\])?)*$")
_PART = re.compile(r"^([a-z_][a-z0-9_]*)(?:\[(\d+)\])?$")


class SweepError(TandemError):
    """A sweep could not be started or completed."""


class OutputConflictError(SweepError, ValueError):
    """``--out`` holds something that is not this sweep's results."""


class SweepOptionError(SweepError, InputError):
    """An option of the sweep's run (``--workers``) has a bad value."""


class SchedulerError(SweepError, ConnectionError):
    """The dask scheduler could not be reached."""


class TooManyRunsError(SweepError, ValueError):
    """A sweep larger than the confirmation limit, without ``--yes``.

    Attributes:
        runs: the number of runs; seconds: the estimated wall time [s].
    """

    def __init__(self, message: str, *, runs: int, seconds: float) -> None:
        super().__init__(message)
        self.runs = runs
        self.seconds = seconds


def _parts(key: str) -> list[tuple[str, int | None]]:
    out = []
    for part in key.split("."):
        match = _PART.match(part)
        assert match is not None
        out.append((match.group(1), None if match.group(2) is None else int(match.group(2))))
    return out


def _model_of(annotation: object) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_of(arg)
        if found is not None:
            return found
    return None


def _check_key(key: str, where: str, root: type[BaseModel], base: dict[str, Any]) -> None:
    """``key`` names a field of the scenario (and an existing list entry for ``[i]``)."""
    label = f"{where}.{key}"
    if not _KEY.match(key):
        raise _bad(label, 'is not a dotted scenario key such as "leader.kp" or "arms.dof"')
    model: type[BaseModel] | None = root
    node: TomlValue = base
    parts = _parts(key)
    for depth, (name, index) in enumerate(parts):
        if model is None or name not in model.model_fields:
            valid = ", ".join(model.model_fields) if model is not None else "(none)"
            prefix = ".".join(p for p, _ in parts[:depth])
            scope = f"[{prefix}]" if prefix else "the top level"
            raise _bad(label, f"unknown scenario key; the keys of {scope} are: {valid}")
        info = model.model_fields[name]
        node = node.get(name) if isinstance(node, dict) else None
        if index is not None:
            if not isinstance(node, list) or index >= len(node):
                held = ".".join(p for p, _ in parts[: depth + 1])
                raise _bad(
                    label,
                    f"the scenario has no entry {index} of {held}: give the whole list in "
                    "the scenario first",
                )
            node = node[index]
        model = _model_of(info.annotation)
        if depth + 1 < len(parts) and model is None:
            raise _bad(label, f"unknown scenario key: {name} holds a value, not a table")


def _set(data: dict[str, Any], key: str, value: TomlValue) -> None:
    node: TomlValue = data
    parts = _parts(key)
    for depth, (name, index) in enumerate(parts):
        last = depth + 1 == len(parts)
        if last and index is None:
            node[name] = value
            return
        if index is None:
            node = node.setdefault(name, {})
            continue
        if last:
            node[name][index] = value
            return
        node = node[name][index]


def _canonical(value: object) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def run_key(data: dict[str, Any]) -> str:
    """The hash of one run's complete scenario (16 hex digits of its SHA-256)."""
    return hashlib.sha256(_canonical(data).encode()).hexdigest()[:16]


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        if isinstance(value, float) and not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
        )
    raise TypeError(f"no TOML form for {value!r}")


def scenario_text(data: dict[str, Any]) -> str:
    """A scenario dict as TOML text (what ``tandem simulate`` reads back to ``data``)."""
    scalars = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    tables = [
        f"\n[{k}]\n" + "\n".join(f"{json.dumps(n)} = {_toml_value(x)}" for n, x in v.items())
        for k, v in data.items()
        if isinstance(v, dict)
    ]
    return "\n".join(scalars) + "\n" + "\n".join(tables) + "\n"


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep: the base scenario data and the axes (see the module docstring).

    Attributes:
        base: the scenario's TOML data without ``[sweep]``.
        grid: the grid axes (their product is the grid).
        random: the random axes, drawn ``samples`` times with ``seed``.
        batch: runs per task.
        source: the folder relative paths in the scenario are resolved against.
        placement: the ``[sweep.placement]`` table (θ* over two arms' placements), or None.
    """

    base: dict[str, Any]
    grid: tuple[Axis, ...]
    random: tuple[Axis, ...]
    samples: int
    seed: int
    batch: int
    source: str | None
    placement: dict[str, Any] | None

    @property
    def keys(self) -> tuple[str, ...]:
        """The swept keys, grid first, in file order."""
        return tuple(a.key for a in self.grid + self.random)

    @property
    def count(self) -> int:
        """The number of runs (the grid's size times the random samples)."""
        size = math.prod(len(a.values) for a in self.grid)
        return size * (self.samples if self.random else 1)

    @property
    def sweep_id(self) -> str:
        """A hash of everything that defines the runs (not how they are run)."""
        axes = [[a.key, list(a.values), a.low, a.high, a.log] for a in self.grid + self.random]
        text = _canonical([self.base, axes, self.samples, self.seed, self.placement])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def _draws(self) -> Iterator[tuple[float, ...]]:
        """The random axes' draws, one row per sample, made :data:`_DRAW_BLOCK` at a time.

        The values are those of one ``default_rng(seed)`` drawing each axis's ``samples``
        in turn (axis j's draws start ``j × samples`` numbers into the stream, where the
        generator is advanced to), so a plan of millions of samples holds one block.
        """
        streams = []
        for j in range(len(self.random)):
            bits = np.random.PCG64(self.seed)
            bits.advance(j * self.samples)  # one 64-bit draw per uniform double
            streams.append(np.random.Generator(bits))
        for start in range(0, self.samples, _DRAW_BLOCK):
            size = min(_DRAW_BLOCK, self.samples - start)
            columns = []
            for axis, rng in zip(self.random, streams, strict=True):
                if axis.log:
                    low, high = math.log(axis.low), math.log(axis.high)
                    columns.append(np.exp(rng.uniform(low, high, size)))
                else:
                    columns.append(rng.uniform(axis.low, axis.high, size))
            yield from zip(*(c.tolist() for c in columns), strict=True)

    def points(self) -> Iterator[dict[str, Any]]:
        """Each run's swept values ``{key: value}``, lazily, in a fixed order: every grid
        point with each random draw (the draws made again for each grid point)."""
        names = [a.key for a in self.random]
        for values in itertools.product(*(a.values for a in self.grid)):
            point = dict(zip((a.key for a in self.grid), values, strict=True))
            if not self.random:
                yield point
                continue
            for row in self._draws():
                yield {**point, **dict(zip(names, row, strict=True))}

    def scenario_data(self, point: dict[str, Any]) -> dict[str, Any]:
        """The base scenario with ``point``'s values set."""
        data = copy.deepcopy(self.base)
        for key, value in point.items():
            _set(data, key, value)
        return data

    def parse(self, data: dict[str, Any]) -> Any:
        """One run's scenario, parsed and built by its engine (:func:`tandem.sim.build`;
        a ScenarioError names the bad key): the setup the run goes from.

        A ``point`` model (which reads no file, so its source folder does not matter) is
        validated from ``data`` directly, a third of a millisecond less per run than the
        TOML text; anything else, and any run that fails validation (for the message),
        is read from the TOML text (:func:`tandem.scenario.read_scenario`).
        """
        arms = data.get("arms")
        if (
            data.get("engine") == "paper"
            and isinstance(arms, dict)
            and arms.get("model") == "point"
        ):
            try:
                scenario = Scenario.model_validate(data)
            except ValidationError:
                pass
            else:
                return build(scenario)
        text = scenario_text(data)
        return build(read_scenario(text, source=self.source, filename="<sweep run>"))


def _int(table: dict[str, Any], name: str, default: int, low: int, high: int) -> int:
    value = table.pop(name, default)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise _bad(f"sweep.{name}", f"must be a whole number in {low}..{high}, got {value!r:.60}")
    return value


def parse_sweep(
    text: str, *, source: str | Path | None = None, filename: str = "<sweep>"
) -> SweepSpec:
    """Parse a sweep file: its ``[sweep]`` table, and the rest as a scenario.

    Raises:
        ScenarioError: a bad scenario or ``[sweep]`` key (its ``key`` is the dotted name,
            ``sweep.grid.leader.kpp`` for a swept key that is no scenario key).
    """
    data = parse(text, name=filename, kind="toml", error=ScenarioError, dates=False)
    table = data.pop("sweep", None)
    if not isinstance(table, dict):
        raise _bad(
            "sweep",
            "missing: a sweep file needs a [sweep] table with [sweep.grid] or [sweep.random]",
        )
    table = dict(table)
    src = None if source is None else str(source)
    parse_scenario(scenario_text(data), source=src, filename=filename)  # the base must be valid
    root: type[BaseModel] = schema_of(data)
    seed = _int(table, "seed", 0, 0, 2**63 - 1)
    batch = _int(table, "batch", 64, 1, 100_000)
    grid_table = table.pop("grid", {})
    random_table = dict(table.pop("random", {}))
    placement = table.pop("placement", None)
    if table:
        raise _bad(
            f"sweep.{next(iter(table))}",
            "unknown key; the keys of [sweep] are: seed, batch, grid, random, placement",
        )
    if not isinstance(grid_table, dict) or not isinstance(random_table, dict):
        raise _bad("sweep.grid", "must be tables of dotted keys")
    samples = _int(random_table, "samples", 0, 0, MAX_SAMPLES) if random_table else 0
    grid = []
    runs = max(1, samples)
    for key, spec in grid_table.items():
        _check_key(key, "sweep.grid", root, data)
        grid.append(grid_axis(key, spec, f"sweep.grid.{key}"))
        runs *= len(grid[-1].values)
        if runs > MAX_RUNS:
            raise _bad(
                f"sweep.grid.{key}",
                f"makes the sweep more than {MAX_RUNS:,} runs (the grid's size times the "
                "random samples); sweep fewer values",
            )
    random = []
    for key, spec in random_table.items():
        _check_key(key, "sweep.random", root, data)
        random.append(random_axis(key, spec, f"sweep.random.{key}"))
    if random and samples < 1:
        raise _bad("sweep.random.samples", "missing or 0: how many random draws to make")
    keys = [a.key for a in grid + random]
    if len(set(keys)) != len(keys):
        raise _bad("sweep", "a key is swept twice (in [sweep.grid] and [sweep.random])")
    if not keys and placement is None:
        raise _bad("sweep.grid", "is an empty grid: sweep at least one key")
    if placement is not None and not isinstance(placement, dict):
        raise _bad("sweep.placement", "must be a table")
    if placement is not None:
        from tandem.sweep.placement import read_placement

        read_placement(placement)  # refused now, not after the runs
    return SweepSpec(
        base=data,
        grid=tuple(grid),
        random=tuple(random),
        samples=samples,
        seed=seed,
        batch=batch,
        source=src,
        placement=placement,
    )


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and parse a sweep file (:func:`parse_sweep`). Raises ScenarioError."""
    file = Path(path)
    text = read_text(file, limit=MAX_TEXT_BYTES, what="sweep file", error=ScenarioError)
    return parse_sweep(text, source=file.parent, filename=str(file))
