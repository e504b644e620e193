"""The robustness map: scenarios/robustness_beam.toml, the success map of a MuJoCo sweep,
and a MuJoCo sweep that loses a worker or is stopped part-way (every run ends with exactly
one record)."""

from __future__ import annotations

import json
import math
import os
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.scenario.mujoco import TrackingSection
from tandem.sweep import load_sweep, parse_sweep, run_sweep
from tandem.sweep.report import SUCCESS_FIGURE
from tandem.sweep.store import RECORDS
from tandem.sweep.success import (
    FAILURE_KINDS,
    KINDS,
    TRACKING_FIGURES,
    failure_kinds,
    success_map,
    worst_tracking_ratio,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "scenarios" / "robustness_beam.toml"
SMALL_GRID = """[sweep.grid]
"object.mass" = [1.0, 3.0]
"model_error.link_mass" = [0.0, 0.01]
"model_error.joint_coulomb" = [0.0, 0.3]
"""


def _small(grid: str = SMALL_GRID, batch: int = 1) -> Any:
    """The shipped sweep cut to a few runs (``grid`` replaces its [sweep.grid])."""
    text = SHIPPED.read_text(encoding="utf-8")
    head = text[: text.index("[sweep]")]
    return parse_sweep(f"{head}[sweep]\nbatch = {batch}\n{grid}", source=SHIPPED.parent)


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / RECORDS).read_text().splitlines()]


@pytest.mark.parametrize("name", ["robustness_beam.toml", "robustness_friction.toml"])
def test_shipped_sweep_is_500_short_carries(name: str) -> None:
    spec = load_sweep(SHIPPED.parent / name)
    assert spec.count >= 500
    assert spec.base["engine"] == "mujoco" and spec.base["video"] is False
    assert spec.base["duration"] <= 5.0  # a short carry: under a second of CPU
    assert {"object.mass", "model_error.link_mass"} <= set(spec.keys)
    found = success_map(spec, [])
    assert found is not None and found.x_key == "object.mass"
    assert found.runs.sum() == 0 and found.panels.size == 4


# --- failure kinds and the worst tracking figure ---------------------------------------


@pytest.mark.parametrize(("start", "kind"), FAILURE_KINDS)
def test_each_failure_string_has_its_kind(start: str, kind: str) -> None:
    record = {"status": "ok", "summary": {"passed": False}, "failures": [start + " 3 N > 1 N"]}
    assert failure_kinds(record) == [kind]


def test_a_passed_run_has_no_kind() -> None:
    assert failure_kinds({"status": "ok", "summary": {"passed": True}, "failures": []}) == []


def test_an_unknown_failure_is_other_and_an_incomplete_run_stopped() -> None:
    summary = {"passed": False, "incomplete": False}
    assert failure_kinds({"status": "ok", "summary": summary, "failures": ["odd"]}) == ["other"]
    summary = {"passed": False, "incomplete": True}
    assert failure_kinds({"status": "ok", "summary": summary, "failures": ["wall"]}) == ["stopped"]


@pytest.mark.parametrize(("status", "kind"), [("failed", "run failed"), ("invalid", "invalid")])
def test_a_run_that_failed_or_was_invalid_is_its_own_kind(status: str, kind: str) -> None:
    assert failure_kinds({"status": status, "summary": {}, "failures": []}) == [kind]


TOLERANCES = {name: float(getattr(TrackingSection(), name)) for _, name in TRACKING_FIGURES}


@given(
    ratios=st.lists(st.floats(0.0, 1e3), min_size=len(TRACKING_FIGURES) + 1,
                    max_size=len(TRACKING_FIGURES) + 1),
    missing=st.sets(st.integers(0, len(TRACKING_FIGURES))),
)  # fmt: skip
def test_worst_tracking_ratio_is_the_largest_figure_over_its_tolerance(
    ratios: list[float], missing: set[int]
) -> None:
    summary: dict[str, Any] = {"max_follower_force_error_ratio": ratios[0]}
    for (name, tolerance), ratio in zip(TRACKING_FIGURES, ratios[1:], strict=True):
        summary[name] = ratio * TOLERANCES[tolerance]
    names = ["max_follower_force_error_ratio", *(n for n, _ in TRACKING_FIGURES)]
    for i in missing:
        summary[names[i]] = None  # a figure the run does not have
    got = worst_tracking_ratio({"status": "ok", "summary": summary}, TOLERANCES)
    kept = [r for i, r in enumerate(ratios) if i not in missing]
    if kept:
        assert got == pytest.approx(max(kept), rel=1e-12, abs=1e-300)
    else:
        assert math.isnan(got)


