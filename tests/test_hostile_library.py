"""The library's error contract (issue 11, kind 6), as a property over the public API.

Each public function or method below is called with valid arguments, one of them made
hostile: NaN, ±inf, ±1e300, 1e-300, a complex number, a string, None, a bool, an empty
or wrongly shaped array, a huge size, or one entry of an array replaced by such a value.
Every call must either

* return a result whose numbers are all finite (a result that says it failed, with a
  false ``found``, ``passed`` or ``holds``, may hold NaN), or
* raise a :class:`tandem.errors.TandemError` with a one-line message, which is a
  ``ValueError`` when the hostile value is not a number, not finite, or misshapen;

never a bare ``ValueError``/``TypeError``, a NumPy, SciPy, qpsolvers or Pinocchio
exception, and never a warning (warnings are errors here).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tandem
from tandem import control, load, robots, sim, stability
from tandem._checks import MAX_DIMENSION
from tandem.control.carry_plan import CarryGains
from tandem.errors import (
    InputError,
    ModelNotFoundError,
    ResultsError,
    ShapeError,
    TandemError,
)
from tandem.results import Recording, Results
from tandem.sim.common.timing import MAX_SAMPLES
from tandem.stability import limits

PLANAR = robots.load("planar2")
PANDA = robots.load("panda")
Q7 = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])
_J7 = PANDA.jacobian(Q7)
_B7 = PANDA.gravity(Q7)
_ARM_PAIR = {"biases": [_B7, _B7 + 1.0], "jacobians": [_J7, _J7]}
_WRENCH = np.array([0.0, 0.0, -30.0, 0.5, 0.0, 0.0])
_POSES = np.stack([np.eye(4), np.eye(4), np.eye(4)])
_POSES[1, :3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
_POSES[2, :3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]


def _readings() -> np.ndarray:
    """The wrenches a 2 kg load with its COM at (0.1, 0, 0.05) exerts at _POSES."""
    g = np.array([0.0, 0.0, -9.81])
    out = []
    for pose in _POSES:
        r = pose[:3, :3] @ np.array([0.1, 0.0, 0.05])
        out.append(np.concatenate([2.0 * g, np.cross(r, 2.0 * g)]))
    return np.array(out)


def _certificate_inputs() -> dict[str, Any]:
    t = np.linspace(0.0, 1.0, 50)
    decay = np.exp(-5.0 * t)
    return {
        "time": t,
        "lyapunov_values": decay,
        "vdot_predicted": -5.0 * decay,
        "e1": 1e-5 * decay[:, None],
        "e2": 1e-5 * decay[:, None],
        "ef": 1e-5 * decay[:, None],
    }


def _leader(kp: Any, kv: Any, target: Any, position: Any, velocity: Any, force: Any) -> Any:
    return control.Leader(kp, kv, target).force(position, velocity, force)


def _follower(kf: Any, desired_force: Any, damping: Any, sensor_force: Any, velocity: Any) -> Any:
    return control.Follower(kf, desired_force, damping).force(sensor_force, velocity)


def _team(
    stiffness: Any, length: Any, x1: Any, v1: Any, x2: Any, v2: Any, sensor_force: Any
) -> Any:
    team = control.Team(
        control.Leader(100.0, 20.0, [0.5, 0.3]),
        control.Follower(1.0, [5.0, 0.0]),
        control.Sensor(stiffness, length),
    )
    return team.forces(x1, v1, x2, v2, sensor_force), team.errors(x1, x2)


def _object_team(offsets: Any, load_: Any, desired: Any, axes: Any) -> Any:
    leader = control.Leader(100.0, 20.0, [0.5, 0.3])
    followers = [control.Follower(1.0, [0.0, 0.0]) for _ in range(2)]
    return control.ObjectTeam(leader, followers, axes, offsets, load_, desired).grasp


def _distribute_two_steps(biases: Any, jacobians: Any, wrench: Any, torque_limits: Any) -> Any:
    problem = load.build_distribution(biases, jacobians, wrench, torque_limits=torque_limits)
    return load.solve_distribution(problem)


def _friction(normal: Any, coefficient: Any, facets: Any, min_normal: Any) -> Any:
    """A FrictionCone is checked where a problem uses it."""
    cone = load.FrictionCone(normal, coefficient, facets, min_normal)
    return load.distribute(
        **_ARM_PAIR, wrench=_WRENCH, torque_limits=None, friction=[cone, cone]
    ).wrenches


def _linear_loop(
    mass_leader: Any,
    kp: Any,
    kf: Any,
    ks: Any,
    control_dt: Any,
    points: Any,
    tolerance: Any,
    leader_share: Any,
) -> Any:
    """The parts of :func:`tandem.stability.margins` (which scans 300 stiffnesses), an
    infinite margin read as None, as margins does ("no delay or stiffness limit")."""
    loop = stability.LinearLoop(mass_leader, 2.0, kp, 20.0, kf, ks)
    forces = limits.wrong_payload_forces(0.5, 0.0, leader_share, (-9.81,))
    delay = limits.delay_margin(loop)
    stiff = limits.discrete_stiffness_margin(loop, control_dt, points=points, tolerance=tolerance)
    margins = [*dataclasses.astuple(delay), *dataclasses.astuple(stiff)]
    return (
        limits.critical_kf(loop, tolerance=tolerance),
        [x if math.isfinite(x) else None for x in margins],
        limits.payload_offset(loop.kp, loop.kf, loop.ks, *forces),
    )


def _results_round_trip(t: Any, x1: Any, summary: Any, folder: Path) -> None:
    """Results that can be built are saved and read back as they were (a run's signals
    may hold NaN: they are data, not a claim)."""
    results = Results.from_signals({"t": t, "x1": x1}, summary)
    results.save(folder)
    loaded = Results.load(folder)
    assert loaded.summary == results.summary, "the summary did not read back"
    for name, array in results.signals.items():
        assert np.array_equal(loaded.signals[name], array, equal_nan=True), name


def _results_options(stride: Any, digits: Any, fps: Any, folder: Path) -> Any:
    """Results' own options: a recording's frame rate, a stride, the CSV's digits, then
    the folder read back."""
    recording = Recording(object(), [np.zeros(3)], fps)
    results = Results.from_signals(
        {"t": np.linspace(0, 1, 5), "x1": np.ones((5, 2))}, {"passed": True}, recording=recording
    )
    results.every(stride).save(folder, digits=digits)
    return Results.load(folder).signals


# name -> (function, valid keyword arguments)
CASES: dict[str, tuple[Callable[..., Any], dict[str, Any]]] = {
    # --- tandem.load -----------------------------------------------------------------
    "optimal_theta": (
        load.optimal_theta,
        {**_ARM_PAIR, "wrench": _WRENCH, "internal": np.zeros(6), "clamp": True},
    ),
    "optimal_split": (load.optimal_split, {**_ARM_PAIR, "wrench": _WRENCH, "clamp": False}),
    "optimal_shares": (
        load.optimal_shares,
        {"biases": [_B7] * 3, "jacobians": [_J7] * 3, "wrench": _WRENCH},
    ),
    "even_split_residual": (load.even_split_residual, {**_ARM_PAIR, "wrench": _WRENCH}),
    "distribute": (
        load.distribute,
        {**_ARM_PAIR, "wrench": _WRENCH, "torque_limits": (np.full(7, 80.0), 80.0)},
    ),
    "build_then_solve": (
        _distribute_two_steps,
        {**_ARM_PAIR, "wrench": _WRENCH, "torque_limits": (np.full(7, 80.0), 80.0)},
    ),
    "identify_load": (load.identify_load, {"wrenches": _readings(), "poses": _POSES}),
    "split": (load.split, {"wrench": _WRENCH, "theta": 0.4, "internal": np.ones(6)}),
    "split_shares": (load.split_shares, {"wrench": _WRENCH, "shares": [0.2, 0.3, 0.5]}),
    "grasp_matrix": (load.grasp_matrix, {"offsets": [[0.1, 0, 0], [-0.1, 0, 0]], "arms": 2}),
    "internal_basis": (load.internal_basis, {"offsets": None, "arms": 3}),
    "joint_torques": (
        load.joint_torques,
        {**_ARM_PAIR, "wrenches": [_WRENCH / 2, _WRENCH / 2]},
    ),
    "friction": (
        _friction,
        {"normal": (0.0, 0.0, -1.0), "coefficient": 0.5, "facets": 4, "min_normal": 0.0},
    ),
    # --- tandem.robots ---------------------------------------------------------------
    "robots.load": (robots.load, {"name": "planar2", "base": np.eye(4), "armature": 0.1}),
    "dynamics": (PANDA.dynamics, {"q": Q7, "qd": np.full(7, 0.1)}),
    "forward_dynamics": (
        PANDA.forward_dynamics,
        {"q": Q7, "qd": np.zeros(7), "tau": np.ones(7), "ee_wrench": np.ones(6)},
    ),
    "inverse_dynamics": (
        PANDA.inverse_dynamics,
        {"q": Q7, "qd": np.zeros(7), "qdd": np.ones(7)},
    ),
    "kinetic_energy": (PANDA.kinetic_energy, {"q": Q7, "qd": np.ones(7)}),
    "potential_energy": (PANDA.potential_energy, {"q": Q7}),
    "ee_twist": (PANDA.ee_twist, {"q": Q7, "qd": np.ones(7)}),
    "opspace": (
        PANDA.opspace,
        {"q": Q7, "qd": np.ones(7), "rows": (0, 1, 2), "singular_threshold": 1e-4},
    ),
    "inverse_kinematics": (
        PLANAR.inverse_kinematics,
        {"position_world": [0.5, 0.0, 0.4], "q0": [0.3, -0.6], "tolerance": 1e-8},
    ),
    # --- tandem.control --------------------------------------------------------------
    "leader": (
        _leader,
        {
            "kp": 100.0,
            "kv": np.diag([20.0, 30.0]),
            "target": [0.5, 0.3],
            "position": [0.4, 0.3],
            "velocity": [0.0, 0.1],
            "force": [5.0, 0.0],
        },
    ),
    "follower": (
        _follower,
        {
            "kf": 1.0,
            "desired_force": [5.0, 0.0],
            "damping": 2.0,
            "sensor_force": [4.0, 0.0],
            "velocity": [0.1, 0.0],
        },
    ),
    "team": (
        _team,
        {
            "stiffness": 2000.0,
            "length": [0.3, 0.0],
            "x1": [0.4, 0.3],
            "v1": [0.0, 0.0],
            "x2": [0.7, 0.3],
            "v2": [0.0, 0.0],
            "sensor_force": None,
        },
    ),
    "object_team": (
        _object_team,
        {
            "offsets": [[0.2, 0, 0], [-0.1, 0.1, 0], [-0.1, -0.1, 0]],
            "load_": [0.0, -30.0],
            "desired": None,
            "axes": ("x", "z"),
        },
    ),
    # --- tandem.stability ------------------------------------------------------------
    "certify": (stability.certify, _certificate_inputs()),
    "lyapunov": (
        stability.lyapunov,
        {
            "kinetic_leader": 0.5,
            "kinetic_follower": 0.2,
            "e1": [0.1, 0.0],
            "ef": [1.0, 0.0],
            "kp": 100.0,
            "kf": 1.0,
            "ks": 2000.0,
        },
    ),
    "point_lyapunov": (
        stability.point_lyapunov,
        {
            "position_leader": [0.4],
            "velocity_leader": [0.1],
            "position_follower": [0.7],
            "velocity_follower": [0.0],
            "mass_leader": 1.0,
            "mass_follower": 2.0,
            "kp": 100.0,
            "kf": 1.0,
            "ks": 2000.0,
            "target_leader": [0.5],
            "length": [0.3],
            "desired_force": [5.0],
        },
    ),
    "predicted_vdot": (stability.predicted_vdot, {"velocity_leader": [0.1, 0.2], "kv": 20.0}),
    "numeric_vdot": (
        stability.numeric_vdot,
        {"time": np.linspace(0, 1, 20), "lyapunov_values": np.exp(-np.linspace(0, 1, 20))},
    ),
    "kinetic_energy_task": (
        stability.kinetic_energy,
        {"velocity": [0.1, 0.2], "mass": np.diag([1.0, 2.0])},
    ),
    "force_error": (
        stability.force_error,
        {
            "position_leader": [0.4, 0.3],
            "position_follower": [0.7, 0.3],
            "ks": 2000.0,
            "length": [0.3, 0.0],
            "desired_force": [5.0, 0.0],
        },
    ),
    "follower_target": (
        stability.follower_target,
        {"target_leader": [0.5], "length": [0.3], "desired_force": [5.0], "ks": 2000.0},
    ),
    "damping_power": (stability.damping_power, {"velocity": [0.1, 0.2], "damping": 3.0}),
    "linear_loop": (
        _linear_loop,
        {
            "mass_leader": 1.0,
            "kp": 100.0,
            "kf": 1.0,
            "ks": 2000.0,
            "control_dt": 0.001,
            "points": 6,
            "tolerance": 1e-6,
            "leader_share": 0.5,
        },
    ),
    # --- tandem.sim ------------------------------------------------------------------
    "sample_times": (sim.sample_times, {"duration": 1.0, "control_dt": 0.01}),
    "constant_mass": (
        lambda mass, dof: (lambda m: (m.matrix, m.inverse))(sim.ConstantMass(mass, dof)),
        {"mass": np.diag([1.0, 2.0]), "dof": 2},
    ),
    "facing_base": (sim.facing_base, {"position_world": [1.2, 0.0, 0.0], "facing": True}),
    # --- tandem.results --------------------------------------------------------------
    "results_round_trip": (
        _results_round_trip,
        {
            "t": np.linspace(0, 1, 5),
            "x1": np.ones((5, 2)),
            "summary": {"passed": True, "V0": 1.0},
        },
    ),
    "results_options": (_results_options, {"stride": 2, "digits": 10, "fps": 30.0}),
    # --- tandem.control.carry ----------------------------------------------------------
    "carry_gains": (
        CarryGains,
        {
            "kp": 2000.0,
            "kp_rot": 100.0,
            "kv": 200.0,
            "kv_rot": 10.0,
            "kf": 0.5,
            "stiffness": 5000.0,
            "torsional_stiffness": 100.0,
            "blend_force_rate": 30.0,
        },
    ),
}

HOSTILE: list[Any] = [
    math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, -1e-300, 0.0, -1.0, 1j, 1 + 2j,
    "x", "1.0", "", None, True, False, [], (), {}, [[]], [1.0, [2.0]], object(),
    10**30, -(10**30), 2**63, np.zeros(0), np.zeros((0, 6)), np.ones((3, 3, 3)),
    np.array([math.nan]), np.array(["a", "b"]), np.ones(10**6),
]  # fmt: skip
"""What replaces a whole argument: non-numbers, non-finite and extreme numbers, empty,
ragged and wrongly shaped arrays, and a huge one (a million entries)."""
ENTRY: list[Any] = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 1j, 0.0]
"""What replaces one entry of an array argument."""


@dataclasses.dataclass(frozen=True)
class Call:
    """One hostile call: a case, its arguments with ``arg`` made hostile, and whether the
    new value is bad in itself (not a finite real number)."""

    name: str
    kwargs: dict[str, Any]
    arg: str
    kind: str
    bad: bool

    @property
    def value(self) -> Any:
        return self.kwargs[self.arg]

    def __str__(self) -> str:
        shown = " ".join(repr(self.value).split())
        return f"{self.name}({self.arg} = {self.kind} {shown:.70})"


def _finite_real(value: Any) -> bool:
    return isinstance(value, bool | int | float) and math.isfinite(value)


def _is_array_like(value: Any) -> bool:
    if not isinstance(value, np.ndarray | list | tuple):
        return False
    try:
        return np.asarray(value, dtype=float).size > 0
    except (TypeError, ValueError):
        return False


def _with_entry(value: Any, index: int, entry: Any) -> Any:
    arr = np.array(value, dtype=complex if isinstance(entry, complex) else float)
    flat = arr.reshape(-1)
    flat[index % flat.size] = entry
    return flat.reshape(arr.shape)


def _reshaped(value: Any, change: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if change == "drop":
        return arr.reshape(-1)[:-1]
    if change == "add":
        return np.append(arr.reshape(-1), 1.0)
    if change == "wrap":
        return arr[None]
    if change == "transpose":
        return arr.T[..., ::-1] if arr.ndim > 1 else arr[:, None]
    return arr.reshape(-1)


@st.composite
def hostile_calls(draw: st.DrawFn, names: list[str]) -> Call:
    """A case with one argument made hostile: replaced, one entry replaced, scaled to the
    edge of the float range, or reshaped."""
    name = draw(st.sampled_from(names))
    kwargs = dict(CASES[name][1])
    arg = draw(st.sampled_from(sorted(kwargs)))
    value = kwargs[arg]
    kind = draw(st.sampled_from(["replace", "entry", "scale", "shape"]))
    if kind == "replace" or not _is_array_like(value):
        kind, new = "replace", draw(st.sampled_from(HOSTILE))
        bad = not _finite_real(new)
    elif kind == "entry":
        entry = draw(st.sampled_from(ENTRY))
        new, bad = _with_entry(value, draw(st.integers(0, 99)), entry), not _finite_real(entry)
    elif kind == "scale":
        new = np.asarray(value, dtype=float) * draw(st.sampled_from([1e300, 1e-300, -1e200]))
        bad = False
    else:
        change = draw(st.sampled_from(["drop", "add", "wrap", "transpose", "flatten"]))
        new, bad = _reshaped(value, change), True
    return Call(name, {**kwargs, arg: new}, arg, kind, bad)


# --- the contract -----------------------------------------------------------------------

_BOUNDS = ("lower", "upper")  # a problem's ±inf bound is "no bound", not a number


def _numbers(value: Any, depth: int = 0) -> Iterator[complex | float]:
    """Every number inside a result (arrays, dataclasses, named tuples, containers)."""
    if depth > 6 or (callable(value) and not isinstance(value, np.ndarray)):
        return
    if isinstance(value, bool | str | bytes | type(None) | Path):
        return
    if isinstance(value, int | float | complex | np.number):
        yield complex(value) if isinstance(value, complex) else float(value)
    elif isinstance(value, np.ndarray):
        if value.dtype.kind in "fciu":
            yield from value.reshape(-1)[:100_000].tolist()
    elif dataclasses.is_dataclass(value):
        for field in dataclasses.fields(value):
            if not (isinstance(value, load.DistributionProblem) and field.name in _BOUNDS):
                yield from _numbers(getattr(value, field.name), depth + 1)
    elif isinstance(value, dict):
        for item in value.values():
            yield from _numbers(item, depth + 1)
    elif isinstance(value, list | tuple):  # named tuples too
        for item in value:
            yield from _numbers(item, depth + 1)


def _claims_failure(value: Any) -> bool:
    return any(getattr(value, flag, None) is False for flag in ("found", "passed", "holds"))


def _with_folder(
    function: Callable[..., Any], kwargs: dict[str, Any], folder: Path
) -> dict[str, Any]:
    """The arguments, with a fresh folder for a case that writes files."""
    if "folder" in inspect.signature(function).parameters:
        return {**kwargs, "folder": folder}
    return kwargs


def check(call: Call, folder: Path) -> None:
    """The contract, for one call (see the module docstring)."""
    function = CASES[call.name][0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            result = function(**_with_folder(function, call.kwargs, folder))
        except TandemError as exc:
            message = str(exc)
            assert message and "\n" not in message, f"{call}: a message of many lines:\n{message}"
            if call.bad and not call.name.startswith("results"):  # ResultsError is its own
                assert isinstance(exc, ValueError | LookupError), (
                    f"{call}: a bad value raised {type(exc).__name__}, not a ValueError: {exc}"
                )
            return
        except Exception as exc:  # the contract's violation: report it with its type
            raise AssertionError(f"{call}: raised {type(exc).__name__}: {exc}") from exc
    if _claims_failure(result):
        return
    bad = [x for x in _numbers(result) if not (isinstance(x, float) and math.isfinite(x))]
    assert not bad, f"{call}: returned non-finite or complex numbers {bad[:3]}"


@settings(
    max_examples=600,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(call=hostile_calls(sorted(CASES)))
def test_a_hostile_argument_is_refused_with_a_tandem_error_or_gives_finite_numbers(
    call: Call, tmp_path_factory: pytest.TempPathFactory
) -> None:
    check(call, tmp_path_factory.mktemp("r") / "out")


@pytest.mark.parametrize("name", sorted(CASES))
def test_each_case_is_valid_as_written(name: str, tmp_path: Path) -> None:
    """The unmutated calls succeed with finite numbers (so a mutation is what fails)."""
    function, kwargs = CASES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = function(**_with_folder(function, kwargs, tmp_path / "out"))
    assert all(isinstance(x, float) and math.isfinite(x) for x in _numbers(result)), name


def test_the_cases_cover_the_public_functions_named_by_the_issue() -> None:
    assert tandem.TandemError is TandemError
    named = {"optimal_theta", "optimal_split", "optimal_shares", "distribute",
             "build_then_solve", "identify_load", "inverse_kinematics", "opspace", "leader",
             "follower", "team", "certify", "results_round_trip"}  # fmt: skip
    assert named <= set(CASES)


# --- single cases: each kind of violation the property found, fixed at its root --------


def _refused(
    error: type[Exception], function: Callable[..., Any], *args: Any, **kwargs: Any
) -> str:
    """The one-line message of the ``error`` that the call raises, with no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(error) as info:
            function(*args, **kwargs)
    message = str(info.value)
    assert message and "\n" not in message, message
    return message


