"""Scenario files: a TOML description of one run of the leader/follower loop.

A scenario is read with :mod:`tomllib`, parsed by pydantic models that forbid unknown
keys, and then checked for consistency (dimensions, definiteness, the follower gain's
rules). Every problem is a :class:`~tandem.errors.ScenarioError` whose ``key`` is the
dotted name of the bad key, e.g. ``leader.kp``. The format::

    engine = "paper"          # "paper" (or "mujoco": not available yet)
    duration = 10.0           # [s]
    control_dt = 0.001        # [s] control period, and the log's sample period
    discrete = false          # optional: zero-order-hold control at control_dt
    sensor_delay = 0.0        # optional [s]: delay of the force reading (discrete only)
    [arms]
    model = "point"           # "point", "planar2", "panda", "ur5" or a URDF path
    dof = 1                   # task dimensions ("point": 1..6; arms: their task rows)
    leader_mass = 2.0         # "point" only: D1 [kg], a scalar or a dof×dof SPD matrix
    follower_mass = 3.0       # "point" only: D2 [kg]
    # arms only: leader_base, follower_base ([m], the follower faces the leader),
    # axes (the task's world axes, e.g. ["x", "z"]; default: the model's translational
    # task rows), ee_frame and locked_joints (URDF), null_damping [N·m·s/rad]
    [leader]
    kp = 100.0                # [N/m], scalar or SPD matrix
    kv = 20.0                 # [N·s/m]
    target = [0.2]            # x1d [m]
    [follower]
    kf = 0.5                  # scalar > -1 (a matrix only with a constant point mass)
    desired_force = [10.0]    # F_d [N], tension positive
    # damping = 0.0           # optional [N·s/m], not in the paper
    # unproven = false        # accept gains outside the proof (k_f <= -1)
    [sensor]
    stiffness = 1000.0        # k_s [N/m]
    length = 0.5              # L [m]: x2 - x1 at zero force (a scalar lies on axis 0)
    [initial]
    leader = [0.0]            # x1(0) [m]; velocities start at 0 unless given
    follower = [0.5]          # x2(0) [m]
    # arms only: q_leader, q_follower [rad] instead of (or with) the positions
    # leader_velocity, follower_velocity [m/s]
    # optional tables: [disturbance] leader, follower [N] (forces the controllers do
    # not know: a wrong payload model); [solver] method, rtol, atol;
    # [certificate] rtol, atol, position_tol, force_tol, settle_fraction

For joint-space arms the positions are end-effector positions in the task rows of the
world frame (x and z for ``planar2``; x, y and z otherwise).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError

from tandem import _checks
from tandem._checks import FloatArray
from tandem.control import Follower, Leader, Sensor, Team
from tandem.control._gains import damping_matrix, follower_gain, gain_matrix
from tandem.errors import ScenarioError, TandemError
from tandem.scenario_mujoco import MujocoScenario

__all__ = [
    "ENGINES",
    "MODELS",
    "Scenario",
    "Setup",
    "load_scenario",
    "parse_scenario",
]

ENGINES = ("paper", "mujoco")
"""The engines a scenario can name (only "paper" runs in this version)."""

MODELS = ("point", "planar2", "panda", "ur5")
"""The built-in arm models (or give a path to a URDF file)."""

MAX_SAMPLES = 10_000_000

_NUMBER = "a number"
_VECTOR = "a list of numbers"
_GAIN = "a number or a matrix (a list of rows of numbers)"
_LENGTH = "a number or a list of numbers"

Number = float
Vector = list[float]
Matrix = list[list[float]]


def _field(expected: str, default: Any = ...) -> Any:
    return Field(default, description=expected)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class ArmsSection(_Section):
    """``[arms]``: which arms, and their masses or bases."""

    model: Annotated[str, _field('"point", "planar2", "panda", "ur5" or a URDF path')] = "point"
    dof: Annotated[int | None, _field("an integer")] = None
    leader_mass: Annotated[Number | Matrix | None, _field(_GAIN)] = None
    follower_mass: Annotated[Number | Matrix | None, _field(_GAIN)] = None
    leader_base: Annotated[Vector | None, _field("a list of 3 numbers [m]")] = None
    follower_base: Annotated[Vector | None, _field("a list of 3 numbers [m]")] = None
    axes: Annotated[
        list[Literal["x", "y", "z"]] | None, _field('a list of world axes, e.g. ["x", "z"]')
    ] = None
    ee_frame: Annotated[str | None, _field("a frame name")] = None
    locked_joints: Annotated[list[str] | None, _field("a list of joint names")] = None
    null_damping: Annotated[Number, _field(_NUMBER)] = 1.0


class LeaderSection(_Section):
    """``[leader]``: eq 3's gains and set point."""

    kp: Annotated[Number | Matrix, _field(_GAIN)]
    kv: Annotated[Number | Matrix, _field(_GAIN)]
    target: Annotated[Vector, _field(_VECTOR)]


