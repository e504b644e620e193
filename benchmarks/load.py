"""Timings of tandem.load, all measured in one run; prints one JSON object.

Run: ``python benchmarks/load.py`` (``TANDEM_BENCH_REPEATS`` sets the repeats, default 31).

Instances are two Franka Panda arms (``tandem.robots.load("panda")``, real Pinocchio
dynamics) at random configurations, random joint velocities and accelerations
(``B = D q̈ + C q̇ + G``), holding a 10 kg object that accelerates at random
(``F_o = m g − m a``, plus a random torque); the torque limits are the Panda's URDF effort
limits (87 and 12 N m). Without Pinocchio the script falls back to synthetic 7-DOF arms
and says so in ``"instances"``.

Goals: ``optimal_theta`` ≤ 3 µs per call for one 7-DOF pair; batched ≥ 5 million
instances/s; ``distribute`` ≤ 30 µs per solve; ≥ 100× faster than cvxpy on the same problem.
``optimal_theta`` with an internal wrench ``F_i`` (eq 37 as printed) ≤ 1 µs for one
pair; ``optimal_theta_internal_offsets_us`` times the same with the grasp offsets of eq 29.

Every figure is the median over the repeats (``*_min`` is the best repeat, a view of the
cost without interference from other processes). ``reference_numpy_matvec_us`` times one
bare ``F @ J`` (6 × 7) to show how fast the machine was during the run. cvxpy (with
Clarabel) solves the same QP over the wrenches two ways: a parametrised (DPP) problem
re-solved with new values, cvxpy's fastest use, and a problem built afresh per solve.
"""

from __future__ import annotations

import gc
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from tandem.errors import InfeasibleDistribution
from tandem.load import distribute, optimal_split, optimal_theta

MASS = 10.0  # [kg]
G_WORLD = np.array([0.0, 0.0, -9.81])
OFFSETS = np.array([[0.0, -0.3, 0.0], [0.0, 0.3, 0.0]])  # grasps at the ends of a 0.6 m beam


def _seconds_per_call(
    fn: Callable[..., object], calls: int, args: tuple[Any, ...], kwargs: dict[str, Any]
) -> float:
    start = time.perf_counter_ns()
    for _ in range(calls):
        fn(*args, **kwargs)
    return (time.perf_counter_ns() - start) * 1e-9 / calls


