"""What a ``paper`` run will cost, estimated before it starts: memory, wall time, numbers.

* **Memory.** The log keeps every control sample: about :func:`bytes_per_sample` bytes
  each, through the recorder, the results' columns and the CSV text. A run whose log
  would not fit in :data:`tandem._resources.MEMORY_FRACTION` of the free memory is
  refused, naming ``duration`` and the memory it would need.
* **Time.** The closed loop's fastest rates [1/s] follow from its gains and masses: an
  oscillation ``ω = √(k/m)`` (``leader.kp``, ``sensor.stiffness``) and a decay
  ``σ = c/m`` (``leader.kv``, ``follower.damping``), with ``m`` the smallest task-space
  mass (eq 2's D). An explicit method (DOP853, RK45, RK23) needs steps of about
  ``1/max(ω, σ)``; an implicit one (Radau, BDF, LSODA) still resolves every oscillation
  (``1/ω``) but not a fast decay. The wall time is that many steps times the measured
  cost of one right-hand side. A run that would take more than twice its
  ``wall_budget`` with an explicit method but fits with Radau runs with Radau, saying
  so; one that fits with neither is refused, naming the key that sets the fastest rate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from tandem._checks import FloatArray
from tandem._resources import fits_in_memory
from tandem.scenario.base import (
    MAX_MAGNITUDE,
    MIN_MAGNITUDE,
    ScenarioFile,
    bad_key,
    magnitude_problem,
)

if TYPE_CHECKING:
    from tandem.sim.common.joint import JointArm
    from tandem.sim.common.point import PointArm
    from tandem.sim.paper.setup import Setup

__all__ = [
    "EXPLICIT_METHODS",
    "MAX_MAGNITUDE",
    "MIN_MAGNITUDE",
    "Rate",
    "bytes_per_sample",
    "check_budget",
    "fastest_rates",
    "magnitude_problem",
    "refuse_extreme_numbers",
    "rhs_seconds",
    "steps_needed",
]

EXPLICIT_METHODS = ("DOP853", "RK45", "RK23")
"""scipy's explicit Runge–Kutta methods: their step is bounded by the fastest rate."""

STEPS_PER_RADIAN = 2.0
"""Integrator steps per radian of the fastest mode, or per e-fold of the fastest decay
(DOP853 at the default tolerances takes about one: the estimate has a margin of 2)."""

CALLS_PER_STEP = {"DOP853": 12.0, "RK45": 6.0, "RK23": 3.0}
"""Right-hand-side calls per step of each explicit method; implicit methods take
:data:`IMPLICIT_CALLS_PER_STEP` plus one finite-difference Jacobian column per state."""

IMPLICIT_CALLS_PER_STEP = 8.0

SAMPLE_OVERHEAD_BYTES = 3000.0
"""Bytes per logged sample besides its numbers: the recorder's small arrays and lists
(measured: 2.5–3 kB per sample for the 1-D point and the planar arm)."""


@dataclass(frozen=True)
class Rate:
    """One of the closed loop's rates [1/s], from a gain over a mass, with their keys."""

    key: str
    value: float
    oscillatory: bool
    gain: float
    mass: float
    mass_key: str

    @property
    def culprit(self) -> str:
        """The key further from ordinary magnitudes (in decades): the gain's, or the
        mass's when a tiny or huge mass makes an ordinary gain fast."""
        decades = [abs(math.log10(v)) if v > 0 else math.inf for v in (self.gain, self.mass)]
        return self.key if decades[0] >= decades[1] else self.mass_key

    @property
    def remedy(self) -> str:
        """What to change: lower the gain, or raise the mass."""
        return f"lower {self.key}" if self.culprit == self.key else f"raise {self.mass_key}"

    def describe(self) -> str:
        kind = "an oscillation of ω" if self.oscillatory else "a decay rate of σ"
        return (
            f"{kind} = {self.value:.3g} 1/s ({self.key} = {self.gain:.3g} over the mass "
            f"{self.mass:.3g} kg of {self.mass_key})"
        )


def bytes_per_sample(task_dims: int, joints: int) -> float:
    """The memory one control sample takes [B]: the recorder's arrays (positions,
    velocities, forces, commands, the mass matrices), their copies in the trajectory and
    the results' columns, and the CSV text."""
    numbers = 2 * joints * joints + 16 * joints + 16 * task_dims
    return SAMPLE_OVERHEAD_BYTES + 8.0 * 3.0 * numbers


def _largest(matrix: FloatArray) -> float:
    values = np.asarray(matrix, dtype=float)
    if values.ndim == 0:
        return abs(float(values))
    return float(np.abs(np.linalg.eigvalsh(0.5 * (values + values.T))).max())


def _smallest(matrix: FloatArray) -> float:
    values = np.asarray(matrix, dtype=float)
    if values.ndim == 0:
        return abs(float(values))
    return float(np.abs(np.linalg.eigvalsh(0.5 * (values + values.T))).min())


