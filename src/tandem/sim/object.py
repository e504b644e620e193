"""The ``paper`` engine with an object: N arms, each holding it through its own wrist spring.

The plant (a star; docs/stability.md): arm k is a point of eq 2 or a joint-space arm of
eq 1 (:mod:`tandem.sim.point`, :mod:`tandem.sim.joint`); the object is the linear body

    Do ÿ = w − Σ_k G_k F_k,        F_k = K_s,k (G_kᵀ y + ℓ_k − x_k)

with coordinates y (the reference point's position, and small rotations on rotational
task axes), constant inertia Do, load w, the grasp maps G_k (eq 29's W_k on the task
axes) and the rest offsets ℓ_k (the grasp points). ``F_k`` is the wrench the object
exerts on end-effector k, which arm k's sensor reads. The controller is an
:class:`~tandem.control.ObjectTeam`; its desired wrenches are recomputed from the state
at every evaluation of the right-hand side (the continuous loop; the engine has no
discrete form for the star). Integrated with scipy's ``solve_ivp``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from tandem._checks import FloatArray
from tandem.control import ArmFeedback, self_motion
from tandem.control.object_team import ObjectTeam
from tandem.errors import SimulationError
from tandem.sim.joint import JointArm
from tandem.sim.paper import Solver
from tandem.sim.point import ConstantMass, PointArm
from tandem.sim.timing import sample_times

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
        diverged: the run stopped early because the state blew up.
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


def _feedback(body: Any, state: FloatArray) -> tuple[ArmFeedback, FloatArray]:
    """An arm's feedback and its bias ``B = C q̇ + G`` at q̈ = 0 [N m] (eq 32)."""
    if isinstance(body, JointArm):
        q, qd = state[: body.nv], state[body.nv :]
        dyn = body.arm.dynamics(q, qd)
        return ArmFeedback.from_dynamics(dyn, qd, body.rows), np.asarray(dyn.bias)
    fb = body.feedback(state)
    if isinstance(body.task_mass, ConstantMass):
        return fb, np.zeros(body.dof)
    return fb, body.task_mass.coriolis(fb.position, fb.velocity) @ fb.velocity


class _StarLoop:
    def __init__(self, team: ObjectTeam, bodies: Sequence[Any], body: ObjectBody) -> None:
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
) -> StarTrajectory:
    """Run the star (N arms and the object) from the given initial states.

    Args:
        team: the controller.
        bodies: one body per arm, leader first. states: their ``[q, q̇]``.
        body: the object. object_state: ``[y, ẏ]`` (2n).
        duration, control_dt: simulated time and log period [s].
        solver: the integrator's settings. progress: called with the simulated time [s].

    Raises:
        SimulationError: the integrator failed.
    """
    solver = solver or Solver()
    loop = _StarLoop(team, bodies, body)
    y0 = np.concatenate([*(np.asarray(s, dtype=float) for s in states), object_state])
    times = sample_times(duration, control_dt)

    def rhs(t: float, y: FloatArray) -> FloatArray:
        if progress is not None:
            progress(t)
        return loop.derivative(y)

    def blown(t: float, y: FloatArray) -> float:
        return solver.divergence_limit - float(np.abs(y).max())

    blown.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(
        rhs, (float(times[0]), float(times[-1])), y0, method=solver.method, t_eval=times,
        rtol=solver.rtol, atol=solver.atol, events=blown,
    )  # fmt: skip
    if sol.status == -1:
        raise SimulationError(f"the integrator failed: {sol.message}")
    return _record(loop, sol.t, sol.y.T, diverged=sol.status == 1)


def _record(
    loop: _StarLoop, t: FloatArray, states: FloatArray, *, diverged: bool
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
    )
