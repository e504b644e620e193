"""The N-arm ``paper`` setup: a :class:`~tandem.scenario.paper.TeamScenario` checked and built.

Every consistency check of an N-arm file lives here, each problem a
:class:`~tandem.errors.ScenarioError` naming its key (``arms[2].kf``, ``arms[1].grasp``,
...); :func:`build_star` returns the team, the bodies, the object and their initial
states, built once per scenario and kept on it. Desired wrenches given by hand that do not
balance the load are allowed (the wrong-payload study) with an :class:`ImbalanceWarning`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tandem import _checks
from tandem._checks import FloatArray
from tandem._resources import fits_in_memory
from tandem.control import Follower, Leader
from tandem.control.gains import damping_matrix, follower_gain, gain_matrix
from tandem.control.object_team import AXES, ObjectTeam
from tandem.scenario.base import bad_key, keyed
from tandem.scenario.paper import MODELS, TeamScenario
from tandem.sim.common import budget as paper_budget
from tandem.sim.common.budget import SMALL_LOG_BYTES, Rate, bytes_per_sample
from tandem.sim.common.timing import check_scenario_grid
from tandem.sim.star.loop import ObjectBody

__all__ = ["ImbalanceWarning", "StarSetup", "build_star"]


class ImbalanceWarning(UserWarning):
    """Hand-given desired wrenches that do not sum to the load (allowed: a limits study)."""


@dataclass(frozen=True)
class StarSetup:
    """What an N-arm scenario becomes.

    Attributes:
        scenario: the scenario it came from. team: the controller.
        bodies: one body per arm, leader first. states: their initial ``[q, q̇]``.
        object: the object's model. object_state: ``[y(0), ẏ(0)]``.
        axes: the task axes. imbalance: ``w − Σ_k G_k F_d,k`` at the start [N (, N m)].
    """

    scenario: TeamScenario
    team: ObjectTeam
    bodies: tuple[Any, ...]
    states: tuple[FloatArray, ...]
    object: ObjectBody
    object_state: FloatArray
    axes: tuple[str, ...]
    imbalance: FloatArray

    @property
    def order(self) -> list[int]:
        """The arms' indices in the file, in the order of :attr:`bodies` (leader first)."""
        arms = self.scenario.arms
        return _order(len(arms), next(k for k, arm in enumerate(arms) if arm.role == "leader"))


def _order(count: int, lead: int) -> list[int]:
    """The leader first, then the followers in file order."""
    return [lead] + [k for k in range(count) if k != lead]


def build_star(scenario: TeamScenario) -> StarSetup:
    """The checked setup of an N-arm scenario."""
    return _build(scenario)


def _vector(value: ArrayLike, size: int, key: str) -> FloatArray:
    with keyed(key):
        return _checks.vector(value, size, key)


def _check_times(scenario: TeamScenario) -> None:
    """The time grid (:mod:`tandem.sim.common.timing`); the schema declares each value's
    range."""
    check_scenario_grid(scenario.duration, scenario.control_dt)


def _roles(scenario: TeamScenario) -> int:
    """The leader's index; the checks of the team's shape."""
    arms = scenario.arms
    if len(arms) < 2:
        raise bad_key(
            "arms", f"needs one leader and at least one follower: got {len(arms)} [[arms]] entries"
        )
    leaders = [k for k, arm in enumerate(arms) if arm.role == "leader"]
    if not leaders:
        raise bad_key("arms[0].role", 'no arm has role = "leader": exactly one must lead')
    if len(leaders) > 1:
        raise bad_key(
            f"arms[{leaders[1]}].role",
            f"two leaders (arms[{leaders[0]}] and arms[{leaders[1]}]): exactly one must lead",
        )
    kinds = {arm.model == "point" for arm in arms}
    if len(kinds) > 1:
        first = arms[0].model == "point"
        mixed = next(k for k, arm in enumerate(arms) if (arm.model == "point") != first)
        raise bad_key(f"arms[{mixed}].model", "point models and joint-space arms do not mix")
    for k, arm in enumerate(arms):
        if arm.model not in MODELS and not arm.model.lower().endswith(".urdf"):
            raise bad_key(
                f"arms[{k}].model",
                f"unknown model {arm.model!r}: use one of {', '.join(MODELS)} or a .urdf path",
            )
        unused = ("kf", "damping") if arm.role == "leader" else ("kp", "kv", "target")
        for name in unused:
            if getattr(arm, name) is not None:
                raise bad_key(f"arms[{k}].{name}", f"does not apply to a {arm.role}")
    return leaders[0]


