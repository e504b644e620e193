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
import itertools
import os
import socket
import struct
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tandem.sweep.spec import (
    SchedulerError,
    SweepOptionError,
    SweepSpec,
    TooManyRunsError,
    run_key,
)
from tandem.sweep.store import RECORDS, Store
from tandem.sweep.tasks import run_chunk

if TYPE_CHECKING:  # distributed is imported when a sweep runs
    from dask.typing import Key
    from distributed import Client, LocalCluster

__all__ = [
    "CONFIRM_RUNS",
    "HANDSHAKE_TIMEOUT",
    "LOCAL_CLUSTER_CONFIG",
    "MAX_HANDSHAKE_BYTES",
    "OVERSUBSCRIBE",
    "RETRIES",
    "SCHEDULER_TIMEOUT",
    "WINDOW",
    "estimate_seconds",
    "run_sweep",
    "worker_count",
]

CONFIRM_RUNS = 100_000  # larger sweeps need yes=True (``--yes``)
RETRIES = 3  # resubmissions of a chunk whose task failed or kept killing workers
SCHEDULER_TIMEOUT = 5.0  # [s] to reach a scheduler
MAX_HANDSHAKE_BYTES = 1 << 20  # a dask handshake is ~100 bytes
HANDSHAKE_TIMEOUT = 2.0  # [s] for a scheduler's handshake, which it sends on accepting
OVERSUBSCRIBE = 4  # with --oversubscribe: at most this many workers per core
WINDOW = 4  # chunks in flight per worker: the plan is walked only this far ahead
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
    """The wall time [s] the whole sweep would take on ``workers`` workers: for a MuJoCo
    sweep from the engine's own per-step estimate (a MuJoCo run takes seconds, so timing
    one would make the refusal slow), else from timing a few of its runs here (the first
    ``min(count, batch, 16)``)."""
    per_run = _mujoco_seconds(spec.base)
    if per_run is None:
        points = list(itertools.islice(spec.points(), min(spec.batch, 16)))
        start = time.perf_counter()
        run_chunk(spec, points)
        per_run = (time.perf_counter() - start) / max(1, len(points))
    return spec.count * per_run / max(1, workers)


def _mujoco_seconds(base: dict[str, Any]) -> float | None:
    """A MuJoCo run's wall time [s] from ``STEP_SECONDS_ESTIMATE`` per control step, or
    None for another engine (or values that are no numbers: then a run is timed)."""
    if base.get("engine") != "mujoco":
        return None
    from tandem.sim.mujoco.setup import STEP_SECONDS_ESTIMATE

    duration, control_dt = base.get("duration"), base.get("control_dt", 0.001)
    physics_dt = base.get("physics_dt", 0.001)
    numbers = (duration, control_dt, physics_dt)
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and v > 0 for v in numbers):
        return None
    substeps = control_dt / physics_dt
    return (duration / control_dt + 1) * STEP_SECONDS_ESTIMATE * max(1.0, substeps / 2)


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
    except Exception as exc:  # whatever dask makes of a peer that is no scheduler
        raise _unreachable(scheduler, " ".join(str(exc).split()) or type(exc).__name__) from None
    return client, None


def _unreachable(scheduler: str, reason: str) -> SchedulerError:
    return SchedulerError(
        f"--scheduler {scheduler}: cannot reach a dask scheduler within "
        f"{SCHEDULER_TIMEOUT:g} s ({reason[:120]}); start one with `dask scheduler` and "
        "give its tcp://host:port"
    )


def _probe(scheduler: str) -> None:
    """A plain TCP look at ``tcp://host:port`` before dask connects: a dask scheduler
    sends its handshake first, one small frame; anything else (an HTTP server, which waits
    for a request, or a peer sending a length of exabytes) is refused here, where dask
    would wait or try to allocate the length it read. Other schemes are left to dask."""
    scheme, _, rest = scheduler.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise SchedulerError(f"--scheduler {scheduler}: is not an address tcp://host:port")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), SCHEDULER_TIMEOUT) as sock:
            sock.settimeout(HANDSHAKE_TIMEOUT)
            (size,) = struct.unpack("<Q", _receive(sock, 8))
            if not 0 < size <= MAX_HANDSHAKE_BYTES:
                raise _unreachable(scheduler, f"the peer's first frame claims {size:,} bytes")
            frames = _receive(sock, size)
    except TimeoutError:
        reason = f"the peer sent no dask handshake in {HANDSHAKE_TIMEOUT:g} s: not a scheduler?"
        raise _unreachable(scheduler, reason) from None
    except OSError as exc:
        raise _unreachable(scheduler, exc.strerror or str(exc) or type(exc).__name__) from None
    try:
        from distributed.protocol import loads
        from distributed.protocol.utils import unpack_frames

        handshake = loads(unpack_frames(frames))
    except Exception:
        handshake = None
    if not isinstance(handshake, dict):
        raise _unreachable(scheduler, "the peer's first frame is no dask handshake")


