"""The ``paper`` engine: two arms joined by the sensor spring, integrated with scipy.

The plant is the paper's model (eq 1 for real arms, eq 2 for the reduced one), the
controllers are eqs 3 and 4 with the desired-force feed-forward, and the coupling is the
sensor spring: it exerts ``+F_c`` on the leader's end-effector and ``−F_c`` on the
follower's, ``F_c = k_s(x2 − x1 − L)``. In the reduced model the closed loop is exactly
eqs 7 and 8::

    D1 ẍ1 + (H1 + k_v) ẋ1 + k_p (x1 − x1d) = −(F_d − F_c)
    D2 ẍ2 + H2 ẋ2 − k_f (F_d − F_c) = F_d − F_c

Two loops:

* continuous (default): the control is a function of the state, the closed loop is one
  ODE integrated at tight tolerance, and the log is sampled every ``control_dt``;
* discrete: the controller runs every ``control_dt`` and its torques are held (zero-order
  hold) while the plant is integrated between samples; the sensor reading can then be
  delayed by a whole number of samples. This is the loop of a real controller.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from tandem._checks import FloatArray, positive, vector
from tandem.control import ArmFeedback, Team
from tandem.errors import InputError, SimulationError
from tandem.sim.log import Recorder, Trajectory
from tandem.sim.timing import sample_times, whole_multiple


class Body(Protocol):
    """One arm as the engine integrates it (a point of eq 2 or a joint-space arm of eq 1)."""

    @property
    def state_size(self) -> int: ...

    def feedback(self, state: FloatArray) -> ArmFeedback: ...

    def derivative(
        self, state: FloatArray, feedback: ArmFeedback, command: FloatArray, ee_force: FloatArray
    ) -> FloatArray: ...

    def configuration(self, state: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class Solver:
    """Integrator settings (scipy ``solve_ivp``).

    The defaults are tight enough that V is monotone to round-off along a proven run.
    """

    method: str = "DOP853"
    rtol: float = 1e-9
    atol: float = 1e-11
    divergence_limit: float = 1e6
    """The growth that is divergence: the run stops when an entry of the state grows past
    ``divergence_limit`` times the run's own scale (the largest of 1, the initial state's
    entries and the set points), not when it crosses a fixed value: a run that starts
    fast and decays has not diverged."""
    wall_budget: float = math.inf
    """[s] wall-clock time after which the run stops, its trajectory marked incomplete."""


@dataclass(frozen=True)
class Disturbance:
    """Constant forces [N] on the end-effectors that the controllers do not know about,
    in the task dimensions, world frame: for instance a payload the gravity compensation
    leaves out (``m g`` minus the modelled ``m̂ g``). ``None`` means none."""

    leader: FloatArray | None = None
    follower: FloatArray | None = None


class _Loop:
    """The closed loop of two bodies, a team and a sensor: the right-hand side."""

    def __init__(self, team: Team, leader: Body, follower: Body, disturbance: Disturbance) -> None:
        self.team = team
        self.leader = leader
        self.follower = follower
        self.split = leader.state_size
        m = team.dof
        self.d1 = (
            np.zeros(m)
            if disturbance.leader is None
            else vector(disturbance.leader, m, "disturbance.leader")
        )
        self.d2 = (
            np.zeros(m)
            if disturbance.follower is None
            else vector(disturbance.follower, m, "disturbance.follower")
        )

    def feedback(self, state: FloatArray) -> tuple[ArmFeedback, ArmFeedback]:
        return (
            self.leader.feedback(state[: self.split]),
            self.follower.feedback(state[self.split :]),
        )

    def sensor_force(self, leader: ArmFeedback, follower: ArmFeedback) -> FloatArray:
        # the states come from the integrator: no need to re-check them at every step
        return self.team.sensor.read(leader, follower)

    def derivative(
        self, state: FloatArray, commands: tuple[FloatArray, FloatArray] | None
    ) -> FloatArray:
        """``ẏ`` with the given held commands, or with the control of this state (``None``)."""
        fb1, fb2 = self.feedback(state)
        fc = self.sensor_force(fb1, fb2)
        tau1, tau2 = self.team.torques(fb1, fb2, fc) if commands is None else commands
        return np.concatenate(
            [
                self.leader.derivative(state[: self.split], fb1, tau1, fc + self.d1),
                self.follower.derivative(state[self.split :], fb2, tau2, -fc + self.d2),
            ]
        )

    def record(
        self,
        recorder: Recorder,
        t: float,
        state: FloatArray,
        reading: FloatArray | None = None,
        commands: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        fb1, fb2 = self.feedback(state)
        fc = self.sensor_force(fb1, fb2)
        reading = fc if reading is None else reading
        if commands is None:
            commands = self.team.torques(fb1, fb2, reading)
        generalised = (
            self.leader.configuration(state[: self.split]),
            self.follower.configuration(state[self.split :]),
        )
        recorder.record(t, fb1, fb2, generalised, commands, fc, reading)


class _Watch:
    """The terminal event of a run: the state grew past its limit (divergence), or the
    wall-clock budget ran out. Once out of time it is ``t_ok − t``, with ``t_ok`` the last
    time it was evaluated in time: the event's root is then the last step's start, so
    the samples up to there are kept."""

    def __init__(self, limit: float, wall_budget: float) -> None:
        self.limit = limit
        self.budget = wall_budget
        self.deadline = time.perf_counter() + wall_budget
        self.out_of_time = False
        self.t_ok = -math.inf
        self.terminal = True

    def check_clock(self) -> bool:
        """True (and latched) once the wall-clock budget has run out."""
        if not self.out_of_time and time.perf_counter() > self.deadline:
            self.out_of_time = True
        return self.out_of_time

    def __call__(self, t: float, y: FloatArray) -> float:
        if self.check_clock():
            return min(self.t_ok - t, 0.0)
        self.t_ok = max(self.t_ok, t)
        size = float(np.abs(y).max())
        return self.limit - size if math.isfinite(size) else -1.0


def _scale(team: Team, y0: FloatArray) -> float:
    """The run's own scale: the largest of 1, the initial state's entries and the set
    points (the divergence check measures growth from it)."""
    points = [np.abs(y0), np.abs(team.leader.target), np.abs(team.follower_target)]
    return max(1.0, *(float(p.max()) for p in points if p.size))


def divergence_reason(
    y0: FloatArray, y_beyond: FloatArray, split: int, limit: float, t_last: float
) -> str:
    """One sentence: which entry of the state grew past ``limit`` (in ``y_beyond``, the
    first state beyond it), from what, and where the run stopped (its last sample)."""
    index = int(np.argmax(np.nan_to_num(np.abs(y_beyond), nan=np.inf)))
    arm, local, size = (
        ("leader", index, split)
        if index < split
        else ("follower", index - split, y0.shape[0] - split)
    )
    half = size // 2
    quantity = "velocity" if local >= half else "coordinate"
    return (
        f"the state diverged: the {arm}'s {quantity} {local % half} grew from "
        f"{float(abs(y0[index])):.3g} past {limit:.3g} (the divergence limit times the run's "
        f"scale); the run stopped at t = {t_last:.6g} s"
    )


def divergence_threshold(team: Team, y0: FloatArray, factor: float) -> float:
    """The state size that is divergence: ``factor`` times the run's own scale."""
    return factor * _scale(team, y0)