def _ratio(num: float, den: float) -> float:
    """``num / den``, ``inf`` where that overflows (the rates of 1e300 over 1e-300)."""
    if den <= 0.0:
        return math.inf
    with np.errstate(over="ignore"):
        return float(np.float64(num) / np.float64(den))


def fastest_rates(
    *,
    kp: FloatArray,
    kv: FloatArray,
    stiffness: FloatArray,
    kf: FloatArray,
    damping: FloatArray | None,
    leader_mass: FloatArray,
    follower_mass: FloatArray,
    mass_keys: tuple[str, str],
) -> list[Rate]:
    """The loop's rates (eqs 7, 8 linearised), fastest first, each with its key.

    ``leader_mass`` and ``follower_mass`` are the task-space masses D1, D2 [kg] (for
    joint-space arms: eq 2's D at the initial pose); ``mass_keys`` name them.
    """
    m1, m2 = _smallest(leader_mass), _smallest(follower_mass)
    key1, key2 = mass_keys
    spring = _largest(stiffness)
    # the spring's mode: k_s (1/D1 + (1 + k_f)/D2), eq 7 and 8 linearised
    spring_over_mass = _ratio(spring, m1) + _ratio((1.0 + _largest(kf)) * spring, m2)
    light, light_key = (m1, key1) if m1 <= m2 else (m2, key2)
    rates = [
        Rate("leader.kp", math.sqrt(_ratio(_largest(kp), m1)), True, _largest(kp), m1, key1),
        Rate("sensor.stiffness", math.sqrt(spring_over_mass), True, spring, light, light_key),
        Rate("leader.kv", _ratio(_largest(kv), m1), False, _largest(kv), m1, key1),
    ]
    if damping is not None:
        c = _largest(damping)
        rates.append(Rate("follower.damping", _ratio(c, m2), False, c, m2, key2))
    return sorted(rates, key=lambda r: -r.value)


def steps_needed(rates: list[Rate], duration: float, method: str) -> float:
    """Integrator steps over ``duration`` [s]: the fastest rate for an explicit method,
    the fastest oscillation for an implicit one (plus a floor of 100 steps)."""
    if method in EXPLICIT_METHODS:
        fastest = max(r.value for r in rates)
    else:
        fastest = max([r.value for r in rates if r.oscillatory], default=0.0)
    with np.errstate(over="ignore"):
        return float(100.0 + np.float64(STEPS_PER_RADIAN) * duration * fastest)


def calls_per_step(method: str, state_size: int) -> float:
    """Right-hand-side calls per step (a finite-difference Jacobian for implicit ones)."""
    return CALLS_PER_STEP.get(method, IMPLICIT_CALLS_PER_STEP + state_size)


def rhs_seconds(rhs: Callable[[], object], repeats: int = 5) -> float:
    """The median wall time of one right-hand-side call [s], measured here."""
    rhs()  # warm up (caches, first allocations)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        rhs()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


# --- the float range: declared with the schema --------------------------------------


def refuse_extreme_numbers(scenario: ScenarioFile) -> None:
    """Raise a ScenarioError naming the first physical number of a scenario (a pydantic
    model) outside the float range tandem computes in. Validating a scenario already
    does this (:func:`tandem.scenario.base.magnitude_problem`); this is for a scenario
    changed without validation (``model_copy(update=...)``)."""
    edge = magnitude_problem(scenario.model_dump(warnings=False))
    if edge is not None:
        raise bad_key(*edge)


# --- the up-front check of a two-arm run --------------------------------------------

LOG_SECONDS_PER_SAMPLE = 30e-6
"""[s] the recorder's own work per sample, besides its right-hand-side calls."""

SWITCH_SECONDS = 30.0
"""[s] an explicit run estimated longer than this switches to Radau when Radau is
estimated at least :data:`SWITCH_FACTOR` times faster (a fast decay: a stiff loop)."""

SWITCH_FACTOR = 10.0

RHS_SECONDS_CEILING = {True: 2e-4, False: 3e-3}
"""[s] a ceiling on one right-hand-side call, for point models (True: ~30 µs measured)
and joint-space arms (False: ~0.3 ms for two Pandas): a run that fits with it is not
measured (sweeps build thousands)."""

SMALL_LOG_BYTES = 64e6
"""A log below this size is not weighed against the free memory."""


def _task_mass(body: PointArm | JointArm, state: FloatArray) -> FloatArray:
    """Eq 2's D = (J D_q⁻¹ Jᵀ)⁻¹ at ``state`` (the point model's own D)."""
    constant = getattr(getattr(body, "task_mass", None), "constant", None)
    if constant is not None:
        return np.asarray(constant, dtype=float)
    feedback = body.feedback(state)
    jac = np.asarray(feedback.jacobian, dtype=float)
    inverse = jac @ np.linalg.solve(np.asarray(feedback.mass, dtype=float), jac.T)
    return np.asarray(np.linalg.inv(inverse), dtype=float)


