"""tandem.stability.limits: each way "always stable" can fail is detected, and the
margins agree with simulations written here (fixed-step integrators of our own)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tandem.errors import GainError, InputError
from tandem.stability import certify, lyapunov, predicted_vdot
from tandem.stability.limits import (
    LinearLoop,
    characteristic_quasipolynomial,
    closed_loop_matrix,
    critical_kf,
    delay_margin,
    discrete_closed_loop,
    discrete_stiffness_margin,
    kf_sweep,
    margins,
    payload_offset,
    spectral_abscissa,
    spectral_radius,
    wrong_payload_forces,
)
from tandem.stability.limits_figure import plot_limits

DEMO = LinearLoop(mass_leader=2.0, mass_follower=3.0, kp=100.0, kv=20.0, kf=0.5, ks=1000.0)


def accelerations(loop: LinearLoop, state: np.ndarray, follower_force: float) -> np.ndarray:
    """ż of the 1-D loop in deviations z = [e1, ė1, e2, ė2]; ``follower_force`` is the
    follower's control force (its feedback part), the spring acts at once."""
    e1, v1, e2, v2 = state
    spring = loop.ks * (e2 - e1)  # e_f
    a1 = (-loop.kp * e1 - loop.kv * v1 + spring) / loop.mass_leader
    a2 = (follower_force - spring - loop.follower_damping * v2) / loop.mass_follower
    return np.array([v1, a1, v2, a2])


def amplitude_growth(times: np.ndarray, signal: np.ndarray) -> float:
    """max |signal| over the last quarter of the run over that of the second quarter."""
    end = times[-1]
    late = np.abs(signal[times >= 0.75 * end]).max()
    early = np.abs(signal[(times >= 0.25 * end) & (times < 0.5 * end)]).max()
    return float(late / early)


# --- (a) kf ≤ −1 -----------------------------------------------------------------------------


def test_kf_boundary_is_minus_one():
    assert critical_kf(DEMO) == pytest.approx(-1.0, abs=1e-6)
    eigs = kf_sweep(DEMO, [-1.5, -1.0, -0.9])
    assert eigs[0].real.max() > 0.0  # kf = −1.5: a real root in the right half-plane
    assert abs(eigs[1].real.max()) < 1e-9  # kf = −1: the follower floats (double zero)
    assert eigs[2].real.max() < 0.0
    # stable for any kf > −1, however large
    assert all(spectral_abscissa(DEMO.replace(kf=k)) < 0.0 for k in (-0.99, 0.0, 10.0, 1e3))


def test_kf_below_minus_one_diverges_and_the_certificate_fails():
    loop = DEMO.replace(kf=-1.5)
    matrix = closed_loop_matrix(loop)
    t = np.linspace(0.0, 3.0, 601)
    sol = solve_ivp(
        lambda _t, z: matrix @ z,
        (0.0, 3.0),
        [0.05, 0.0, 0.0, 0.0],
        t_eval=t,
        rtol=1e-10,
        atol=1e-12,
    )
    e1, v1, e2, v2 = sol.y
    assert abs(e2[-1]) > 100.0 * 0.05  # it runs away
    with pytest.raises(GainError):  # V of eq 14 is not a Lyapunov function here
        lyapunov(np.zeros(601), np.zeros(601), e1[:, None], e1[:, None], loop.kp, loop.kf, loop.ks)
    # eq 14 written out with (kf+1)⁻¹ = −2: V̇ = −kv ė1² still holds, but V is indefinite
    ef = loop.ks * (e2 - e1)
    values = 0.5 * (
        loop.mass_leader * v1**2
        + loop.kp * e1**2
        + loop.mass_follower * v2**2 / (loop.kf + 1.0)
        + ef**2 / loop.ks
    )
    cert = certify(t, values, -loop.kv * v1**2, e1, e2, ef, rtol=1e-6)
    assert cert.V_nonincreasing  # V falls ... to −∞
    assert values[-1] < -1e3 * abs(values[0])
    assert not cert.converged and not cert.passed