def _timings(
    fn: Callable[..., object],
    calls: int,
    repeats: int,
    args: tuple[Any, ...] = (),
    kwargs: dict[str, Any] | None = None,
) -> list[float]:
    """``repeats`` mean times per call of ``fn(*args, **kwargs)`` [s], after a warm-up."""
    keywords = kwargs or {}
    _seconds_per_call(fn, max(1, calls // 10), args, keywords)
    return [_seconds_per_call(fn, calls, args, keywords) for _ in range(repeats)]


def _instances(count: int, rng: np.random.Generator) -> tuple[str, list[dict[str, Any]]]:
    """``count`` two-arm instances: biases, Jacobians, object wrench, torque limits."""
    try:
        from tandem.robots import load

        arm = load("panda")
    except Exception:  # pragma: no cover (no robot data)
        arm = None
    out = []
    for _ in range(count):
        accel = rng.normal(0.0, 1.0, 3)
        wrench = np.concatenate([MASS * (G_WORLD - accel), rng.normal(0.0, 1.0, 3)])
        if arm is not None:
            bs, js = [], []
            for _ in range(2):
                q = arm.random_configuration(rng)
                qd = rng.uniform(-0.5, 0.5, arm.nv)
                qdd = rng.uniform(-1.0, 1.0, arm.nv)
                dyn = arm.dynamics(q, qd)
                bs.append(dyn.mass @ qdd + dyn.bias)
                js.append(np.ascontiguousarray(dyn.jacobian))
            limits: tuple[Any, Any] = (arm, arm)
        else:
            bs = [rng.normal(0.0, 5.0, 7) for _ in range(2)]
            js = [rng.normal(0.0, 0.4, (6, 7)) for _ in range(2)]
            limits = (np.array([87.0] * 4 + [12.0] * 3),) * 2
        out.append({"b": bs, "j": js, "wrench": wrench, "limits": limits})
    source = (
        "two Panda arms (Pinocchio) at random q, q̇, q̈; 10 kg object"
        if arm is not None
        else "synthetic 7-DOF arms (tandem.robots.load('panda') unavailable)"
    )
    return source, out


def _cvxpy_problems(limits_nm: list[np.ndarray]) -> tuple[Any, Callable[[dict[str, Any]], float]]:
    """The same QP in cvxpy: a parametrised (DPP) problem re-solved, and a fresh build."""
    import cvxpy as cp

    f = cp.Variable((2, 6))
    j_par = [cp.Parameter((6, 7)) for _ in range(2)]
    b_par = [cp.Parameter(7) for _ in range(2)]
    w_par = cp.Parameter(6)
    taus = [b_par[k] - j_par[k].T @ f[k] for k in range(2)]
    param = cp.Problem(
        cp.Minimize(sum(cp.sum_squares(t) for t in taus)),
        [f[0] + f[1] == w_par] + [cp.abs(t) <= lim for t, lim in zip(taus, limits_nm, strict=True)],
    )

    def solve_param(inst: dict[str, Any]) -> float:
        for k in range(2):
            j_par[k].value = inst["j"][k]
            b_par[k].value = inst["b"][k]
        w_par.value = inst["wrench"]
        param.solve(solver=cp.CLARABEL)
        return float(param.value)

    def solve_fresh(inst: dict[str, Any]) -> float:
        fv = cp.Variable((2, 6))
        ts = [inst["b"][k] - inst["j"][k].T @ fv[k] for k in range(2)]
        cons = [fv[0] + fv[1] == inst["wrench"]]
        cons += [cp.abs(t) <= lim for t, lim in zip(ts, limits_nm, strict=True)]
        problem = cp.Problem(cp.Minimize(sum(cp.sum_squares(t) for t in ts)), cons)
        problem.solve(solver=cp.CLARABEL)
        return float(problem.value)

    return solve_param, solve_fresh


def main() -> None:
    repeats = int(os.environ.get("TANDEM_BENCH_REPEATS", "31"))
    rng = np.random.default_rng(0)
    source, pool = _instances(400, rng)
    limits_nm = [
        np.asarray(getattr(lim, "effort_limit", lim), dtype=float) for lim in pool[0]["limits"]
    ]

    # --- how fast is this machine right now: one bare numpy product -------------------
    w0, j0 = pool[0]["wrench"], pool[0]["j"][0]
    reference = _timings(w0.dot, 20000, repeats, (j0,))

    # --- optimal_theta, one 7-DOF pair ------------------------------------------------
    single = []
    for inst in pool[:repeats]:
        args = (inst["b"], inst["j"], inst["wrench"])
        single += _timings(optimal_theta, 20000, 1, args)
    theta_us = statistics.median(single) * 1e6

    # --- optimal_theta with an internal wrench F_i (eq 37 as printed), and with eq 29 ---
    # a squeeze [N] and a twist [N m] at arm 1's grasp (its own generator, so that the
    # instances of the other figures stay those of earlier runs)
    internals = np.random.default_rng(1).normal(0.0, 5.0, (repeats, 6))
    with_internal = []
    with_offsets = []
    for inst, f_i in zip(pool[:repeats], internals, strict=True):
        args = (inst["b"], inst["j"], inst["wrench"], f_i)
        with_internal += _timings(optimal_theta, 20000, 1, args)
        with_offsets += _timings(optimal_theta, 20000, 1, args, {"offsets": OFFSETS})
    internal_us = statistics.median(with_internal) * 1e6
    offsets_us = statistics.median(with_offsets) * 1e6

    # --- optimal_theta, batched -------------------------------------------------------
    count = int(os.environ.get("TANDEM_BENCH_BATCH", "200000"))
    pick = rng.integers(0, len(pool), count)
    b_batch = [np.stack([pool[i]["b"][k] for i in pick]) for k in range(2)]
    j_batch = [np.stack([pool[i]["j"][k] for i in pick]) for k in range(2)]
    w_batch = np.stack([pool[i]["wrench"] for i in pick]) + rng.normal(0.0, 1.0, (count, 6))
    batched = _timings(optimal_theta, 1, max(5, repeats // 2), (b_batch, j_batch, w_batch))
    batched_s = statistics.median(batched)
    check = optimal_theta(b_batch, j_batch, w_batch)
    spot = [int(i) for i in rng.integers(0, count, 50)]
    batch_error = max(
        abs(check[i] - optimal_theta([b[i] for b in b_batch], [j[i] for j in j_batch], w_batch[i]))
        for i in spot
    )

    del b_batch, j_batch, w_batch, check  # free ~170 MB before the µs timings
    gc.collect()

    # --- distribute with the Panda's torque limits ------------------------------------
    feasible = []
    for inst in pool:
        try:
            inst["dist"] = distribute(
                inst["b"], inst["j"], inst["wrench"], torque_limits=inst["limits"]
            )
        except InfeasibleDistribution:
            continue
        feasible.append(inst)
    active = sum(bool(inst["dist"].active) for inst in feasible)
    timed = feasible[:200]

    def run_all() -> None:
        for inst in timed:
            distribute(inst["b"], inst["j"], inst["wrench"], torque_limits=inst["limits"])

    dist_runs = [t / len(timed) for t in _timings(run_all, 1, repeats)]
    distribute_us = statistics.median(dist_runs) * 1e6
    solver_us = statistics.median(inst["dist"].solve_time for inst in timed) * 1e6

    # --- the same problems through cvxpy, in this run ---------------------------------
    solve_param, solve_fresh = _cvxpy_problems(limits_nm)
    sample = timed[:40]
    agreement = max(
        abs(solve_param(inst) - inst["dist"].energy) / max(1.0, inst["dist"].energy)
        for inst in sample
    )

    def param_all() -> None:
        for inst in sample:
            solve_param(inst)

    def fresh_all() -> None:
        for inst in sample[:20]:
            solve_fresh(inst)

    cvxpy_param_us = statistics.median(_timings(param_all, 1, 5)) / len(sample) * 1e6
    cvxpy_fresh_us = statistics.median(_timings(fresh_all, 1, 3)) / 20 * 1e6

    # --- energy: the full QP against the θ-only split (eq 31 with eq 37) ---------------
    savings = []
    theta_violates = 0
    for inst in feasible:
        theta_only = optimal_split(inst["b"], inst["j"], inst["wrench"])
        full = distribute(inst["b"], inst["j"], inst["wrench"], torque_limits=None)
        savings.append(1.0 - full.energy / theta_only.energy)
        over = [
            np.any(np.abs(t) > lim) for t, lim in zip(theta_only.torques, limits_nm, strict=True)
        ]
        theta_violates += any(over)
    first = feasible[0]
    first_theta = optimal_split(first["b"], first["j"], first["wrench"]).energy
    first_full = distribute(first["b"], first["j"], first["wrench"], torque_limits=None).energy

    results = {
        "instances": source,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "cpus": os.cpu_count(),
            "processor": platform.machine(),
        },
        "repeats": repeats,
        "reference_numpy_matvec_us": round(statistics.median(reference) * 1e6, 3),
        "reference_numpy_matvec_min_us": round(min(reference) * 1e6, 3),
        "optimal_theta_single_us": round(theta_us, 3),
        "optimal_theta_single_min_us": round(min(single) * 1e6, 3),
        "optimal_theta_internal_us": round(internal_us, 3),
        "optimal_theta_internal_min_us": round(min(with_internal) * 1e6, 3),
        "optimal_theta_internal_offsets_us": round(offsets_us, 3),
        "optimal_theta_batched_instances_per_s": round(count / batched_s),
        "optimal_theta_batched_best_instances_per_s": round(count / min(batched)),
        "optimal_theta_batch_size": count,
        "optimal_theta_batch_max_abs_error_vs_single": batch_error,
        "distribute_us": round(distribute_us, 2),
        "distribute_min_us": round(min(dist_runs) * 1e6, 2),
        "distribute_daqp_solve_us": round(solver_us, 2),
        "distribute_instances_timed": len(timed),
        "distribute_feasible_fraction": round(len(feasible) / len(pool), 3),
        "distribute_with_active_limits_fraction": round(active / len(feasible), 3),
        "cvxpy_parametrised_resolve_us": round(cvxpy_param_us, 1),
        "cvxpy_fresh_build_us": round(cvxpy_fresh_us, 1),
        "speedup_vs_cvxpy_parametrised": round(cvxpy_param_us / distribute_us, 1),
        "speedup_vs_cvxpy_fresh": round(cvxpy_fresh_us / distribute_us, 1),
        "cvxpy_max_relative_energy_difference": agreement,
        "energy_saving_full_qp_vs_theta_split": {
            "first_instance_percent": round(100 * (1 - first_full / first_theta), 2),
            "first_instance_energy_theta_split": round(first_theta, 3),
            "first_instance_energy_full_qp": round(first_full, 3),
            "median_percent": round(100 * statistics.median(savings), 2),
            "mean_percent": round(100 * statistics.mean(savings), 2),
            "min_percent": round(100 * min(savings), 2),
            "theta_split_violates_limits_fraction": round(theta_violates / len(feasible), 3),
        },
        "goals": {
            "optimal_theta_single_us<=3": theta_us <= 3.0,
            "optimal_theta_internal_us<=1": internal_us <= 1.0,
            "batched>=5e6_per_s": count / batched_s >= 5e6,
            "distribute_us<=30": distribute_us <= 30.0,
            "speedup_vs_cvxpy>=100 (parametrised)": cvxpy_param_us / distribute_us >= 100,
            "speedup_vs_cvxpy>=100 (fresh)": cvxpy_fresh_us / distribute_us >= 100,
        },
    }
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
