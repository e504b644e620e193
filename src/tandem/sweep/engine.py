"""Running a sweep on dask.distributed: chunks of runs as tasks, records as they finish.

Without a scheduler address a :class:`distributed.LocalCluster` of worker processes
bound to 127.0.0.1 is started (and stopped at the end); with one, the sweep runs on that
scheduler's workers. Each task is a chunk of ``[sweep] batch`` runs
(:func:`tandem.sweep.tasks.run_chunk`) under a key made from its runs' keys. When a
worker dies, the scheduler gives its tasks to the others; a task that keeps killing
workers (``KilledWorker``) or fails is submitted again, up to :data:`RETRIES` times, and
then its runs are recorded as failed. The client appends each finished chunk's records
to the store, so a sweep that stops and starts again continues where it stopped, and a
run key that is already recorded is never recorded again.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tandem.sweep.spec import SchedulerError, SweepSpec, TooManyRunsError, run_key
from tandem.sweep.store import Store
from tandem.sweep.tasks import run_chunk

if TYPE_CHECKING:  # distributed is imported when a sweep runs
    from dask.typing import Key
    from distributed import Client, Future, LocalCluster

__all__ = [
    "CONFIRM_RUNS",
    "LOCAL_CLUSTER_CONFIG",
    "RETRIES",
    "SCHEDULER_TIMEOUT",
    "estimate_seconds",
    "run_sweep",
]

CONFIRM_RUNS = 100_000  # larger sweeps need yes=True (``--yes``)
RETRIES = 3  # resubmissions of a chunk whose task failed or kept killing workers
SCHEDULER_TIMEOUT = 5.0  # [s] to reach a scheduler
LOCAL_CLUSTER_CONFIG: dict[str, object] = {
    # What the local cluster's processes do besides the runs. The defaults (a stack
    # sampler every 10 ms in each worker for the dashboard's profile page; system and
    # memory monitors and event-loop ticks every 20-500 ms in every process) cost the
    # 2 workers, 2 nannies and the scheduler about 30 % of a core when idle, and more
    # while busy; these are their dashboard-only or slower settings.
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.tick.interval": "1s",
}


def estimate_seconds(spec: SweepSpec, workers: int) -> float:
    """The wall time [s] the whole sweep would take on ``workers`` workers, from timing a
    few of its runs here (the first ``min(count, batch, 16)``)."""
    points = []
    for point in spec.points():
        points.append(point)
        if len(points) >= min(spec.batch, 16):
            break
    start = time.perf_counter()
    run_chunk(spec, points)
    per_run = (time.perf_counter() - start) / max(1, len(points))
    return spec.count * per_run / max(1, workers)


def _duration(seconds: float) -> str:
    for unit, size in (
        ("years", 365.25 * 86400),
        ("days", 86400),
        ("hours", 3600),
        ("minutes", 60),
    ):
        if seconds >= 2 * size:
            return f"about {seconds / size:,.0f} {unit}"
    return f"about {seconds:,.0f} s"


def _connect(scheduler: str | None, workers: int) -> tuple[Client, LocalCluster | None]:
    """``(client, cluster)``: a client of ``scheduler``, or of a new loopback LocalCluster."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            silence_logs=40,
        )
        return Client(cluster), cluster
    try:
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
    except (OSError, ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise SchedulerError(
            f"--scheduler {scheduler}: cannot reach a dask scheduler within "
            f"{SCHEDULER_TIMEOUT:g} s ({reason[:120]}); start one with `dask scheduler` and "
            "give its tcp://host:port"
        ) from None
    return client, None


def _chunk_key(spec: SweepSpec, keys: list[str], attempt: int) -> str:
    digest = hashlib.sha256(",".join(keys).encode()).hexdigest()[:16]
    return f"tandem-sweep-{spec.sweep_id}-{digest}-{attempt}"


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    yes: bool = False,
    client: Client | None = None,
    on_records: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Run (or continue) a sweep into ``out``; returns what ``summary.json`` holds.

    Args:
        spec: the sweep (:func:`~tandem.sweep.spec.load_sweep`).
        out: its folder (see :mod:`tandem.sweep.store`).
        scheduler: a dask scheduler address (``tcp://host:port``); None for a LocalCluster.
        workers: the LocalCluster's worker processes (default: the CPU count).
        yes: run a sweep of more than :data:`CONFIRM_RUNS` runs.
        client: an existing ``distributed.Client`` to use instead (not closed here).
        on_records: called with the number of runs recorded so far, after each chunk.

    Raises:
        TooManyRunsError: more than :data:`CONFIRM_RUNS` runs and not ``yes``.
        OutputConflictError: ``out`` holds something else.
        SchedulerError: the scheduler cannot be reached.
        SweepError: runs are missing at the end (should not happen).
    """
    count = workers or os.cpu_count() or 1
    if spec.count > CONFIRM_RUNS and not yes:
        seconds = estimate_seconds(spec, count)
        raise TooManyRunsError(
            f"the sweep has {spec.count:,} runs, which would take {_duration(seconds)} on "
            f"{count} worker{'s' if count != 1 else ''} ({seconds / spec.count * 1e3:.3g} ms "
            "per run measured here); pass --yes to run it, or make the grid smaller",
            runs=spec.count,
            seconds=seconds,
        )
    store = Store(out, spec)
    done = store.done()
    order: list[str] = []
    pending: dict[str, dict[str, Any]] = {}
    for point in spec.points():
        key = run_key(spec.scenario_data(point))
        order.append(key)
        if key not in done and key not in pending:
            pending[key] = point
    resumed = len(set(order) & set(done))
    start = time.perf_counter()
    import dask

    with dask.config.set(LOCAL_CLUSTER_CONFIG if client is None and scheduler is None else {}):
        own_client, cluster = (client, None) if client is not None else _connect(scheduler, count)
        try:
            compute_start = time.perf_counter()
            computed = _compute(spec, store, own_client, pending, done, on_records)
            compute_time = time.perf_counter() - compute_start
        finally:
            if client is None:
                own_client.close()
                if cluster is not None:
                    cluster.close()
    from tandem.sweep.report import finish

    return finish(
        spec,
        store,
        done,
        order,
        computed=computed,
        resumed=resumed,
        times=(start, compute_time),
    )


def _compute(
    spec: SweepSpec,
    store: Store,
    client: Client,
    pending: dict[str, dict[str, Any]],
    done: dict[str, dict[str, Any]],
    on_records: Callable[[int], None] | None,
) -> int:
    """Submit the pending runs in chunks and record each chunk as it finishes."""
    from distributed import as_completed

    items = list(pending.items())
    chunks = [items[i : i + spec.batch] for i in range(0, len(items), spec.batch)]
    attempts: dict[Key, int] = {}
    owner: dict[Key, list[tuple[str, dict[str, Any]]]] = {}

    def submit(chunk: list[tuple[str, dict[str, Any]]], attempt: int) -> Future:
        name = _chunk_key(spec, [k for k, _ in chunk], attempt)
        future = client.submit(run_chunk, spec, [p for _, p in chunk], key=name, pure=False)
        attempts[future.key] = attempt
        owner[future.key] = chunk
        return future

    computed = 0
    futures = as_completed([submit(c, 0) for c in chunks])
    for future in futures:
        chunk = owner.pop(future.key)
        attempt = attempts.pop(future.key)
        if future.status == "finished":
            records = future.result()
        elif attempt < RETRIES:
            futures.add(submit(chunk, attempt + 1))
            continue
        else:
            error = repr(future.exception())[:300]
            records = [_failed(key, point, error) for key, point in chunk]
        fresh = [r for r in records if r["key"] not in done]
        for record in fresh:
            done[record["key"]] = record
        store.append(fresh)
        computed += len(fresh)
        future.release()
        if on_records is not None:
            on_records(len(done))
    return computed


def _failed(key: str, point: dict[str, Any], error: str) -> dict[str, Any]:
    return {
        "key": key,
        "point": point,
        "status": "failed",
        "summary": {},
        "failures": [],
        "convergence_time": None,
        "error": f"the task failed {RETRIES + 1} times: {error}",
    }
