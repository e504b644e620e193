"""Timings of tandem sweep, all measured in one run; prints one JSON object.

Run: ``python benchmarks/sweep.py``. Environment: ``TANDEM_BENCH_SWEEP_PARTS`` (which
parts to run, a comma list of ``point``, ``full``, ``theta``, ``mujoco``; default all),
``TANDEM_BENCH_SWEEP_RUNS`` (runs per point-model scaling measurement, default 4000),
``TANDEM_BENCH_SWEEP_FULL`` (0 skips the end-to-end 10,000-run sweep),
``TANDEM_BENCH_BATCH`` (optimal_theta batch size, default 1,000,000),
``TANDEM_BENCH_MUJOCO_RUNS`` (MuJoCo carries per measurement, default 16) and
``TANDEM_BENCH_MUJOCO_ROUNDS`` (measurements per worker count, default 3).

- ``mujoco_carries_per_s_1_worker`` / ``_2_workers``: short MuJoCo beam carries
  (``scenarios/robustness_beam.toml``'s carry, over listed payload masses, one run per
  task) per second, the median of the rounds; a LocalCluster of 1 and one of 2 worker
  processes are started and warmed up first, and each round times the one, then the
  other, so that both see the same load; ``mujoco_speedup_1_to_2`` is the ratio of the
  medians (and ``mujoco_round_speedups`` each round's). ``worker_cpu_s_per_carry`` is the
  workers' CPU seconds per carry and ``worker_core_share`` the CPU each worker got while
  timed, as a fraction of a core (medians): on a machine whose cores other work also
  uses, the workers' share, not tandem, bounds the speed-up.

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
ROBUSTNESS = ROOT / "scenarios" / "robustness_beam.toml"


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


def _mujoco_spec(runs: int) -> Any:
    """robustness_beam.toml's carry over ``runs`` payload masses (1 to 5 kg), a run a task."""
    text = ROBUSTNESS.read_text(encoding="utf-8")
    masses = ", ".join(repr(float(m)) for m in np.linspace(1.0, 5.0, runs))
    grid = f'[sweep]\nbatch = 1\n[sweep.grid]\n"object.mass" = [{masses}]\n'
    return parse_sweep(text[: text.index("[sweep]")] + grid, source=ROBUSTNESS.parent)


def _medians(values: dict[int, list[float]]) -> dict[str, float]:
    return {
        f"{k}_worker{'s' if k > 1 else ''}": round(statistics.median(v), 3)
        for k, v in values.items()
    }


