"""The load's mass is identified within 2 % when the controller's model of the arms is
wrong (each link's mass off by up to 10 %, signs drawn by the seed) and the plant's joints
have friction the controller does not model.

Why it holds: the identification (:mod:`tandem.control.identification`, through
:func:`tandem.load.identify_load`) reads only the wrist sensors, which sit between the
flanges and the object, and the grasp poses, which come from the joint angles through the
kinematics (exact: a model error changes inertias only). The link-mass error changes the
joint torques the arms apply (a wrong gravity compensation), so it changes where the
arms settle and how hard they squeeze the object, but not what the sensors measure of
it: at rest, the two readings summed at one grasp are the weight of what lies beyond
the sensors, and the squeeze is an internal wrench, which cancels in that sum. The error
enters only through motion during the reading window (the second half of the hold): the
object still settling after the grippers close adds ``m a`` (object and grippers) to the
readings, and a wrong model settles differently. So the error shrinks with a longer hold,
with or without a model error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tandem.sim import run_setup
from tandem.sweep import parse_sweep

SHIPPED = Path(__file__).resolve().parents[1] / "scenarios" / "robustness_beam.toml"
_TEXT = SHIPPED.read_text(encoding="utf-8")
SPEC = parse_sweep(
    _TEXT[: _TEXT.index("[sweep]")] + '[sweep]\n[sweep.grid]\n"model_error.seed" = [0]\n',
    source=SHIPPED.parent,
)
CLOSE_TIME = SPEC.base["path"]["close_time"]


def _identified(point: dict[str, Any]) -> tuple[float, float]:
    """``(m̂, m)`` [kg] of the short beam carry of ``point``, run until just after the hold
    (the estimate is made at the carry's first step)."""
    identify = point.get("path.identify_time", SPEC.base["path"]["identify_time"])
    data = SPEC.scenario_data({**point, "duration": CLOSE_TIME + identify + 0.05})
    summary = run_setup(SPEC.parse(data)).summary
    return summary["mass_estimate"], summary["true_object_mass"]


def _off_or(low: float, high: float) -> st.SearchStrategy[float]:
    """0 (off) or a value from ``low`` to ``high`` (a scenario takes no value below 1e-30)."""
    return st.one_of(st.just(0.0), st.floats(low, high))


@settings(max_examples=5, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    link_mass=_off_or(1e-3, 0.1),
    coulomb=_off_or(1e-3, 1.0),
    viscous=_off_or(1e-3, 0.5),
    mass=st.floats(1.0, 5.0),
)
@example(seed=0, link_mass=0.1, coulomb=0.0, viscous=0.0, mass=5.0)
@example(seed=1, link_mass=0.1, coulomb=0.3, viscous=0.0, mass=5.0)
@example(seed=2, link_mass=0.1, coulomb=1.0, viscous=0.5, mass=1.0)
def test_mass_within_2_percent_with_a_wrong_model_and_friction(
    seed: int, link_mass: float, coulomb: float, viscous: float, mass: float
) -> None:
    estimate, true = _identified(
        {
            "model_error.seed": seed,
            "model_error.link_mass": link_mass,
            "model_error.joint_coulomb": coulomb,
            "model_error.joint_viscous": viscous,
            "object.mass": mass,
        }
    )
    assert true == mass
    assert abs(estimate - true) / true < 0.02


@pytest.mark.parametrize("seed", [0, 3])
def test_at_rest_the_link_mass_error_does_not_enter(seed: int) -> None:
    """With a hold long enough for the object to come to rest, m̂ is the true mass to
    1e-4 with the links' masses 10 % off and joint friction, as it is without them: the
    model error reaches the estimate only through motion in the reading window."""
    long_hold = {"path.identify_time": 2.4, "object.mass": 5.0, "model_error.seed": seed}
    wrong = {**long_hold, "model_error.link_mass": 0.1, "model_error.joint_coulomb": 0.3}
    for point in (long_hold, wrong):
        estimate, true = _identified(point)
        assert abs(estimate - true) / true < 1e-4


def test_a_short_hold_is_where_the_error_comes_from() -> None:
    """The same 5 kg carry with the shipped sweep's 0.6 s hold: the estimate is off by
    more than with a long hold (the object still settles in the reading window), still
    within 2 %, and the 10 % link-mass error moves it by less than the settling does."""
    base = {"object.mass": 5.0, "model_error.seed": 1}
    short_right = abs(_identified(base)[0] - 5.0) / 5.0
    short_wrong = abs(_identified({**base, "model_error.link_mass": 0.1})[0] - 5.0) / 5.0
    long_wrong = _identified({**base, "model_error.link_mass": 0.1, "path.identify_time": 2.4})
    assert abs(long_wrong[0] - 5.0) / 5.0 < short_right < 0.02
    assert abs(short_wrong - short_right) < short_right
