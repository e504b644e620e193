"""How well a carry tracks its plan while the object moves: the worst figures of a run.

The paper's promise is that the follower holds the wrench the split asks of it (eq 4 with
eq 31 and θ* of eq 37) while the leader places the object (eq 3). :func:`carry_tracking`
measures it on a finished run's log, from the privileged truth of the plant
(:meth:`~tandem.sim.mujoco.plant.Plant.true_grasps`), at every control step of the carry
except a settling window after each phase switch (the carry's start, when the split
takes over from the identification hold, and the start of the final hold, when the path
ends):

* the follower wrench error ``F_k − F_h,k`` of each follower k (force [N], moment [N m]),
  with ``F_k`` the true grasp wrench during that control period and ``F_h,k`` the wrench
  it is asked to hold (``CarryLog.held``: eq 31's ``F_d,k``, plus the blend of the phase
  switch while it lasts);
* the internal-wrench error: the part of ``F − F_h`` (all grasps) in the null space of the
  grasp matrix W of eq 29, per grasp (force [N], moment [N m]): the true internal wrench
  against the planned one;
* the object's path error: its true centre of mass against the planned path [m];
* the jump of ``F_h,k`` between two control steps, per arm (force [N], moment [N m]),
  over the whole carry (no settling window): at the carry's first step, against the
  true wrench the arm held at the hold's last step. The controller's F_h there is the
  mean of noisy readings, so that step's tolerance adds the noise's allowance
  (``start_force_allowance``, ``start_moment_allowance``); every later step is the plan's
  own, which takes no reading (:mod:`tandem.control.carry_held`).

Each worst figure comes with where (the arm, counting from 0 for the leader) and when
(``t`` [s]) it happened. The tolerances (:class:`TrackingTolerances`) are the defaults of
the carry's goals; a figure beyond its tolerance gives one failure string.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_plan import CarryGains, CarryPlan
from tandem.scenario.mujoco import MujocoScenario, TrackingSection
from tandem.sim.mujoco.loop import CarryLog

__all__ = ["SETTLE_TIME", "TrackingTolerances", "blend_rates", "carry_tracking", "counted_rows"]

SETTLE_TIME = TrackingSection().settle_time
"""[s] the settling window after each phase switch (the carry's start, the final hold's
start) in which the wrench and path figures are not counted (the F_d jumps always are)."""


_DEFAULT = TrackingSection()
"""The tolerances' one home is the scenario's ``[tracking]`` table and its defaults."""


@dataclass(frozen=True)
class TrackingTolerances:
    """The carry's tracking tolerances (defaults: the scenario's ``[tracking]`` table's).

    Attributes:
        follower_force: the follower force error's floor [N]; a follower's tolerance is
            ``max(follower_force, follower_force_fraction · its share)``, its share being
            ``|F_d,k|`` (force) at the carry's last step.
        follower_force_fraction: see above [-].
        follower_moment: the follower moment error [N m].
        internal_force, internal_moment: the internal-wrench error per grasp [N], [N m].
        path: the object's path error [m].
        jump_force, jump_moment: the F_d change between two control steps [N], [N m].
        settle: the settling window after each phase switch [s].
        start_force_allowance, start_moment_allowance: what the carry's first step may
            add to ``jump_force``, ``jump_moment`` [N], [N m]: that step is against the
            true wrench the arm held, and F_h is the mean of noisy readings
            (:func:`tandem.sim.mujoco.verdict.noise_allowances`; 0 for ideal sensors).
    """

    follower_force: float = _DEFAULT.follower_force
    follower_force_fraction: float = _DEFAULT.follower_force_fraction
    follower_moment: float = _DEFAULT.follower_moment
    internal_force: float = _DEFAULT.internal_force
    internal_moment: float = _DEFAULT.internal_moment
    path: float = _DEFAULT.path
    jump_force: float = _DEFAULT.jump_force
    jump_moment: float = _DEFAULT.jump_moment
    settle: float = _DEFAULT.settle_time
    start_force_allowance: float = 0.0
    start_moment_allowance: float = 0.0


def _norms(values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per row and arm, ``|force|`` and ``|moment|`` of wrenches (T, N, 6)."""
    return np.linalg.norm(values[..., :3], axis=-1), np.linalg.norm(values[..., 3:], axis=-1)


def _worst(values: FloatArray, mask: FloatArray, t: FloatArray) -> tuple[float, float, int]:
    """The largest entry of ``values`` (T, N) on the rows of ``mask``: (value, t, arm);
    NaN (a row not reached, a non-finite value) counts as the worst."""
    picked = np.where(mask[:, None], values, -np.inf)
    picked = np.where(np.isnan(picked), np.inf, picked)
    if not mask.any():
        return math.nan, math.nan, -1
    row, arm = np.unravel_index(int(np.argmax(picked)), picked.shape)
    return float(values[row, arm]), float(t[row]), int(arm)