# --- (b) a delay in the force measurement ---------------------------------------------------


def simulate_delayed(loop: LinearLoop, delay: float, duration: float, per_delay: int = 16):
    """RK4 with a step of delay/per_delay; the follower reads e_f(t − τ) from the stored
    history (linear interpolation at half steps), the spring acts at once."""
    step = delay / per_delay
    count = round(duration / step)
    states = np.zeros((count + 1, 4))
    states[0] = [0.02, 0.0, 0.0, 0.0]
    force_error = lambda z: loop.ks * (z[2] - z[0])  # noqa: E731

    def delayed(index: float) -> float:
        """e_f at sample ``index`` − per_delay (index may be a half step)."""
        back = index - per_delay
        if back <= 0.0:
            return force_error(states[0])
        low = math.floor(back)
        frac = back - low
        return (1.0 - frac) * force_error(states[low]) + frac * force_error(states[low + 1])

    for n in range(count):
        z = states[n]
        f0, fh, f1 = (-loop.kf * delayed(n + d) for d in (0.0, 0.5, 1.0))
        k1 = accelerations(loop, z, f0)
        k2 = accelerations(loop, z + 0.5 * step * k1, fh)
        k3 = accelerations(loop, z + 0.5 * step * k2, fh)
        k4 = accelerations(loop, z + step * k3, f1)
        states[n + 1] = z + step / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return np.arange(count + 1) * step, states


def test_delay_margin_matches_a_simulation():
    loop = DEMO.replace(kf=2.0)
    margin = delay_margin(loop)
    assert 0.0 < margin.delay < 0.1 and margin.frequency > 0.0
    # at τ*, χ(jω*) = 0: a root sits on the imaginary axis
    a, b = characteristic_quasipolynomial(loop)
    s = 1j * margin.frequency
    chi = np.polyval(a, s) + np.polyval(b, s) * np.exp(-s * margin.delay)
    assert abs(chi) < 1e-8 * abs(np.polyval(a, s))
    for factor, grows in ((0.8, False), (1.2, True)):
        t, states = simulate_delayed(loop, factor * margin.delay, duration=8.0)
        growth = amplitude_growth(t, states[:, 2] - states[:, 0])
        assert (growth > 2.0) if grows else (growth < 0.5), (factor, growth)


def test_small_kf_tolerates_any_delay():
    margin = delay_margin(DEMO.replace(kf=0.3))
    assert math.isinf(margin.delay) and margin.kf_delay_independent > 0.3
    t, states = simulate_delayed(DEMO.replace(kf=0.3), 0.2, duration=8.0, per_delay=64)
    assert amplitude_growth(t, states[:, 2] - states[:, 0]) < 0.5
    # just above the threshold a finite margin appears
    above = delay_margin(DEMO.replace(kf=1.01 * margin.kf_delay_independent))
    assert math.isfinite(above.delay)
    assert delay_margin(DEMO.replace(kf=0.0)).delay == math.inf


# --- (c) a sampled controller and a stiff sensor -------------------------------------------


def simulate_sampled(loop: LinearLoop, control_dt: float, duration: float, substeps: int = 10):
    """The continuous plant (spring included) by RK4 substeps; the controller samples
    e1, ė1, e_f every control_dt and holds its forces (zero-order hold)."""
    steps = round(duration / control_dt)
    h = control_dt / substeps
    z = np.array([0.02, 0.0, 0.0, 0.0])
    history = np.zeros((steps + 1, 4))
    history[0] = z

    def plant(state: np.ndarray, leader: float, follower: float) -> np.ndarray:
        e1, v1, e2, v2 = state
        spring = loop.ks * (e2 - e1)
        return np.array(
            [v1, (leader + spring) / loop.mass_leader, v2, (follower - spring) / loop.mass_follower]
        )

    for k in range(steps):
        held = (  # the forces computed at the sample, held over the period
            -loop.kp * z[0] - loop.kv * z[1],
            -loop.kf * loop.ks * (z[2] - z[0]) - loop.follower_damping * z[3],
        )
        for _ in range(substeps):
            k1 = plant(z, *held)
            k2 = plant(z + 0.5 * h * k1, *held)
            k3 = plant(z + 0.5 * h * k2, *held)
            k4 = plant(z + h * k3, *held)
            z = z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        history[k + 1] = z
    return np.arange(steps + 1) * control_dt, history


