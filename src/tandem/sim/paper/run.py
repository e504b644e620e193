"""From a scenario to results: build, run the paper engine, certify.

The certificate is :func:`tandem.stability.certify`'s; this module only collects its
inputs (V, the predicted V̇ and the errors of eqs 9–11) from the trajectory.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import cumulative_trapezoid

from tandem._checks import FloatArray
from tandem.control import Team
from tandem.results import Results
from tandem.sim.common import energy as _energy
from tandem.sim.common.watch import stop_summary
from tandem.sim.paper.log import Trajectory
from tandem.sim.paper.loop import Disturbance, Solver, simulate
from tandem.sim.paper.setup import Setup
from tandem.stability import certify, numeric_vdot

__all__ = ["run_setup", "run_summary", "trajectory_columns"]


def run_setup(setup: Setup, *, progress: Callable[[float], None] | None = None) -> Results:
    """Run a built two-arm setup (:func:`tandem.sim.paper.setup.build_setup`) and certify it
    (``progress`` as in :func:`simulate`)."""
    scenario = setup.scenario
    solver = Solver(
        method=setup.solver_method,
        rtol=scenario.solver.rtol,
        atol=scenario.solver.atol,
        wall_budget=scenario.wall_budget,
    )
    start = time.perf_counter()
    trajectory = simulate(
        setup.team,
        setup.leader,
        setup.follower,
        setup.leader_state,
        setup.follower_state,
        duration=scenario.duration,
        control_dt=scenario.control_dt,
        discrete=scenario.discrete,
        sensor_delay=scenario.sensor_delay,
        disturbance=Disturbance(setup.disturbance_leader, setup.disturbance_follower),
        solver=solver,
        progress=progress,
    )
    wall_time = time.perf_counter() - start
    columns = trajectory_columns(setup.team, trajectory, joint_space=not scenario.is_point)
    summary = run_summary(setup, trajectory, columns)
    summary["wall_time"] = wall_time
    return Results(columns, summary)


def _errors(team: Team, trajectory: Trajectory) -> tuple[FloatArray, FloatArray, FloatArray]:
    """e1, e2 (from the eq 16 target), e_f along the run (eqs 9–11)."""
    e1 = trajectory.x1 - team.leader.target
    e2 = trajectory.x2 - team.follower_target
    ef = trajectory.fc - team.desired_force
    return e1, e2, ef


def trajectory_columns(
    team: Team, trajectory: Trajectory, *, joint_space: bool
) -> dict[str, FloatArray]:
    """The flat columns of ``timeseries.csv`` (see :mod:`tandem.results`)."""
    t = trajectory.t
    values = trajectory.lyapunov
    finite = bool(np.isfinite(values).all()) and t.shape[0] >= 2
    vdot = numeric_vdot(t, values) if finite else np.full(t.shape, np.nan)
    v_pred = (
        values[0] + cumulative_trapezoid(trajectory.vdot_predicted, t, initial=0.0)
        if finite
        else np.full(t.shape, np.nan)
    )
    columns: dict[str, FloatArray] = {
        "t": t,
        "V": values,
        "Vdot": vdot,
        "V_pred": v_pred,
        "Vdot_pred": trajectory.vdot_predicted,
    }
    e1, e2, ef = _errors(team, trajectory)
    vectors: list[tuple[str, FloatArray]] = [
        ("x1", trajectory.x1), ("x2", trajectory.x2), ("v1", trajectory.v1), ("v2", trajectory.v2),
        ("Fc", trajectory.fc),
    ]  # fmt: skip
    if not np.array_equal(trajectory.fc, trajectory.fc_measured):
        vectors.append(("Fc_read", trajectory.fc_measured))
    vectors += [("e1", e1), ("e2", e2), ("ef", ef)]
    if joint_space:
        vectors += [
            ("q1", trajectory.q1), ("q2", trajectory.q2),
            ("tau1", trajectory.tau1), ("tau2", trajectory.tau2),
        ]  # fmt: skip
    else:
        vectors += [("f1", trajectory.tau1), ("f2", trajectory.tau2)]
    for prefix, array in vectors:
        for i in range(array.shape[1]):
            columns[f"{prefix}_{i}"] = array[:, i]
    return columns


def run_summary(
    setup: Setup, trajectory: Trajectory, columns: dict[str, FloatArray]
) -> dict[str, Any]:
    scenario, team = setup.scenario, setup.team
    e1, e2, ef = _errors(team, trajectory)
    described: dict[str, Any] = {
        "scenario": {
            "name": scenario.name,
            "description": scenario.description,
            "engine": scenario.engine,
            "model": scenario.arms.model,
            "dof": team.dof,
            "duration": scenario.duration,
            "control_dt": scenario.control_dt,
            "discrete": scenario.discrete,
            "sensor_delay": scenario.sensor_delay,
        },
        "axes": list(setup.axes),
        "leader_target": team.leader.target,
        "follower_target": team.follower_target,
        "desired_force": team.desired_force,
        **stop_summary(trajectory.diverged, trajectory.stop_reason, scenario.wall_budget),
        "solver_method": setup.solver_method,
        "solver_note": setup.solver_note,
        "t_end": float(trajectory.t[-1]),
        "final_follower_error": float(np.linalg.norm(e2[-1])),
    }
    failures: list[str] = []
    if trajectory.stop_reason is not None:
        failures.append(trajectory.stop_reason)
    unproven = not _energy.proven(team) or not np.isfinite(trajectory.lyapunov[:1]).all()
    if unproven or trajectory.t.shape[0] < 2:
        reason = (
            "k_f is outside the proof (k_f ≤ −1, or a matrix k_f without a valid "
            "(I + k_f)⁻¹ D2): eq 14 is no Lyapunov function, there is nothing to certify"
            if unproven
            else "too few samples to certify"
        )
        failures.append(reason)
        verdict: dict[str, Any] = {
            "passed": False,
            "certificate_checked": False,
            "V0": None,
            "V_final": None,
            "max_Vdot": None,
            "final_position_error": float(np.linalg.norm(e1[-1])),
            "final_force_error": float(np.linalg.norm(ef[-1])),
        }
        return {**verdict, "failures": failures, **described}
    tolerances = scenario.certificate
    certificate = certify(
        trajectory.t,
        trajectory.lyapunov,
        trajectory.vdot_predicted,
        e1,
        e2,
        ef,
        rtol=tolerances.rtol,
        atol=tolerances.atol,
        position_tol=tolerances.position_tol,
        force_tol=tolerances.force_tol,
        settle_fraction=tolerances.settle_fraction,
    )
    failures += certificate.failures
    numbers = certificate.summary()
    return {
        **numbers,
        "passed": bool(certificate.passed and trajectory.stop_reason is None),
        "certificate_checked": True,
        "failures": failures,
        **described,
    }