def _mujoco_scaling(runs: int, rounds: int) -> dict[str, Any]:
    """MuJoCo carries per second on 1 and on 2 workers, the rounds interleaved."""
    import dask
    from distributed import Client, LocalCluster

    spec = _mujoco_spec(runs)
    rates: dict[int, list[float]] = {1: [], 2: []}
    cpu_per_run: dict[int, list[float]] = {1: [], 2: []}  # the workers' CPU s per carry
    share: dict[int, list[float]] = {1: [], 2: []}  # of a core per worker, while timed
    settings = {"threads_per_worker": 1, "processes": True, "host": "127.0.0.1"}
    with (
        dask.config.set(LOCAL_CLUSTER_CONFIG),
        LocalCluster(n_workers=1, dashboard_address="127.0.0.1:0", **settings) as one,
        LocalCluster(n_workers=2, dashboard_address="127.0.0.1:0", **settings) as two,
        Client(one) as client_one,
        Client(two) as client_two,
    ):
        clients = {1: client_one, 2: client_two}
        warm = list(spec.points())[:1]
        for client in clients.values():
            client.run(run_chunk, spec, warm)  # imports, the URDF and first calls, untimed
        for _ in range(rounds):
            for workers, client in clients.items():
                cpu_before = sum(client.run(time.process_time).values())
                with tempfile.TemporaryDirectory() as folder:
                    summary = run_sweep(spec, Path(folder) / "out", client=client)
                assert summary["ok"] == summary["computed"] == runs, summary
                cpu = sum(client.run(time.process_time).values()) - cpu_before
                rates[workers].append(summary["runs_per_second"])
                cpu_per_run[workers].append(cpu / runs)
                share[workers].append(cpu / (summary["compute_time"] * workers))
    one_rate, two_rate = statistics.median(rates[1]), statistics.median(rates[2])
    return {
        "runs": runs,
        "rounds": rounds,
        "mujoco_carries_per_s_1_worker": round(one_rate, 3),
        "mujoco_carries_per_s_2_workers": round(two_rate, 3),
        "mujoco_speedup_1_to_2": round(two_rate / one_rate, 3),
        "mujoco_round_speedups": [round(b / a, 3) for a, b in zip(rates[1], rates[2], strict=True)],
        "mujoco_rates": {f"{k}_worker{'s' if k > 1 else ''}": v for k, v in rates.items()},
        "worker_cpu_s_per_carry": _medians(cpu_per_run),
        "worker_core_share": _medians(share),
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


def _theta_all(count: int) -> dict[str, Any]:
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
    return {
        "memory_bandwidth_GB_per_s": round(bandwidth / 1e9, 2),
        "optimal_theta_batched": {"batch": count, **theta},
    }


def main() -> None:
    parts = set(os.environ.get("TANDEM_BENCH_SWEEP_PARTS", "point,full,theta,mujoco").split(","))
    runs = int(os.environ.get("TANDEM_BENCH_SWEEP_RUNS", "4000"))
    full = os.environ.get("TANDEM_BENCH_SWEEP_FULL", "1") != "0" and "full" in parts
    count = int(os.environ.get("TANDEM_BENCH_BATCH", "1000000"))
    load_before = os.getloadavg()
    out: dict[str, Any] = {"machine": {"cpus": os.cpu_count()}}
    goals: dict[str, bool] = {}

    if "point" in parts:
        one = _rate(1, runs)
        two = _rate(2, runs)
        efficiency = two["runs_per_s"] / (2 * one["runs_per_s"])
        out["point_runs_per_s_1_worker"] = round(one["runs_per_s"], 1)
        out["point_runs_per_s_2_workers"] = round(two["runs_per_s"], 1)
        out["scaling_efficiency_1_to_2"] = round(efficiency, 3)
        out["scaling_runs"] = {"1_worker": one, "2_workers": two}
        goals["scaling_efficiency>=0.8"] = efficiency >= 0.8
    if full:
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            run_sweep(load_sweep(GAINS), Path(folder) / "out", workers=2)
        seconds = time.perf_counter() - start
        out["sweep_gains_10000_runs_s"] = round(seconds, 2)
        goals["10000_runs_within_30_s"] = seconds <= 30.0
    if "theta" in parts:
        out.update(_theta_all(count))
        for name in ("without_F_i", "with_F_i"):
            fraction = out["optimal_theta_batched"][name]["fraction_of_bandwidth_limit"]
            goals[f"optimal_theta>=50%_of_bandwidth ({name})"] = fraction >= 0.5
    if "mujoco" in parts:
        mujoco_runs = int(os.environ.get("TANDEM_BENCH_MUJOCO_RUNS", "16"))
        rounds = int(os.environ.get("TANDEM_BENCH_MUJOCO_ROUNDS", "3"))
        load_mujoco = os.getloadavg()
        out["mujoco"] = _mujoco_scaling(mujoco_runs, rounds)
        out["mujoco"]["load_average_before"] = [round(v, 2) for v in load_mujoco]
        out["mujoco"]["load_average_after"] = [round(v, 2) for v in os.getloadavg()]
        goals["mujoco_speedup_1_to_2>=1.7"] = out["mujoco"]["mujoco_speedup_1_to_2"] >= 1.7
    out["machine"]["load_average_before"] = [round(v, 2) for v in load_before]
    out["machine"]["load_average_after"] = [round(v, 2) for v in os.getloadavg()]
    out["goals"] = goals
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