def test_discrete_map_matches_the_sampled_simulation():
    _, states = simulate_sampled(DEMO, 1e-3, duration=0.05)
    phi = discrete_closed_loop(DEMO, 1e-3)
    predicted = np.linalg.matrix_power(phi, 50) @ states[0]
    np.testing.assert_allclose(states[-1], predicted, rtol=1e-7, atol=1e-12)


def test_stiff_sensor_destabilises_the_sampled_loop():
    dt = 1e-3
    margin = discrete_stiffness_margin(DEMO, dt)
    assert DEMO.ks < margin.ks < 1e6
    assert spectral_radius(DEMO.replace(ks=0.99 * margin.ks), dt) < 1.0
    assert spectral_radius(DEMO.replace(ks=1.01 * margin.ks), dt) > 1.0
    # the continuous loop is stable at every ks: it is the sampling that fails
    assert spectral_abscissa(DEMO.replace(ks=2.0 * margin.ks)) < 0.0
    for factor, grows in ((0.7, False), (1.3, True)):
        t, states = simulate_sampled(DEMO.replace(ks=factor * margin.ks), dt, duration=4.0)
        growth = amplitude_growth(t, states[:, 2] - states[:, 0])
        assert (growth > 2.0) if grows else (growth < 0.5), (factor, growth)


def test_stiffness_margin_scales_with_one_over_dt():
    coarse = discrete_stiffness_margin(DEMO, 1e-3)
    fine = discrete_stiffness_margin(DEMO, 1e-4)
    assert fine.stiffness_time == pytest.approx(coarse.stiffness_time, rel=0.05)
    assert fine.ks == pytest.approx(10.0 * coarse.ks, rel=0.05)


def test_already_unstable_sampled_loop_reports_zero():
    margin = discrete_stiffness_margin(DEMO.replace(ks=1e7), 1e-3)
    assert margin.ks == 0.0


# --- (d) a wrong payload in the gravity compensation ---------------------------------------


@pytest.mark.parametrize("size", [1, 3])
def test_wrong_payload_converges_to_the_predicted_offset(size):
    rng = np.random.default_rng(size)
    kp = np.diag(rng.uniform(50.0, 150.0, size))
    kv = np.diag(rng.uniform(10.0, 30.0, size))
    ks = np.diag(rng.uniform(500.0, 2000.0, size))
    mass1, mass2, kf = np.eye(size) * 2.0, np.eye(size) * 3.0, 0.5
    gravity = np.zeros(size)
    gravity[-1] = -9.81
    w1, w2 = wrong_payload_forces(1.5, 1.0, 0.4, gravity)  # 0.5 kg heavier than modelled
    np.testing.assert_allclose(w1 + w2, 0.5 * gravity)

    def rhs(_t, s):
        e1, v1, e2, v2 = np.split(s, 4)
        ef = ks @ (e2 - e1)
        a1 = np.linalg.solve(mass1, -kp @ e1 - kv @ v1 + ef + w1)
        a2 = np.linalg.solve(mass2, -(kf + 1.0) * ef + w2)
        return np.concatenate([v1, a1, v2, a2])

    t = np.linspace(0.0, 40.0, 2001)
    sol = solve_ivp(
        rhs, (0, 40), np.zeros(4 * size), t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12
    )
    e1, v1, e2, v2 = (part.T for part in np.split(sol.y, 4))
    ef = e2 @ ks.T - e1 @ ks.T
    offset = payload_offset(kp, kf, ks, w1, w2)
    np.testing.assert_allclose(e1[-1], offset.e1, atol=1e-6)
    np.testing.assert_allclose(ef[-1], offset.ef, atol=1e-5)
    np.testing.assert_allclose(e2[-1], offset.e2, atol=1e-6)
    assert np.abs(offset.e1).max() > 1e-3  # a real bias, millimetres or more
    kinetic1 = 0.5 * np.einsum("ti,ij,tj->t", v1, mass1, v1)
    kinetic2 = 0.5 * np.einsum("ti,ij,tj->t", v2, mass2, v2)
    values = lyapunov(kinetic1, kinetic2, e1, ef, kp, kf, ks)
    cert = certify(t, values, predicted_vdot(v1, kv), e1, e2, ef)
    assert not cert.passed and not cert.converged_e1
    assert cert.final_e1 == pytest.approx(float(np.linalg.norm(offset.e1)), rel=1e-4)


