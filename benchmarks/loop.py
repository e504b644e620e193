"""The 1 kHz hot paths of the mujoco engine, and how well each shipped carry tracks its
plan. Prints one JSON object.

Every shipped MuJoCo scenario (``scenarios/beam_carry.toml``, ``asymmetric_carry.toml``,
``three_arm_plate.toml``) runs ``TANDEM_BENCH_REPEATS`` times (default 3) as
``tandem simulate`` runs it (no video); each figure below is taken over all those runs of
one scenario, so that a figure at the top and the same figure of ``beam_carry`` under
``tracking`` are one number (no run is picked as the least loaded one):

* ``controller_step_us``: the carry controller's step for two 7-DOF Pandas (both arms'
  dynamics, θ* of eq 37, both control laws with their feed-forward, V) as the beam carry's
  loop ran it, over the carry phase of every run pooled: P50, P99, P99.9 and the maximum
  [µs]. On the loop's C path (:mod:`tandem.sim.mujoco.fastloop`) that is the fused C step
  alone; ``reference_loop`` gives the same figures of one run of the Python reference loop
  (``TANDEM_REFERENCE_LOOP=1``), where the step is the public ``CarryController.step``;
* ``realtime_factor``: the beam carry (physics, control, monitoring and logging; no
  video), simulated seconds per wall-clock second (median over the runs);
* ``loop_over_mj_step``: the beam carry's loop wall time per control step over the time
  of plain ``mj_step`` on the same scene, replaying that run's logged torques and grasp
  switches right after it (median over the runs) [-];
* ``optimal_theta_internal_us``: eq 37 with an internal wrench F_i and eq 29 offsets for
  one 7-DOF pair, median µs per call;
* ``three_arm_step_us``: the same step for three Pandas carrying the triangular plate
  (the simplex shares instead of θ*), P50, P99, P99.9, max [µs];
* ``tracking``: per scenario, the worst tracking figures over the carry after the
  settling window at each phase switch (:func:`tandem.sim.mujoco.tracking.carry_tracking`:
  the follower wrench error, the true internal wrench against the planned one, the
  object's path error, the largest F_d change between two control steps, each with where
  and when; from its first run, the runs being the same), the goals it misses, and the
  step's P50 and the loop's ratio to ``mj_step`` over its runs.

Run: ``python benchmarks/loop.py`` (``TANDEM_BENCH_REPEATS=1`` for one run of each).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from tandem.load import optimal_theta
from tandem.scenario.read import read_scenario, read_scenario_file
from tandem.sim.mujoco.loop import CarryLog, run_loop
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.setup import CarrySetup, build_setup
from tandem.sim.mujoco.tracking import carry_tracking

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("beam_carry", "asymmetric_carry", "three_arm_plate")
GOALS = {
    "controller_step_p50_us": 15.0,
    "controller_step_p999_us": 80.0,
    "three_arm_step_p50_us": 45.0,
    "optimal_theta_internal_us": 1.0,
    "realtime_factor": 10.0,
    "loop_over_mj_step": 2.0,
    "follower_force_error": "max(1 N, 5 % of the follower's share)",
    "follower_moment_error_Nm": 0.1,
    "internal_wrench_force_error_N": 1.0,
    "internal_wrench_moment_error_Nm": 0.1,
    "path_error_m": 2e-3,
    "held_force_jump_N": 0.05,
    "held_moment_jump_Nm": 0.005,
}


def _setup(name: str) -> CarrySetup:
    text, folder = read_scenario_file(ROOT / "scenarios" / f"{name}.toml")
    scenario = read_scenario(text, source=folder, filename=f"{name}.toml")
    scenario = scenario.model_copy(update={"video": False})
    return build_setup(scenario)  # type: ignore[arg-type]


def _run(setup: CarrySetup) -> CarryLog:
    """The scenario's loop, as ``tandem simulate`` runs it (no video)."""
    s = setup.scenario
    return run_loop(
        Plant(setup.scene), setup.controller(), duration=s.duration, control_dt=s.control_dt,
        substeps=setup.substeps, weight_scale=s.object.mass * 9.81, wall_budget=s.wall_budget,
    )  # fmt: skip


