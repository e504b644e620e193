"""tandem.sweep: parameter sweeps of scenarios on dask.distributed.

- :func:`load_sweep` / :func:`parse_sweep` → :class:`SweepSpec`: a scenario plus its
  ``[sweep]`` table (grids and seeded random samples over dotted scenario keys).
- :func:`run_sweep`: the runs as dask tasks (a loopback LocalCluster, or a scheduler
  address), one record per run keyed by :func:`run_key`, resumable; ``runs.csv``, the
  maps and ``summary.json`` at the end. The ``point`` model runs batched
  (:mod:`tandem.sim.paper.batch`).
- :func:`placement_map`: θ* and the energy saving over two arms' placements.

See ``docs/sweep.md``.
"""

from __future__ import annotations

from tandem.sweep.engine import CONFIRM_RUNS, estimate_seconds, run_sweep, worker_count
from tandem.sweep.placement import PlacementMap, placement_map
from tandem.sweep.spec import (
    Axis,
    OutputConflictError,
    SchedulerError,
    SweepError,
    SweepOptionError,
    SweepSpec,
    TooManyRunsError,
    load_sweep,
    parse_sweep,
    run_key,
    scenario_text,
)

__all__ = [
    "CONFIRM_RUNS",
    "Axis",
    "OutputConflictError",
    "PlacementMap",
    "SchedulerError",
    "SweepError",
    "SweepOptionError",
    "SweepSpec",
    "TooManyRunsError",
    "estimate_seconds",
    "load_sweep",
    "parse_sweep",
    "placement_map",
    "run_key",
    "run_sweep",
    "scenario_text",
    "worker_count",
]
