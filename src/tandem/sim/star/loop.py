"""The ``paper`` engine with an object: N arms, each holding it through its own wrist spring.

The plant (a star; docs/stability.md): arm k is a point of eq 2 or a joint-space arm of
eq 1 (:mod:`tandem.sim.common.point`, :mod:`tandem.sim.common.joint`); the object is the linear body

    Do ÿ = w − Σ_k G_k F_k,        F_k = K_s,k (G_kᵀ y + ℓ_k − x_k)

with coordinates y (the reference point's position, and small rotations on rotational
task axes), constant inertia Do, load w, the grasp maps G_k (eq 29's W_k on the task
axes) and the rest offsets ℓ_k (the grasp points). ``F_k`` is the wrench the object
exerts on end-effector k, which arm k's sensor reads. The controller is an
:class:`~tandem.control.ObjectTeam`; its desired wrenches are recomputed from the state
at every evaluation of the right-hand side (the continuous loop; the engine has no
discrete form for the star). Integrated with scipy's ``solve_ivp``, under the two-arm
engine's watch (:mod:`tandem.sim.common.watch`): the run stops when the state grows past
``Solver.divergence_limit`` times its own scale, or when ``Solver.wall_budget`` runs out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray
from tandem.control import ArmFeedback, self_motion
from tandem.control.object_team import ObjectTeam
from tandem.sim.common.joint import JointArm
from tandem.sim.common.point import ConstantMass, PointArm
from tandem.sim.common.timing import sample_times
from tandem.sim.common.watch import Watch, grew, out_of_time, run_scale, solve_watched
from tandem.sim.paper.loop import Solver, state_entry

__all__ = ["ObjectBody", "StarTrajectory", "simulate_star"]


@dataclass(frozen=True)
class ObjectBody:
    """The carried object in the task coordinates (the linear model of the module docstring).

    Attributes:
        mass: Do (n, n) [kg (, kg m²)], SPD.
        load: w (n,) [N (, N m)], the true load (m g on the task axes).
        rest: ℓ_k (N, n) [m], the grasp points from the reference point (0 on
            rotational axes).
        stiffness: K_s,k (N, n, n) [N/m (, N m/rad)].
    """

    mass: FloatArray
    load: FloatArray
    rest: FloatArray
    stiffness: FloatArray


@dataclass(frozen=True)
class StarTrajectory:
    """A star run sampled every ``control_dt``: arms on axis 1, task dimension last.

    Attributes:
        t: (T,) [s]. x, v: end-effector positions [m] and velocities [m/s] (T, N, n).
        q, qd, tau: per arm, (T, nv_k): joint angles (x for a point), rates, commands.
        forces: ``F_k`` (T, N, n) [N]. desired: ``F_d,k`` (T, N, n) [N].
        desired_rate: ``Ḟ_d,k`` (T, N, n) [N/s]. shares: θ_k (T, N) (NaN if by hand).
        y, ydot: the object's coordinates and rates (T, n).
        kinetic: ``½ q̇kᵀ Dk q̇k`` (T, N) [J]. self_motion: per arm ``N q̇`` (T, nv_k).
        diverged: the run stopped early because the state grew without bound.
        stop_reason: why the run stopped early (what grew, or the wall-clock budget), or
            None when it reached its end.
    """

    t: FloatArray
    x: FloatArray
    v: FloatArray
    q: list[FloatArray]
    qd: list[FloatArray]
    tau: list[FloatArray]
    forces: FloatArray
    desired: FloatArray
    desired_rate: FloatArray
    shares: FloatArray
    y: FloatArray
    ydot: FloatArray
    kinetic: FloatArray
    self_motion: list[FloatArray]
    diverged: bool = False
    stop_reason: str | None = None


def _feedback(body: PointArm | JointArm, state: FloatArray) -> tuple[ArmFeedback, FloatArray]:
    """An arm's feedback and its bias ``B = C q̇ + G`` at q̈ = 0 [N m] (eq 32)."""
    if isinstance(body, JointArm):
        q, qd = state[: body.nv], state[body.nv :]
        dyn = body.arm.dynamics(q, qd)
        return ArmFeedback.from_dynamics(dyn, qd, body.rows), np.asarray(dyn.bias)
    fb = body.feedback(state)
    if isinstance(body.task_mass, ConstantMass):
        return fb, np.zeros(body.dof)
    return fb, body.task_mass.coriolis(fb.position, fb.velocity) @ fb.velocity


