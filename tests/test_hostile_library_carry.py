"""The library's error contract for the carry controller (tandem.control.carry).

``CarryGains``, ``CarryController(arms, plan, gains, start_poses)`` and its ``step(t,
joint_states, readings)`` are called with one argument made hostile: NaN, ±inf, 1e308, a
complex number, a string, None, a bool, an array where a number goes, a wrong shape or
count, something that is not an arm model. Each call must either return torques that are
all finite, or raise a :class:`tandem.errors.TandemError` with a one-line message naming
the argument (a ``ValueError`` too: an InputError, ShapeError or GainError), never a bare
TypeError, AttributeError, IndexError, AssertionError or RuntimeError, and no warning.
Construction checks what the controller is built from; the step checks its time at once
and its readings where the fused C step hands them back (so the 1 kHz path is unchanged).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tandem._native import AVAILABLE
from tandem.control.carry import CarryController, CarryGains
from tandem.control.carry_checks import MAX_READING
from tandem.errors import GainError, InputError, TandemError, UnidentifiableLoadError
from tandem.scenario.read import read_scenario, read_scenario_file
from tandem.sim.mujoco.setup import build_setup

ROOT = Path(__file__).resolve().parents[1]
TIMES = {"approach": 0.5, "identify": 2.6, "carry": 5.0}
"""A time in each phase of beam_carry (close at 2 s, carry from 3 s)."""


@pytest.fixture(scope="module")
def setup() -> Any:
    text, folder = read_scenario_file(ROOT / "scenarios" / "beam_carry.toml")
    return build_setup(read_scenario(text, source=folder))  # type: ignore[arg-type]


def _parts(setup: Any) -> dict[str, Any]:
    arms = setup.scene.arms
    starts = [arm.ee_pose(q) for arm, q in zip(arms, setup.start_q, strict=True)]
    return {"arms": arms, "plan": setup.plan, "gains": setup.gains, "start_poses": starts}


def _controller(setup: Any, phase: str, kernels: bool = True) -> CarryController:
    """A controller ready for a step in ``phase`` (past the identification for the carry)."""
    controller = CarryController(**_parts(setup))
    controller.use_kernels = kernels
    if phase == "carry":
        controller.assume_load(2.0, np.array([0.3, 0.0, 0.0]))
        controller._closed = True
    return controller


def _step_args(setup: Any) -> dict[str, Any]:
    states = [(q.copy(), np.zeros(q.size)) for q in setup.grasp_q]
    readings = [np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]) for _ in states]
    return {"joint_states": states, "readings": readings}


def _refused(error: type[Exception], function: Callable[..., Any], *args: Any, **kw: Any) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(error) as info:
            function(*args, **kw)
    message = str(info.value)
    assert isinstance(info.value, TandemError) and isinstance(info.value, ValueError)
    assert message and "\n" not in message, message
    return message


# --- construction --------------------------------------------------------------------------

NOT_A_NUMBER = ["x", "1.0", np.ones(3), np.ones(1), 1j, 1 + 2j, None, True, [1.0], object()]


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(CarryGains)])
@pytest.mark.parametrize("value", NOT_A_NUMBER, ids=repr)
def test_a_gain_that_is_not_a_real_number_is_a_gain_error_naming_it(
    setup: Any, name: str, value: Any
) -> None:
    if value is True and name in ("kf", "feedforward"):
        pytest.skip("valid: feedforward is a bool; kf's own check takes True as 1")
    fields = {f.name: getattr(setup.gains, f.name) for f in dataclasses.fields(CarryGains)}
    message = _refused(InputError, CarryGains, **{**fields, name: value})
    assert name in message


@pytest.mark.parametrize(
    ("arg", "value", "named"),
    [
        ("gains", "x", "gains"),
        ("gains", None, "gains"),
        ("gains", CarryGains, "gains"),
        ("arms", ["a", "b"], "arms[0]"),
        ("arms", "ab", "arms"),
        ("arms", 2, "arms"),
        ("arms", [None, None], "arms[0]"),
        ("plan", None, "plan"),
        ("plan", "plan", "plan"),
        ("start_poses", "x", "start_poses"),
        ("start_poses", [np.eye(4)], "start_poses"),
        ("start_poses", [np.full((4, 4), math.nan), np.eye(4)], "start_poses[0]"),
        ("start_poses", [np.eye(4), np.eye(4) * 1e308], "start_poses[1]"),
        ("start_poses", [np.eye(3), np.eye(4)], "start_poses[0]"),
        ("start_poses", [np.eye(4), 2 * np.eye(4)], "start_poses[1]"),
        ("start_poses", [np.eye(4), np.eye(4) + 1j], "start_poses[1]"),
    ],
    ids=lambda v: " ".join(repr(v).split())[:30],
)
def test_what_a_controller_is_built_from_is_checked_at_construction(
    setup: Any, arg: str, value: Any, named: str
) -> None:
    parts = _parts(setup) | {arg: value}
    assert named in _refused(InputError, CarryController, **parts)


def test_one_arm_is_not_a_carry(setup: Any) -> None:
    parts = _parts(setup)
    parts["arms"] = parts["arms"][:1]
    assert "leader and at least one follower" in _refused(GainError, CarryController, **parts)


def test_a_plan_for_other_arms_is_refused(setup: Any) -> None:
    plan = dataclasses.replace(setup.plan, grasp_offsets=setup.plan.grasp_offsets[:1])
    assert "plan.grasp_offsets" in _refused(
        InputError, CarryController, **(_parts(setup) | {"plan": plan})
    )


def test_a_plan_with_a_nan_start_is_refused(setup: Any) -> None:
    start = setup.plan.object_start.copy()
    start[0, 3] = math.nan
    plan = dataclasses.replace(setup.plan, object_start=start)
    assert "plan.object_start" in _refused(
        InputError, CarryController, **(_parts(setup) | {"plan": plan})
    )


# --- the step ----------------------------------------------------------------------------------


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf, "0", None, 1j, True, np.ones(2)])
def test_a_step_time_that_is_not_a_finite_number_is_named(setup: Any, t: Any) -> None:
    controller = _controller(setup, "approach")
    assert "t must be a finite time" in _refused(
        InputError, controller.step, t, **_step_args(setup)
    )


@pytest.mark.parametrize("t", [np.float64(0.5), 1, np.int64(2)])
def test_a_step_time_of_another_real_type_is_taken(setup: Any, t: Any) -> None:
    command = _controller(setup, "approach").step(t, **_step_args(setup))
    assert all(np.isfinite(tau).all() for tau in command.torques)


def _spoil(args: dict[str, Any], what: str, value: Any) -> dict[str, Any]:
    """The step's arguments with one part replaced: ``readings[0]``, ``readings`` (all),
    ``q[1]``, ``qd[0]``, ``joint_states``, or one entry (``reading entry``)."""
    states = [list(pair) for pair in args["joint_states"]]
    readings = list(args["readings"])
    if what == "readings":
        return {"joint_states": args["joint_states"], "readings": value}
    if what == "joint_states":
        return {"joint_states": value, "readings": readings}
    kind, index = what.split("[")
    k = int(index[:-1])
    if kind == "readings":
        readings[k] = value
    elif kind == "reading entry":
        readings[k] = readings[k].astype(type(value) if isinstance(value, complex) else float)
        readings[k][2] = value
    else:
        states[k][0 if kind == "q" else 1] = value
    return {"joint_states": [tuple(s) for s in states], "readings": readings}


SPOILT = [
    ("readings[0]", np.full(6, 1e308), "readings[0]"),
    ("readings[1]", np.full(6, math.nan), "readings[1]"),
    ("readings[0]", np.full(6, math.inf), "readings[0]"),
    ("reading entry[1]", 1e308, "readings[1]"),
    ("reading entry[0]", -math.inf, "readings[0]"),
    ("reading entry[0]", 1j, "readings[0]"),
    ("readings[0]", np.zeros(5), "readings[0]"),
    ("readings[0]", "x", "readings[0]"),
    ("readings[0]", None, "readings[0]"),
    ("readings", [np.zeros(6)], "readings"),
    ("readings", "xy", "readings"),
    ("q[0]", np.full(7, math.nan), "joint_states[0].q"),
    ("q[1]", np.full(7, 1e308), "joint_states[1].q"),
    ("qd[0]", np.full(7, -math.inf), "joint_states[0].qd"),
    ("qd[1]", np.zeros(6), "joint_states[1].qd"),
    ("joint_states", [], "joint_states"),
    ("joint_states", [1.0, 2.0], "joint_states[0]"),
]


@pytest.mark.parametrize("kernels", [True, False], ids=["kernels", "numpy"])
@pytest.mark.parametrize("phase", sorted(TIMES))
@pytest.mark.parametrize(
    ("what", "value", "named"), SPOILT, ids=[f"{w}={v!r:.20}" for w, v, _ in SPOILT]
)
def test_a_hostile_reading_or_joint_state_is_named_in_every_phase(
    setup: Any, phase: str, kernels: bool, what: str, value: Any, named: str
) -> None:
    if kernels and not AVAILABLE:
        pytest.skip("the C kernels are not built")
    controller = _controller(setup, phase, kernels)
    args = _spoil(_step_args(setup), what, value)
    if isinstance(value, np.ndarray) and value.shape in {(6,), (7,)} and np.isfinite(value).all():
        with warnings.catch_warnings():  # huge but finite: the fused step may take it
            warnings.simplefilter("error")
            try:
                command = controller.step(TIMES[phase], **args)
            except InputError as exc:
                assert named in str(exc) and "\n" not in str(exc)
                return
        assert all(np.isfinite(tau).all() for tau in command.torques)
        return
    assert named in _refused(InputError, controller.step, TIMES[phase], **args)


@pytest.mark.parametrize("kernels", [True, False], ids=["kernels", "numpy"])
@pytest.mark.parametrize("phase", sorted(TIMES))
def test_lists_of_numbers_are_taken_as_readings_and_joint_states(
    setup: Any, phase: str, kernels: bool
) -> None:
    args = _step_args(setup)
    states: Any = [([float(x) for x in q], [0] * q.size) for q, _ in args["joint_states"]]
    readings: Any = [[0, 0, -9.81, 0, 0, 0] for _ in states]
    lists = _controller(setup, phase, kernels and AVAILABLE).step(TIMES[phase], states, readings)
    arrays = _controller(setup, phase, kernels and AVAILABLE).step(TIMES[phase], **args)
    for a, b in zip(lists.torques, arrays.torques, strict=True):
        assert np.allclose(a, b, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize(
    ("mass", "com", "named"),
    [
        (math.nan, [0.3, 0, 0], "mass"),
        ("2", [0.3, 0, 0], "mass"),
        (-1.0, [0.3, 0, 0], "mass"),
        (1e300, [0.3, 0, 0], "mass"),
        (2.0, [0.3, math.inf, 0], "com_leader"),
        (2.0, [0.3, 0], "com_leader"),
        (2.0, "x", "com_leader"),
        (2.0, [1e300, 0, 0], "com_leader"),
    ],
)
def test_an_assumed_load_is_checked(setup: Any, mass: Any, com: Any, named: str) -> None:
    controller = _controller(setup, "approach")
    assert named in _refused(InputError, controller.assume_load, mass, com)
    assert controller.mass_estimate == 0.0  # unchanged


def test_a_carry_step_without_an_identification_hold_is_an_input_error(setup: Any) -> None:
    controller = _controller(setup, "approach")  # no hold, no assumed load
    _refused(UnidentifiableLoadError, controller.step, TIMES["carry"], **_step_args(setup))


@pytest.mark.parametrize("kernels", [True, False], ids=["kernels", "numpy"])
@pytest.mark.parametrize("phase", sorted(TIMES))
def test_the_valid_step_gives_finite_torques(setup: Any, phase: str, kernels: bool) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        command = _controller(setup, phase, kernels).step(TIMES[phase], **_step_args(setup))
    assert command.phase == phase
    assert all(np.isfinite(tau).all() for tau in command.torques)


# --- the property: any one hostile value, any phase ------------------------------------------

HOSTILE = [math.nan, math.inf, -math.inf, 1e308, -1e308, MAX_READING * 10, 1e-300, 0.0, 1j]
"""What replaces one entry of a reading or a joint state."""


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    phase=st.sampled_from(sorted(TIMES)),
    kernels=st.booleans(),
    part=st.sampled_from(["readings", "q", "qd"]),
    arm=st.integers(0, 1),
    entry=st.integers(0, 6),
    value=st.sampled_from(HOSTILE),
    scale=st.sampled_from([1.0, 1e3, 1e100]),
)
def test_one_hostile_entry_is_refused_naming_it_or_gives_finite_torques(
    setup: Any,
    phase: str,
    kernels: bool,
    part: str,
    arm: int,
    entry: int,
    value: Any,
    scale: float,
) -> None:
    args = _step_args(setup)
    states = [[q.copy(), qd.copy()] for q, qd in args["joint_states"]]
    readings = [r.copy() for r in args["readings"]]
    target = readings[arm] if part == "readings" else states[arm][part == "qd"]
    target = target.astype(complex) if isinstance(value, complex) else target
    target[entry % target.size] = value * scale if not isinstance(value, complex) else value
    if part == "readings":
        readings[arm] = target
    else:
        states[arm][part == "qd"] = target
    controller = _controller(setup, phase, kernels and AVAILABLE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            command = controller.step(TIMES[phase], [tuple(s) for s in states], readings)
        except TandemError as exc:  # a finite but huge value may be refused further on
            message = str(exc)
            assert message and "\n" not in message, message
            assert isinstance(exc, ValueError), message
            if not (isinstance(value, float) and math.isfinite(value)):
                name = "readings" if part == "readings" else f"joint_states[{arm}].{part}"
                assert name in message, message
            return
        except Exception as exc:
            raise AssertionError(
                f"{part}[{arm}][{entry}] = {value}: {type(exc).__name__}: {exc}"
            ) from exc
    assert all(np.isfinite(tau).all() for tau in command.torques), (part, arm, entry, value)


# --- still open: the feed-forward's public function ---------------------------------------


@pytest.fixture(scope="module")
def terms(setup: Any) -> Any:
    arm = setup.scene.arms[0]
    return arm.control_terms(setup.grasp_q[0], np.zeros(arm.nv))


FEEDFORWARD = [
    ("terms", "x"),
    ("acceleration", np.full(6, math.nan)),
    ("acceleration", np.zeros(3)),
    ("acceleration", np.full(6, 1e308)),
    ("damping", "x"),
    ("qd", np.zeros(6)),
    ("qd", np.full(7, math.inf)),
]


@pytest.mark.parametrize(
    ("arg", "value"), FEEDFORWARD, ids=[f"{a}={v!r:.20}" for a, v in FEEDFORWARD]
)
def test_feedforward_refuses_a_hostile_argument(terms: Any, arg: str, value: Any) -> None:
    from tandem.control.carry import feedforward

    args = {"terms": terms, "acceleration": np.zeros(6), "damping": np.zeros(7), "qd": np.zeros(7)}
    _refused(InputError, feedforward, **(args | {arg: value}))


def test_feedforward_as_written_gives_finite_torques(terms: Any) -> None:
    from tandem.control.carry import feedforward

    tau = feedforward(terms, np.r_[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], np.zeros(7), np.zeros(7))
    assert tau.shape == (7,) and np.isfinite(tau).all()


def test_docs_limits_names_the_carry_limits_with_their_values() -> None:
    from tandem.control import carry_checks, identification

    page = (ROOT / "docs" / "limits.md").read_text()
    for name, value, written, text in [
        ("MAX_READING", carry_checks.MAX_READING, 1e150, "≤ 1e150"),
        ("MAX_CARRY_ARMS", carry_checks.MAX_CARRY_ARMS, 64, "2 to 64 arms"),
        ("MAX_MASS", identification.MAX_MASS, 1e30, "1e30 kg"),
    ]:
        assert f"`{name}`" in page and text in page, name
        assert value == written, f"{name} changed: update docs/limits.md"
