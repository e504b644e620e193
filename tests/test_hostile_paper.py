"""Hostile inputs to the ``paper`` engine (issue 11, kinds 1, 2, 3 and 7): a run that
would not fit in memory or in its wall-clock budget is refused before it starts, a stiff
loop runs with Radau, a budget that runs out marks the run incomplete, divergence is
judged by growth and says what grew, and numbers at the edge of the float range are
refused in one line naming their key, without a NumPy warning."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem import _resources
from tandem.errors import ScenarioError
from tandem.runs import verdict_of
from tandem.scenario.read import read_scenario
from tandem.sim import build, parse_scenario, run_scenario, run_setup
from tandem.sim.common import budget as paper_budget
from tandem.sim.paper.loop import Solver, simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

POINT1D = (SCENARIOS / "point1d.toml").read_text(encoding="utf-8")
_KEYS = {
    "duration": "duration", "dt": "control_dt", "m1": "leader_mass", "m2": "follower_mass",
    "kp": "kp", "kv": "kv", "target": "target", "kf": "kf", "force": "desired_force",
    "ks": "stiffness",
}  # fmt: skip


def _text(top: str = "", follower: str = "", initial: str = "", **values: object) -> str:
    """scenarios/point1d.toml with the given values (by short name) and extra lines at
    the top level, in [follower] and in [initial]."""
    text = POINT1D
    for name, value in {"duration": 1.0, **values}.items():
        text = re.sub(rf"(?m)^{_KEYS[name]} = .*$", f"{_KEYS[name]} = {value}", text)
    text = re.sub(r"(?m)^(control_dt = .*)$", lambda m: f"{m.group(1)}\n{top}", text)
    text = re.sub(r"(?m)^(desired_force = .*)$", lambda m: f"{m.group(1)}\n{follower}", text)
    return f"{text}\n{initial}\n"


def _refused(text: str) -> ScenarioError:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no NumPy (or other) warning on the way
        with pytest.raises(ScenarioError) as info:
            parse_scenario(text)
    assert "\n" not in str(info.value)
    return info.value


# --- kind 1: memory ------------------------------------------------------------------


def test_a_run_whose_log_would_not_fit_is_refused_naming_duration(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(_resources, "available_memory", lambda: 2_000_000_000)
    error = _refused(_text(duration=10000.0))  # 1e7 samples: the issue's 14 GB run
    assert error.key == "duration"
    assert "GB" in str(error) and "free memory" in str(error)


def test_a_run_that_fits_is_not_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_resources, "available_memory", lambda: 2_000_000_000)
    parse_scenario(_text(duration=10.0))  # 1e4 samples, ~40 MB


def test_the_log_estimate_grows_linearly_with_the_model() -> None:
    small = paper_budget.bytes_per_sample(1, 1)
    assert 2_500 <= small <= 6_000  # measured: ~3 kB per sample for the 1-D point
    assert paper_budget.bytes_per_sample(3, 7) > paper_budget.bytes_per_sample(3, 3) > small


def test_an_n_arm_run_whose_log_would_not_fit_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_resources, "available_memory", lambda: 2_000_000_000)
    text = (SCENARIOS / "three_point_arms.toml").read_text()
    text = text.replace("duration = 20.0", "duration = 100000.0", 1)
    error = _refused(text)
    assert error.key == "duration"


# --- kind 2: stiffness and the wall-clock budget --------------------------------------


def test_a_stiffness_no_integrator_can_take_in_time_is_refused_naming_it() -> None:
    error = _refused(_text(ks=1e12, duration=10.0))
    assert error.key == "sensor.stiffness"
    assert "wall_budget" in str(error) and "steps" in str(error)


def test_a_fast_decay_switches_to_radau_and_says_so() -> None:
    scenario = parse_scenario(_text(kv=1e6, duration=0.5, dt=0.01))
    setup = build(scenario)
    assert setup.solver_method == "Radau"
    assert setup.solver_note is not None and "leader.kv" in setup.solver_note
    results = run_setup(setup)  # the setup built (and timed) once
    assert results.summary["solver_method"] == "Radau"
    assert results.summary["solver_note"] == setup.solver_note
    assert not results.summary["diverged"] and not results.summary["incomplete"]


def test_an_ordinary_run_keeps_its_method() -> None:
    setup = build(parse_scenario(_text()))
    assert setup.solver_method == "DOP853" and setup.solver_note is None


def test_a_tiny_mass_names_the_mass_not_the_gain() -> None:
    error = _refused(_text(m1=1e-12, duration=10.0))
    assert error.key == "arms.leader_mass" and "raise arms.leader_mass" in str(error)


def test_an_n_arm_loop_too_stiff_to_finish_is_refused_naming_the_arm() -> None:
    text = (SCENARIOS / "three_point_arms.toml").read_text()
    first = text.index("mass = ", text.index("[[arms]]"))
    end = text.index("\n", first)
    error = _refused(text[:first] + "mass = 1e-8" + text[end:])
    assert error.key == "arms[0].mass" and "steps" in str(error)
    error = _refused(text.replace("stiffness = ", "stiffness = 1e12 #", 1))
    assert error.key is not None and error.key.endswith("].stiffness")


def test_a_run_whose_samples_outrun_the_budget_is_refused_naming_wall_budget() -> None:
    error = _refused(_text(duration=5.0, top="wall_budget = 0.01"))
    assert error.key == "wall_budget" and "samples" in str(error)


def test_wall_budget_must_be_positive() -> None:
    assert _refused(_text(top="wall_budget = 0.0")).key == "wall_budget"
    assert _refused(_text(top="wall_budget = -3.0")).key == "wall_budget"


@pytest.mark.parametrize("discrete", [False, True])
def test_a_run_that_outruns_its_budget_stops_and_is_marked_incomplete(
    discrete: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the up-front estimate lets it through; the budget stops it on the way
    monkeypatch.setattr(paper_budget, "_seconds", lambda *args: 0.0)
    top = f"wall_budget = 0.05\ndiscrete = {'true' if discrete else 'false'}"
    scenario = parse_scenario(_text(duration=20.0, top=top))
    results = run_scenario(scenario)
    summary = results.summary
    assert summary["incomplete"] is True and summary["diverged"] is False
    assert summary["passed"] is False
    assert "wall-clock budget of 0.05 s" in summary["stop_reason"]
    assert summary["stop_reason"] in summary["failures"]
    assert summary["t_end"] < 20.0
    assert verdict_of(summary) == "stopped"


# --- kind 3: divergence by growth -----------------------------------------------------


def test_a_run_that_starts_fast_and_decays_has_not_diverged() -> None:
    results = run_scenario(parse_scenario(_text(duration=3.0, initial="leader_velocity = [1e8]")))
    summary = results.summary
    assert summary["diverged"] is False and summary["incomplete"] is False
    assert summary["t_end"] == pytest.approx(3.0)
    assert not any("diverged" in f for f in summary["failures"])


def test_a_divergence_says_what_grew() -> None:
    text = _text(kf=-1.5, follower="unproven = true", duration=10.0)
    summary = run_scenario(parse_scenario(text)).summary
    assert summary["diverged"] is True
    reason = summary["stop_reason"]
    assert reason.startswith("the state diverged: the ")
    assert "grew from" in reason and f"t = {summary['t_end']:.6g} s" in reason
    assert reason in summary["failures"]
    assert verdict_of(summary) == "diverged"


def test_growth_is_measured_from_the_run_s_own_scale() -> None:
    scenario = parse_scenario(_text(initial="leader_velocity = [1e8]"))
    setup = build(scenario)
    trajectory = simulate(
        setup.team, setup.leader, setup.follower, setup.leader_state, setup.follower_state,
        duration=0.2, control_dt=0.01, solver=Solver(divergence_limit=10.0),
    )  # fmt: skip
    # |v1| = 1e8 at the start is the scale: the decay never grows past 10 times it
    assert not trajectory.diverged and trajectory.stop_reason is None


# --- kind 7: the float range ----------------------------------------------------------


@pytest.mark.parametrize(
    ("key", "values"),
    [
        ("leader.kp", {"kp": 1e300}),
        ("leader.kv", {"kv": 1e300}),
        ("leader.target[0]", {"target": "[1e300]"}),
        ("follower.desired_force[0]", {"force": "[-1e300]"}),
        ("arms.leader_mass", {"m1": 1e-300}),
        ("arms.follower_mass", {"m2": 1e300}),
        ("sensor.stiffness", {"ks": 1e-300}),
        ("sensor.stiffness", {"ks": 1e300}),
        ("initial.leader_velocity[0]", {"initial": "leader_velocity = [1e300]"}),
        ("follower.kf", {"kf": 1e300}),
    ],
)
def test_a_number_at_the_edge_of_the_float_range_is_refused_naming_its_key(
    key: str, values: dict[str, object]
) -> None:
    error = _refused(_text(**values))
    assert error.key == key
    assert str(error).startswith(f"{key}: ")


def test_the_n_arm_engine_refuses_the_float_edge_naming_the_arm() -> None:
    text = (SCENARIOS / "three_point_arms.toml").read_text()
    first = text.index("mass = ", text.index("[[arms]]"))
    end = text.index("\n", first)
    error = _refused(text[:first] + "mass = 1e-300" + text[end:])
    assert error.key is not None and error.key.startswith("arms[") and error.key.endswith("mass")


def test_small_harmless_numbers_are_accepted() -> None:
    parse_scenario(_text(kf=1e-200, target="[1e-300]", force="[1e-300]"))


@settings(max_examples=30, deadline=None)
@given(
    name=st.sampled_from(["kp", "kv", "m1", "m2", "ks", "kf"]),
    exponent=st.integers(-308, 308),
)
def test_any_magnitude_is_refused_in_one_line_or_runs_without_warnings(
    name: str, exponent: int
) -> None:
    value = 10.0**exponent
    text = _text(duration=0.05, dt=0.01, **{name: value})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            setup = build(read_scenario(text))  # checked and built once, as the CLI does
        except ScenarioError as exc:
            assert "\n" not in str(exc) and exc.key is not None
            return
        results = run_setup(setup)
    assert np.isfinite(results.summary["t_end"])


# --- docs/limits.md -------------------------------------------------------------------


def test_the_limits_page_names_each_limit_with_its_value() -> None:
    from tandem.present import video
    from tandem.scenario import read
    from tandem.sim.mujoco import scene
    from tandem.sim.paper import setup as paper_setup
    from tandem.stability.certificate import CERTIFICATE_BOUNDS

    page = (Path(__file__).resolve().parents[1] / "docs" / "limits.md").read_text()
    pairs = {
        "MAX_SCENARIO_BYTES": (read.MAX_SCENARIO_BYTES, 1 << 20, "1 MiB"),
        "MEMORY_FRACTION": (_resources.MEMORY_FRACTION, 0.5, "50 %"),
        "MAX_SAMPLES": (paper_setup.MAX_SAMPLES, 10_000_000, "10,000,000"),
        "MAX_MAGNITUDE": (paper_budget.MAX_MAGNITUDE, 1e30, "1e30"),
        "MIN_MAGNITUDE": (paper_budget.MIN_MAGNITUDE, 1e-30, "1e-30"),
        "MAX_GIF_FRAMES": (video.MAX_GIF_FRAMES, 300, "300"),
        "STABILITY_MARGIN": (scene.STABILITY_MARGIN, 0.5, "0.5"),
        "SWITCH_SECONDS": (paper_budget.SWITCH_SECONDS, 30.0, "30 s"),
    }
    for name, (value, written, text) in pairs.items():
        assert name in page and text in page, name
        assert value == written, f"{name} changed: update docs/limits.md"
    assert Solver().divergence_limit == 1e6 and "1e6" in page
    for name, bound in CERTIFICATE_BOUNDS.items():
        assert f"`{name}` ≤ {bound:g}" in page, name