class FollowerSection(_Section):
    """``[follower]``: eq 4's gain and the desired internal force."""

    kf: Annotated[Number | Matrix, _field(_GAIN)]
    desired_force: Annotated[Vector, _field(_VECTOR)]
    damping: Annotated[Number | Matrix | None, _field(_GAIN)] = None
    unproven: Annotated[bool, _field("true or false")] = False


class SensorSection(_Section):
    """``[sensor]``: the spring between the end-effectors."""

    stiffness: Annotated[Number | Matrix, _field(_GAIN)]
    length: Annotated[Number | Vector, _field(_LENGTH)]


class InitialSection(_Section):
    """``[initial]``: where the arms start (at rest unless velocities are given)."""

    leader: Annotated[Vector | None, _field(_VECTOR)] = None
    follower: Annotated[Vector | None, _field(_VECTOR)] = None
    q_leader: Annotated[Vector | None, _field(_VECTOR)] = None
    q_follower: Annotated[Vector | None, _field(_VECTOR)] = None
    leader_velocity: Annotated[Vector | None, _field(_VECTOR)] = None
    follower_velocity: Annotated[Vector | None, _field(_VECTOR)] = None


class DisturbanceSection(_Section):
    """``[disturbance]``: constant end-effector forces the controllers do not know [N]."""

    leader: Annotated[Vector | None, _field(_VECTOR)] = None
    follower: Annotated[Vector | None, _field(_VECTOR)] = None


class SolverSection(_Section):
    """``[solver]``: scipy ``solve_ivp`` settings."""

    method: Annotated[
        Literal["DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA"],
        _field('one of "DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA"'),
    ] = "DOP853"
    rtol: Annotated[Number, _field(_NUMBER)] = 1e-9
    atol: Annotated[Number, _field(_NUMBER)] = 1e-11


class CertificateSection(_Section):
    """``[certificate]``: the tolerances of :func:`tandem.stability.certify`."""

    rtol: Annotated[Number, _field(_NUMBER)] = 1e-6
    atol: Annotated[Number, _field(_NUMBER)] = 1e-9
    position_tol: Annotated[Number, _field(_NUMBER)] = 1e-3
    force_tol: Annotated[Number, _field(_NUMBER)] = 1e-2
    settle_fraction: Annotated[Number, _field(_NUMBER)] = 0.05


class Scenario(_Section):
    """A parsed scenario file (see the module docstring for the format).

    Build it with :func:`load_scenario` or :func:`parse_scenario`, which also check it;
    :meth:`build` turns it into controllers, arms and initial states.
    """

    engine: Annotated[Literal["paper", "mujoco"], _field('"paper" or "mujoco"')]
    duration: Annotated[Number, _field("a number [s]")]
    control_dt: Annotated[Number, _field("a number [s]")]
    discrete: Annotated[bool, _field("true or false")] = False
    sensor_delay: Annotated[Number, _field("a number [s]")] = 0.0
    name: Annotated[str | None, _field("a string")] = None
    description: Annotated[str | None, _field("a string")] = None
    arms: ArmsSection
    leader: LeaderSection
    follower: FollowerSection
    sensor: SensorSection
    initial: InitialSection
    disturbance: DisturbanceSection = DisturbanceSection()
    solver: SolverSection = SolverSection()
    certificate: CertificateSection = CertificateSection()

    # The file's folder, against which a URDF path is resolved (set by the readers).
    _source: str | None = PrivateAttr(default=None)
    _setup: Setup | None = PrivateAttr(default=None)

    @property
    def source(self) -> str | None:
        """The folder a relative URDF path is resolved against (None: the cwd)."""
        return self._source

    @property
    def is_point(self) -> bool:
        """The reduced model of the paper (operational-space point masses)."""
        return self.arms.model == "point"

    def build(self) -> Setup:
        """Controllers, arms and initial states, checked; every problem is a
        :class:`ScenarioError` naming its key. Built once, then reused."""
        if self._setup is None:
            self._setup = _build(self)
        return self._setup