class StarLoop:
    def __init__(
        self, team: ObjectTeam, bodies: Sequence[PointArm | JointArm], body: ObjectBody
    ) -> None:
        self.team, self.bodies, self.object = team, list(bodies), body
        sizes = [b.state_size for b in self.bodies]
        self.starts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n = team.dof
        self.mass_inverse = np.linalg.inv(body.mass)

    def split(self, state: FloatArray) -> tuple[list[FloatArray], FloatArray, FloatArray]:
        arms = [state[a:b] for a, b in zip(self.starts[:-1], self.starts[1:], strict=True)]
        tail = state[self.starts[-1] :]
        return arms, tail[: self.n], tail[self.n :]

    def evaluate(self, state: FloatArray) -> dict[str, Any]:
        arms, y, ydot = self.split(state)
        pairs = [_feedback(b, s) for b, s in zip(self.bodies, arms, strict=True)]
        fbs = [p[0] for p in pairs]
        grasp = np.einsum("kji,j->ki", self.team.grasp, y) + self.object.rest  # G_kᵀ y + ℓ_k
        positions = np.array([fb.position for fb in fbs])
        forces = np.einsum("kij,kj->ki", self.object.stiffness, grasp - positions)
        desired, shares = self.team.desired_wrenches(fbs, [p[1] for p in pairs])
        torques = self.team.torques(fbs, forces, desired)
        return {
            "arms": arms, "fbs": fbs, "y": y, "ydot": ydot, "forces": forces,
            "desired": desired, "shares": shares, "torques": torques,
        }  # fmt: skip

    def derivative(self, state: FloatArray) -> FloatArray:
        e = self.evaluate(state)
        parts = [
            b.derivative(s, fb, tau, f)
            for b, s, fb, tau, f in zip(
                self.bodies, e["arms"], e["fbs"], e["torques"], e["forces"], strict=True
            )
        ]
        pushed = np.einsum("kij,kj->i", self.team.grasp, e["forces"])
        parts.append(e["ydot"])
        parts.append(self.mass_inverse @ (self.object.load - pushed))
        return np.concatenate(parts)

    def desired_rate(self, state: FloatArray, step: float = 1e-6) -> FloatArray:
        """``Ḟ_d,k`` by a central difference along the state's own derivative."""
        if self.team.fixed is not None:
            return np.zeros((self.team.arms, self.n))
        rate = self.derivative(state)
        scale = step / max(1.0, float(np.abs(rate).max()))
        ahead = self.evaluate(state + scale * rate)["desired"]
        behind = self.evaluate(state - scale * rate)["desired"]
        return (ahead - behind) / (2.0 * scale)