def simulate(
    team: Team,
    leader: Body,
    follower: Body,
    leader_state: ArrayLike,
    follower_state: ArrayLike,
    *,
    duration: float,
    control_dt: float,
    discrete: bool = False,
    sensor_delay: float = 0.0,
    disturbance: Disturbance | None = None,
    solver: Solver | None = None,
    progress: Callable[[float], None] | None = None,
) -> Trajectory:
    """Run the closed loop of eqs 3–8 from the given initial states.

    Args:
        team: the leader, follower and sensor.
        leader, follower: the two bodies (:class:`~tandem.sim.point.PointArm` or
            :class:`~tandem.sim.joint.JointArm`).
        leader_state, follower_state: their initial states ``[q, q̇]`` (or ``[x, ẋ]``).
        duration: simulated time [s].
        control_dt: control period and log period [s].
        discrete: zero-order-hold control at ``control_dt`` instead of continuous control.
        sensor_delay: delay of the force reading [s], a multiple of ``control_dt``
            (discrete loop only).
        disturbance: forces the controllers do not compensate.
        solver: integrator settings.
        progress: called with the simulated time [s] as the run goes (an observer).

    Returns:
        The :class:`Trajectory`, sampled at :func:`sample_times`. It stops early, with
        ``diverged`` true and ``stop_reason`` saying what grew, when the state grows past
        ``solver.divergence_limit`` times its own scale; with ``stop_reason`` alone when
        ``solver.wall_budget`` runs out.

    Raises:
        GainError: a matrix ``k_f`` with a follower whose mass is not constant.
        SimulationError: the integrator failed.
    """
    solver = solver or Solver()
    # a matrix k_f keeps eq 14 only with a constant follower mass (Follower.check_mass)
    task_mass = getattr(follower, "task_mass", None)
    team.follower.check_mass(None if task_mass is None else task_mass.constant)
    loop = _Loop(team, leader, follower, disturbance or Disturbance())
    y0 = np.concatenate(
        [
            vector(leader_state, leader.state_size, "leader_state"),
            vector(follower_state, follower.state_size, "follower_state"),
        ]
    )
    times = sample_times(duration, control_dt)
    delay = positive(sensor_delay, "sensor_delay", allow_zero=True)
    if delay and not discrete:
        raise InputError("sensor_delay needs the discrete loop (discrete=True)")
    recorder = Recorder(team)
    watch = _Watch(divergence_threshold(team, y0, solver.divergence_limit), solver.wall_budget)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if discrete:
            stop = _run_discrete(
                loop, recorder, y0, times, control_dt, delay, solver, watch, progress
            )
        else:
            stop = _run_continuous(loop, recorder, y0, times, solver, watch, progress)
        if stop is None:
            return recorder.trajectory()
        t_last = recorder.last_time
        if watch.out_of_time:
            reason = (
                f"stopped at t = {t_last:.6g} s: the wall-clock budget of {watch.budget:g} s "
                "ran out"
            )
            return recorder.trajectory(stop_reason=reason)
        reason = divergence_reason(y0, stop[1], loop.split, watch.limit, t_last)
        return recorder.trajectory(diverged=True, stop_reason=reason)