def _axes(scenario: TeamScenario) -> tuple[str, ...]:
    point = scenario.is_point
    if scenario.axes is not None:
        axes = tuple(scenario.axes)
        if not axes or len(set(axes)) != len(axes) or list(axes) != sorted(axes, key=AXES.index):
            raise bad_key("axes", f"must name distinct axes in the order {' '.join(AXES)}")
        if not point and any(a.startswith("r") for a in axes):
            raise bad_key("axes", "joint-space arms take translational axes only (x, y, z)")
        if scenario.dof is not None and scenario.dof != len(axes):
            raise bad_key("dof", f"disagrees with axes ({len(axes)} axes)")
        return axes
    if point:
        if scenario.dof is None:
            raise bad_key("dof", "missing: point models need the task dimension, 1..6")
        return AXES[: scenario.dof]
    if all(arm.model == "planar2" for arm in scenario.arms):
        return ("x", "z")
    return ("x", "y", "z")


def _object(
    scenario: TeamScenario, axes: tuple[str, ...], order: list[int]
) -> tuple[ObjectBody, FloatArray, FloatArray, FloatArray]:
    """The object's model, its initial state, the grasp offsets (N, 3) and m̂ g (n,)."""
    obj, n = scenario.object, len(axes)
    mass = obj.mass
    size = np.asarray(obj.size, dtype=float)
    if obj.inertia is None:
        a, b, c = size
        inertia = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12.0
    else:
        with keyed("object.inertia"):
            raw = np.asarray(obj.inertia, dtype=float)
            inertia = _checks.spd(np.diag(raw) if raw.ndim == 1 else raw, 3, "object.inertia")
    full = np.zeros((6, 6))
    full[:3, :3] = mass * np.eye(3)
    full[3:, 3:] = inertia
    rows = [AXES.index(a) for a in axes]
    gravity = np.asarray(obj.gravity, dtype=float)
    arms = [scenario.arms[k] for k in order]
    offsets = np.array([scenario.arms[k].grasp for k in order], dtype=float)
    for k, offset in zip(order, offsets, strict=True):
        if (np.abs(offset) > 0.5 * size * (1.0 + 1e-9)).any():
            raise bad_key(
                f"arms[{k}].grasp",
                f"{offset.tolist()} m lies outside the object (a box of {size.tolist()} m "
                "about its centre of mass)",
            )
    believed = mass if scenario.load.mass is None else scenario.load.mass
    weight = np.concatenate([gravity, np.zeros(3)])[rows]
    rest = np.zeros((len(arms), n))
    for i, axis in enumerate(axes):
        if not axis.startswith("r"):
            rest[:, i] = offsets[:, AXES.index(axis)]
    stiffness = []
    for k, arm in zip(order, arms, strict=True):
        with keyed(f"arms[{k}].stiffness"):
            stiffness.append(gain_matrix(arm.stiffness, n, f"arms[{k}].stiffness"))
    body = ObjectBody(full[np.ix_(rows, rows)], mass * weight, rest, np.array(stiffness))
    y0 = np.zeros(n) if obj.position is None else _vector(obj.position, n, "object.position")
    v0 = np.zeros(n) if obj.velocity is None else _vector(obj.velocity, n, "object.velocity")
    return body, np.concatenate([y0, v0]), offsets, believed * weight


def _controllers(scenario: TeamScenario, order: list[int], n: int) -> tuple[Leader, list[Follower]]:
    index = order[0]
    leader_entry = scenario.arms[index]
    for name in ("kp", "kv", "target"):
        if getattr(leader_entry, name) is None:
            raise bad_key(f"arms[{index}].{name}", "missing: the leader needs kp, kv and target")
    for name in ("kp", "kv"):
        with keyed(f"arms[{index}].{name}"):
            gain_matrix(getattr(leader_entry, name), n, f"arms[{index}].{name}")
    assert leader_entry.kp is not None and leader_entry.kv is not None
    assert leader_entry.target is not None  # all three checked above
    target = _vector(leader_entry.target, n, f"arms[{index}].target")
    leader = Leader(
        leader_entry.kp, leader_entry.kv, target, null_damping=leader_entry.null_damping
    )
    followers = []
    for k in order[1:]:
        arm = scenario.arms[k]
        if arm.kf is None:
            raise bad_key(f"arms[{k}].kf", "missing: a follower needs its force gain kf (> −1)")
        with keyed(f"arms[{k}].kf"):
            follower_gain(arm.kf, n, f"arms[{k}].kf", unproven=scenario.unproven)
        if arm.damping is not None:
            with keyed(f"arms[{k}].damping"):
                damping_matrix(arm.damping, n, f"arms[{k}].damping")
        with keyed(f"arms[{k}].kf"):
            followers.append(
                Follower(arm.kf, np.zeros(n), arm.damping, null_damping=arm.null_damping,
                         unproven=scenario.unproven)
            )  # fmt: skip
    return leader, followers