def test_a_ragged_nested_list_is_a_shape_error_not_numpys_value_error() -> None:
    # _checks.as_array: np.iscomplexobj(value) built the array outside the try
    assert "wrench" in _refused(ShapeError, load.optimal_theta, **_ARM_PAIR, wrench=[1.0, [2.0]])
    assert "target" in _refused(ShapeError, control.Leader, 1.0, 1.0, [0.5, [0.3]])


def test_a_string_is_not_read_as_a_number() -> None:
    assert "string" in _refused(ShapeError, control.Leader, 100.0, 20.0, "0.5")
    assert "string" in _refused(ShapeError, PANDA.gravity, "0 0 0 0 0 0 0")
    assert "tolerance" in _refused(
        ShapeError, PLANAR.inverse_kinematics, [0.5, 0, 0.4], tolerance="1e-9"
    )


def test_an_array_in_a_message_is_shown_on_one_line() -> None:
    message = _refused(
        ShapeError, PLANAR.inverse_kinematics, [0.5, 0, 0.4], tolerance=np.ones((3, 3))
    )
    assert "array([[1., 1., 1.], [1., 1., 1.]" in message
    assert "unknown robot" in _refused(ModelNotFoundError, robots.load, np.ones((3, 3)))


@pytest.mark.parametrize("rows", [(0, 1j, 2), (0, True), (0.5,), (0, 0)])
def test_task_rows_must_be_distinct_whole_numbers(rows: tuple[Any, ...]) -> None:
    _refused(InputError, PANDA.opspace, Q7, np.zeros(7), rows=rows)


