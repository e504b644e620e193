"""Median µs per call of ArmModel.dynamics() and ArmModel.opspace() for the Panda.

Prints one JSON object. Run: ``python benchmarks/dynamics.py``.
Goals: dynamics() ≤ 10 µs, opspace() ≤ 20 µs per call on a 2-core machine.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from tandem.robots import load


def _median_us(fn: Callable[[], object], calls: int, repeats: int) -> tuple[float, float]:
    for _ in range(calls // 10):  # warm up
        fn()
    per_call = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        per_call.append((time.perf_counter_ns() - start) / calls / 1e3)
    return statistics.median(per_call), min(per_call)


def main() -> None:
    calls = int(os.environ.get("TANDEM_BENCH_CALLS", "5000"))
    repeats = int(os.environ.get("TANDEM_BENCH_REPEATS", "21"))
    arm = load("panda")
    rng = np.random.default_rng(0)
    q = arm.random_configuration(rng)
    qd = rng.uniform(-1.0, 1.0, arm.nv)
    results: dict[str, object] = {
        "robot": "panda",
        "nv": arm.nv,
        "calls": calls,
        "repeats": repeats,
    }
    for name, fn, goal in (
        ("dynamics", lambda: arm.dynamics(q, qd), 10.0),
        ("opspace", lambda: arm.opspace(q, qd), 20.0),
        ("inverse_dynamics", lambda: arm.inverse_dynamics(q, qd, qd), None),
        ("forward_dynamics", lambda: arm.forward_dynamics(q, qd, qd), None),
    ):
        median, best = _median_us(fn, calls, repeats)
        results[f"{name}_median_us"] = round(median, 3)
        results[f"{name}_min_us"] = round(best, 3)
        if goal is not None:
            results[f"{name}_goal_us"] = goal
            results[f"{name}_meets_goal"] = median <= goal
    results["python"] = platform.python_version()
    results["machine"] = platform.machine()
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