def counted_rows(log: CarryLog, plan: CarryPlan, settle: float) -> tuple[FloatArray, FloatArray]:
    """The carry's rows (T,) and those counted (T,): the carry less ``settle`` [s] after
    each phase switch (the carry's start, the final hold's start)."""
    t = log.t
    carry = np.array([p == "carry" for p in log.phase], dtype=bool)
    counted = carry.copy()
    for switch in (plan.carry_time, plan.path.end_time):
        counted &= ~((t >= switch - 1e-12) & (t < switch + settle - 1e-12))
    return carry, counted


def carry_tracking(
    log: CarryLog, plan: CarryPlan, tolerances: TrackingTolerances | None = None
) -> tuple[dict[str, Any], list[str]]:
    """The worst tracking figures of a run and the tolerances they break.

    Args:
        log: the run's log (with its privileged ``true_…`` columns).
        plan: the controller's plan (its carry start, path and end of path).
        tolerances: the tolerances (default: :class:`TrackingTolerances`'s).

    Returns:
        ``(summary, failures)``: new summary keys (see :data:`SUMMARY_KEYS`; lengths [m],
        forces [N], moments [N m], times [s]; ``None`` where the run has no carry) and one
        string per figure beyond its tolerance (empty when all hold).
    """
    tol = tolerances if tolerances is not None else TrackingTolerances()
    t = log.t
    carry, counted = counted_rows(log, plan, tol.settle)
    true = np.stack(log.true_grasp_wrench, axis=1)  # (T, N, 6)
    held = np.stack(log.held, axis=1)
    follower_force, follower_moment = _norms(true - held)
    follower_force[:, 0] = follower_moment[:, 0] = 0.0  # the leader is position-controlled
    internal_error = np.stack(log.true_internal_wrench, axis=1) - np.stack(
        log.true_internal_held, axis=1
    )
    internal_force, internal_moment = _norms(internal_error)
    planned = np.array([plan.path.at(float(s))[0] for s in t]) if carry.any() else np.zeros((0, 3))
    path_error = np.full(t.shape, np.nan)
    if carry.any():
        path_error = np.linalg.norm(log.true_object_position - planned, axis=1)
    # F_d's step-to-step change in the carry; at its first step, against the true wrench
    # the arm held at the hold's last step (privileged: the readings' noise is not in it)
    previous = np.empty_like(held)
    previous[1:] = held[:-1]
    previous[0] = held[0]
    starts = carry & ~np.r_[False, carry[:-1]]
    for row in np.flatnonzero(starts):
        previous[row] = true[row - 1] if row > 0 else held[row]
    jump_force, jump_moment = _norms(held - previous)
    start_allowance = starts.astype(float)[:, None]  # the first step's limit is widened
    jump_limits = (tol.jump_force + tol.start_force_allowance * start_allowance,
                   tol.jump_moment + tol.start_moment_allowance * start_allowance)  # fmt: skip

    summary: dict[str, Any] = {"tracking_settle_time": tol.settle}
    failures: list[str] = []
    if not counted.any():  # no carry, or one that ended inside its settling window
        for key in SUMMARY_KEYS:
            summary.setdefault(key, None)
        what = (
            "no carry to track"
            if not carry.any()
            else (
                f"the carry ended within its settling window ({tol.settle:g} s): nothing to track"
            )
        )
        return summary, [what]
    last = int(np.flatnonzero(carry)[-1])
    shares = np.linalg.norm(held[last, :, :3], axis=1)
    force_tol = np.maximum(tol.follower_force, tol.follower_force_fraction * shares)
    ratio = follower_force / force_tol[None, :]
    ratio_worst = _worst(ratio, counted, t)

    def put(name: str, values: FloatArray, mask: FloatArray, limit: float | None,
            unit: str, what: str) -> None:  # fmt: skip
        value, when, arm = _worst(values, mask, t)
        summary[name] = _finite(value)
        summary[f"{name}_t"] = _finite(when)
        summary[f"{name}_arm"] = arm if arm >= 0 else None
        if limit is not None and not value <= limit:
            failures.append(
                f"{what} {value:.3g} {unit} > {limit:g} {unit} (arm {arm}, t = {when:.4g} s)"
            )

    value, when, arm = _worst(follower_force, counted, t)
    summary["max_follower_force_error"] = _finite(value)
    summary["max_follower_force_error_t"] = _finite(when)
    summary["max_follower_force_error_arm"] = arm if arm >= 0 else None
    summary["follower_force_tolerance"] = [float(x) for x in force_tol[1:]]
    summary["max_follower_force_error_ratio"] = _finite(ratio_worst[0])
    if not ratio_worst[0] <= 1.0:
        k = ratio_worst[2]
        failures.append(
            f"follower force error in the carry {follower_force[t == ratio_worst[1], k][0]:.3g} N "
            f"> {force_tol[k]:.3g} N (arm {k}, t = {ratio_worst[1]:.4g} s)"
        )
    put("max_follower_moment_error", follower_moment, counted, tol.follower_moment, "N m",
        "follower moment error in the carry")  # fmt: skip
    put("max_internal_wrench_force_error", internal_force, counted, tol.internal_force, "N",
        "true internal force against the plan")  # fmt: skip
    put("max_internal_wrench_moment_error", internal_moment, counted, tol.internal_moment, "N m",
        "true internal moment against the plan")  # fmt: skip
    value, when, _ = _worst(path_error[:, None], counted, t)
    summary["max_path_error"] = _finite(value)
    summary["max_path_error_t"] = _finite(when)
    if not value <= tol.path:
        failures.append(
            f"object path error in the carry {1e3 * value:.3g} mm > {1e3 * tol.path:g} mm "
            f"(t = {when:.4g} s)"
        )
    put("max_held_force_jump", jump_force, carry, None, "N", "")
    put("max_held_moment_jump", jump_moment, carry, None, "N m", "")
    summary["start_jump_allowance"] = [tol.start_force_allowance, tol.start_moment_allowance]
    for values, limit, unit, what in zip((jump_force, jump_moment), jump_limits, ("N", "N m"),
                                         ("force", "moment"), strict=True):  # fmt: skip
        with np.errstate(divide="ignore", invalid="ignore"):  # a zero tolerance: any jump
            ratio = np.where(limit > 0.0, values / limit, np.where(values > 0.0, np.inf, 0.0))
        value, when, arm = _worst(ratio, carry, t)
        if not value <= 1.0:
            at = int(np.argmin(np.abs(t - when)))
            first = " (the carry's first step, against the true wrench held)" if starts[at] else ""
            failures.append(
                f"held wrench's (F_d with its blend) {what} jump between two control steps "
                f"{values[at, arm]:.3g} {unit} > {limit[at, 0]:.3g} {unit}{first} "
                f"(arm {arm}, t = {when:.4g} s)"
            )
    summary["tracking_passed"] = not failures
    return summary, failures