def test_a_damping_law_argument_that_is_an_array_is_a_shape_error() -> None:
    _refused(ShapeError, PANDA.opspace, Q7, np.zeros(7), singular_threshold=np.zeros(0))


def test_a_state_of_a_million_entries_is_refused_before_a_gain_matrix_is_built() -> None:
    # predicted_vdot built kv·I of 10⁶ × 10⁶ (8 TB) and raised MemoryError
    message = _refused(ShapeError, stability.predicted_vdot, np.ones(10**6), 20.0)
    assert f"1 to {MAX_DIMENSION} entries" in message
    _refused(ShapeError, stability.follower_target, np.ones(10**6), 0.3, 5.0, 2000.0)


def test_an_empty_state_is_a_shape_error() -> None:
    _refused(ShapeError, stability.damping_power, [], 3.0)


@pytest.mark.parametrize(
    ("function", "kwargs"),
    [
        (stability.kinetic_energy, {"velocity": [1e200, 2e200], "mass": 1.0}),
        (stability.damping_power, {"velocity": [1e300, 0.2], "damping": 3.0}),
        (stability.predicted_vdot, {"velocity_leader": [0.1, 1e300], "kv": 20.0}),
        (stability.lyapunov, {**CASES["lyapunov"][1], "e1": [1e299, 0.0]}),
        (stability.numeric_vdot, {"time": [0.0, 1e-310], "lyapunov_values": [1.0, 0.0]}),
        (stability.certify, {**_certificate_inputs(), "ef": np.full((50, 1), 1e295)}),
    ],
    ids=[
        "kinetic_energy",
        "damping_power",
        "predicted_vdot",
        "lyapunov",
        "numeric_vdot",
        "certify",
    ],
)
def test_finite_inputs_whose_result_overflows_are_an_input_error_naming_the_function(
    function: Callable[..., Any], kwargs: dict[str, Any]
) -> None:
    # _checks.finite_result: the arithmetic printed RuntimeWarnings and returned inf
    assert "overflows" in _refused(InputError, function, **kwargs)


