"""Random mutations of valid scenario files through ``tandem simulate`` (issue 11's
property test): wrong types, extreme magnitudes, deep nesting, long lists, missing and
extra keys. For every mutation the command exits 0, 1 or 2, prints no traceback, and
leaves no folder that looks complete unless the run completed. Its time is bounded by
design, not by a stopwatch here: each base's wall_budget refuses a run estimated past it
and stops one that outlasts it (the time to refuse is a figure of
``benchmarks/refusal.py``).

The bases are four two-arm files and the N-arm paper file (three_point_arms.toml), each
shortened to 0.2 s at 10 ms with a wall_budget of 20 s, so that an example runs in a few
seconds and none runs longer than its budget; CI runs the 20 examples below (more ran
clean locally). A mutation that stops a run at its first sample (a huge gravity
diverges at once) draws its figures without a warning (``_mpl.set_span``: a one-sample
time axis has no span to set).
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tandem.cli import app
from tandem.results import INCOMPLETE_FILE, SUMMARY_FILE, is_complete
from tandem.scenario.overrides import toml_text

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
BASES = (
    "point1d.toml",
    "point3d.toml",
    "follower_damping.toml",
    "sensor_delay.toml",
    "three_point_arms.toml",
)
BUDGET = 20.0
"""[s] each base's wall_budget: a mutated run estimated at more than twice it is refused,
and one that outlasts it stops, so that a run's time is bounded by design (a stiffness
of 1e10 on an N-arm wrist is accepted by the default 600 s and takes about 130 s)."""

runner = CliRunner()


def _base(name: str) -> dict[str, Any]:
    data = tomllib.loads((SCENARIOS / name).read_text(encoding="utf-8"))
    data["duration"], data["control_dt"] = 0.2, 0.01
    data["wall_budget"] = BUDGET
    return data


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key and list entry of a TOML document, as a path of keys and indices."""
    found = [prefix] if prefix else []
    if isinstance(value, dict):
        for key, item in value.items():
            found += _paths(item, (*prefix, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            found += _paths(item, (*prefix, index))
    return found


def _parent(data: Any, path: tuple[Any, ...]) -> Any:
    for step in path[:-1]:
        data = data[step]
    return data


HOSTILE = st.one_of(
    st.sampled_from(
        ["x", "", True, [], {}, [1.0, 2.0], {"a": 1.0}, 0, -1, math.nan, math.inf, -math.inf]
    ),
    st.integers(-320, 320).map(lambda e: 10.0**e if e < 309 else math.inf),
    st.integers(-320, 308).map(lambda e: -(10.0**e)),
    st.integers(-(2**63), 2**63 - 1),
)


def _mutate(draw: st.DrawFn, data: dict[str, Any]) -> str:
    """Mutate ``data`` once in place: a hostile value, a scaled number, deep nesting, a
    long list, a missing or an extra key. Returns what was done."""
    path = draw(st.sampled_from(_paths(data)))
    parent, last = _parent(data, path), path[-1]
    kind = draw(st.sampled_from(["value", "scale", "nest", "grow", "drop", "extra"]))
    old = parent[last]
    if kind == "value":
        parent[last] = draw(HOSTILE)
    elif kind == "scale" and isinstance(old, int | float) and not isinstance(old, bool):
        parent[last] = old * 10.0 ** draw(st.sampled_from([-300, -30, -8, 8, 30, 300]))
    elif kind == "nest":
        nested: Any = old
        for _ in range(draw(st.integers(2, 60))):
            nested = [nested]
        parent[last] = nested
    elif kind == "grow":
        size = draw(st.sampled_from([7, 1000, 30000]))
        parent[last] = [old if not isinstance(old, dict) else 1.0] * size
    elif kind == "drop" and isinstance(parent, dict):
        del parent[last]
    else:
        table = parent if isinstance(parent, dict) else data
        table[draw(st.sampled_from(["bogus", "kp", "wall_budget", "duration"]))] = draw(HOSTILE)
    return f"{kind} at {'.'.join(map(str, path))}"


@st.composite
def mutations(draw: st.DrawFn) -> tuple[str, dict[str, Any], str]:
    """A base file's data, mutated once, and what was done (for the failure message)."""
    name = draw(st.sampled_from(BASES))
    data = _base(name)
    return name, data, f"{_mutate(draw, data)} of {name}"


@settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(mutation=mutations())
def test_a_mutated_scenario_exits_cleanly_and_leaves_no_false_results(
    mutation: tuple[str, dict[str, Any], str], tmp_path_factory: Any
) -> None:
    _, data, what = mutation
    folder = tmp_path_factory.mktemp("mutation")
    scenario = folder / "s.toml"
    try:
        scenario.write_text(toml_text(copy.deepcopy(data)), encoding="utf-8")
    except (TypeError, ValueError):  # not representable in TOML (the writer refuses it)
        return
    out = folder / "out"
    result = runner.invoke(app, ["simulate", str(scenario), "--out", str(out)])
    output = result.output
    assert result.exit_code in (0, 1, 2), f"{what}: exit {result.exit_code}\n{output}"
    assert "Traceback" not in output, f"{what}:\n{output}"
    assert not re.search(r"\w+Warning:", output), f"{what}:\n{output}"
    if result.exit_code == 2:
        assert output.startswith("error: ") and len(output.strip().splitlines()) == 1, output
        assert not (out / SUMMARY_FILE).exists(), what
        return
    if not is_complete(out):  # the run failed: marked incomplete, no summary
        assert result.exit_code == 1 and not (out / SUMMARY_FILE).exists(), what
        assert (out / INCOMPLETE_FILE).exists() or not out.exists(), what
        return
    summary = json.loads((out / SUMMARY_FILE).read_text(encoding="utf-8"))
    assert (result.exit_code == 0) == (summary["passed"] is True), what
    if summary.get("incomplete") or summary.get("diverged"):
        assert summary["passed"] is False and summary.get("stop_reason"), what


# --- MuJoCo files, sweep files and problem files -------------------------------------------

MUJOCO_BASE = "beam_carry.toml"
"""The MuJoCo base: the beam carry, cut to 3.5 s without video, with the same budget."""


def _mujoco_base() -> dict[str, Any]:
    data = tomllib.loads((SCENARIOS / MUJOCO_BASE).read_text(encoding="utf-8"))
    data["duration"], data["video"], data["wall_budget"] = 3.5, False, BUDGET
    return data


def _sweep_base() -> dict[str, Any]:
    """A 2 × 2 sweep over the 1-D point model (no placement map): four short runs."""
    data = _base("point1d.toml")
    data["sweep"] = {
        "batch": 2,
        "grid": {
            "leader.kp": {"start": 50.0, "stop": 100.0, "num": 2},
            "follower.kf": {"start": 0.0, "stop": 1.0, "num": 2},
        },
    }
    return data


PROBLEM = {
    "robots": ["panda", "panda"],
    "q": [[0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]] * 2,
    "wrench": [0.0, 0.0, -98.1, 0.0, 0.0, 0.0],
    "internal": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
}
"""A load-distribution instance (``tandem distribute``)."""


@st.composite
def mutated(draw: st.DrawFn, base: Any) -> tuple[dict[str, Any], str]:
    """``base()``'s data mutated once (:func:`_mutate`), and what was done."""
    data = base()
    return data, _mutate(draw, data)


def _clean(result: Any, what: str) -> str:
    """The checks every command's outcome must pass: an exit of 0, 1 or 2, no traceback,
    no warning, and a refusal that is one line."""
    output: str = result.output
    assert result.exit_code in (0, 1, 2), f"{what}: exit {result.exit_code}\n{output}"
    assert "Traceback" not in output, f"{what}:\n{output}"
    assert not re.search(r"\w+Warning:", output), f"{what}:\n{output}"
    if result.exit_code == 2:
        errors = [line for line in output.strip().splitlines() if not line.startswith("note:")]
        assert len(errors) == 1 and errors[0].startswith("error: "), f"{what}:\n{output}"
    return output


def _written(data: dict[str, Any], folder: Path, name: str) -> Path | None:
    path = folder / name
    try:
        path.write_text(toml_text(copy.deepcopy(data)), encoding="utf-8")
    except (TypeError, ValueError):  # not representable in TOML (the writer refuses it)
        return None
    return path


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(mutation=mutated(_mujoco_base))
def test_a_mutated_mujoco_file_exits_cleanly_and_leaves_no_false_results(
    mutation: tuple[dict[str, Any], str], tmp_path_factory: Any
) -> None:
    data, what = mutation
    folder = tmp_path_factory.mktemp("mujoco")
    scenario = _written(data, folder, "s.toml")
    if scenario is None:
        return
    out = folder / "out"
    args = ["simulate", str(scenario), "--out", str(out)]
    result = runner.invoke(app, args)
    _clean(result, f"{what} of {MUJOCO_BASE}")
    if result.exit_code == 2:
        assert not (out / SUMMARY_FILE).exists(), what
    elif is_complete(out):
        summary = json.loads((out / SUMMARY_FILE).read_text(encoding="utf-8"))
        assert (result.exit_code == 0) == (summary["passed"] is True), what
    else:
        assert result.exit_code == 1 and not (out / SUMMARY_FILE).exists(), what


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(mutation=mutated(_sweep_base))
def test_a_mutated_sweep_file_exits_cleanly(
    mutation: tuple[dict[str, Any], str], tmp_path_factory: Any
) -> None:
    data, what = mutation
    folder = tmp_path_factory.mktemp("sweep")
    path = _written(data, folder, "sweep.toml")
    if path is None:
        return
    args = ["sweep", str(path), "--out", str(folder / "out"), "--workers", "1", "--yes"]
    _clean(runner.invoke(app, args), f"{what} of the sweep file")


@settings(max_examples=40, deadline=None)
@given(mutation=mutated(lambda: copy.deepcopy(PROBLEM)))
def test_a_mutated_problem_file_exits_cleanly(mutation: tuple[dict[str, Any], str]) -> None:
    data, what = mutation
    try:
        text = json.dumps(data, allow_nan=True)
    except (TypeError, ValueError):
        return
    result = runner.invoke(app, ["distribute", "-", "--json"], input=text)
    output = _clean(result, f"{what} of the problem")
    if result.exit_code == 0:
        assert all(math.isfinite(x) for x in _numbers(json.loads(output))), what


def _numbers(value: Any) -> list[float]:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, int | float):
        return [float(value)]
    items = value.values() if isinstance(value, dict) else value
    return [x for item in items for x in _numbers(item)]
