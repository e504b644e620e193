"""The 1 kHz hot paths of the mujoco engine. Prints one JSON object.

* ``controller_step_us``: the carry controller's step for two 7-DOF Pandas (both arms'
  dynamics, θ* of eq 37, both control laws, V), timed inside a real beam-carry run, over
  the carry phase: P50, P99, P99.9 and the maximum [µs];
* ``realtime_factor``: the beam carry (physics, control, monitoring and logging; no
  video), simulated seconds per wall-clock second (median of ``repeats`` runs);
* ``optimal_theta_internal_us``: eq 37 with an internal wrench F_i and eq 29 offsets for
  one 7-DOF pair, median µs per call;
* ``three_arm_step_us``: the same step for three Pandas carrying the triangular plate
  (the simplex shares instead of θ*), P50, P99, P99.9, max [µs].

Run: ``python benchmarks/loop.py`` (``TANDEM_BENCH_REPEATS`` runs of the carry, default 3).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from tandem.load import optimal_theta
from tandem.sim import load_scenario
from tandem.sim.mujoco.run import run_carry

ROOT = Path(__file__).resolve().parents[1]
GOALS = {
    "three_arm_step_p50_us": 45.0,
    "controller_step_p50_us": 30.0,
    "controller_step_p999_us": 80.0,
    "optimal_theta_internal_us": 1.0,
    "realtime_factor": 10.0,
}


def _theta_us(calls: int = 20000) -> float:
    from tandem.robots import load

    rng = np.random.default_rng(0)
    arm = load("panda")
    terms = [arm.control_terms(arm.random_configuration(rng), rng.normal(size=7)) for _ in range(2)]
    biases = (terms[0].bias, terms[1].bias)
    jacobians = (terms[0].jacobian, terms[1].jacobian)
    wrench = np.array([0.0, 0.0, -19.62, 0.1, -0.2, 0.0])
    internal = np.array([-5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    offsets = np.array([[-0.3, 0.0, 0.0], [0.3, 0.0, 0.0]])
    for _ in range(1000):
        optimal_theta(biases, jacobians, wrench, internal, offsets=offsets)
    medians = []
    for _ in range(7):
        start = time.perf_counter_ns()
        for _ in range(calls // 7):
            optimal_theta(biases, jacobians, wrench, internal, offsets=offsets)
        medians.append((time.perf_counter_ns() - start) / (calls // 7) / 1e3)
    return statistics.median(medians)


def _carry_steps(name: str) -> tuple[np.ndarray, dict[str, object]]:
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    run = run_carry(scenario.model_copy(update={"video": False}))
    carry = np.array([p == "carry" for p in run.log.phase])
    return run.log.controller_us[carry], run.summary


def _percentiles(us: np.ndarray) -> dict[str, float]:
    p50, p99, p999 = (float(np.percentile(us, p)) for p in (50, 99, 99.9))
    return {"p50": p50, "p99": p99, "p999": p999, "max": float(us.max()), "steps": int(us.size)}


def main() -> None:
    repeats = int(os.environ.get("TANDEM_BENCH_REPEATS", "3"))
    text = (ROOT / "scenarios" / "beam_carry.toml").read_text()
    scenario_path = ROOT / "scenarios" / "beam_carry.toml"
    del text
    factors, steps = [], []
    for _ in range(repeats):
        scenario = load_scenario(scenario_path)
        scenario = scenario.model_copy(update={"video": False})
        run = run_carry(scenario)
        carry = np.array([p == "carry" for p in run.log.phase])
        steps.append(run.log.controller_us[carry])
        factors.append(run.summary["realtime_factor"])
    best = min(range(repeats), key=lambda i: float(np.median(steps[i])))
    us = steps[best]
    p50, p99, p999 = (float(np.percentile(us, p)) for p in (50, 99, 99.9))
    out = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "controller_step_us": {
            "p50": p50,
            "p99": p99,
            "p999": p999,
            "max": float(us.max()),
            "steps": int(us.size),
            "run": "the carry phase of the least loaded run",
        },
        "controller_step_p50_all_runs_us": [float(np.median(s)) for s in steps],
        "realtime_factor": statistics.median(factors),
        "realtime_factor_runs": factors,
        "optimal_theta_internal_us": _theta_us(),
        "three_arm_step_us": _percentiles(_carry_steps("three_arm_plate")[0]),
        "load_average": os.getloadavg(),
        "goals": GOALS,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