def test_a_figure_beyond_a_zero_tolerance_is_infinitely_bad() -> None:
    tolerances = dict(TOLERANCES, path=0.0)
    record = {"status": "ok", "summary": {"max_path_error": 1e-9}}
    assert worst_tracking_ratio(record, tolerances) == math.inf
    record["summary"]["max_path_error"] = 0.0
    assert worst_tracking_ratio(record, tolerances) == 0.0


# --- the map's cells, from synthetic records -------------------------------------------

GRID_SPEC = _small(SMALL_GRID + '"model_error.seed" = [0, 1, 2]\n')
POINTS = list(GRID_SPEC.points())
_STRINGS = [start + " …" for start, _ in FAILURE_KINDS]


@st.composite
def _fake_records(draw: st.DrawFn) -> list[dict[str, Any]]:
    out = []
    for point in POINTS:
        status = draw(st.sampled_from(["ok", "ok", "ok", "failed", "invalid"]))
        failures = draw(st.lists(st.sampled_from(_STRINGS), max_size=3, unique=True))
        ratio = draw(st.floats(0.0, 100.0))
        summary = {"passed": not failures, "max_follower_force_error_ratio": ratio}
        out.append({"point": point, "status": status, "failures": failures, "summary": summary})
    return out


def _cell(found: Any, point: dict[str, Any]) -> tuple[int, int, int]:
    p = int(np.flatnonzero(found.panels == point["model_error.joint_coulomb"])[0])
    i = int(np.flatnonzero(found.y == point["model_error.link_mass"])[0])
    j = int(np.flatnonzero(found.x == point["object.mass"])[0])
    return p, i, j


@settings(max_examples=40, deadline=None)
@given(records=_fake_records())
def test_success_map_counts_every_run_in_its_cell(records: list[dict[str, Any]]) -> None:
    found = success_map(GRID_SPEC, records)
    assert found is not None and found.panel_key == "model_error.joint_coulomb"
    assert found.runs.sum() == len(records) and (found.runs == 3).all()  # the seeds in a cell
    by_cell: dict[tuple[int, int, int], list[dict[str, Any]]] = {}
    for record in records:
        by_cell.setdefault(_cell(found, record["point"]), []).append(record)
    for cell, held in by_cell.items():
        passing = [r for r in held if r["status"] == "ok" and r["summary"]["passed"]]
        assert found.passed[cell] == len(passing)
        ratios = [
            r["summary"]["max_follower_force_error_ratio"] for r in held if r["status"] == "ok"
        ]
        if ratios:
            assert found.worst_ratio[cell] == max(ratios)
        else:
            assert math.isnan(found.worst_ratio[cell])
        counts = {k: sum(k in failure_kinds(r) for r in held) for k in KINDS}
        if len(passing) == len(held):
            assert found.kind[cell] == -1
        else:
            kind = KINDS[found.kind[cell]]
            assert counts[kind] == max(counts.values())  # the most common
            assert all(counts[k] < counts[kind] for k in KINDS[: found.kind[cell]])  # the graver


def test_success_map_is_for_mujoco_sweeps_only() -> None:
    from test_sweep import GRID, sweep_text

    assert success_map(parse_sweep(sweep_text(GRID)), []) is None


