"""The carry's certificate in motion (tandem.sim.mujoco.certificate) on synthetic signals:
the per-step check of the measured V̇ against its bound, and the object's twist from the
logged positions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.sim.mujoco.certificate import (
    TrackingEnergy,
    certificate_summary,
    object_twist,
    step_allowance,
)


def _energy(t: np.ndarray, V: np.ndarray, bound: np.ndarray) -> TrackingEnergy:  # noqa: N803
    zero = np.zeros_like(t)
    vdot = np.diff(V) / np.diff(t)
    return TrackingEnergy(
        V=V, terms={}, dissipation=bound, load_balance=zero, reference=zero, target=zero,
        model=zero, acceleration=zero, allowance=step_allowance(vdot, bound, float(t[1] - t[0])),
    )  # fmt: skip


@given(rate=st.floats(0.1, 5.0), scale=st.floats(1e-6, 1.0))
@settings(max_examples=30, deadline=None)
def test_a_v_that_decays_as_its_bound_says_is_within_the_certificate(
    rate: float, scale: float
) -> None:
    """V = V0 e^(−λt) with the bound V̇ = −λ V: every step within (the trapezoid and the
    allowance cover the sampling), at 1 ms and 2 ms."""
    for dt in (1e-3, 2e-3):
        t = dt * np.arange(2000)
        V = scale * np.exp(-rate * t)
        energy = _energy(t, V, -rate * V)
        summary, failures = certificate_summary(energy, t, np.ones(t.size, bool), 1.0)
        assert failures == [] and summary["Vdot_within_certificate"] is True
        assert summary["max_Vdot_excess"] <= 0.0


def test_a_step_of_v_that_its_bound_does_not_explain_is_caught_with_its_time_and_phase() -> None:
    dt = 1e-3
    t = dt * np.arange(3000)
    V = 1e-3 * np.exp(-t)
    bound = -V.copy()
    V[2200:] += 1e-6  # one step gains 1 µJ: 1 mW that nothing explains
    energy = _energy(t, V, bound)
    summary, failures = certificate_summary(energy, t, np.ones(t.size, bool), 2.0)
    assert summary["max_Vdot_excess_t"] == pytest.approx(2.199)
    assert summary["max_Vdot_excess_phase"] == "hold"
    assert summary["max_Vdot_excess_measured"] == pytest.approx(
        1e-3 * (1 - np.exp(-2.199)), rel=0.01
    )
    assert summary["Vdot_within_certificate"] is False
    assert len(failures) == 1 and "t = 2.199 s, hold" in failures[0]


def test_steps_outside_the_counted_rows_are_not_checked() -> None:
    dt = 1e-3
    t = dt * np.arange(3000)
    V = 1e-3 * np.exp(-t)
    bound = -V.copy()
    V[500:] += 1e-6  # inside a settling window
    counted = t >= 1.0
    summary, failures = certificate_summary(_energy(t, V, bound), t, counted, 2.0)
    assert failures == [] and summary["max_Vdot_excess_t"] >= 1.0
    summary, failures = certificate_summary(_energy(t, V, bound), t, np.zeros(t.size, bool), 2.0)
    assert failures == [] and summary["max_Vdot_excess"] is None


@given(
    omega=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    velocity=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
)
@settings(max_examples=30, deadline=None)
def test_the_objects_twist_is_recovered_from_three_grasp_points(
    omega: list[float], velocity: list[float]
) -> None:
    """A rigid body turning at a constant ω and moving at a constant v: v and ω from the
    centre and three grasp points to the accuracy of central differences."""
    from scipy.spatial.transform import Rotation

    dt = 1e-3
    t = dt * np.arange(200)
    w, v = np.array(omega), np.array(velocity)
    levers = np.array([[0.3, 0.0, 0.0], [-0.15, 0.26, 0.0], [-0.15, -0.26, 0.02]])
    rotations = Rotation.from_rotvec(t[:, None] * w[None]).as_matrix()
    centre = 0.5 + t[:, None] * v[None]
    points = centre[:, None] + np.einsum("tij,kj->tki", rotations, levers)
    twist = object_twist(t, centre, points, np.arange(t.size))
    assert twist[1:-1, :3] == pytest.approx(np.broadcast_to(v, (198, 3)), abs=1e-9)
    assert twist[5:-5, 3:] == pytest.approx(np.broadcast_to(w, (190, 3)), abs=1e-5)