@dataclass(frozen=True)
class Setup:
    """What a scenario becomes: the team, the two bodies and their initial states.

    Attributes:
        scenario: the scenario it came from.
        team: leader, follower and sensor (``tandem.control``).
        leader, follower: the engine's bodies (``tandem.sim`` point or joint arms).
        leader_state, follower_state: the initial states ``[q, q̇]``.
        disturbance_leader, disturbance_follower: unmodelled forces [N] or ``None``.
        axes: the world axes of the task dimensions (e.g. ``("x", "z")``).
    """

    scenario: Scenario
    team: Team
    leader: Any
    follower: Any
    leader_state: FloatArray
    follower_state: FloatArray
    disturbance_leader: FloatArray | None
    disturbance_follower: FloatArray | None
    axes: tuple[str, ...]


# --- reading ---------------------------------------------------------------------------


def load_scenario(path: str | Path) -> Scenario | MujocoScenario:
    """Read, parse and check a scenario file. Raises :class:`ScenarioError`."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8-sig")  # a byte-order mark is no error
    except FileNotFoundError:
        raise ScenarioError(f"{file}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{file}: cannot read the scenario file: {exc}") from None
    return parse_scenario(text, source=file.parent, filename=str(file))


def parse_scenario(
    text: str, *, source: str | Path | None = None, filename: str = "<scenario>"
) -> Scenario | MujocoScenario:
    """Parse and check a scenario from TOML text. Raises :class:`ScenarioError`.

    Args:
        text: the TOML text.
        source: the folder a relative URDF path is resolved against (default: cwd).
        filename: the name used in messages about the file as a whole.

    Returns:
        a :class:`Scenario` for the ``paper`` engine, a
        :class:`~tandem.scenario_mujoco.MujocoScenario` for ``mujoco``.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{filename}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{filename}: nested too deeply to be a scenario") from None
    root: type[BaseModel] = MujocoScenario if data.get("engine") == "mujoco" else Scenario
    try:
        parsed = root.model_validate(data)
    except ValidationError as exc:
        raise _from_pydantic(exc, root) from None
    parsed._source = None if source is None else str(source)  # type: ignore[attr-defined]
    if isinstance(parsed, MujocoScenario):
        from tandem.sim.mujoco.setup import check_scenario

        check_scenario(parsed)
        return parsed
    assert isinstance(parsed, Scenario)
    parsed.build()  # the consistency checks; cheap next to a run
    return parsed


def _from_pydantic(exc: ValidationError, root: type[BaseModel]) -> ScenarioError:
    """The first problem pydantic found, as a one-line ScenarioError naming its key."""
    errors = exc.errors()
    # An unknown key usually explains a "missing" one (a typo): report it first.
    error = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [str(part) for part in error["loc"]]
    if error["type"] == "extra_forbidden":
        key = _dotted(loc)
        parent = _model_at(root, loc[:-1])
        valid = ", ".join(parent.model_fields)
        where = f"[{_dotted(loc[:-1])}]" if len(loc) > 1 else "the top level"
        hint = difflib.get_close_matches(loc[-1], list(parent.model_fields), n=1)
        mean = f" (did you mean {hint[0]!r}?)" if hint else ""
        return ScenarioError(f"{key}: unknown key{mean}; the keys of {where} are: {valid}", key=key)
    key, expected = _key_of(root, loc)
    if error["type"] == "missing":
        return ScenarioError(f"{key}: missing (a required key)", key=key)
    if error["type"] in ("literal_error",) or expected is None:
        msg = str(error["msg"])
        return ScenarioError(f"{key}: {msg[:1].lower()}{msg[1:]}", key=key)
    got = error.get("input")
    return ScenarioError(f"{key}: must be {expected}, got {got!r:.60}", key=key)


