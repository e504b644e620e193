"""The carry's certificate in motion (tandem.sim.mujoco.certificate) on synthetic signals:
the per-step check of the measured V̇ against its bound."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.sim.mujoco.certificate import (
    TrackingEnergy,
    certificate_summary,
    step_allowance,
)


def _energy(t: np.ndarray, V: np.ndarray, bound: np.ndarray) -> TrackingEnergy:  # noqa: N803
    zero = np.zeros_like(t)
    return TrackingEnergy(
        V=V, terms={}, dissipation=bound, load_balance=zero, reference=zero, target=zero,
        model=zero, acceleration=zero, sensing=zero, hold=zero,
        allowance=step_allowance(bound),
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


def _semi_implicit(
    h: float, steps: int, m: float, k: float, c: float, push: float
) -> tuple[np.ndarray, ...]:
    """A particle on a spring k with a damper c and a constant push [N], integrated as
    MuJoCo does (semi-implicit Euler: v += h a(x_n, v_n), then x += h v_n+1): t, x, v, the
    force held over each step, V = ½ m v² + ½ k x², and the bound b = −c v² + push·v."""
    x, v = np.empty(steps), np.empty(steps)
    x[0], v[0] = 0.01, 0.1
    force = np.empty(steps)
    for n in range(steps):
        force[n] = -k * x[n] - c * v[n] + push
        if n + 1 < steps:
            v[n + 1] = v[n] + h * force[n] / m
            x[n + 1] = x[n] + h * v[n + 1]
    t = h * np.arange(steps)
    V = 0.5 * m * v * v + 0.5 * k * x * x
    return t, x, v, force, V, -c * v * v + push * v


@given(k=st.floats(100.0, 5000.0), c=st.floats(0.0, 20.0), push=st.floats(-5.0, 5.0))
@settings(max_examples=20, deadline=None)
def test_the_hold_and_update_terms_are_the_integrators_first_order_error(
    k: float, c: float, push: float
) -> None:
    """On a semi-implicit particle driven like the leader (a pose spring, a damper and a
    push in its held torque), the step's mean V̇ less the trapezoid of the bound is the
    hold term plus the position update against the spring, to second order: the rest
    shrinks four times when h halves, the uncorrected error only twice."""
    from types import SimpleNamespace

    from tandem.sim.mujoco.certificate_terms import hold_work, update_work

    m, rests, raws = 1.0, [], []
    for h in (1e-4, 5e-5):
        t, x, v, _force, V, b = _semi_implicit(h, int(0.05 / h), m, k, c, push)
        measured = np.diff(V) / h
        trapezoid = 0.5 * (b[:-1] + b[1:])
        # the law holds its pose spring, damper and push over the step (the leader's τ)
        law = (-k * x - c * v + push)[:, None]
        hold = hold_work(t, [law], [SimpleNamespace(xi=v[:, None])], np.ones(1))
        acceleration = np.r_[np.diff(v) / h, np.nan][:, None]
        update = update_work(t, (-k * x)[:, None], acceleration, h)
        raw = measured - trapezoid
        rest = raw - hold[:-1] - update[:-1]
        rests.append(np.max(np.abs(rest[2:-2])))
        raws.append(np.max(np.abs(raw[2:-2])))
    assert rests[1] < 0.3 * rests[0] + 1e-6 * raws[0]  # above the rounding's floor
    assert raws[1] > 0.4 * raws[0]
    assert rests[0] < 0.2 * raws[0]


@given(jump=st.floats(1e-6, 1e-2), at=st.integers(100, 900))
@settings(max_examples=30, deadline=None)
def test_a_kink_of_the_bound_within_a_step_is_covered_and_nothing_more(
    jump: float, at: int
) -> None:
    """V whose slope jumps at a row, its bound the true slope sampled with a central
    difference across the kink (as the certificate's rates are): within the allowance;
    the same V with one step gaining jump·Δt more is caught there."""
    dt = 1e-3
    t = dt * np.arange(1000)
    slope = np.where(np.arange(1000) < at, -jump, 0.0)
    V = 1.0 + np.r_[0.0, np.cumsum(slope[:-1] * dt)]
    bound = np.gradient(V, t)
    summary, failures = certificate_summary(_energy(t, V, bound), t, np.ones(t.size, bool), 9.0)
    assert failures == [] and summary["Vdot_within_certificate"] is True
    bumped = V.copy()
    bumped[at + 50 :] += 2.0 * jump * dt
    summary, failures = certificate_summary(
        _energy(t, bumped, bound), t, np.ones(t.size, bool), 9.0
    )
    assert summary["first_Vdot_excess_t"] == pytest.approx(t[at + 49])
    assert summary["first_Vdot_excess_phase"] == "path" and len(failures) == 1