def _receive(sock: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        part = sock.recv(min(size - len(data), 65536))
        if not part:
            raise ConnectionError("the peer closed the connection")
        data += part
    return data


def worker_count(
    workers: int | None, *, oversubscribe: bool = False, note: Callable[[str], None] | None = None
) -> int:
    """The LocalCluster's worker processes: ``workers`` (default: the CPU cores), at most
    the cores (or :data:`OVERSUBSCRIBE` × the cores with ``oversubscribe``); more are
    capped there, with a ``note``.

    Raises:
        SweepOptionError: ``workers`` is not a whole number ≥ 1.
    """
    cores = os.cpu_count() or 1
    if workers is None:
        return cores
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepOptionError(
            f"--workers {workers!r:.40}: must be a whole number ≥ 1 (worker processes; "
            f"this machine has {cores} cores)"
        )
    most = cores * OVERSUBSCRIBE if oversubscribe else cores
    if workers > most:
        if note is not None:
            more = "" if oversubscribe else f"; --oversubscribe allows up to {most * OVERSUBSCRIBE}"
            note(f"--workers {workers}: this machine has {cores} cores, so {most} start{more}")
        return most
    return workers


def _chunk_key(spec: SweepSpec, keys: list[str], attempt: int) -> str:
    digest = hashlib.sha256(",".join(keys).encode()).hexdigest()[:16]
    return f"tandem-sweep-{spec.sweep_id}-{digest}-{attempt}"


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    oversubscribe: bool = False,
    yes: bool = False,
    client: Client | None = None,
    on_records: Callable[[int], None] | None = None,
    on_note: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or continue) a sweep into ``out``; returns what ``summary.json`` holds.

    The plan is walked lazily: runs are keyed and submitted a chunk at a time, at most
    :data:`WINDOW` chunks per worker ahead of the records, so the first records of a
    sweep of millions of runs arrive within seconds.

    Args:
        spec: the sweep (:func:`~tandem.sweep.spec.load_sweep`).
        out: its folder (see :mod:`tandem.sweep.store`).
        scheduler: a dask scheduler address (``tcp://host:port``); None for a LocalCluster.
        workers: the LocalCluster's worker processes (default and most: the CPU cores,
            see :func:`worker_count`).
        oversubscribe: allow up to :data:`OVERSUBSCRIBE` workers per core.
        yes: run a sweep of more than :data:`CONFIRM_RUNS` runs.
        client: an existing ``distributed.Client`` to use instead (not closed here).
        on_records: called with the number of runs recorded so far, after each chunk.
        on_note: called with a one-line note: workers capped at the cores, bad records
            found in ``records.jsonl`` (their runs are done again).

    Raises:
        TooManyRunsError: more than :data:`CONFIRM_RUNS` runs and not ``yes``.
        SweepOptionError: ``workers`` is not a whole number ≥ 1.
        OutputConflictError: ``out`` holds something else.
        SchedulerError: the scheduler cannot be reached, or is no dask scheduler.
        SweepError: runs are missing at the end (should not happen).
    """
    local = client is None and scheduler is None  # workers started here
    count = worker_count(workers, oversubscribe=oversubscribe, note=on_note if local else None)
    if spec.count > CONFIRM_RUNS and not yes:
        seconds = estimate_seconds(spec, count)
        raise TooManyRunsError(
            f"the sweep has {spec.count:,} runs, which would take {_duration(seconds)} on "
            f"{count} worker{'s' if count != 1 else ''} ({seconds / spec.count * 1e3:.3g} ms "
            "per run, estimated here); pass --yes to run it, or make the grid smaller",
            runs=spec.count,
            seconds=seconds,
        )
    if scheduler is not None and client is None:
        _probe(scheduler)  # before anything is written
    fresh = not Path(out).exists()
    store = Store(out, spec)
    plan = _Plan(spec, store.done())
    _say_bad(store, store.bad, "are done again", on_note)  # before the runs
    start = time.perf_counter()
    import dask
    import distributed  # noqa: F401  (its defaults enter dask's config on import)

    # set only once distributed's defaults are in dask's config: set() restores what it
    # changed on exit, and a "distributed" table that it made would go whole, defaults too
    with dask.config.set(LOCAL_CLUSTER_CONFIG if local else {}):
        try:
            own_client, cluster = (
                (client, None) if client is not None else _connect(scheduler, count)
            )
        except BaseException:
            if fresh:
                store.discard()  # refused before any run: no folder left behind
            raise
        try:
            compute_start = time.perf_counter()
            threads = count if local else sum(own_client.nthreads().values())
            window = WINDOW * max(1, threads)
            computed = _compute(spec, store, own_client, plan, window, on_records)
            compute_time = time.perf_counter() - compute_start
        finally:
            if client is None:
                own_client.close()
                if cluster is not None:
                    cluster.close()
    _say_bad(store, plan.off_plan, "were done again", on_note)
    from tandem.sweep.report import finish

    return finish(
        spec,
        store,
        plan.done,
        plan.order,
        computed=computed,
        resumed=plan.resumed,
        times=(start, compute_time),
        bad_records=len(store.bad) + len(plan.off_plan),
    )


def _say_bad(store: Store, bad: list[str], done: str, note: Callable[[str], None] | None) -> None:
    """One note for the bad records found (``line 5: …``, ``run KEY: …``), if any."""
    if not bad or note is None:
        return
    more = f" and {len(bad) - 3} more" if len(bad) > 3 else ""
    note(
        f"{store.folder / RECORDS}: {len(bad)} bad record{'s' if len(bad) != 1 else ''} "
        f"({'; '.join(bad[:3])}{more}); skipped, and the runs without a sound record {done}"
    )


class _Plan:
    """The sweep's runs not yet recorded, ``(key, point)`` a chunk at a time, walked
    lazily over :meth:`SweepSpec.points`.

    A run whose key is recorded is skipped (and counted as resumed), unless its record's
    ``point`` is not the plan's (a tampered or foreign record): then it is listed in
    :attr:`off_plan` and run again. A key that repeats in the plan, or is in flight, is
    not submitted twice.
    """

    def __init__(self, spec: SweepSpec, done: dict[str, dict[str, Any]]) -> None:
        self.spec = spec
        self.done = done
        self.order: list[str] = []
        self.resumed = 0
        self.off_plan: list[str] = []
        self.in_flight: set[str] = set()
        self._checked: set[str] = set()  # recorded keys met in the plan
        self._recorded = set(done)
        self._points = self._pending()

    def _pending(self) -> Iterator[tuple[str, dict[str, Any]]]:
        for point in self.spec.points():
            key = run_key(self.spec.scenario_data(point))
            self.order.append(key)
            if key in self._recorded and key not in self._checked:
                self._checked.add(key)
                if self.done[key]["point"] == point:
                    self.resumed += 1
                    continue
                self.off_plan.append(f"run {key}: its point is not the plan's")
                del self.done[key]
            if key in self.done or key in self.in_flight:
                continue
            self.in_flight.add(key)
            yield key, point

    def chunk(self) -> list[tuple[str, dict[str, Any]]]:
        return list(itertools.islice(self._points, self.spec.batch))


def _compute(
    spec: SweepSpec,
    store: Store,
    client: Client,
    plan: _Plan,
    window: int,
    on_records: Callable[[int], None] | None,
) -> int:
    """Submit the plan's runs in chunks, at most ``window`` in flight, and record each
    chunk as it finishes."""
    from distributed import as_completed

    attempts: dict[Key, int] = {}
    owner: dict[Key, list[tuple[str, dict[str, Any]]]] = {}
    futures = as_completed()

    def submit(chunk: list[tuple[str, dict[str, Any]]], attempt: int) -> None:
        name = _chunk_key(spec, [k for k, _ in chunk], attempt)
        future = client.submit(run_chunk, spec, [p for _, p in chunk], key=name, pure=False)
        attempts[future.key] = attempt
        owner[future.key] = chunk
        futures.add(future)

    def refill() -> None:
        while len(owner) < window:
            chunk = plan.chunk()
            if not chunk:
                return
            submit(chunk, 0)

    computed = 0
    refill()
    for future in futures:
        chunk = owner.pop(future.key)
        attempt = attempts.pop(future.key)
        if future.status == "finished":
            records = future.result()
        elif attempt < RETRIES:
            submit(chunk, attempt + 1)
            continue
        else:
            error = repr(future.exception())[:300]
            records = [_failed(key, point, error) for key, point in chunk]
        fresh = [r for r in records if r["key"] not in plan.done]
        for record in fresh:
            plan.done[record["key"]] = record
        plan.in_flight.difference_update(key for key, _ in chunk)
        store.append(fresh)
        computed += len(fresh)
        future.release()
        if on_records is not None:
            on_records(len(plan.done))
        refill()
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
