"""Hostile N-arm ``paper`` runs (issue 11, kinds 2 and 3, for sim/star/loop.py): the
``wall_budget`` key stops a run that outlasts it (results marked incomplete, verdict
``stopped``, exit 1), a run estimated at more than twice it is refused, and divergence
is judged by growth from the run's own scale and says what grew, through the same
mechanism as the two-arm engine (sim/common/watch.py)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import ScenarioError
from tandem.results import SUMMARY_FILE
from tandem.runs import verdict_of
from tandem.sim import build, parse_scenario, run_scenario
from tandem.sim.common import budget as paper_budget
from tandem.sim.paper.loop import Solver
from tandem.sim.star.loop import simulate_star
from tandem.sim.star.setup import build_star

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
THREE = (SCENARIOS / "three_point_arms.toml").read_text(encoding="utf-8")


def _text(*, top: str = "", obj: str = "", duration: float = 0.5, control_dt: float = 0.01) -> str:
    """scenarios/three_point_arms.toml with extra top-level and [object] lines."""
    text = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", THREE)
    text = re.sub(r"(?m)^control_dt = .*$", f"control_dt = {control_dt}", text)
    text = text.replace("dof = 3\n", f"dof = 3\n{top}\n", 1)
    return text.replace("[object]\n", f"[object]\n{obj}\n", 1)


def _unstable() -> str:
    """A follower gain below −1 (a positive force feedback): the state grows."""
    return _text(top="unproven = true", duration=10.0).replace("kf = 0.5", "kf = -1.5", 1)


@pytest.fixture
def estimated_fast(monkeypatch: pytest.MonkeyPatch) -> None:
    """The up-front estimate lets any run through (the budget then stops it on the way)."""
    monkeypatch.setattr(paper_budget, "steps_needed", lambda *args: 0.0)
    monkeypatch.setattr(paper_budget, "rhs_seconds", lambda *args, **kwargs: 0.0)


# --- wall_budget ----------------------------------------------------------------------


def test_wall_budget_defaults_to_600_s_and_is_in_the_summary() -> None:
    scenario = parse_scenario(_text(duration=0.05))
    assert scenario.wall_budget == 600.0
    summary = run_scenario(scenario).summary
    assert summary["wall_budget"] == 600.0
    assert summary["incomplete"] is False and summary["stop_reason"] is None


@pytest.mark.parametrize("value", ["0.0", "-3.0", '"fast"'])
def test_wall_budget_must_be_a_positive_number(value: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_text(top=f"wall_budget = {value}"))
    assert info.value.key == "wall_budget" and "\n" not in str(info.value)


def test_a_star_run_that_outruns_its_budget_stops_and_is_marked_incomplete(
    estimated_fast: None,
) -> None:
    results = run_scenario(parse_scenario(_text(top="wall_budget = 0.05", duration=20.0)))
    summary = results.summary
    assert summary["incomplete"] is True and summary["diverged"] is False
    assert summary["passed"] is False
    assert "wall-clock budget of 0.05 s" in summary["stop_reason"]
    assert summary["stop_reason"] in summary["failures"]
    assert summary["t_end"] < 20.0 and results.t[-1] == summary["t_end"]
    assert verdict_of(summary) == "stopped"


def test_the_cli_exits_1_with_the_partial_results_of_a_stopped_star_run(
    estimated_fast: None, tmp_path: Path
) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(_text(top="wall_budget = 0.05", duration=20.0), encoding="utf-8")
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["simulate", str(scenario), "--out", str(out)])
    assert result.exit_code == 1, result.output
    summary = json.loads((out / SUMMARY_FILE).read_text(encoding="utf-8"))
    assert summary["incomplete"] is True and summary["passed"] is False
    assert "wall-clock budget" in summary["stop_reason"]


def test_a_star_run_whose_samples_outrun_twice_its_budget_is_refused_naming_wall_budget() -> None:
    with pytest.raises(ScenarioError) as info:
        build(parse_scenario(_text(top="wall_budget = 1.0", duration=20.0, control_dt=1e-4)))
    assert info.value.key == "wall_budget" and "samples" in str(info.value)


def test_a_star_run_too_stiff_for_its_budget_names_the_arm_and_wall_budget() -> None:
    text = _text(top="wall_budget = 10.0", duration=20.0).replace(
        "stiffness = 800.0", "stiffness = 1e9", 1
    )
    with pytest.raises(ScenarioError) as info:
        build(parse_scenario(text))
    assert info.value.key == "arms[1].stiffness"
    assert "twice wall_budget (10 s)" in str(info.value)


# --- divergence by growth ------------------------------------------------------------


def test_a_star_run_that_starts_fast_has_not_diverged() -> None:
    # the absolute limit of 1e6 called this "diverged" at t = 0
    summary = run_scenario(parse_scenario(_text(obj="velocity = [1e8, 0.0, 0.0]"))).summary
    assert summary["diverged"] is False and summary["incomplete"] is False
    assert summary["t_end"] == pytest.approx(0.5)


def test_star_growth_is_measured_from_the_run_s_own_scale() -> None:
    setup = build_star(parse_scenario(_text(obj="velocity = [1e8, 0.0, 0.0]")))
    run = simulate_star(
        setup.team, setup.bodies, setup.states, setup.object, setup.object_state,
        duration=0.2, control_dt=0.01, solver=Solver(divergence_limit=10.0),
    )  # fmt: skip
    # |ẏ| = 1e8 at the start is the scale: the motion never grows past 10 times it
    assert not run.diverged and run.stop_reason is None


def test_a_star_divergence_says_what_grew_and_where_it_stopped() -> None:
    results = run_scenario(parse_scenario(_unstable()))
    summary = results.summary
    assert summary["diverged"] is True and summary["incomplete"] is True
    reason = summary["stop_reason"]
    assert re.match(
        r"the state diverged: (arms\[\d\]|the object)'s (coordinate|velocity) \d", reason
    )
    assert "grew from" in reason and f"t = {summary['t_end']:.6g} s" in reason
    assert reason in summary["failures"] and summary["passed"] is False
    assert verdict_of(summary) == "diverged"
    assert np.isfinite(results["x1"]).all()


@pytest.mark.parametrize("leader_last", [False, True])
def test_a_star_divergence_names_the_arm_by_its_index_in_the_file(leader_last: bool) -> None:
    # the follower with kf = -1.5 grows: arms[1] as written, arms[0] with the leader last
    # (the engine runs the leader first, whatever the file's order)
    header, leader, unstable, other = _unstable().split("[[arms]]")
    order = [unstable, other, leader] if leader_last else [leader, unstable, other]
    reason = run_scenario(parse_scenario("[[arms]]".join([header, *order]))).summary["stop_reason"]
    assert f"arms[{0 if leader_last else 1}]'s" in reason, reason