def _run_continuous(
    loop: _Loop,
    recorder: Recorder,
    y0: FloatArray,
    times: FloatArray,
    solver: Solver,
    watch: _Watch,
    progress: Callable[[float], None] | None = None,
) -> tuple[float, FloatArray] | None:
    """None when the run reached its end, else the time and state where it stopped."""

    def rhs(t: float, y: FloatArray) -> FloatArray:
        if progress is not None:
            progress(t)
        return loop.derivative(y, None)

    sol = solve_ivp(
        rhs,
        (float(times[0]), float(times[-1])),
        y0,
        method=solver.method,
        t_eval=times,
        rtol=solver.rtol,
        atol=solver.atol,
        events=watch,
    )
    if sol.status == -1:
        raise SimulationError(f"the integrator failed: {sol.message}")
    for k in range(sol.t.shape[0]):
        loop.record(recorder, float(sol.t[k]), sol.y[:, k])
    if sol.status != 1:
        return None
    return float(sol.t_events[0][0]), np.asarray(sol.y_events[0][0], dtype=float)


def _run_discrete(
    loop: _Loop,
    recorder: Recorder,
    y0: FloatArray,
    times: FloatArray,
    control_dt: float,
    delay: float,
    solver: Solver,
    watch: _Watch,
    progress: Callable[[float], None] | None = None,
) -> tuple[float, FloatArray] | None:
    lag = whole_multiple(delay, control_dt)
    if lag is None:
        raise InputError(
            f"sensor_delay ({delay} s) must be a multiple of control_dt ({control_dt} s)"
        )
    readings: deque[FloatArray] = deque(maxlen=lag + 1)
    state = y0
    for k, t in enumerate(times):
        fb1, fb2 = loop.feedback(state)
        fc = loop.sensor_force(fb1, fb2)
        if not readings:
            readings.extend([fc] * (lag + 1))
        else:
            readings.append(fc)
        reading = readings[0]
        commands = loop.team.torques(fb1, fb2, reading)
        loop.record(recorder, float(t), state, reading, commands)
        if progress is not None:
            progress(float(t))
        if k + 1 == times.shape[0]:
            break
        if watch.check_clock():  # out of time (between samples)
            return float(t), state
        sol = solve_ivp(
            lambda _t, y, u=commands: loop.derivative(y, u),
            (float(t), float(times[k + 1])),
            state,
            method=solver.method,
            rtol=solver.rtol,
            atol=solver.atol,
            events=watch,
        )
        if sol.status == -1:
            raise SimulationError(f"the integrator failed at t = {t:.6g} s: {sol.message}")
        if sol.status == 1:
            return float(sol.t_events[0][0]), np.asarray(sol.y_events[0][0], dtype=float)
        state = sol.y[:, -1]
    return None
