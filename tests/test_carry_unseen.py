"""Carries nobody shipped: other masses, grasps, paths, arm pairs and control periods,
within the envelope docs/mujoco.md states (*Carries beyond the shipped ones*). Each passes
its whole verdict: its [tracking] tolerances at every control step, its end on target, and
the certificate in motion; and a carry beyond the envelope fails its verdict, saying which
figure."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from tandem.errors import TandemError
from tandem.scenario.mujoco import MujocoScenario
from tandem.scenario.read import read_scenario
from tandem.sim.mujoco.run import run_carry_setup
from tandem.sim.mujoco.setup import build_setup

SHIPPED_JERK = 60.0 * 0.2 / 2.0**3  # [m/s³] the shipped paths' largest (0.2 m in 2 s)


def slowest(length: float, slower: float) -> float:
    """A segment's duration [s] for ``length`` [m]: the shipped paths' largest jerk
    (``60 |Δ|/T³`` at a minimum-jerk segment's ends) or less, ``slower`` ≥ 1 times it."""
    return max(1.0, slower * (60.0 * length / SHIPPED_JERK) ** (1.0 / 3.0))


def carry_text(
    *,
    mass: float,
    length: float,
    leader_grasp: float,
    follower_grasp: float,
    follower: str,
    lift: float,
    move: float,
    lift_time: float,
    move_time: float,
    control_dt: float,
) -> str:
    """A two-arm beam carry: each grasp 0.3 m in front of its arm's base (as the shipped
    carries), the leader a Panda at the origin, the follower facing it."""
    centre = 0.3 + leader_grasp
    return f"""engine = "mujoco"
name = "unseen"
duration = {3.0 + lift_time + move_time + 1.0}
control_dt = {control_dt}
physics_dt = 0.001
video = false
[object]
shape = "box"
size = [{length}, 0.08, 0.08]
mass = {mass}
position = [{centre}, 0.0, 0.45]
[[arms]]
model = "panda"
base = [0.0, 0.0, 0.0]
grasp = [{-leader_grasp}, 0.0, 0.0]
[[arms]]
model = "{follower}"
base = [{centre + follower_grasp + 0.3}, 0.0, 0.0]
yaw = 3.141592653589793
grasp = [{follower_grasp}, 0.0, 0.0]
[follower]
kf = 0.5
[path]
displacements = [[0.0, 0.0, {lift}], [0.0, {move}, {lift}]]
durations = [{lift_time}, {move_time}]
approach_time = 1.5
close_time = 2.0
identify_time = 1.0
"""


def _summary(**kwargs: Any) -> dict[str, Any]:
    scenario = read_scenario(carry_text(**kwargs))
    assert isinstance(scenario, MujocoScenario)
    try:
        setup = build_setup(scenario)
    except TandemError as error:  # out of reach, or grippers too heavy for the inertia
        assume(False)
        raise AssertionError from error
    return run_carry_setup(setup).summary


@st.composite
def carries(draw: st.DrawFn) -> dict[str, Any]:
    length = draw(st.floats(0.5, 1.0))
    lift = draw(st.floats(0.05, 0.2))
    move = draw(st.floats(0.0, 0.3))
    slower = draw(st.floats(1.0, 1.5))  # the shipped jerk or less
    return {
        "mass": draw(st.floats(0.5, 3.5)),
        "length": length,
        "leader_grasp": draw(st.floats(0.15, length / 2 - 0.02)),
        "follower_grasp": draw(st.floats(0.15, length / 2 - 0.02)),
        "follower": draw(st.sampled_from(["panda", "ur5"])),
        "lift": lift,
        "move": move,
        "lift_time": slowest(lift, slower),
        "move_time": slowest(move, slower),
        "control_dt": draw(st.sampled_from([0.001, 0.002])),
    }


@pytest.mark.slow
@given(carry=carries())
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_an_unseen_carry_within_the_envelope_passes_its_whole_verdict(
    carry: dict[str, Any],
) -> None:
    """Its [tracking] tolerances at every control step, its end state, and the certificate
    in motion (V̇ within its bound at every counted step, V in the final hold)."""
    summary = _summary(**carry)
    assert summary["tracking_passed"] is True, (carry, summary["failures"])
    assert summary["final_object_error"] < 5e-3 and summary["final_force_error"] < 1.0
    assert not summary["incomplete"]
    assert summary["Vdot_within_certificate"] is True, (carry, summary["failures"])
    assert summary["passed"] is True, (carry, summary["failures"])


def test_an_unseen_carry_that_the_rounded_scene_pushed_off_its_certificate_now_passes() -> None:
    """A 1.6 kg beam (Panda pair, 1 ms) that failed only the certificate in the final hold,
    by 0.06 nW, before the certificate took the compiled scene's object mass (its core
    3.7e-6 kg lighter than the scenario's) and arms' torques: its whole verdict passes."""
    summary = _summary(
        mass=1.615563709610318, length=0.6813484285289242, leader_grasp=0.23142423105815418,
        follower_grasp=0.1717815603916079, follower="panda", lift=0.16411831768752239,
        move=0.007945364671191701, lift_time=2.2907434721399738, move_time=1.0,
        control_dt=0.001,
    )  # fmt: skip
    assert summary["Vdot_within_certificate"] is True, summary["Vdot_certificate_failure"]
    assert summary["passed"] is True, summary["failures"]


def test_a_path_three_times_the_shipped_speed_fails_its_verdict_saying_which_figure() -> None:
    """0.2 m in 0.8 s, 0.3 m in 1.2 s: the follower's moment at the segments' junction."""
    summary = _summary(
        mass=2.0, length=0.6, leader_grasp=0.28, follower_grasp=0.28, follower="panda",
        lift=0.2, move=0.3, lift_time=0.8, move_time=1.2, control_dt=0.001,
    )  # fmt: skip
    assert summary["passed"] is False
    assert summary["tracking_passed"] is False
    assert any(f.startswith("follower moment error in the carry") for f in summary["failures"])
