"""The library's error contract for the MuJoCo engine's public pieces.

``tandem.sim.mujoco.run.run_carry``, ``run_carry_setup``, ``carry_results``,
``save_carry``, ``tandem.sim.mujoco.Plant`` and ``build_scene`` are called with one
argument made hostile. Each call must return a result whose numbers are finite, or raise
a :class:`tandem.errors.TandemError` with a one-line message (a ``ValueError`` for a bad
value), never an AttributeError, TypeError, ZeroDivisionError, LinAlgError, MuJoCo's own
ValueError, or a warning. The checks run where the objects are made (``build_scene`` and
the ``Grasp``, ``Compliance``, ``ObjectBody`` dataclasses, ``Plant(scene)``, the top of
each run function), never in the 1 kHz loop.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tandem.errors import TandemError
from tandem.scenario.overrides import apply_overrides, toml_text
from tandem.sim import load_scenario, parse_scenario
from tandem.sim.mujoco import Plant, build_scene
from tandem.sim.mujoco.run import carry_results, run_carry, run_carry_setup, save_carry
from tandem.sim.mujoco.setup import build_setup

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="module")
def short() -> Any:
    """A short beam carry (checked scenario, its setup)."""
    data = apply_overrides(
        tomllib.loads((SCENARIOS / "beam_carry.toml").read_text()),
        ["duration=3.2", "video=false"],
    )
    scenario = parse_scenario(toml_text(data), source=SCENARIOS)
    return scenario, build_setup(scenario)  # type: ignore[arg-type]


def _contract(call: Callable[[], Any], *, bad: bool = True) -> None:
    """The call raises a one-line TandemError (a ValueError), or, when the value is not
    ``bad`` in itself, may return (its numbers finite)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            result = call()
        except TandemError as exc:
            message = str(exc)
            assert message and "\n" not in message, message
            assert isinstance(exc, ValueError | LookupError), f"{type(exc).__name__}: {message}"
            return
        except Exception as exc:
            raise AssertionError(f"raised {type(exc).__name__}: {exc}") from exc
    assert not bad, f"a bad value was taken: returned {type(result).__name__}"
    xml = str(getattr(result, "xml", ""))  # a scene: no NaN (or inf) in its model
    assert not re.search(r'="[^"]*\b(nan|inf)\b', xml.lower()), "a scene with NaN or inf"


def _scene_args(setup: Any) -> dict[str, Any]:
    scene = setup.scene
    return {"arms": scene.arms, "grasps": scene.grasps, "body": scene.body, "physics_dt": 1e-3}


def _grasp(setup: Any, **changes: Any) -> tuple[Any, ...]:
    first, *rest = setup.scene.grasps
    return (dataclasses.replace(first, **changes), *rest)


def _compliance(setup: Any, **changes: Any) -> tuple[Any, ...]:
    first = setup.scene.grasps[0]
    return _grasp(setup, compliance=dataclasses.replace(first.compliance, **changes))


def _body(setup: Any, **changes: Any) -> Any:
    return dataclasses.replace(setup.scene.body, **changes)