def _dotted(loc: list[str]) -> str:
    """``arms.0.base`` as ``arms[0].base``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if part.isdigit() else (f".{part}" if out else part)
    return out


def _nested(info_annotation: object) -> type[BaseModel] | None:
    """The model a field holds (directly, or as the items of a list)."""
    if isinstance(info_annotation, type) and issubclass(info_annotation, BaseModel):
        return info_annotation
    args = getattr(info_annotation, "__args__", ())
    if getattr(info_annotation, "__origin__", None) is list and args:
        item = args[0]
        if isinstance(item, type) and issubclass(item, BaseModel):
            return item
    return None


def _model_at(root: type[BaseModel], loc: list[str]) -> type[BaseModel]:
    model = root
    for part in loc:
        if part.isdigit():
            continue
        info = model.model_fields.get(part)
        nested = None if info is None else _nested(info.annotation)
        if nested is None:
            break
        model = nested
    return model


def _key_of(root: type[BaseModel], loc: list[str]) -> tuple[str, str | None]:
    """The dotted key of a pydantic location (union tags dropped, list indices kept) and
    the form its value should have."""
    model = root
    parts: list[str] = []
    expected = None
    for part in loc:
        if part.isdigit() and parts:
            parts.append(part)
            continue
        info = model.model_fields.get(part)
        if info is None:
            break
        parts.append(part)
        expected = info.description
        nested = _nested(info.annotation)
        if nested is None:
            break
        model = nested
    return _dotted(parts) or _dotted(loc), expected


# --- checking and building -----------------------------------------------------------------


@contextmanager
def _key(key: str) -> Iterator[None]:
    """Turn any tandem error raised inside into a ScenarioError naming ``key``."""
    try:
        yield
    except ScenarioError:
        raise
    except (TandemError, ValueError) as exc:
        message = str(exc)
        if message.startswith(key + " "):
            message = message[len(key) + 1 :]
        raise ScenarioError(f"{key}: {message}", key=key) from None


def _bad(key: str, message: str) -> ScenarioError:
    return ScenarioError(f"{key}: {message}", key=key)


def _vec(value: ArrayLike | None, size: int, key: str) -> FloatArray | None:
    """An optional vector of ``size`` numbers, checked under ``key``."""
    return None if value is None else _required_vec(value, size, key)


def _required_vec(value: ArrayLike, size: int, key: str) -> FloatArray:
    with _key(key):
        return _checks.vector(value, size, key)


def _robot_axes(scenario: Scenario) -> tuple[int, ...] | None:
    """The task rows a scenario asks for (``[arms] axes``), or None for the model's own."""
    axes = scenario.arms.axes
    if axes is None:
        return None
    if not axes or len(set(axes)) != len(axes):
        raise _bad("arms.axes", f"must name distinct world axes, got {axes}")
    return tuple(sorted("xyz".index(a) for a in axes))


def _robot_dof(scenario: Scenario) -> int:
    """The task dimensions of a joint-space model, loading nothing but the catalogue."""
    rows = _robot_axes(scenario)
    if rows is not None:
        return len(rows)
    return 2 if scenario.arms.model == "planar2" else 3


def _check_times(scenario: Scenario) -> None:
    with _key("duration"):
        _checks.positive(scenario.duration, "duration")
    with _key("control_dt"):
        dt = _checks.positive(scenario.control_dt, "control_dt")
    if dt > scenario.duration:
        raise _bad("control_dt", f"must not exceed duration ({scenario.duration} s), got {dt}")
    if scenario.duration / dt > MAX_SAMPLES:
        raise _bad("control_dt", f"gives more than {MAX_SAMPLES} samples; use a larger control_dt")
    with _key("sensor_delay"):
        delay = _checks.positive(scenario.sensor_delay, "sensor_delay", allow_zero=True)
    if delay and not scenario.discrete:
        raise _bad("sensor_delay", "needs the discrete loop: set discrete = true")
    if delay and abs(round(delay / dt) * dt - delay) > 1e-9 * max(delay, dt):
        raise _bad("sensor_delay", f"must be a multiple of control_dt ({dt} s), got {delay}")
    for name in ("rtol", "atol"):
        with _key(f"solver.{name}"):
            value = _checks.positive(getattr(scenario.solver, name), f"solver.{name}")
        if value > 1e-3:
            raise _bad(
                f"solver.{name}",
                f"must be ≤ 1e-3, got {value}: a looser integration makes V's monotonicity "
                "meaningless",
            )
    if scenario.solver.rtol < 1e-13:
        raise _bad(
            "solver.rtol", f"must be ≥ 1e-13 (the integrator's limit), got {scenario.solver.rtol}"
        )
    cert = scenario.certificate
    for name in ("rtol", "atol"):
        with _key(f"certificate.{name}"):
            _checks.positive(getattr(cert, name), f"certificate.{name}", allow_zero=True)
    for name in ("position_tol", "force_tol", "settle_fraction"):
        with _key(f"certificate.{name}"):
            _checks.positive(getattr(cert, name), f"certificate.{name}")
    if cert.settle_fraction > 1.0:
        raise _bad("certificate.settle_fraction", f"must be in (0, 1], got {cert.settle_fraction}")


