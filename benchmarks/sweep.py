"""Timings of tandem sweep, all measured in one run; prints one JSON object.

Run: ``python benchmarks/sweep.py``. Environment: ``TANDEM_BENCH_SWEEP_RUNS`` (runs per
scaling measurement, default 4000), ``TANDEM_BENCH_SWEEP_FULL`` (0 skips the end-to-end
10,000-run sweep), ``TANDEM_BENCH_BATCH`` (optimal_theta batch size, default 1,000,000).

- ``point_runs_per_s_1_worker`` / ``_2_workers``: reduced-model runs of 10 s
  (``scenarios/sweep_gains.toml``'s model) per second through dask, with a LocalCluster
  of 1 and of 2 worker processes already started and warmed up (start-up and imports
  are timed apart; the settings of ``tandem sweep``'s own cluster, LOCAL_CLUSTER_CONFIG),
  over the sweep's compute time (first task submitted to last record written), and the
  scaling efficiency ``rate_2 / (2 rate_1)``. On a 2-core machine the client and
  scheduler share the cores with the 2 workers.
- ``sweep_gains_10000_runs_s``: ``tandem sweep scenarios/sweep_gains.toml`` end to end
  (10,000 runs, the cluster's start included), as the README runs it.
- batched ``optimal_theta`` on 7-DOF pairs (the streaming kernel ``theta_batch``),
  without and with ``F_i``, against this machine's memory bandwidth measured in the same
  run (a 512 MB ``np.copyto``: bytes read plus bytes written per second): the limit is
  bandwidth / bytes per instance (the inputs read once and θ written once).

The machine is shared: ``load_average`` (1, 5, 15 min) is recorded before and after so
that the figures can be read with the load they were measured under.
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from tandem.load import optimal_theta
from tandem.sweep import load_sweep, parse_sweep, run_sweep
from tandem.sweep.engine import LOCAL_CLUSTER_CONFIG
from tandem.sweep.tasks import run_chunk

ROOT = Path(__file__).resolve().parents[1]
GAINS = ROOT / "scenarios" / "sweep_gains.toml"


def _spec(runs: int) -> Any:
    """sweep_gains.toml cut to about ``runs`` runs (a square kp × kf grid)."""
    side = max(2, round(runs**0.5))
    text = GAINS.read_text(encoding="utf-8").replace("num = 100", f"num = {side}")
    return parse_sweep(text, source=GAINS.parent)


def _rate(workers: int, runs: int) -> dict[str, float]:
    import dask
    from distributed import Client, LocalCluster

    start = time.perf_counter()
    with (
        dask.config.set(LOCAL_CLUSTER_CONFIG),  # as tandem sweep's own LocalCluster
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        ) as cluster,
        Client(cluster) as client,
    ):
        started = time.perf_counter() - start
        spec = _spec(runs)
        warm = [p for _, p in zip(range(4), spec.points(), strict=False)]
        client.run(run_chunk, spec, warm)  # each worker's imports and first calls, untimed
        with tempfile.TemporaryDirectory() as folder:
            summary = run_sweep(spec, Path(folder) / "out", client=client)
    return {
        "runs": summary["computed"],
        "seconds": summary["compute_time"],
        "runs_per_s": summary["runs_per_second"],
        "cluster_start_s": started,
    }


def _bandwidth() -> float:
    """Bytes per second of a large copy (read + write), the best of 5."""
    size = 64 * 1024 * 1024  # float64s: 512 MB
    src = np.ones(size)
    dst = np.empty(size)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - start)
    return 2 * src.nbytes / best


def _theta(count: int, internal: bool, repeats: int = 7) -> dict[str, float]:
    rng = np.random.default_rng(0)
    bs = [rng.normal(0.0, 5.0, (count, 7)) for _ in range(2)]
    js = [rng.normal(0.0, 0.4, (count, 6, 7)) for _ in range(2)]
    wrench = rng.normal(0.0, 30.0, (count, 6))
    f_i = rng.normal(0.0, 5.0, (count, 6)) if internal else None
    optimal_theta(bs, js, wrench, f_i)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        optimal_theta(bs, js, wrench, f_i)
        times.append(time.perf_counter() - start)
    inputs = sum(a.nbytes for a in [*bs, *js, wrench]) + (0 if f_i is None else f_i.nbytes)
    per_instance = (inputs + 8 * count) / count
    return {
        "instances_per_s": count / statistics.median(times),
        "best_instances_per_s": count / min(times),
        "bytes_per_instance": per_instance,
    }


def main() -> None:
    runs = int(os.environ.get("TANDEM_BENCH_SWEEP_RUNS", "4000"))
    full = os.environ.get("TANDEM_BENCH_SWEEP_FULL", "1") != "0"
    count = int(os.environ.get("TANDEM_BENCH_BATCH", "1000000"))
    load_before = os.getloadavg()

    one = _rate(1, runs)
    two = _rate(2, runs)
    efficiency = two["runs_per_s"] / (2 * one["runs_per_s"])

    end_to_end = None
    if full:
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            summary = run_sweep(load_sweep(GAINS), Path(folder) / "out", workers=2)
        end_to_end = {"runs": summary["runs"], "seconds": time.perf_counter() - start}

    bandwidth = _bandwidth()
    theta = {}
    for name, internal in (("without_F_i", False), ("with_F_i", True)):
        got = _theta(count, internal)
        limit = bandwidth / got["bytes_per_instance"]
        theta[name] = {
            **{k: round(v, 1) for k, v in got.items()},
            "bandwidth_limit_instances_per_s": round(limit),
            "fraction_of_bandwidth_limit": round(got["instances_per_s"] / limit, 3),
        }

    out = {
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_before": [round(v, 2) for v in load_before],
            "load_average_after": [round(v, 2) for v in os.getloadavg()],
        },
        "point_runs_per_s_1_worker": round(one["runs_per_s"], 1),
        "point_runs_per_s_2_workers": round(two["runs_per_s"], 1),
        "scaling_efficiency_1_to_2": round(efficiency, 3),
        "scaling_runs": {"1_worker": one, "2_workers": two},
        "sweep_gains_10000_runs_s": None if end_to_end is None else round(end_to_end["seconds"], 2),
        "memory_bandwidth_GB_per_s": round(bandwidth / 1e9, 2),
        "optimal_theta_batched": {"batch": count, **theta},
        "goals": {
            "10000_runs_within_30_s": None if end_to_end is None else end_to_end["seconds"] <= 30.0,
            "scaling_efficiency>=0.8": efficiency >= 0.8,
            "optimal_theta>=50%_of_bandwidth (without F_i)": theta["without_F_i"][
                "fraction_of_bandwidth_limit"
            ]
            >= 0.5,
            "optimal_theta>=50%_of_bandwidth (with F_i)": theta["with_F_i"][
                "fraction_of_bandwidth_limit"
            ]
            >= 0.5,
        },
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