def _seconds(setup: Setup, rates: list[Rate], method: str, rhs: float, samples: float) -> float:
    scenario = setup.scenario
    steps = steps_needed(rates, scenario.duration, method)
    if scenario.discrete:  # one solve_ivp per sample, a few steps each
        steps = max(steps, 2.0 * samples)
    size = float(setup.leader_state.shape[0] + setup.follower_state.shape[0])
    with np.errstate(over="ignore"):
        calls = np.float64(steps) * calls_per_step(method, int(size))
        return float(samples * (3.0 * rhs + LOG_SECONDS_PER_SAMPLE) + calls * rhs)


def check_budget(setup: Setup) -> Setup:
    """Refuse a run that would not fit in memory or in twice its ``wall_budget``; return
    the setup with the integrator it will use (Radau for a stiff loop, with a note).

    Raises:
        ScenarioError: naming ``duration`` (memory) or the key of the fastest rate.
    """
    from tandem.sim.paper.loop import ClosedLoop, Disturbance

    scenario, team = setup.scenario, setup.team
    samples = scenario.duration / scenario.control_dt + 1.0
    joints = max(setup.leader_state.shape[0], setup.follower_state.shape[0]) // 2
    needed = samples * bytes_per_sample(team.dof, joints)
    problem = None if needed < SMALL_LOG_BYTES else fits_in_memory(needed)
    if problem is not None:
        raise bad_key("duration", f"{problem}; shorten the run or lengthen control_dt")
    point = scenario.is_point
    rates = fastest_rates(
        kp=team.leader.kp,
        kv=team.leader.kv,
        stiffness=np.asarray(scenario.sensor.stiffness, dtype=float),
        kf=np.asarray(scenario.follower.kf, dtype=float),
        damping=None
        if scenario.follower.damping is None
        else np.asarray(scenario.follower.damping, dtype=float),
        leader_mass=_task_mass(setup.leader, setup.leader_state),
        follower_mass=_task_mass(setup.follower, setup.follower_state),
        mass_keys=("arms.leader_mass", "arms.follower_mass") if point else ("arms.model",) * 2,
    )
    method = scenario.solver.method
    budget = scenario.wall_budget
    if _seconds(setup, rates, method, RHS_SECONDS_CEILING[point], samples) <= min(
        SWITCH_SECONDS, 2.0 * budget
    ):
        return setup  # fits even at the ceiling: no need to measure
    loop = ClosedLoop(
        team,
        setup.leader,
        setup.follower,
        Disturbance(setup.disturbance_leader, setup.disturbance_follower),
    )
    y0 = np.concatenate([setup.leader_state, setup.follower_state])
    rhs = rhs_seconds(lambda: loop.derivative(y0, None))
    seconds = _seconds(setup, rates, method, rhs, samples)
    note = None
    if method in EXPLICIT_METHODS and seconds > SWITCH_SECONDS:
        stiff = _seconds(setup, rates, "Radau", rhs, samples)
        if stiff * SWITCH_FACTOR <= seconds:
            note = (
                f"solver.method: the loop is stiff ({rates[0].describe()}): {method} would take "
                f"about {seconds:.3g} s, so the run uses Radau (implicit), about {stiff:.3g} s"
            )
            method, seconds = "Radau", stiff
    logging = samples * (3.0 * rhs + LOG_SECONDS_PER_SAMPLE)
    steps = steps_needed(rates, scenario.duration, method)
    refuse_over_budget(rates, seconds, logging, budget, method, steps, samples)
    return replace(setup, solver_method=method, solver_note=note)


def refuse_over_budget(
    rates: list[Rate],
    seconds: float,
    logging: float,
    budget: float,
    method: str,
    steps: float,
    samples: float,
) -> None:
    """Refuse a run estimated at more than twice its ``wall_budget`` (both paper
    engines): naming ``wall_budget`` when the samples (``logging`` [s] of the estimated
    ``seconds``) take the time, else the key of the fastest of ``rates``."""
    if seconds <= 2.0 * budget:
        return
    if logging >= 0.5 * seconds:  # the samples, not the stiffness, take the time
        raise bad_key(
            "wall_budget",
            f"the run would take about {seconds:.3g} s ({samples:.3g} samples), more "
            f"than twice its wall-clock budget of {budget:g} s: raise wall_budget, "
            "shorten the run or lengthen control_dt",
        )
    fastest = rates[0]
    raise bad_key(
        fastest.culprit,
        f"the loop has {fastest.describe()}: {method} would need about {steps:.3g} steps, "
        f"about {seconds:.3g} s, more than twice wall_budget ({budget:g} s); "
        f"{fastest.remedy}, shorten duration or raise wall_budget",
    )
