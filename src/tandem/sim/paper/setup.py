"""The ``paper`` engine's setup: a :class:`~tandem.scenario.Scenario` checked and built.

Every consistency check of a paper scenario lives here (dimensions, definiteness, the
follower gain's rules, the time grid), each problem a :class:`~tandem.errors.ScenarioError`
naming its key; :func:`build_setup` returns the controllers, the bodies and their initial
states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from tandem import _checks
from tandem._checks import FloatArray
from tandem.control import Follower, Leader, Sensor, Team
from tandem.control.gains import damping_matrix, follower_gain, gain_matrix
from tandem.errors import ScenarioError, TandemError
from tandem.scenario.base import bad_key, keyed, keyed_urdf
from tandem.scenario.paper import MODELS, Scenario
from tandem.sim.common.budget import check_budget
from tandem.sim.common.timing import MAX_SAMPLES, check_scenario_grid, on_grid

if TYPE_CHECKING:
    from tandem.sim.common.joint import JointArm
    from tandem.sim.common.point import PointArm

__all__ = ["MAX_SAMPLES", "Setup", "build_setup"]


def build_setup(scenario: Scenario) -> Setup:
    """Controllers, arms and initial states, checked; every problem is a
    :class:`ScenarioError` naming its key."""
    return _build(scenario)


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
        solver_method: the integrator the run uses: ``solver.method``, or Radau when the
            loop is too stiff for that explicit method (:mod:`tandem.sim.common.budget`).
        solver_note: why the method changed, or ``None``.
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
    solver_method: str = "DOP853"
    solver_note: str | None = None


def _vec(value: ArrayLike | None, size: int, key: str) -> FloatArray | None:
    """An optional vector of ``size`` numbers, checked under ``key``."""
    return None if value is None else _required_vec(value, size, key)


def _required_vec(value: ArrayLike, size: int, key: str) -> FloatArray:
    with keyed(key):
        return _checks.vector(value, size, key)


def _robot_axes(scenario: Scenario) -> tuple[int, ...] | None:
    """The task rows a scenario asks for (``[arms] axes``), or None for the model's own."""
    axes = scenario.arms.axes
    if axes is None:
        return None
    if not axes or len(set(axes)) != len(axes):
        raise bad_key("arms.axes", f"must name distinct world axes, got {axes}")
    return tuple(sorted("xyz".index(a) for a in axes))


def _robot_dof(scenario: Scenario) -> int:
    """The task dimensions of a joint-space model, loading nothing but the catalogue."""
    rows = _robot_axes(scenario)
    if rows is not None:
        return len(rows)
    return 2 if scenario.arms.model == "planar2" else 3


def _check_times(scenario: Scenario) -> None:
    """The time grid (:mod:`tandem.sim.common.timing`) and the delay on it; the schema
    declares each value's range."""
    check_scenario_grid(scenario.duration, scenario.control_dt)
    delay = scenario.sensor_delay
    if delay and not scenario.discrete:
        raise bad_key("sensor_delay", "needs the discrete loop: set discrete = true")
    if delay:
        on_grid("sensor_delay", delay, scenario.control_dt, "control_dt")