def _mj_step_us(setup: CarrySetup, log: CarryLog) -> float:
    """Plain ``mj_step`` per control step [µs]: the run's torques and grasp switches
    replayed on a fresh ``MjData`` of the same scene, only the steps timed."""
    scene = setup.scene
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    torques = np.concatenate(log.tau, axis=1)
    actuators = np.concatenate(scene.actuator_arm)
    closed = False
    clock = time.perf_counter
    total = 0.0
    for row in range(log.steps - 1):
        if not closed and log.grasp_closed[row] > 0.5:
            for index in scene.grasp_eq:
                data.eq_active[index] = 1
            data.eq_active[scene.fixture_eq] = 0
            closed = True
        data.ctrl[actuators] = torques[row]
        tick = clock()
        mujoco.mj_step(model, data, nstep=setup.substeps)
        total += clock() - tick
    return 1e6 * total / max(log.steps - 1, 1)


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


def _carry_us(log: CarryLog) -> np.ndarray:
    carry = np.array([p == "carry" for p in log.phase])
    return log.controller_us[carry]


def _percentiles(us: np.ndarray) -> dict[str, float]:
    p50, p99, p999 = (float(np.percentile(us, p)) for p in (50, 99, 99.9))
    return {"p50": p50, "p99": p99, "p999": p999, "max": float(us.max()), "steps": int(us.size)}


def _scenario(name: str, repeats: int) -> dict[str, Any]:
    """``repeats`` runs of a shipped scenario: its tracking figures (first run), misses,
    and the speed over all runs."""
    setup = _setup(name)
    logs, ratios, loop_us, mj_us = [], [], [], []
    for _ in range(repeats):
        log = _run(setup)
        logs.append(log)
        mj_us.append(_mj_step_us(setup, log))
        loop_us.append(1e6 * log.wall_time / max(log.steps, 1))
        ratios.append(loop_us[-1] / mj_us[-1])
    summary, failures = carry_tracking(logs[0], setup.plan)
    steps = np.concatenate([_carry_us(log) for log in logs])
    return {
        "arms": [a.model for a in setup.scenario.arms],
        **summary,
        "failures": failures,
        "controller_step_us": _percentiles(steps),
        "controller_step_p50_us": float(np.median(steps)),
        "controller_step_p50_runs_us": [float(np.median(_carry_us(log))) for log in logs],
        "loop_step_us": statistics.median(loop_us),
        "mj_step_us": statistics.median(mj_us),
        "loop_over_mj_step": statistics.median(ratios),
        "loop_over_mj_step_runs": ratios,
        "realtime_factor": statistics.median(float(log.t[-1] / log.wall_time) for log in logs),
        "incomplete": any(log.incomplete for log in logs),
    }


def _fast_loop() -> str:
    """Whether the loop's C path runs here ("on"), else why not (a tree without it too)."""
    try:
        from tandem.sim.mujoco import fastloop
    except ImportError:
        return "not in this tree"
    return fastloop.unavailable() or "on"


def _reference(name: str) -> dict[str, Any]:
    """One run of the Python reference loop: its controller step and loop ratio."""
    setup = _setup(name)
    os.environ["TANDEM_REFERENCE_LOOP"] = "1"
    try:
        log = _run(setup)
    finally:
        del os.environ["TANDEM_REFERENCE_LOOP"]
    mj_us = _mj_step_us(setup, log)
    return {
        "controller_step_us": _percentiles(_carry_us(log)),
        "loop_over_mj_step": 1e6 * log.wall_time / max(log.steps, 1) / mj_us,
    }


def main() -> None:
    repeats = int(os.environ.get("TANDEM_BENCH_REPEATS", "3"))
    tracking = {name: _scenario(name, repeats) for name in SCENARIOS}
    beam, plate = tracking["beam_carry"], tracking["three_arm_plate"]
    out = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "repeats": repeats,
        "fast_loop": _fast_loop(),
        "controller_step_us": beam["controller_step_us"],
        "controller_step_p50_all_runs_us": beam["controller_step_p50_runs_us"],
        "realtime_factor": beam["realtime_factor"],
        "loop_over_mj_step": beam["loop_over_mj_step"],
        "loop_over_mj_step_runs": beam["loop_over_mj_step_runs"],
        "reference_loop": _reference("beam_carry"),
        "optimal_theta_internal_us": _theta_us(),
        "three_arm_step_us": plate["controller_step_us"],
        "tracking": tracking,
        "load_average": os.getloadavg(),
        "goals": GOALS,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