def _unknown_model(model: str) -> ScenarioError:
    return _bad(
        "arms.model",
        f"unknown model {model!r}: use one of {', '.join(MODELS)} or the path of an existing "
        ".urdf file",
    )


def _dof(scenario: Scenario) -> int:
    arms = scenario.arms
    if arms.model not in MODELS and not arms.model.lower().endswith(".urdf"):
        raise _unknown_model(arms.model)
    if scenario.is_point:
        if arms.dof is None:
            raise _bad("arms.dof", 'missing: model = "point" needs the task dimension, 1..6')
        if not 1 <= arms.dof <= 6:
            raise _bad("arms.dof", f"must be between 1 and 6, got {arms.dof}")
        for name in ("leader_base", "follower_base", "axes", "ee_frame", "locked_joints"):
            if getattr(arms, name) is not None:
                raise _bad(f"arms.{name}", 'only applies to joint-space arms, not model = "point"')
        return arms.dof
    for name in ("leader_mass", "follower_mass"):
        if getattr(arms, name) is not None:
            raise _bad(
                f"arms.{name}",
                f'only applies to model = "point"; the mass of {arms.model!r} comes from its model',
            )
    dof = _robot_dof(scenario)
    if arms.dof is not None and arms.dof != dof:
        raise _bad("arms.dof", f"the task of {arms.model!r} has {dof} dimensions, got {arms.dof}")
    return dof


def _team(scenario: Scenario, dof: int, follower_mass: FloatArray | None) -> Team:
    lead, fol, sens = scenario.leader, scenario.follower, scenario.sensor
    with _key("leader.kp"):
        gain_matrix(lead.kp, dof, "leader.kp")
    with _key("leader.kv"):
        gain_matrix(lead.kv, dof, "leader.kv")
    target = _required_vec(lead.target, dof, "leader.target")
    desired = _required_vec(fol.desired_force, dof, "follower.desired_force")
    with _key("follower.kf"):
        kf = follower_gain(fol.kf, dof, "follower.kf", unproven=fol.unproven)
    if fol.damping is not None:
        with _key("follower.damping"):
            damping_matrix(fol.damping, dof, "follower.damping")
    with _key("arms.null_damping"):
        null = _checks.positive(scenario.arms.null_damping, "arms.null_damping", allow_zero=True)
    with _key("sensor.stiffness"):
        gain_matrix(sens.stiffness, dof, "sensor.stiffness")
    if isinstance(sens.length, list):
        length: float | FloatArray = _required_vec(sens.length, dof, "sensor.length")
    elif math.isfinite(sens.length):
        length = float(sens.length)
    else:
        raise _bad("sensor.length", f"must be finite, got {sens.length}")
    leader = Leader(lead.kp, lead.kv, target, null_damping=null)
    with _key("follower.damping"):
        follower = Follower(kf, desired, fol.damping, null_damping=null, unproven=fol.unproven)
    with _key("follower.kf"):
        follower.check_mass(follower_mass)
    stiffness = np.asarray(sens.stiffness, dtype=float)
    sensor = Sensor(float(stiffness) if stiffness.ndim == 0 else stiffness, length, dof=dof)
    return Team(leader, follower, sensor)


def _build(scenario: Scenario) -> Setup:
    _check_times(scenario)
    dof = _dof(scenario)
    if scenario.is_point:
        return _build_point(scenario, dof)
    return _build_arms(scenario, dof)


def _build_point(scenario: Scenario, dof: int) -> Setup:
    from tandem.sim.point import ConstantMass, PointArm

    arms, init = scenario.arms, scenario.initial
    masses = []
    for name in ("leader_mass", "follower_mass"):
        value = getattr(arms, name)
        if value is None:
            raise _bad(f"arms.{name}", 'missing: model = "point" needs D1 and D2 [kg]')
        with _key(f"arms.{name}"):
            masses.append(_checks.spd(value, dof, f"arms.{name}"))
    team = _team(scenario, dof, masses[1])
    for name in ("q_leader", "q_follower"):
        if getattr(init, name) is not None:
            raise _bad(f"initial.{name}", 'only applies to joint-space arms, not model = "point"')
    bodies = (PointArm(ConstantMass(masses[0], dof)), PointArm(ConstantMass(masses[1], dof)))
    states = []
    for name, body in zip(("leader", "follower"), bodies, strict=True):
        position = getattr(init, name)
        if position is None:
            raise _bad(f"initial.{name}", "missing: the initial end-effector position [m]")
        states.append(
            body.initial_state(
                _required_vec(position, dof, f"initial.{name}"),
                _vec(getattr(init, f"{name}_velocity"), dof, f"initial.{name}_velocity"),
            )
        )
    axes = tuple(str(i) for i in range(dof))
    return _setup(scenario, team, *bodies, states[0], states[1], dof, axes)