@pytest.mark.parametrize(
    ("method", "args"),
    [
        ("kinetic_energy", (Q7, np.full(7, 1e300))),
        ("inverse_dynamics", (Q7, np.eye(7)[0] * 1e300, np.zeros(7))),
        ("opspace", (Q7, np.eye(7)[3] * -1e300)),
    ],
)
def test_an_arm_term_that_overflows_is_an_input_error(method: str, args: tuple[Any, ...]) -> None:
    assert "overflows" in _refused(InputError, getattr(PANDA, method), *args)


def test_a_base_pose_near_the_float_limit_is_not_a_rotation_and_prints_no_warning() -> None:
    assert "rotation" in _refused(ShapeError, robots.load, "planar2", base=np.eye(4) * 1e300)


def test_a_target_far_out_of_reach_is_an_input_error_without_warnings() -> None:
    assert "did not reach" in _refused(InputError, PLANAR.inverse_kinematics, [5e299, 0.0, 4e299])


def test_team_errors_check_the_positions() -> None:
    team = control.Team(
        control.Leader(1.0, 1.0, [0.5]), control.Follower(1.0, [5.0]), control.Sensor(1.0, 0.3)
    )
    _refused(ShapeError, team.errors, [0.4, [0.1]], [0.7])
    _refused(ShapeError, team.errors, [0.4], [0.7, 0.1])