def _check_memory(scenario: TeamScenario, bodies: list[Any], n: int) -> None:
    """Refuse a run whose log would not fit in memory (:mod:`tandem.sim.common.budget`)."""
    samples = scenario.duration / scenario.control_dt + 1.0
    joints = max(int(getattr(b, "nv", n)) for b in bodies)
    # a two-arm sample's worth per pair of arms (measured: 3.5 kB for three point arms)
    needed = samples * 0.5 * len(bodies) * bytes_per_sample(n, joints)
    problem = None if needed < SMALL_LOG_BYTES else fits_in_memory(needed)
    if problem is not None:
        raise bad_key("duration", f"{problem}; shorten the run or lengthen control_dt")


def _check_time(
    scenario: TeamScenario, order: list[int], bodies: list[Any], states: list[FloatArray],
    body: ObjectBody, team: ObjectTeam,
) -> None:  # fmt: skip
    """Refuse a star loop too stiff to finish (:mod:`tandem.sim.common.budget`'s rates:
    each wrist's spring over its arm's and the object's mass, the leader's gains)."""
    from tandem.sim.star.loop import StarLoop

    big = paper_budget._largest
    rates: list[Rate] = []
    m_object = float(scenario.object.mass)
    for slot, k in enumerate(order):
        arm = scenario.arms[k]
        mass = paper_budget._smallest(paper_budget._task_mass(bodies[slot], states[slot]))
        key = f"arms[{k}].mass" if arm.model == "point" else f"arms[{k}].model"
        spring = big(np.asarray(arm.stiffness, dtype=float))
        gain = 1.0 + abs(float(arm.kf or 0.0))
        over = paper_budget._ratio(gain * spring, mass) + paper_budget._ratio(spring, m_object)
        rates.append(Rate(f"arms[{k}].stiffness", float(np.sqrt(over)), True, spring, mass, key))
        for name, value in (("kp", arm.kp), ("kv", arm.kv), ("damping", arm.damping)):
            if value is not None:
                c = big(np.asarray(value, dtype=float))
                rate = paper_budget._ratio(c, mass)
                rate = float(np.sqrt(rate)) if name == "kp" else rate
                rates.append(Rate(f"arms[{k}].{name}", rate, name == "kp", c, mass, key))
    rates.sort(key=lambda r: -r.value)
    samples = scenario.duration / scenario.control_dt + 1.0
    steps = paper_budget.steps_needed(rates, scenario.duration, scenario.solver.method)
    loop = StarLoop(team, bodies, body)
    y0 = np.concatenate([*states, np.zeros(2 * team.dof)])
    rhs = paper_budget.rhs_seconds(lambda: loop.derivative(y0))
    calls = paper_budget.calls_per_step(scenario.solver.method, int(y0.shape[0]))
    logging = samples * 3.0 * rhs
    with np.errstate(over="ignore"):
        seconds = float(logging + np.float64(steps) * calls * rhs)
    paper_budget.refuse_over_budget(
        rates, seconds, logging, scenario.wall_budget, scenario.solver.method, steps, samples
    )


def _build(scenario: TeamScenario) -> StarSetup:
    _check_times(scenario)
    lead = _roles(scenario)
    axes = _axes(scenario)
    n = len(axes)
    order = _order(len(scenario.arms), lead)
    body, object_state, offsets, believed = _object(scenario, axes, order)
    leader, followers = _controllers(scenario, order, n)
    desired = scenario.load.desired_wrenches
    if desired is not None:
        rows = np.asarray(desired, dtype=float)
        if rows.shape != (len(order), n):
            raise bad_key(
                "load.desired_wrenches",
                f"must be {len(order)} lists of {n} numbers (one per arm, leader first)",
            )
    team = ObjectTeam(leader, followers, axes, offsets, believed, None if desired is None else rows)
    from tandem.sim.star.bodies import arm_bodies

    bodies, states = arm_bodies(scenario, order, axes, team, body, object_state)
    _check_memory(scenario, list(bodies), n)
    _check_time(scenario, order, list(bodies), list(states), body, team)
    imbalance = np.zeros(n)
    if team.fixed is not None:
        imbalance = team.imbalance(team.fixed, body.load)
        size = float(np.abs(imbalance).max())
        if size > 1e-9 * max(1.0, float(np.abs(body.load).max())):
            warnings.warn(
                f"load.desired_wrenches: they do not balance the load: w − Σ G_k F_d,k = "
                f"{np.round(imbalance, 6).tolist()} (the load-balance work term will not vanish)",
                ImbalanceWarning,
                stacklevel=2,
            )
    return StarSetup(
        scenario, team, tuple(bodies), tuple(states), body, object_state, axes, imbalance
    )