def _unknown_model(model: str) -> ScenarioError:
    return bad_key(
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
            raise bad_key("arms.dof", 'missing: model = "point" needs the task dimension, 1..6')
        for name in ("leader_base", "follower_base", "axes", "ee_frame", "locked_joints"):
            if getattr(arms, name) is not None:
                raise bad_key(
                    f"arms.{name}", 'only applies to joint-space arms, not model = "point"'
                )
        return arms.dof
    for name in ("leader_mass", "follower_mass"):
        if getattr(arms, name) is not None:
            raise bad_key(
                f"arms.{name}",
                f'only applies to model = "point"; the mass of {arms.model!r} comes from its model',
            )
    dof = _robot_dof(scenario)
    if arms.dof is not None and arms.dof != dof:
        raise bad_key(
            "arms.dof", f"the task of {arms.model!r} has {dof} dimensions, got {arms.dof}"
        )
    return dof


def _team(scenario: Scenario, dof: int, follower_mass: FloatArray | None) -> Team:
    lead, fol, sens = scenario.leader, scenario.follower, scenario.sensor
    with keyed("leader.kp"):
        gain_matrix(lead.kp, dof, "leader.kp")
    with keyed("leader.kv"):
        gain_matrix(lead.kv, dof, "leader.kv")
    target = _required_vec(lead.target, dof, "leader.target")
    desired = _required_vec(fol.desired_force, dof, "follower.desired_force")
    with keyed("follower.kf"):
        kf = follower_gain(fol.kf, dof, "follower.kf", unproven=fol.unproven)
    if fol.damping is not None:
        with keyed("follower.damping"):
            damping_matrix(fol.damping, dof, "follower.damping")
    null = scenario.arms.null_damping
    with keyed("sensor.stiffness"):
        gain_matrix(sens.stiffness, dof, "sensor.stiffness")
    if isinstance(sens.length, list):
        length: float | FloatArray = _required_vec(sens.length, dof, "sensor.length")
    else:
        length = float(sens.length)
    leader = Leader(lead.kp, lead.kv, target, null_damping=null)
    with keyed("follower.damping"):
        follower = Follower(kf, desired, fol.damping, null_damping=null, unproven=fol.unproven)
    with keyed("follower.kf"):
        follower.check_mass(follower_mass)
    stiffness = np.asarray(sens.stiffness, dtype=float)
    sensor = Sensor(float(stiffness) if stiffness.ndim == 0 else stiffness, length, dof=dof)
    return Team(leader, follower, sensor)


def _build(scenario: Scenario) -> Setup:
    _check_times(scenario)
    dof = _dof(scenario)
    build = _build_point if scenario.is_point else _build_arms
    return check_budget(build(scenario, dof))


def _build_point(scenario: Scenario, dof: int) -> Setup:
    from tandem.sim.common.point import ConstantMass, PointArm

    arms, init = scenario.arms, scenario.initial
    masses = []
    for name in ("leader_mass", "follower_mass"):
        value = getattr(arms, name)
        if value is None:
            raise bad_key(f"arms.{name}", 'missing: model = "point" needs D1 and D2 [kg]')
        with keyed(f"arms.{name}"):
            masses.append(_checks.spd(value, dof, f"arms.{name}"))
    team = _team(scenario, dof, masses[1])
    for name in ("q_leader", "q_follower"):
        if getattr(init, name) is not None:
            raise bad_key(
                f"initial.{name}", 'only applies to joint-space arms, not model = "point"'
            )
    bodies = (PointArm(ConstantMass(masses[0], dof)), PointArm(ConstantMass(masses[1], dof)))
    states = []
    for name, body in zip(("leader", "follower"), bodies, strict=True):
        position = getattr(init, name)
        if position is None:
            raise bad_key(f"initial.{name}", "missing: the initial end-effector position [m]")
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
    leader: PointArm | JointArm,
    follower: PointArm | JointArm,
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
    with keyed("arms.model"):
        if arms.model in MODELS:
            if arms.ee_frame is not None or arms.locked_joints is not None:
                key = "arms.ee_frame" if arms.ee_frame is not None else "arms.locked_joints"
                raise bad_key(key, f"only applies to a URDF path, not model = {arms.model!r}")
            return robots.load(arms.model, base=base)
        path = scenario.file_path(arms.model)
        if not path.is_file():
            raise _unknown_model(arms.model)
        if arms.ee_frame is None:
            raise bad_key("arms.ee_frame", "missing: a URDF model needs its end-effector frame")
    with keyed_urdf("arms.model", "arms.ee_frame"):
        return robots.from_urdf(
            path, arms.ee_frame, locked_joints=arms.locked_joints or (), base=base
        )


def _check_reachable(
    body: JointArm, position: FloatArray, state: FloatArray, key: str, what: str
) -> None:
    """Refuse a set point the arm cannot reach (it would run, fail, and exit 1)."""
    try:
        body.initial_state(None, position=position, seeds=[state[: body.nv], *body.default_seeds()])
    except (TandemError, ValueError):
        raise bad_key(
            key, f"{what}, {np.round(position, 4).tolist()} m, is out of the arm's reach"
        ) from None


def _build_arms(scenario: Scenario, dof: int) -> Setup:
    from tandem.sim.common.joint import JointArm, facing_base

    arms, init = scenario.arms, scenario.initial
    base1 = _required_vec(arms.leader_base or [0.0, 0.0, 0.0], 3, "arms.leader_base")
    base2 = _required_vec(
        arms.follower_base or list(DEFAULT_FOLLOWER_BASE), 3, "arms.follower_base"
    )
    model1 = _load_arm(scenario, facing_base(base1, facing=False))
    model2 = _load_arm(scenario, facing_base(base2, facing=True))
    rows = _robot_axes(scenario)
    with keyed("arms.model" if rows is None else "arms.axes"):
        leader, follower = JointArm(model1, rows), JointArm(model2, rows)
    if leader.dof != dof:
        raise bad_key("arms.model", f"has {leader.dof} translational task rows; expected {dof}")
    team = _team(scenario, dof, None)
    for arm_name in ("leader", "follower"):
        if getattr(init, arm_name) is None and getattr(init, f"q_{arm_name}") is None:
            raise bad_key(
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
        with keyed(key):
            state = body.initial_state(
                q,
                position=position,
                velocity=velocity,
                seeds=None if seeds is None else [*seeds, *body.default_seeds()],
            )
        states.append(state)
        seeds = [state[: body.nv]]  # the follower mirrors the leader: start from its angles
    _check_reachable(leader, team.leader.target, states[0], "leader.target", "the leader's target")
    _check_reachable(
        follower, team.follower_target, states[1], "leader.target",
        "the follower's rest point x1d + L + k_s⁻¹ F_d (eq 16)",
    )  # fmt: skip
    axes = tuple("xyz"[r] for r in leader.rows)
    return _setup(scenario, team, leader, follower, states[0], states[1], dof, axes)