@pytest.mark.parametrize(
    ("arg", "value", "error"),
    [
        ("offsets", np.zeros(8), ShapeError),
        ("offsets", object(), ShapeError),
        ("load_", [1.0, 2.0, 3.0], ShapeError),
        ("desired", math.nan, ShapeError),
        ("axes", None, InputError),
        ("axes", ("z", "x"), InputError),
        ("axes", "xz", InputError),
        ("axes", np.ones((2, 2)), InputError),
    ],
)
def test_object_team_checks_its_arrays_and_axes(
    arg: str, value: Any, error: type[Exception]
) -> None:
    _refused(error, _object_team, **{**CASES["object_team"][1], arg: value})


@pytest.mark.parametrize(
    ("arg", "value"),
    [
        ("kf", "x"), ("kf", None), ("kf", 1j), ("kp", 1e300), ("mass_leader", 1e-300),
        ("control_dt", 1e-300), ("control_dt", 1e300), ("points", 10**9), ("tolerance", 0.0),
        ("leader_share", "0.5"),
    ],
)  # fmt: skip
def test_the_linear_loop_refuses_what_it_cannot_analyse(arg: str, value: Any) -> None:
    _refused(InputError, _linear_loop, **{**CASES["linear_loop"][1], arg: value})


def test_a_time_grid_of_more_than_max_samples_is_refused_before_it_is_built() -> None:
    # sample_times(10, 1e-8) built 10⁹ samples (8 GB) before anything looked at the count
    message = _refused(InputError, sim.sample_times, 10.0, 1e-8)
    assert "control_dt" in message and f"{MAX_SAMPLES}" in message
    _refused(InputError, sim.sample_times, 1e30, 1e-30)


