"""The motors as a real arm's (tandem.sim.mujoco.actuators): the torque-rate limit and
the effort limits never exceeded in the applied torques, a command within both applied
as it is, the summary's saturation figures against a direct count, a run at the Panda's
rate limit, and each bad key refused in one line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tandem.sim import parse_scenario
from tandem.sim.mujoco.actuators import TorqueLimits, saturation
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.run import run_carry_setup
from tandem.sim.mujoco.setup import build_setup
from test_hostile_mujoco import _refused as refused

ROOT = Path(__file__).resolve().parents[1]
BEAM = (ROOT / "scenarios" / "beam_carry.toml").read_text().replace("video = true", "video = false")
PANDA_HIGH = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])

commands = st.lists(
    st.lists(st.floats(-300.0, 300.0), min_size=7, max_size=7), min_size=2, max_size=40
)


@settings(max_examples=60, deadline=None)
@given(sequence=commands, rate=st.floats(1.0, 5000.0), dt=st.sampled_from([1e-3, 2e-3, 5e-4]))
def test_the_applied_torques_keep_both_limits(
    sequence: list[list[float]], rate: float, dt: float
) -> None:
    limits = TorqueLimits(-PANDA_HIGH, PANDA_HIGH, rate, dt)
    applied = np.array([limits.apply(np.array(c)).copy() for c in sequence])
    assert np.all(applied <= PANDA_HIGH) and np.all(applied >= -PANDA_HIGH)
    change = np.abs(np.diff(applied, axis=0))
    assert np.all(change <= rate * dt * (1.0 + 1e-12) + 1e-12)
    assert np.array_equal(applied[0], np.clip(sequence[0], -PANDA_HIGH, PANDA_HIGH))


@settings(max_examples=40, deadline=None)
@given(start=st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7), seed=st.integers(0, 99))
def test_a_command_within_both_limits_is_applied_as_it_is(start: list[float], seed: int) -> None:
    rate, dt = 1000.0, 1e-3
    steps = np.random.default_rng(seed).uniform(-0.99, 0.99, (10, 7)) * rate * dt
    sequence = np.array(start) + np.cumsum(steps, axis=0)  # within 12 N m: 2 + 10 × 0.99
    limits = TorqueLimits(-PANDA_HIGH, PANDA_HIGH, rate, dt)
    for command in sequence:
        assert np.array_equal(limits.apply(command.copy()), command)


@settings(max_examples=40, deadline=None)
@given(sequence=commands, rate=st.floats(10.0, 3000.0))
@example(  # a step of exactly rate·dt back to (nearly) zero: the band's edge, rounded
    sequence=[[0.0] * 7, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0],
              [0.0, 0.0, 4.4570279491595314e-69, 0.0, 0.0, 0.0, 0.0]],
    rate=10.0,
)  # fmt: skip
def test_the_saturation_figures_count_what_the_limits_did(
    sequence: list[list[float]], rate: float
) -> None:
    dt = 1e-3
    limits = TorqueLimits(-PANDA_HIGH, PANDA_HIGH, rate, dt)
    commanded = np.array(sequence)
    applied = np.array([limits.apply(c.copy()) for c in commanded])
    t = dt * np.arange(len(commanded))
    table = saturation(t, [commanded], [applied], (-PANDA_HIGH, PANDA_HIGH), rate, dt)
    over = np.abs(commanded) > PANDA_HIGH
    assert table["effort_saturated_steps"] == [int(over.any(axis=1).sum())]
    excess = (np.abs(commanded) - PANDA_HIGH).max(axis=1)
    if over.any():
        assert table["max_effort_excess"][0] == excess.max()
        assert table["max_effort_excess_t"][0] == t[int(np.argmax(excess))]
    else:
        assert table["max_effort_excess"] == [None]
    wanted = np.clip(commanded[1:], -PANDA_HIGH, PANDA_HIGH) - applied[:-1]
    cut = (np.abs(wanted) > rate * dt).any(axis=1)
    assert table["rate_saturated_steps"] == [int(cut.sum())]
    assert table["rate_saturated_fraction"][0] == int(cut.sum()) / len(commanded)
    # where the rate limit did not cut, the applied torque is the effort-clipped command
    # (not cut: inside the band [previous − rate·dt, previous + rate·dt] as the limiter
    # rounds it, which a step of exactly rate·dt may leave by one rounding)
    clipped, step = np.clip(commanded[1:], -PANDA_HIGH, PANDA_HIGH), rate * dt
    inside = (clipped <= applied[:-1] + step) & (clipped >= applied[:-1] - step)
    same = np.r_[True, inside.all(axis=1)]
    assert np.array_equal(applied[same], np.clip(commanded[same], -PANDA_HIGH, PANDA_HIGH))


@settings(max_examples=40, deadline=None)
@given(sequence=commands, seed=st.integers(0, 999))
def test_a_step_not_logged_counts_as_saturated_at_the_limit(
    sequence: list[list[float]], seed: int
) -> None:
    """The loop's C path logs the applied torques only: a step whose command is NaN
    counts as effort-saturated exactly when an applied torque sits at its limit, and the
    worst excess is that of the logged steps."""
    commanded = np.array(sequence)
    applied = np.clip(commanded, -PANDA_HIGH, PANDA_HIGH)
    hidden = np.random.default_rng(seed).random(len(commanded)) < 0.5
    logged = commanded.copy()
    logged[hidden] = np.nan
    t = 1e-3 * np.arange(len(commanded))
    table = saturation(t, [logged], [applied], (-PANDA_HIGH, PANDA_HIGH), None, 1e-3)
    at_limit = (np.abs(applied) >= PANDA_HIGH).any(axis=1)
    beyond = (np.abs(commanded) > PANDA_HIGH).any(axis=1)
    assert table["effort_saturated_steps"] == [
        int((beyond & ~hidden).sum() + (at_limit & hidden).sum())
    ]
    excess = (np.abs(commanded) - PANDA_HIGH).max(axis=1)
    shown = excess[~hidden & beyond]
    assert table["max_effort_excess"] == [float(shown.max()) if shown.size else None]


def test_without_a_rate_limit_only_the_effort_clip_acts() -> None:
    setup = build_setup(parse_scenario(BEAM.replace("duration = 12.0", "duration = 3.2")))
    plant = Plant(setup.scene)
    _, high = plant.effort_limits
    assert np.array_equal(high, np.r_[PANDA_HIGH, PANDA_HIGH])
    command = [np.full(7, 500.0), np.full(7, -500.0)]
    applied = plant.applied([c.copy() for c in command])
    assert np.array_equal(applied[0], PANDA_HIGH) and np.array_equal(applied[1], -PANDA_HIGH)
    assert not plant.imperfect and plant.fast_path_supported()
    limited = Plant(setup.scene, torque_rate_limit=1000.0, control_dt=1e-3)
    assert limited.imperfect and not limited.fast_path_supported()


def test_a_carry_at_the_pandas_rate_limit_keeps_it_and_says_so() -> None:
    """The beam carry up to the carry's start with a rate limit of 100 N m/s (a tenth of
    the Panda's, so that it binds at the grasp): the logged torques never change faster
    than the limit nor pass the effort limits, the commanded ones are logged, and the
    summary counts the steps the limit cut."""
    text = BEAM.replace("duration = 12.0", "duration = 3.2") + (
        "\n[actuators]\ntorque_rate_limit = 100.0\n"
    )
    run = run_carry_setup(build_setup(parse_scenario(text)))
    cols, summary = run.columns, run.summary
    assert not run.log.incomplete
    for k in (1, 2):
        tau = np.column_stack([cols[f"tau{k}_{i}"] for i in range(7)])
        commanded = np.column_stack([cols[f"tau_cmd{k}_{i}"] for i in range(7)])
        assert np.all(np.abs(np.diff(tau, axis=0)) <= 100.0 * 1e-3 * (1 + 1e-12))
        assert np.all(np.abs(tau) <= PANDA_HIGH)
        assert not np.array_equal(tau, commanded)
    table = summary["actuators"]
    assert table["torque_rate_limit"] == 100.0
    assert all(n > 0 for n in table["rate_saturated_steps"])
    assert all(e is not None and e > 0 for e in table["max_rate_excess"])
    assert all(0 < f <= 1 for f in table["rate_saturated_fraction"])
    assert all(math.isfinite(t) for t in table["max_rate_excess_t"])


BAD_ACTUATOR_KEYS = [
    ("torque_rate_limit = 0.0", "actuators.torque_rate_limit"),
    ("torque_rate_limit = -5.0", "actuators.torque_rate_limit"),
    ("torque_rate_limit = inf", "actuators.torque_rate_limit"),
    ("torque_rate_limit = 1e7", "actuators.torque_rate_limit"),
    ('torque_rate_limit = "fast"', "actuators.torque_rate_limit"),
    ("effort_limit = 5.0", "actuators.effort_limit"),
]
"""Each bad ``[actuators]`` line and the key its one line names."""


@pytest.mark.parametrize(("line", "key"), BAD_ACTUATOR_KEYS, ids=[v for v, _ in BAD_ACTUATOR_KEYS])
def test_a_bad_actuator_key_is_refused_in_one_line(line: str, key: str, tmp_path: Path) -> None:
    refused(f"{BEAM}\n[actuators]\n{line}\n", key, tmp_path)