SUMMARY_KEYS = (
    "max_follower_force_error", "max_follower_force_error_t", "max_follower_force_error_arm",
    "follower_force_tolerance", "max_follower_force_error_ratio",
    "max_follower_moment_error", "max_follower_moment_error_t", "max_follower_moment_error_arm",
    "max_internal_wrench_force_error", "max_internal_wrench_force_error_t",
    "max_internal_wrench_force_error_arm", "max_internal_wrench_moment_error",
    "max_internal_wrench_moment_error_t", "max_internal_wrench_moment_error_arm",
    "max_path_error", "max_path_error_t",
    "max_held_force_jump", "max_held_force_jump_t", "max_held_force_jump_arm",
    "max_held_moment_jump", "max_held_moment_jump_t", "max_held_moment_jump_arm",
    "start_jump_allowance", "tracking_passed",
)  # fmt: skip
"""The summary keys :func:`carry_tracking` adds (besides ``tracking_settle_time``)."""


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def blend_rates(s: MujocoScenario) -> tuple[float, float]:
    """The blend's fastest rates of F_d [N/s], [N m/s]: ``[feedforward]``'s (CarryGains'
    defaults when left out), capped so that one control step of the blend and the path's
    own change of F_d stay within ``[tracking]``'s jumps per control step.

    The tolerances are per control step Δt (``control_dt``), so a rate r moves F_d by
    ``r Δt`` in a step at the blend's peak. The path's own change in a step is at most the
    load's inertial wrench's: ``m j Δt`` of force (m the object's mass, j the path's
    largest jerk, ``60 |Δ|/T³`` of a minimum-jerk segment) and ``ℓ m j Δt`` of moment at a
    grasp ``ℓ`` from the centre of mass (the farthest); the blend gets what each leaves of
    its budget, at least half: ``r_f ≤ max(½, 1 − m j Δt / jump_force) jump_force / Δt``,
    ``r_m ≤ max(½, 1 − ℓ m j Δt / jump_moment) jump_moment / Δt``."""
    defaults = {f.name: f.default for f in fields(CarryGains)}
    force = float(s.feedforward.blend_force_rate or defaults["blend_force_rate"])  # type: ignore[arg-type]
    moment = float(s.feedforward.blend_moment_rate or defaults["blend_moment_rate"])  # type: ignore[arg-type]
    dt, jumps = s.control_dt, s.tracking
    points = np.vstack([np.zeros(3), np.asarray(s.path.displacements, dtype=float)])
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    jerk = float(np.max(60.0 * lengths / np.asarray(s.path.durations, dtype=float) ** 3))
    own = s.object.mass * jerk * dt  # [N] the inertial wrench's change in one step
    lever = max(float(np.linalg.norm(a.grasp)) for a in s.arms)
    if jumps.jump_force > 0.0:
        force = min(force, max(0.5, 1.0 - own / jumps.jump_force) * jumps.jump_force / dt)
    if jumps.jump_moment > 0.0:
        share = max(0.5, 1.0 - lever * own / jumps.jump_moment)
        moment = min(moment, share * jumps.jump_moment / dt)
    return float(force), float(moment)