def test_payload_offset_formula_in_1d():
    offset = payload_offset(100.0, 0.5, 1000.0, [-2.0], [-3.0])
    assert offset.ef[0] == pytest.approx(-3.0 / 1.5)
    assert offset.e1[0] == pytest.approx((-2.0 - 2.0) / 100.0)
    assert offset.e2[0] == pytest.approx(offset.e1[0] - 2.0 / 1000.0)


# --- the dict, the figure, bad inputs ------------------------------------------------------


def test_margins_dict_is_json_and_consistent():
    out = margins(DEMO, control_dt=1e-3, payload_mass_error=0.5)
    json.dumps(out)
    assert out["kf_critical"] == pytest.approx(-1.0, abs=1e-6)
    assert out["delay_margin"] is None  # kf = 0.5 is below the delay-independent threshold
    assert out["kf_delay_independent"] > 0.5
    assert out["discrete_ks_critical"] == pytest.approx(discrete_stiffness_margin(DEMO, 1e-3).ks)
    assert out["discrete_spectral_radius"] < 1.0
    assert out["payload_e1_offset"] < 0.0  # heavier than modelled: the leader sags
    with_delay = margins(DEMO.replace(kf=2.0), control_dt=1e-3)
    assert with_delay["delay_margin"] == pytest.approx(delay_margin(DEMO.replace(kf=2.0)).delay)


def test_plot_limits_writes_a_png(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    path = tmp_path / "limits.png"
    fig = plot_limits(
        DEMO,
        path,
        control_dt=1e-3,
        kf_values=np.linspace(-2, 2, 21),
        payload_mass_errors=[-1, 0, 1],
    )
    assert path.stat().st_size > 10_000
    assert len(fig.axes) == 4
    import matplotlib.pyplot as plt

    plt.close(fig)
    _, axes = plt.subplots(2, 2)
    plot_limits(DEMO, None, control_dt=1e-3, kf_values=[-2.0, 0.0, 1.0], ax=axes)
    with pytest.raises(InputError, match="four"):
        plot_limits(DEMO, None, control_dt=1e-3, ax=axes[0])
    plt.close("all")


def test_bad_inputs():
    with pytest.raises(InputError, match="mass_leader"):
        LinearLoop(-1.0, 3.0, 100.0, 20.0, 0.5, 1000.0)
    with pytest.raises(InputError, match="follower_damping"):
        LinearLoop(2.0, 3.0, 100.0, 20.0, 0.5, 1000.0, -1.0)
    with pytest.raises(InputError, match="kf"):
        LinearLoop(2.0, 3.0, 100.0, 20.0, math.nan, 1000.0)
    with pytest.raises(InputError, match="not stable"):
        critical_kf(DEMO.replace(kf=-2.0))
    with pytest.raises(InputError, match="control_dt"):
        discrete_closed_loop(DEMO, 0.0)
    with pytest.raises(InputError, match="leader_share"):
        wrong_payload_forces(1.0, 0.5, 1.5)
    with pytest.raises(InputError, match="kf"):
        payload_offset(100.0, -1.0, 1000.0, [1.0], [1.0])
    with pytest.raises(InputError, match="entries"):
        payload_offset(100.0, 0.5, 1000.0, [1.0], [1.0, 2.0])
    assert delay_margin(DEMO.replace(kf=-1.5)).delay == 0.0
