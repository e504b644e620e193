"""Friction grasps: the shipped cell under both splits, and what the constrained split
costs. Prints one JSON object.

* ``runs``: ``scenarios/friction_beam_carry.toml`` (μ = 0.5, 30 N on each pad, a 2 kg
  beam) under ``[load] distribution = "paper"`` (eq 31/37 at F_i = 0) and
  ``"constrained"``: per arm the worst slip of its pads on the beam [mm] and the least
  friction margin planned over the carry, the carry steps the QP had no solution, and the
  controller step over the carry, P50 and P99 [µs] (timed inside the run as the loop runs
  it: on the loop's C path the fused C step alone, the constrained split's QP built in C
  and warm-started from the last active set; a step whose active set does not hold goes
  back to the Python step, DAQP), ``c_path_fraction`` (the share of the run's steps the
  C path ran) and the run's wall time [s];
* ``constrained_split_us``: the constrained split alone (the QP built and solved by
  :meth:`~tandem.control.carry_split.CarrySplit.distribute`) on 500 of the run's carry
  states, P50 and P99 [µs];
* ``weld_controller_step_us``: the same cell with welded grasps and the paper's split, in
  the same loop, P50 and P99 [µs], and ``constrained_over_weld_p50``, the ratio of the
  P50s measured in this one process (the VM's load moves every figure; ``load_average``
  says how loaded it was, before and after);
* ``reference_loop``: the constrained and the welded runs again in the Python reference
  loop (``TANDEM_REFERENCE_LOOP=1``), their controller step (the Python call around the
  fused step) and wall time;
* ``replayed_controller_step_us``: per split (and welded), the controller alone on one
  run's recorded inputs, stepped back to back without the physics between its steps (in
  the loop the contacts' physics runs between two controller steps and leaves the caches
  cold; here each step is the Python call ``CarryController.step``), P50 and P99 over
  the carry's first 1.5 s [µs], and ``replayed_constrained_over_weld_p50``;
* ``goal``: the constrained controller step's P50 goal [µs] and whether it is met (in the
  loop).

Run: ``python benchmarks/friction.py [--figure docs/figures/friction_slip.png]`` (the
figure: both runs' slip and planned margins, :func:`tandem.present.slip.compare_slip_figure`).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tandem.scenario.read import read_scenario, read_scenario_file
from tandem.sim.mujoco.fastloop import FastLoop
from tandem.sim.mujoco.run import CarryRun, run_carry_setup
from tandem.sim.mujoco.setup import build_setup

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "friction_beam_carry.toml"
GOAL_P50_US = 30.0


def run(distribution: str, reference: bool = False) -> CarryRun:
    """The shipped cell with this split ("weld": welded grasps and the paper's split), in
    the loop as it runs (``reference``: the Python reference loop)."""
    text, folder = read_scenario_file(SCENARIO)
    if distribution == "weld":
        text = text.replace('kind = "friction"', 'kind = "weld"')
        text = text.replace('distribution = "constrained"', 'distribution = "paper"')
    text = text.replace('distribution = "constrained"', f'distribution = "{distribution}"')
    text = text.replace("video = true", "video = false")
    setup = build_setup(read_scenario(text, source=folder))
    os.environ["TANDEM_REFERENCE_LOOP"] = "1" if reference else "0"
    original, ran = FastLoop._block, [0]

    def counted(self: FastLoop, first: int, stop: int) -> tuple[int, int, str | None]:
        result = original(self, first, stop)
        ran[0] += result[0] - first  # the steps this block of the C path ran
        return result

    FastLoop._block = counted  # type: ignore[method-assign]
    try:
        carry = run_carry_setup(setup)
    finally:
        del os.environ["TANDEM_REFERENCE_LOOP"]
        FastLoop._block = original  # type: ignore[method-assign]
    C_PATH_STEPS[id(carry)] = ran[0]
    return carry


C_PATH_STEPS: dict[int, int] = {}  # per run: the steps its loop's C path ran


def loop_figures(carry: CarryRun) -> dict[str, Any]:
    """The controller step, the share of steps the C path ran and the wall time [s]."""
    return {
        "controller_step_us": step_us(carry),
        "c_path_fraction": round(C_PATH_STEPS[id(carry)] / carry.log.steps, 4),
        "wall_s": round(carry.log.wall_time, 2),
    }


def step_us(carry: CarryRun) -> dict[str, float]:
    """The controller step over the carry, P50 and P99 [µs]."""
    times = carry.log.controller_us[np.array(carry.log.phase) == "carry"]
    return {
        "p50": round(float(np.percentile(times, 50)), 1),
        "p99": round(float(np.percentile(times, 99)), 1),
    }


def figures(carry: CarryRun) -> dict[str, Any]:
    columns, carrying = carry.columns, np.array(carry.log.phase) == "carry"
    arms = range(1, len(carry.setup.scene.arms) + 1)
    return {
        "max_slip_mm": [round(1e3 * float(np.nanmax(columns[f"true_slip{a}"])), 4) for a in arms],
        "min_friction_margin": [
            round(float(np.nanmin(columns[f"friction_margin{a}"][carrying])), 4) for a in arms
        ],
        "fallback_steps": carry.summary["friction"]["fallback_steps"],
        **loop_figures(carry),
        "passed": carry.summary["passed"],
        "failures": carry.summary["failures"],
        "stop_reason": carry.log.stop_reason,
    }


def replayed(setup: Any, steps: int) -> dict[str, float]:
    """The controller alone: a run's encoder and sensor inputs recorded (its plant driven
    by one controller), then a fresh controller stepped on them back to back, without the
    physics between its steps; P50 and P99 over the carry [µs]."""
    from tandem.sim.mujoco.plant import Plant

    plant, driver, inputs = Plant(setup.scene), setup.controller(), []
    for step in range(steps):
        t = step * setup.scenario.control_dt
        states = [plant.joint_state(k) for k in range(2)]
        readings = [plant.sensor_reading(k) for k in range(2)]
        inputs.append((t, states, readings))
        command = driver.step(t, states, readings)
        if command.close_grasp:
            plant.close_grasp()
        if command.grip is not None:
            plant.set_grip(command.grip)
        plant.step(plant.applied(command.torques), setup.substeps)
    fresh, times = setup.controller(), []
    for t, states, readings in inputs:
        tick = time.perf_counter()
        fresh.step(t, states, readings)
        times.append(1e6 * (time.perf_counter() - tick))
    carry = np.array(times)[round(setup.plan.carry_time / setup.scenario.control_dt) :]
    return {
        "p50": round(float(np.percentile(carry, 50)), 1),
        "p99": round(float(np.percentile(carry, 99)), 1),
    }


def split_alone(carry: CarryRun, count: int = 500) -> dict[str, float]:
    """The constrained split's own time on logged carry states."""
    from tandem.control.carry_split import CarrySplit

    setup, columns = carry.setup, carry.columns
    arms = setup.controller_arms
    split = CarrySplit(setup.pinch, "constrained", [a.effort_limit for a in arms])  # type: ignore[arg-type]
    rows = np.flatnonzero(np.array(carry.log.phase) == "carry")
    rows = rows[np.linspace(0, rows.size - 1, count).astype(int)]
    times = []
    for row in rows:
        terms = []
        for k, arm in enumerate(arms):
            n = int(arm.nv)
            q = np.array([columns[f"q{k + 1}_{i}"][row] for i in range(n)])
            qd = np.array([columns[f"qd{k + 1}_{i}"][row] for i in range(n)])
            terms.append(arm.control_terms(q, qd))
        load = np.array([columns[f"Fo_{j}"][row] for j in range(6)])
        offsets = np.array([[columns[f"r{k}_{j}"][row] for j in range(3)] for k in (1, 2)])
        biases = tuple(t.bias for t in terms)
        jacobians = tuple(t.jacobian for t in terms)
        tick = time.perf_counter()
        split.distribute(biases, jacobians, load, offsets)
        times.append(1e6 * (time.perf_counter() - tick))
    return {
        "p50": round(float(np.percentile(times, 50)), 1),
        "p99": round(float(np.percentile(times, 99)), 1),
    }