def simulate_star(
    team: ObjectTeam,
    bodies: Sequence[PointArm | JointArm],
    states: Sequence[ArrayLike],
    body: ObjectBody,
    object_state: ArrayLike,
    *,
    duration: float,
    control_dt: float,
    solver: Solver | None = None,
    progress: Callable[[float], None] | None = None,
    names: Sequence[str] | None = None,
) -> StarTrajectory:
    """Run the star (N arms and the object) from the given initial states.

    Args:
        team: the controller.
        bodies: one body per arm, leader first. states: their ``[q, q̇]``.
        body: the object. object_state: ``[y, ẏ]`` (2n).
        duration, control_dt: simulated time and log period [s].
        solver: the integrator's settings. progress: called with the simulated time [s].
        names: what to call each arm when its state grows (default ``arm 1``, …).

    Returns:
        The :class:`StarTrajectory`, sampled at :func:`sample_times`. It stops early, with
        ``diverged`` true and ``stop_reason`` saying what grew, when the state grows past
        ``solver.divergence_limit`` times its own scale (the largest of 1, the initial
        state's entries and the leader's target); with ``stop_reason`` alone when
        ``solver.wall_budget`` runs out.

    Raises:
        SimulationError: the integrator failed.
    """
    solver = solver or Solver()
    loop = StarLoop(team, bodies, body)
    y0 = np.concatenate([*(np.asarray(s, dtype=float) for s in states), object_state])
    times = sample_times(duration, control_dt)
    limit = solver.divergence_limit * run_scale(y0, team.leader.target)
    watch = Watch(limit, solver.wall_budget)

    def rhs(t: float, y: FloatArray) -> FloatArray:
        if progress is not None:
            progress(t)
        return loop.derivative(y)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        span = (float(times[0]), float(times[-1]))
        sol, stop = solve_watched(rhs, span, y0, solver, watch, t_eval=times)
        if stop is None:
            return _record(loop, sol.t, sol.y.T)
        if watch.out_of_time:
            reason = out_of_time(float(sol.t[-1]), watch.budget)
            return _record(loop, sol.t, sol.y.T, stop_reason=reason)
        labels = list(names) if names is not None else [f"arm {k + 1}" for k in range(len(bodies))]
        reason = grew(y0, stop[1], limit, float(sol.t[-1]), _namer(loop, labels))
        return _record(loop, sol.t, sol.y.T, diverged=True, stop_reason=reason)


def _namer(loop: StarLoop, labels: Sequence[str]) -> Callable[[int], str]:
    """What entry ``index`` of the star's state is: an arm's coordinate or velocity, or
    the object's."""

    def name(index: int) -> str:
        arm = int(np.searchsorted(loop.starts, index, side="right")) - 1
        if arm < len(labels):
            size = int(loop.starts[arm + 1] - loop.starts[arm])
            return f"{labels[arm]}'s {state_entry(index - int(loop.starts[arm]), size)}"
        local = index - int(loop.starts[-1])
        return f"the object's {state_entry(local, 2 * loop.n)}"

    return name


def _record(
    loop: StarLoop,
    t: FloatArray,
    states: FloatArray,
    *,
    diverged: bool = False,
    stop_reason: str | None = None,
) -> StarTrajectory:
    rows: dict[str, list[Any]] = {}
    for state in states:
        e = loop.evaluate(state)
        fbs = e["fbs"]
        values = {
            "x": [fb.position for fb in fbs],
            "v": [fb.velocity for fb in fbs],
            "q": [b.configuration(s) for b, s in zip(loop.bodies, e["arms"], strict=True)],
            "qd": [fb.joint_velocity for fb in fbs],
            "tau": e["torques"],
            "forces": e["forces"],
            "desired": e["desired"],
            "desired_rate": loop.desired_rate(state),
            "shares": e["shares"],
            "y": e["y"],
            "ydot": e["ydot"],
            "kinetic": [0.5 * fb.joint_velocity @ fb.mass @ fb.joint_velocity for fb in fbs],
            "self_motion": [self_motion(fb) for fb in fbs],
        }
        for key, value in values.items():
            rows.setdefault(key, []).append(value)
    arms = loop.team.arms

    def per_arm(key: str) -> list[FloatArray]:
        return [np.array([row[k] for row in rows[key]]) for k in range(arms)]

    return StarTrajectory(
        t=np.asarray(t),
        x=np.array(rows["x"]),
        v=np.array(rows["v"]),
        q=per_arm("q"),
        qd=per_arm("qd"),
        tau=per_arm("tau"),
        forces=np.array(rows["forces"]),
        desired=np.array(rows["desired"]),
        desired_rate=np.array(rows["desired_rate"]),
        shares=np.array(rows["shares"]),
        y=np.array(rows["y"]),
        ydot=np.array(rows["ydot"]),
        kinetic=np.array(rows["kinetic"]),
        self_motion=per_arm("self_motion"),
        diverged=diverged,
        stop_reason=stop_reason,
    )
