"""A MuJoCo carry's summary and verdict, from its log (monitors only: nothing here
steers the run)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_held import HELD_MEAN_TIME
from tandem.control.carry_motion import CarryMotion
from tandem.scenario.mujoco import MujocoScenario
from tandem.sim.mujoco.certificate import (
    TrackingEnergy,
    certificate_summary,
    tracking_energy,
    unchecked_summary,
)
from tandem.sim.mujoco.loop import CarryLog
from tandem.sim.mujoco.setup import CarrySetup
from tandem.sim.mujoco.tracking import TrackingTolerances, carry_tracking, counted_rows

__all__ = [
    "NOISE_K",
    "SETTLE_FRACTION",
    "V_RISE_RTOL",
    "carry_summary",
    "noise_allowances",
    "tolerances",
]

SETTLE_FRACTION = 0.1  # the last 10 % of the hold after the path is "settled"
V_RISE_RTOL = 0.05
"""How far V may climb back above its running minimum during the final hold, relative to
V at the start of the hold. V is the certificate's tracking V on the plant's truth (the
readings' noise is not in it), less the work its bound's terms other than the laws'
damping did over the hold (:func:`_hold_energy`): with the damping ≤ 0, what climbs is
what the bound does not explain, and the check allows this much of it (the summary
reports the climb). Where the certificate is not checked (friction grasps) V is the
controller's, its springs on the true wrench, and no work is taken off."""

NOISE_K = 4.0
"""How many standard deviations per axis a measured mean may be off by its sensors' noise:
over the three axes of a force or a moment, ``√3 k σ_mean`` (a 3-axis Gaussian's norm
passes 4√3 σ with a probability below 1e-9)."""


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def carry_summary(
    setup: CarrySetup,
    log: CarryLog,
    mass_estimate: float,
    controller: CarryMotion | None = None,
    columns: dict[str, FloatArray] | None = None,
) -> dict[str, Any]:
    """The run's summary (docs/summary.md, the ``mujoco`` rows) and its verdict:
    ``passed`` requires a complete run, the object within 5 mm of its target at the end,
    each follower's mean measured force error after settling below 1 N and its noise
    allowance (:func:`noise_allowances`), V non-increasing in the final hold (less the
    work the certificate's imperfection terms did, :data:`V_RISE_RTOL`), the optimal split
    never dearer than the even one, the carry's tracking in motion within the scenario's
    ``[tracking]`` tolerances (:mod:`tandem.sim.mujoco.tracking`),
    and the measured V̇ within its certificate at every counted step of the carry
    (:mod:`tandem.sim.mujoco.certificate`, from ``controller``'s references:
    ``max_Vdot_excess``, ``Vdot_within_certificate``, ``Vdot_certificate_failure``).
    Without the controller's references the check cannot be made, and ``passed`` fails
    saying so; friction grasps, whose grippers are not welded to the object, are outside
    the certificate's V (``Vdot_within_certificate`` null, the reason in
    ``Vdot_certificate_failure``, not a failure). ``columns``, when given, gets the
    certificate's CSV columns."""
    s = setup.scenario
    plan = setup.plan
    carry = np.array([p == "carry" for p in log.phase])
    hold = carry & (log.t >= plan.path.end_time)
    settled = hold & (
        log.t >= log.t[-1] - SETTLE_FRACTION * max(log.t[-1] - plan.path.end_time, 0.0)
    )
    target = plan.path.waypoints[-1]
    final_error = float(np.linalg.norm(log.true_object_position[-1] - target))
    ratio = log.energy[carry] / log.energy_even[carry] if carry.any() else np.array([math.nan])
    max_ratio = float(np.max(ratio)) if carry.any() else math.nan
    total_ratio = (
        float(log.energy[carry].sum() / log.energy_even[carry].sum()) if carry.any() else math.nan
    )
    weight = -s.object.mass * 9.81
    static = settled if settled.any() else hold
    balance = float(np.mean(sum(w[static, 2] for w in log.wrench))) if static.any() else math.nan
    force_error = float(np.max(log.force_error[settled])) if settled.any() else math.nan
    # the check: each follower's mean measured error over the settled rows, within 1 N and
    # the mean's noise allowance (a sample's max would hold the noise's extremes to 1 N)
    measured = [w[settled, :3] - h[settled, :3] for w, h in zip(log.wrench[1:], log.held[1:],
                                                                strict=True)]  # fmt: skip
    mean_error = math.nan
    if settled.any():
        norms = [float(np.linalg.norm(e.mean(axis=0))) for e in measured]
        mean_error = max(norms, default=math.nan)
    mean_allowance = noise_allowances(s, int(settled.sum()))["final_force"]
    internal = log.true_internal_force[carry] if carry.any() else np.full((1, 3), np.nan)
    internal_error = float(np.max(np.linalg.norm(internal - plan.internal_wrench[:3], axis=1)))
    tolerance = tolerances(s)
    certificate, broken, energy = _certificate(setup, log, controller, tolerance.settle, columns)
    v_hold, explained = _hold_energy(setup, log, hold, energy)
    unexplained = v_hold - explained
    climb = (
        float((unexplained - np.minimum.accumulate(unexplained)).max()) if v_hold.size else math.nan
    )
    v0 = float(v_hold[0]) if v_hold.size else math.nan
    v_ok = bool(v_hold.size > 1 and climb <= V_RISE_RTOL * v0 + 1e-12)
    failures: list[str] = []
    if log.incomplete:
        failures.append(log.stop_reason or "the run stopped early")
    if not final_error < 5e-3:
        failures.append(f"final object error {final_error:.3g} m ≥ 5 mm")
    if not mean_error < 1.0 + mean_allowance:
        failures.append(
            f"force error after settling (a follower's mean) {mean_error:.3g} N ≥ 1 N + "
            f"{mean_allowance:.3g} N (the mean's noise allowance)"
        )
    if not v_ok:
        failures.append(
            f"V rose by {climb:.3g} J during the final hold beyond the work its bound's terms "
            f"but the damping did (allowed: {V_RISE_RTOL:g} V0)"
            if v_hold.size > 1
            else "no final hold to certify"
        )
    if carry.any() and not max_ratio <= 1.0 + 1e-9:
        failures.append("the optimal split cost more than the even one at some step")
    tracking, missed = carry_tracking(log, plan, tolerance)
    failures += missed
    certificate["Vdot_certificate_failure"] = broken[0] if broken else None
    if certificate["Vdot_within_certificate"] is not None or controller is None:
        failures += broken
    wall = log.wall_time
    return {
        "passed": not failures,
        "incomplete": log.incomplete,
        "stop_reason": log.stop_reason,
        "failures": failures,
        "scenario": {
            "name": s.name,
            "description": s.description,
            "engine": s.engine,
            "models": [a.model for a in s.arms],
            "duration": s.duration,
            "control_dt": s.control_dt,
        },
        "physics_dt": s.physics_dt,
        "control_dt": s.control_dt,
        "t_end": float(log.t[-1]),
        "wall_time": wall,
        "realtime_factor": float(log.t[-1] / wall) if wall > 0 else None,
        "controller_step_mean_us": 1e6 * log.controller_time / max(log.steps, 1),
        "true_object_mass": s.object.mass,
        "mass_estimate": mass_estimate,
        "mass_error_fraction": abs(mass_estimate - s.object.mass) / s.object.mass,
        "com_estimate_object": None,
        "final_object_error": final_error,
        "final_force_error": _finite(force_error),
        "final_force_error_mean": _finite(mean_error),
        "final_force_error_allowance": mean_allowance,
        "max_internal_force_error": _finite(internal_error),
        "static_sensor_sum_z": _finite(balance),
        "weight_z": weight,
        "sensor_balance_error_fraction": _finite(abs(balance - weight) / abs(weight)),
        "energy_ratio_optimal_vs_even": _finite(total_ratio),
        "max_energy_ratio_step": _finite(max_ratio),
        "theta_final": _finite(float(log.theta[-1])),
        "shares_final": [float(x) for x in log.shares[-1]],
        "V0": _finite(v0),
        "V_final": _finite(float(v_hold[-1])) if v_hold.size else None,
        "V_nonincreasing_in_hold": v_ok,
        "max_V_rise_in_hold": _finite(climb),
        "hold_explained_work": _finite(float(explained[-1])) if v_hold.size else None,
        "grasp_time": plan.close_time,
        "carry_start": plan.carry_time,
        "hold_start": plan.path.end_time,
        "physics_substeps": setup.substeps,
        "model_error": _model_error(setup),
        **tracking,
        **certificate,
    }


def _certificate(
    setup: CarrySetup,
    log: CarryLog,
    controller: CarryMotion | None,
    settle: float,
    columns: dict[str, FloatArray] | None,
) -> tuple[dict[str, Any], list[str], TrackingEnergy | None]:
    """The certificate's summary keys and failures (:mod:`tandem.sim.mujoco.certificate`),
    and its V and terms (None where it is not checked)."""
    friction = any(g.pads is not None for g in setup.scene.grasps)
    if controller is None or friction or not any(p == "carry" for p in log.phase):
        why = (
            "no controller's references" if controller is None
            else "friction grasps (the certificate's V welds the grippers to the object)"
            if friction else "no carry"
        )  # fmt: skip
        return unchecked_summary(), [f"V̇ not checked along the carry: {why}"], None
    energy = tracking_energy(setup, log, controller)
    if columns is not None:
        columns.update(energy.columns())
    _, counted = counted_rows(log, setup.plan, settle)
    summary, failures = certificate_summary(energy, log.t, counted, setup.plan.path.end_time)
    return summary, failures, energy


def _hold_energy(
    setup: CarrySetup, log: CarryLog, hold: np.ndarray, energy: TrackingEnergy | None
) -> tuple[FloatArray, FloatArray]:
    """V on the final hold's rows [J] and the work [J] that the cell's imperfections and
    the sampling did on it from the hold's start: with the certificate, its tracking V
    (all on the plant's truth) and the integral of every bound term but the laws'
    damping D, which the derivation signs (L the load estimate, R, P and A the references
    that still move as F_d follows θ*(q), W the model error, the torque offset, the
    joints' friction, S the readings less the truth and the wrists' turn, H the
    discretisation and the wrist dampers), over the hold's steps (the trapezoid, as the
    per-step check); without it (friction grasps, no controller's references), the
    controller's V with its springs on the true wrench and no work."""
    rows = np.flatnonzero(hold)
    if energy is None or not rows.size:
        return _true_lyapunov(setup, log)[hold], np.zeros(rows.size)
    power = energy.bound - energy.dissipation
    step = np.diff(log.t[rows])
    work = (0.5 * (power[rows][:-1] + power[rows][1:]) + energy.hold[rows][:-1]) * step
    return energy.V[rows], np.r_[0.0, np.cumsum(work)]


def tolerances(s: MujocoScenario) -> TrackingTolerances:
    """The carry's tracking tolerances, from the scenario's ``[tracking]`` table, and the
    carry's first jump's noise allowances (:func:`noise_allowances`)."""
    values = s.tracking.model_dump()
    values["settle"] = values.pop("settle_time")
    allowance = noise_allowances(s, 1)
    values["start_force_allowance"] = allowance["start_force"]
    values["start_moment_allowance"] = allowance["start_moment"]
    return TrackingTolerances(**values)


def noise_allowances(s: MujocoScenario, settled_rows: int) -> dict[str, float]:
    """What the verdict allows the measured means it checks for the wrist sensors'
    configured noise (``[sensor]``), :data:`NOISE_K` standard deviations per axis over the
    norm of three, ``√3 k σ_mean`` [N], [N m] (0 for ideal sensors):

    * ``start_force``, ``start_moment``: the blend's F_h (the mean of the n readings of
      the hold's last :data:`~tandem.control.carry_held.HELD_MEAN_TIME`) against the true
      wrench held: ``σ_mean² = σ²/n + σ²/n_b + d² T``, with σ the white noise per axis,
      n_b the bias estimate's readings (that term only with the estimate), d the drift's
      intensity and T the time from the bias estimate's middle (from 0 without it) to
      the tail's middle. A first-order low-pass of unit gain leaves a mean's variance
      σ²/n (its output's variance ``σ² a/(2 − a)`` times its correlation sum
      ``(2 − a)/a``), so the filter is not in it. A bias the controller does not
      estimate is a genuine error and has no allowance.
    * ``final_force``: the mean measured follower force error over the ``settled_rows``
      last rows of the hold, ``σ_mean² = σ²/settled_rows`` (its bias and drift are the
      follower loop's to hold, as any error of the reading's)."""
    sensor, dt, plan = s.sensor, s.control_dt, s.path
    tail_time = min(HELD_MEAN_TIME, 0.5 * plan.identify_time)
    tail = max(1, round(tail_time / dt))
    carry_time = plan.close_time + plan.identify_time
    mid = carry_time - 0.5 * tail_time
    estimated = sensor.bias_estimate_time > 0.0
    rows_b = max(1, round(sensor.bias_estimate_time / dt))
    since = mid - (plan.close_time - 0.5 * sensor.bias_estimate_time if estimated else 0.0)
    root3k = math.sqrt(3.0) * NOISE_K
    out = {}
    for name, white, drift in (("force", sensor.noise_force, sensor.drift_force),
                               ("moment", sensor.noise_moment, sensor.drift_moment)):  # fmt: skip
        variance = white**2 / tail + (white**2 / rows_b if estimated else 0.0)
        out[f"start_{name}"] = root3k * math.sqrt(variance + drift**2 * max(since, 0.0))
    out["final_force"] = root3k * sensor.noise_force / math.sqrt(max(settled_rows, 1))
    return out


def _true_lyapunov(setup: CarrySetup, log: CarryLog) -> FloatArray:
    """The controller's V (``log.lyapunov``) with its springs' term on the true grasp
    wrench: ``V − ½ Σ_k e_kᵀ K_s⁻¹ e_k + ½ Σ_k ẽ_kᵀ K_s⁻¹ ẽ_k``, e_k the read wrench less
    the held one (the controller's), ẽ_k the true one less the held one [J] (T,)."""
    gains = setup.gains
    ks_inv = np.r_[np.full(3, 1.0 / gains.stiffness), np.full(3, 1.0 / gains.torsional_stiffness)]
    held = np.stack(log.held, axis=1)
    read = np.stack(log.wrench, axis=1) - held
    true = np.stack(log.true_grasp_wrench, axis=1) - held
    springs = np.einsum("tki,i,tki->t", true, ks_inv, true)
    return log.lyapunov + 0.5 * (springs - np.einsum("tki,i,tki->t", read, ks_inv, read))


def _model_error(setup: CarrySetup) -> dict[str, Any]:
    """The ``model_error`` table of the summary: the scenario's fractions and frictions,
    and what was drawn per arm (empty lists when the controller's model is the plant's)."""
    error = setup.scenario.model_error
    drawn = setup.inertia_errors
    return {
        **error.model_dump(),
        "mass_factors": [dict(d.mass_factor) for d in drawn],
        "com_shifts": [{k: list(v) for k, v in d.com_shift.items()} for d in drawn],
        "armature_factors": [list(d.armature_factor) for d in drawn],
    }