def test_a_matrix_larger_than_max_dimension_a_side_is_refused_before_it_is_built() -> None:
    # ConstantMass(1.0, dof=30000) asked for a 7 GB identity, then inverted it
    assert "dof" in _refused(InputError, sim.ConstantMass, 1.0, 30_000)


@pytest.mark.parametrize("dimensions", [None, 3, "3", (1.5,), (True,), (7,), ([1],)])
def test_the_proofs_dimensions_are_whole_numbers_in_1_to_6(dimensions: Any) -> None:
    _refused(InputError, stability.derive, dimensions=dimensions, general=False, star=False)


@pytest.mark.parametrize("iterations", [0, 10_001, 2.5, "200", True, None, np.ones(2)])
def test_ik_iterations_are_a_whole_number_in_1_to_10000(iterations: Any) -> None:
    _refused(InputError, PLANAR.inverse_kinematics, [0.5, 0, 0.4], max_iterations=iterations)


def test_critical_kf_ends_when_the_bracket_is_as_narrow_as_floats_get() -> None:
    # kf = 1e30 bisected for ever: the bracket's width stayed above the float spacing
    loop = stability.LinearLoop(1.0, 2.0, 100.0, 20.0, 1e30, 2000.0)
    assert -1.01 < limits.critical_kf(loop) < -0.99 or limits.critical_kf(loop) > 1.0