def main(argv: list[str]) -> None:
    before = [round(x, 2) for x in os.getloadavg()]
    weld = run("weld")
    runs = {name: run(name) for name in ("paper", "constrained")}
    out: dict[str, Any] = {
        "python": platform.python_version(),
        "load_average": before,
        "runs": {name: figures(carry) for name, carry in runs.items()},
        "weld_controller_step_us": step_us(weld),
        "weld_c_path_fraction": loop_figures(weld)["c_path_fraction"],
        "reference_loop": {name: loop_figures(run(name, True)) for name in ("constrained", "weld")},
        "constrained_split_us": split_alone(runs["constrained"]),
    }
    steps = 4500  # through the carry's first 1.5 s
    out["replayed_controller_step_us"] = {
        name: replayed(carry.setup, steps) for name, carry in (("weld", weld), *runs.items())
    }
    p50 = out["runs"]["constrained"]["controller_step_us"]["p50"]
    out["constrained_over_weld_p50"] = round(p50 / out["weld_controller_step_us"]["p50"], 2)
    replay = out["replayed_controller_step_us"]
    out["replayed_constrained_over_weld_p50"] = round(
        replay["constrained"]["p50"] / replay["weld"]["p50"], 2
    )
    out["goal"] = {"constrained_controller_step_p50_us": GOAL_P50_US, "met": p50 <= GOAL_P50_US}
    out["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    if "--figure" in argv:
        from tandem import _mpl
        from tandem.present.slip import compare_slip_figure

        path = Path(argv[argv.index("--figure") + 1])
        margin = runs["constrained"].setup.scenario.load.friction_margin
        fig = compare_slip_figure(
            [
                ("paper's split (eq 31/37, F_i = 0)", runs["paper"].columns),
                ("constrained split", runs["constrained"].columns),
            ],
            required=margin,
            title="friction_beam_carry: μ = 0.5, 30 N on each pad, a 2 kg beam",
            headless=True,
        )
        fig.savefig(path, dpi=110)
        _mpl.pyplot(headless=True).close(fig)
        out["figure"] = str(path)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main(sys.argv[1:])
