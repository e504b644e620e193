"""From an N-arm setup to results: run the star, evaluate V and V̇ term by term, certify.

The formulas are :mod:`tandem.stability.star`'s and the verdict
:func:`tandem.stability.certify`'s. The certificate's predicted V̇ includes the
load-balance work ``ẏᵀ(w − Σ_k G_k F_d,k)`` and the share-rate term, each also reported on
its own (``Vdot_load_balance``, ``Vdot_share_rate`` columns; ``load_balance_*`` in the
summary), so that a run with a wrong payload says so, and by how much.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import cumulative_trapezoid

from tandem._checks import FloatArray
from tandem.control import gains
from tandem.results import Results
from tandem.sim.common.watch import stop_summary
from tandem.sim.paper.loop import Solver
from tandem.sim.star.loop import StarTrajectory, simulate_star
from tandem.sim.star.setup import StarSetup
from tandem.stability import certify, damping_power, follower_damping_power, numeric_vdot
from tandem.stability.star import StarTerms, StarVdot, star_lyapunov_terms, star_vdot

__all__ = ["run_star", "star_energy"]


def _kf(setup: StarSetup) -> list[float] | None:
    values = []
    for follower in setup.team.followers:
        if follower.kf_scalar is None or not gains.kf_in_proof(follower.kf):
            return None
        values.append(follower.kf_scalar)
    return values


def star_energy(setup: StarSetup, run: StarTrajectory) -> tuple[StarTerms, StarVdot] | None:
    """V's terms and the predicted V̇'s terms along a run (None outside the proof)."""
    kf = _kf(setup)
    if kf is None:
        return None
    team, body = setup.team, setup.object
    errors = run.forces - run.desired
    terms = star_lyapunov_terms(
        run.kinetic, run.x[:, 0] - team.leader.target, team.leader.kp, kf,
        run.ydot, body.mass, errors, body.stiffness,
    )  # fmt: skip
    extra = [damping_power(run.self_motion[0], team.leader.null_damping)]
    for k, follower in enumerate(team.followers, start=1):
        extra.append(
            damping_power(run.self_motion[k], follower.null_damping, scale=1 / (1 + kf[k - 1]))
        )
        if follower.damping is not None:
            extra.append(follower_damping_power(run.v[:, k], follower.damping, follower.kf))
    imbalance = body.load[None, :] - np.einsum("kij,tkj->ti", team.grasp, run.desired)
    vdot = star_vdot(
        run.v[:, 0], team.leader.kv, run.ydot, imbalance, errors, body.stiffness,
        run.desired_rate, dissipation=extra,
    )  # fmt: skip
    return terms, vdot


def _targets(setup: StarSetup, run: StarTrajectory) -> FloatArray:
    """Where each follower rests for the current F_d (T, N − 1, n): the object where the
    leader at x1d holds it (F_1 = F_d,1), then each grasp less its deflection."""
    team, body = setup.team, setup.object
    k_inv = np.linalg.inv(body.stiffness)
    lead = team.leader.target + np.einsum("ij,tj->ti", k_inv[0], run.desired[:, 0]) - body.rest[0]
    y_eq = np.linalg.solve(team.grasp[0].T[None], lead[..., None])[..., 0]
    grasps = np.einsum("kji,tj->tki", team.grasp, y_eq) + body.rest[None]
    return grasps[:, 1:] - np.einsum("kij,tkj->tki", k_inv[1:], run.desired[:, 1:])


def run_star(setup: StarSetup, *, progress: Callable[[float], None] | None = None) -> Results:
    """Run a built N-arm scenario and certify it."""
    scenario = setup.scenario
    solver = Solver(
        scenario.solver.method,
        scenario.solver.rtol,
        scenario.solver.atol,
        wall_budget=scenario.wall_budget,
    )
    start = time.perf_counter()
    run = simulate_star(
        setup.team, setup.bodies, setup.states, setup.object, setup.object_state,
        duration=scenario.duration, control_dt=scenario.control_dt, solver=solver,
        progress=progress, names=[f"arms[{k}]" for k in setup.order],
    )  # fmt: skip
    wall = time.perf_counter() - start
    energy = star_energy(setup, run)
    columns = _columns(setup, run, energy)
    summary = _summary(setup, run, energy, columns)
    summary["wall_time"] = wall
    return Results(columns, summary)


def _columns(
    setup: StarSetup, run: StarTrajectory, energy: tuple[StarTerms, StarVdot] | None
) -> dict[str, FloatArray]:
    t, arms = run.t, setup.team.arms
    nan = np.full(t.shape, np.nan)
    columns: dict[str, FloatArray] = {"t": t}
    if energy is not None and t.shape[0] >= 2:
        terms, vdot = energy
        v = terms.total
        columns |= {
            "V": v, "Vdot": numeric_vdot(t, v),
            "V_pred": v[0] + cumulative_trapezoid(vdot.total, t, initial=0.0),
            "Vdot_pred": vdot.total, "Vdot_dissipation": vdot.dissipation,
            "Vdot_load_balance": vdot.load_balance, "Vdot_share_rate": vdot.share_rate,
            "V_leader": terms.leader, "V_object": terms.object,
        }  # fmt: skip
        for k in range(1, arms):
            columns[f"V_follower{k + 1}"] = terms.followers[:, k - 1]
        for k in range(arms):
            columns[f"V_spring{k + 1}"] = terms.springs[:, k]
    else:
        columns |= {"V": nan, "Vdot": nan, "V_pred": nan, "Vdot_pred": nan}
    for k in range(arms):
        columns[f"theta_{k + 1}"] = run.shares[:, k]
    e2 = (run.x[:, 1:] - _targets(setup, run)).reshape(t.shape[0], -1)
    vectors = [
        ("x1", run.x[:, 0]), ("x2", run.x[:, 1]), ("e1", run.x[:, 0] - setup.team.leader.target),
        ("e2", e2), ("ef", (run.forces - run.desired).reshape(t.shape[0], -1)),
        ("Fc", run.forces.reshape(t.shape[0], -1)), ("y", run.y),
    ]  # fmt: skip
    for k in range(arms):
        vectors += [(f"F{k + 1}", run.forces[:, k]), (f"Fd{k + 1}", run.desired[:, k])]
        vectors += [(f"q{k + 1}", run.q[k]), (f"tau{k + 1}", run.tau[k])]
    for prefix, array in vectors:
        for i in range(array.shape[1]):
            columns[f"{prefix}_{i}"] = array[:, i]
    return columns


def _summary(
    setup: StarSetup,
    run: StarTrajectory,
    energy: tuple[StarTerms, StarVdot] | None,
    columns: dict[str, FloatArray],
) -> dict[str, Any]:
    scenario, team = setup.scenario, setup.team
    ef = columns_vector(columns, "ef")
    e1, e2 = columns_vector(columns, "e1"), columns_vector(columns, "e2")
    described: dict[str, Any] = {
        "scenario": {
            "name": scenario.name, "description": scenario.description, "engine": "paper",
            "model": [arm.model for arm in scenario.arms], "arms": team.arms, "dof": team.dof,
            "duration": scenario.duration, "control_dt": scenario.control_dt,
        },
        "axes": list(setup.axes), "arms": team.arms,
        "leader_target": team.leader.target.tolist(),
        "follower_target": _targets(setup, run)[-1, 0].tolist(),
        "desired_force": run.desired[-1].reshape(-1).tolist(),
        "theta_final": run.shares[-1].tolist(),
        "object_mass": float(scenario.object.mass),
        "load_mass_model": float(scenario.load.mass or scenario.object.mass),
        "load_imbalance": setup.imbalance.tolist(),
        **stop_summary(run.diverged, run.stop_reason, scenario.wall_budget),
        "t_end": float(run.t[-1]),
    }  # fmt: skip
    failures: list[str] = []
    if run.stop_reason is not None:
        failures.append(run.stop_reason)
    if energy is None or run.t.shape[0] < 2:
        failures.append(
            "a follower's kf is outside the proof (kf ≤ −1): V is not positive definite, "
            "there is nothing to certify"
            if energy is None
            else "too few samples to certify"
        )
        return {
            "passed": False, "certificate_checked": False, "V0": None, "V_final": None,
            "final_position_error": float(np.linalg.norm(e1[-1])),
            "final_force_error": float(np.linalg.norm(ef[-1])), "failures": failures,
            **described,
        }  # fmt: skip
    _, vdot = energy
    tol = scenario.certificate
    certificate = certify(
        run.t, columns["V"], vdot.total, e1, e2, ef, rtol=tol.rtol, atol=tol.atol,
        position_tol=tol.position_tol, force_tol=tol.force_tol,
        settle_fraction=tol.settle_fraction,
    )  # fmt: skip
    failures += certificate.failures
    work = cumulative_trapezoid(vdot.load_balance, run.t, initial=0.0)
    balanced = float(np.abs(vdot.load_balance).max()) <= max(tol.atol, 1e-9 * abs(columns["V"][0]))
    if not balanced:
        left = setup.object.load - np.einsum("kij,kj->i", team.grasp, run.desired[0])
        failures.append(
            "the desired wrenches do not balance the load: the load-balance work "
            f"ẏᵀ(w − Σ G_k F_d,k) reached {float(np.abs(vdot.load_balance).max()):.4g} W "
            f"({float(work[-1]):.4g} J in all; w − Σ G_k F_d,k = "
            f"{np.round(left, 6).tolist()})"
        )
    return {
        **certificate.summary(),
        "passed": bool(certificate.passed and run.stop_reason is None and balanced),
        "certificate_checked": True,
        "load_balanced": balanced,
        "load_balance_max_power": float(np.abs(vdot.load_balance).max()),
        "load_balance_work": float(work[-1]),
        "share_rate_max_power": float(np.abs(vdot.share_rate).max()),
        "failures": failures,
        **described,
    }


def columns_vector(columns: dict[str, FloatArray], prefix: str) -> FloatArray:
    """The columns ``prefix_0, prefix_1, ...`` as one (T, m) array."""
    count = sum(
        1 for key in columns if key.startswith(prefix + "_") and key[len(prefix) + 1 :].isdigit()
    )
    return np.stack([columns[f"{prefix}_{i}"] for i in range(count)], axis=1)