SCENE_CASES: list[tuple[str, Callable[[Any], dict[str, Any]]]] = [
    ("physics_dt=nan", lambda s: {"physics_dt": math.nan}),
    ("physics_dt=0", lambda s: {"physics_dt": 0.0}),
    ("physics_dt=-1", lambda s: {"physics_dt": -1.0}),
    ("physics_dt='x'", lambda s: {"physics_dt": "x"}),
    ("physics_dt=1j", lambda s: {"physics_dt": 1j}),
    ("arms=strings", lambda s: {"arms": ["a", "b"]}),
    ("arms=None", lambda s: {"arms": None}),
    ("grasps=None", lambda s: {"grasps": None}),
    ("grasps=strings", lambda s: {"grasps": ["a", "b"]}),
    ("body=None", lambda s: {"body": None}),
    ("grasp offset nan", lambda s: {"grasps": _grasp(s, offset_object=np.full(3, np.nan))}),
    ("grasp offset 1e300", lambda s: {"grasps": _grasp(s, offset_object=np.full(3, 1e300))}),
    ("grasp offset (2,)", lambda s: {"grasps": _grasp(s, offset_object=np.zeros(2))}),
    ("grasp rotation nan", lambda s: {"grasps": _grasp(s, rotation_object=np.eye(3) * math.nan)}),
    ("grasp rotation 2I", lambda s: {"grasps": _grasp(s, rotation_object=2 * np.eye(3))}),
    ("stiffness nan", lambda s: {"grasps": _compliance(s, stiffness=math.nan)}),
    ("stiffness -1", lambda s: {"grasps": _compliance(s, stiffness=-1.0)}),
    ("stiffness 'x'", lambda s: {"grasps": _compliance(s, stiffness="x")}),
    ("body.mass nan", lambda s: {"body": _body(s, mass=math.nan)}),
    ("body.mass 'x'", lambda s: {"body": _body(s, mass="x")}),
    ("body.size nan", lambda s: {"body": _body(s, size=np.full(3, np.nan))}),
    ("body.inertia nan", lambda s: {"body": _body(s, inertia=np.full(3, np.nan))}),
    ("body.position nan", lambda s: {"body": _body(s, position_world=np.full(3, np.nan))}),
    ("body.shape 'x'", lambda s: {"body": _body(s, shape="x")}),
    ("body.mesh 'x'", lambda s: {"body": _body(s, mesh="x")}),
    ("initial_q short", lambda s: {"initial_q": [np.zeros(6), np.zeros(7)]}),
    ("initial_q nan", lambda s: {"initial_q": [np.full(7, np.nan)] * 2}),
    ("initial_q 'x'", lambda s: {"initial_q": "x"}),
    ("geometry 'x'", lambda s: {"geometry": "x"}),
]  # fmt: skip


@pytest.mark.parametrize(("label", "change"), SCENE_CASES, ids=[c[0] for c in SCENE_CASES])
def test_build_scene_refuses_a_hostile_argument(
    short: Any, label: str, change: Callable[[Any], dict[str, Any]]
) -> None:
    """A hostile Grasp, Compliance or ObjectBody is refused where it is made (its
    ``__post_init__``), so making the arguments is part of the call."""
    _, setup = short
    base: dict[str, Any] = {**_scene_args(setup), "geometry": False}
    _contract(lambda: build_scene(**{**base, **change(setup)}))


def test_build_scene_as_written_is_valid(short: Any) -> None:
    _, setup = short
    _contract(lambda: build_scene(**_scene_args(setup), geometry=False), bad=False)


HOSTILE_OBJECTS = ["x", None, 1.0]


@pytest.mark.parametrize("value", [*HOSTILE_OBJECTS, "setup"], ids=repr)
def test_a_plant_of_something_that_is_no_scene_is_refused(short: Any, value: Any) -> None:
    _contract(lambda: Plant(short[1] if value == "setup" else value))


@pytest.mark.parametrize("value", [*HOSTILE_OBJECTS, "setup", "paper"], ids=repr)
def test_run_carry_of_something_that_is_no_mujoco_scenario_is_refused(
    short: Any, value: Any
) -> None:
    given = {"setup": short[1], "paper": load_scenario(SCENARIOS / "point1d.toml")}.get(
        value, value
    )
    _contract(lambda: run_carry(given))


@pytest.mark.parametrize("fps", [math.nan, 0.0, "x", None, 1j, 5e-324, 1e300], ids=repr)
def test_run_carry_refuses_a_frame_rate_that_is_no_positive_number(short: Any, fps: Any) -> None:
    scenario = short[0].model_copy(update={"video": True})
    _contract(lambda: run_carry(scenario, fps=fps))


def test_run_carry_refuses_a_progress_that_is_not_callable(short: Any) -> None:
    _contract(lambda: run_carry(short[0], progress="x"))  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [*HOSTILE_OBJECTS, "setup"], ids=repr)
def test_carry_results_of_something_that_is_no_run_is_refused(short: Any, value: Any) -> None:
    _contract(lambda: carry_results(short[1] if value == "setup" else value))


@pytest.mark.parametrize("value", [*HOSTILE_OBJECTS, "scenario"], ids=repr)
def test_run_carry_setup_of_something_that_is_no_setup_is_refused(short: Any, value: Any) -> None:
    _contract(lambda: run_carry_setup(short[0] if value == "scenario" else value))


@pytest.mark.parametrize("value", [*HOSTILE_OBJECTS, "setup"], ids=repr)
def test_save_carry_of_something_that_is_no_run_is_refused(
    short: Any, value: Any, tmp_path: Path
) -> None:
    _contract(lambda: save_carry(short[1] if value == "setup" else value, tmp_path / "out"))
    assert not (tmp_path / "out").exists()