def _setup(
    scenario: Scenario,
    team: Team,
    leader: Any,
    follower: Any,
    state1: FloatArray,
    state2: FloatArray,
    dof: int,
    axes: tuple[str, ...],
) -> Setup:
    return Setup(
        scenario=scenario,
        team=team,
        leader=leader,
        follower=follower,
        leader_state=state1,
        follower_state=state2,
        disturbance_leader=_vec(scenario.disturbance.leader, dof, "disturbance.leader"),
        disturbance_follower=_vec(scenario.disturbance.follower, dof, "disturbance.follower"),
        axes=axes,
    )


DEFAULT_FOLLOWER_BASE = (1.2, 0.0, 0.0)  # [m] on the world x axis, facing the leader


def _load_arm(scenario: Scenario, base: FloatArray) -> Any:
    from tandem import robots

    arms = scenario.arms
    with _key("arms.model"):
        if arms.model in MODELS:
            if arms.ee_frame is not None or arms.locked_joints is not None:
                key = "arms.ee_frame" if arms.ee_frame is not None else "arms.locked_joints"
                raise _bad(key, f"only applies to a URDF path, not model = {arms.model!r}")
            return robots.load(arms.model, base=base)
        path = Path(arms.model).expanduser()
        if not path.is_absolute() and scenario.source is not None:
            path = Path(scenario.source) / path
        if not path.is_file():
            raise _unknown_model(arms.model)
        if arms.ee_frame is None:
            raise _bad("arms.ee_frame", "missing: a URDF model needs its end-effector frame")
    with _key("arms.ee_frame"):
        return robots.from_urdf(
            path, arms.ee_frame, locked_joints=arms.locked_joints or (), base=base
        )


def _build_arms(scenario: Scenario, dof: int) -> Setup:
    from tandem.sim.joint import JointArm, facing_base

    arms, init = scenario.arms, scenario.initial
    base1 = _required_vec(arms.leader_base or [0.0, 0.0, 0.0], 3, "arms.leader_base")
    base2 = _required_vec(
        arms.follower_base or list(DEFAULT_FOLLOWER_BASE), 3, "arms.follower_base"
    )
    model1 = _load_arm(scenario, facing_base(base1, facing=False))
    model2 = _load_arm(scenario, facing_base(base2, facing=True))
    rows = _robot_axes(scenario)
    with _key("arms.model" if rows is None else "arms.axes"):
        leader, follower = JointArm(model1, rows), JointArm(model2, rows)
    if leader.dof != dof:
        raise _bad("arms.model", f"has {leader.dof} translational task rows; expected {dof}")
    team = _team(scenario, dof, None)
    for arm_name in ("leader", "follower"):
        if getattr(init, arm_name) is None and getattr(init, f"q_{arm_name}") is None:
            raise _bad(
                f"initial.{arm_name}",
                f"missing: give the {arm_name}'s end-effector position [m] or q_{arm_name} [rad]",
            )
    states = []
    seeds: list[FloatArray] | None = None
    for arm_name, body in (("leader", leader), ("follower", follower)):
        q = _vec(getattr(init, f"q_{arm_name}"), body.nv, f"initial.q_{arm_name}")
        position = _vec(getattr(init, arm_name), dof, f"initial.{arm_name}")
        velocity = _vec(getattr(init, f"{arm_name}_velocity"), dof, f"initial.{arm_name}_velocity")
        key = f"initial.{arm_name}" if q is None else f"initial.q_{arm_name}"
        with _key(key):
            state = body.initial_state(
                q,
                position=position,
                velocity=velocity,
                seeds=None if seeds is None else [*seeds, *body.default_seeds()],
            )
        states.append(state)
        seeds = [state[: body.nv]]  # the follower mirrors the leader: start from its angles
    axes = tuple("xyz"[r] for r in leader.rows)
    return _setup(scenario, team, leader, follower, states[0], states[1], dof, axes)