@pytest.mark.parametrize(
    "summary", [math.nan, "passed", [("passed", True)], np.ones(3), {"x": 1j}, {"x": object()}]
)
def test_a_summary_that_is_not_a_json_mapping_is_a_results_error(summary: Any) -> None:
    _refused(ResultsError, Results.from_signals, {"t": [0.0, 1.0]}, summary)


def test_a_complex_signal_is_a_results_error_without_a_complex_warning() -> None:
    _refused(ResultsError, Results.from_signals, {"t": [0.0, 1.0j]})


# --- tandem.load: the violations the property found, fixed at their root -------------


def test_load_ragged_offsets_are_a_shape_error() -> None:
    _refused(ShapeError, load.grasp_matrix, [[0.1, 0.0, 0.0], [0.2, [0.0], 0.0]])


def test_load_an_integer_number_of_arms_beyond_int64_is_an_input_error() -> None:
    _refused(InputError, load.internal_basis, arms=2**63)


def test_load_a_number_of_arms_beyond_memory_is_refused_before_allocating() -> None:
    # 2**40 arms asks for 288 TiB at once (an immediate MemoryError); 10**4 arms would
    # ask for 29 GB that the OS may grant, and 10**5 for 2.9 TB of SVD work
    _refused(InputError, load.internal_basis, arms=2**40)


def test_load_a_clamp_that_is_an_array_is_named_on_one_line() -> None:
    _refused(InputError, load.optimal_theta, **_ARM_PAIR, wrench=_WRENCH, clamp=np.ones((2, 2)))


def test_load_friction_facets_beyond_memory_are_refused() -> None:
    # 2**40 facets fail at once; 10**8 would build a 10⁸-row QP and exhaust memory
    _refused(InputError, _friction, (0.0, 0.0, -1.0), 0.5, 2**40, 0.0)


def test_load_a_friction_normal_near_the_float_limit_prints_no_warning() -> None:
    _refused(InputError, _friction, (0.0, 1e300, -1.0), 0.5, 4, 0.0)
