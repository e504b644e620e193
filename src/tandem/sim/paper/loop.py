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
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, positive, vector
from tandem.control import ArmFeedback, Team
from tandem.errors import InputError
from tandem.sim.common.timing import sample_times, whole_multiple
from tandem.sim.common.watch import Watch, grew, out_of_time, run_scale, solve_watched
from tandem.sim.paper.log import Recorder, Trajectory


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


class ClosedLoop:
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


def _scale(team: Team, y0: FloatArray) -> float:
    """The run's own scale (:func:`tandem.sim.common.watch.run_scale`) with the two set points."""
    return run_scale(y0, team.leader.target, team.follower_target)


def divergence_reason(
    y0: FloatArray, y_beyond: FloatArray, split: int, limit: float, t_last: float
) -> str:
    """:func:`tandem.sim.common.watch.grew` for two arms: ``split`` is the leader's state size."""

    def name(index: int) -> str:
        arm, local, size = (
            ("leader", index, split)
            if index < split
            else ("follower", index - split, y0.shape[0] - split)
        )
        return f"the {arm}'s {state_entry(local, size)}"

    return grew(y0, y_beyond, limit, t_last, name)


def state_entry(index: int, size: int) -> str:
    """What entry ``index`` of a body's state ``[q, q̇]`` of ``size`` is: "coordinate 1",
    "velocity 0"."""
    half = size // 2
    return f"{'velocity' if index >= half else 'coordinate'} {index % half}"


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
        leader, follower: the two bodies (:class:`~tandem.sim.common.point.PointArm` or
            :class:`~tandem.sim.common.joint.JointArm`).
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
    loop = ClosedLoop(team, leader, follower, disturbance or Disturbance())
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
    watch = Watch(divergence_threshold(team, y0, solver.divergence_limit), solver.wall_budget)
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
            return recorder.trajectory(stop_reason=out_of_time(t_last, watch.budget))
        reason = divergence_reason(y0, stop[1], loop.split, watch.limit, t_last)
        return recorder.trajectory(diverged=True, stop_reason=reason)


def _run_continuous(
    loop: ClosedLoop,
    recorder: Recorder,
    y0: FloatArray,
    times: FloatArray,
    solver: Solver,
    watch: Watch,
    progress: Callable[[float], None] | None = None,
) -> tuple[float, FloatArray] | None:
    """None when the run reached its end, else the time and state where it stopped."""

    def rhs(t: float, y: FloatArray) -> FloatArray:
        if progress is not None:
            progress(t)
        return loop.derivative(y, None)

    span = (float(times[0]), float(times[-1]))
    sol, stop = solve_watched(rhs, span, y0, solver, watch, t_eval=times)
    for k in range(sol.t.shape[0]):
        loop.record(recorder, float(sol.t[k]), sol.y[:, k])
    return stop


def _run_discrete(
    loop: ClosedLoop,
    recorder: Recorder,
    y0: FloatArray,
    times: FloatArray,
    control_dt: float,
    delay: float,
    solver: Solver,
    watch: Watch,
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

        def held(
            _t: float, y: FloatArray, u: tuple[FloatArray, FloatArray] = commands
        ) -> FloatArray:
            return loop.derivative(y, u)

        sol, stop = solve_watched(
            held,
            (float(t), float(times[k + 1])),
            state,
            solver,
            watch,
            where=f" at t = {t:.6g} s",
        )
        if stop is not None:
            return stop
        state = sol.y[:, -1]
    return None