# --- MuJoCo carries on a LocalCluster: stopped, continued, a worker killed --------------


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """Two worker processes (each under a nanny, which starts a killed one again)."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0", silence_logs=50,
        ) as local,
        Client(local) as client,
    ):  # fmt: skip
        yield client


def test_a_stopped_mujoco_sweep_continues_with_each_run_once(tmp_path: Path, cluster: Any) -> None:
    spec = _small(SMALL_GRID.replace("[0.0, 0.3]", "[0.3]"))
    out = tmp_path / "out"

    def stop(recorded: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, client=cluster, on_records=stop)
    before = (out / RECORDS).read_bytes()
    first = len(_records(out))
    assert 0 < first < spec.count
    summary = run_sweep(spec, out, client=cluster)
    assert (out / RECORDS).read_bytes().startswith(before)  # nothing recorded is lost
    keys = [r["key"] for r in _records(out)]
    assert len(keys) == len(set(keys)) == spec.count == summary["recorded"]
    assert summary["resumed"] == first and summary["computed"] == spec.count - first
    assert summary["ok"] == spec.count and summary["missing"] == 0
    assert SUCCESS_FIGURE in summary["figures"] and (out / SUCCESS_FIGURE).stat().st_size > 0
    for record in _records(out):  # the verdict's failures all have a kind
        assert "other" not in failure_kinds(record), record["failures"]
        assert record["summary"]["mass_estimate"] > 0.0


def test_a_worker_killed_mid_mujoco_sweep_loses_nothing(tmp_path: Path, cluster: Any) -> None:
    """SIGKILL a worker process that is running a carry: the scheduler gives its tasks to
    the other (and the restarted) worker, and every run ends with exactly one record."""
    spec = _small()
    out = tmp_path / "out"
    killed: list[tuple[int, int]] = []

    def kill_busy(recorded: int) -> None:
        if killed or recorded >= spec.count:
            return
        processing = cluster.processing()
        pids = cluster.run(os.getpid)
        busy = [address for address, keys in processing.items() if keys]
        assert busy, "no worker is running a carry"
        os.kill(pids[busy[0]], signal.SIGKILL)
        killed.append((recorded, len(processing[busy[0]])))

    summary = run_sweep(spec, out, client=cluster, on_records=kill_busy)
    assert killed and killed[0][0] < spec.count and killed[0][1] >= 1  # it died with work
    records = _records(out)
    keys = [r["key"] for r in records]
    assert len(keys) == len(set(keys)) == spec.count == summary["recorded"]
    assert sorted(json.dumps(r["point"], sort_keys=True) for r in records) == sorted(
        json.dumps(p, sort_keys=True) for p in spec.points()
    )  # every point, each once
    assert summary["ok"] == spec.count and summary["failed"] == 0  # retried, not given up


def test_tandem_sweep_stopped_by_sigterm_continues(tmp_path: Path) -> None:
    """`tandem sweep` of MuJoCo carries, stopped by SIGTERM once it has recorded some runs,
    and run again: it computes only the rest, and each run has one record."""
    import shutil
    import subprocess
    import time

    text = SHIPPED.read_text(encoding="utf-8")
    grid = '[sweep]\nbatch = 1\n[sweep.grid]\n"object.mass" = [1.0, 3.0, 5.0]\n'
    file = tmp_path / "sweep.toml"
    grid += '"model_error.link_mass" = [0.0, 0.01]\n'
    file.write_text(text[: text.index("[sweep]")] + grid)
    out = tmp_path / "out"
    program = shutil.which("tandem")
    assert program is not None, "the tandem command is not on PATH (pip install -e .)"
    command = [program, "sweep", str(file), "--out", str(out)]
    first = subprocess.Popen([*command, "--workers", "2"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not ((out / RECORDS).is_file() and len(_records(out)) >= 2):
            assert first.poll() is None and time.monotonic() < deadline, "no records"
            time.sleep(0.2)
        first.send_signal(signal.SIGTERM)
        assert first.wait(timeout=60) == 143  # 128 + SIGTERM, as a stopped `simulate`
        assert first.stderr is not None
        said = first.stderr.read()
        assert "INTERRUPTED: SIGTERM stopped the sweep" in said and "Traceback" not in said
    finally:
        if first.poll() is None:
            first.kill()
    stopped = len(_records(out))
    assert 2 <= stopped < 6
    done = subprocess.run([*command, "--workers", "2"], capture_output=True, timeout=600)
    assert done.returncode in (0, 1), done.stderr[-500:]  # 1: some carries did not pass
    summary = json.loads((out / "summary.json").read_text())
    keys = [r["key"] for r in _records(out)]
    assert len(keys) == len(set(keys)) == 6 == summary["recorded"]
    assert summary["resumed"] == stopped and summary["computed"] == 6 - stopped
