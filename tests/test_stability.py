"""tandem.stability: V (eq 14), V̇ (eq 20), the certificate, checked against an
independent integration of the closed loop (eqs 7–8) written here."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import tandem.stability as stab
from tandem.errors import (
    GainError,
    InputError,
    NonFiniteError,
    NotPositiveDefiniteError,
    ShapeError,
)

# --- an independent model of eqs 7–8 -------------------------------------------------


def random_spd(rng: np.random.Generator, size: int, low: float, high: float) -> np.ndarray:
    """A random SPD matrix with eigenvalues in [low, high]."""
    q, _ = np.linalg.qr(rng.normal(size=(size, size)))
    return q @ np.diag(rng.uniform(low, high, size)) @ q.T


class PointLoop:
    """The paper's point model: eqs 7–8 with F_c = ks(x2 − x1 − L), optionally with a
    configuration-dependent leader mass D1(x1) = M0 + (uᵀx1)² N and its Christoffel H1,
    follower damping c, and constant unmodelled forces w1, w2."""

    def __init__(self, rng: np.random.Generator, size: int, *, varying: bool = False) -> None:
        self.n = size
        self.mass1 = random_spd(rng, size, 0.5, 5.0)
        self.mass2 = random_spd(rng, size, 0.5, 5.0)
        self.kp = random_spd(rng, size, 10.0, 200.0)
        self.kv = random_spd(rng, size, 2.0, 50.0)
        self.ks = random_spd(rng, size, 100.0, 3000.0)
        self.kf = float(rng.uniform(-0.9, 3.0))
        self.target = rng.uniform(-0.3, 0.3, size)
        self.length = rng.uniform(0.2, 0.6, size)
        self.force = rng.uniform(-10.0, 10.0, size)
        self.damping = np.zeros((size, size))
        self.w1 = np.zeros(size)
        self.w2 = np.zeros(size)
        self.varying = varying
        self.u = rng.normal(size=size)
        self.shape = random_spd(rng, size, 0.5, 2.0)

    def leader_mass(self, x1: np.ndarray) -> np.ndarray:
        if not self.varying:
            return self.mass1
        return self.mass1 + (self.u @ x1) ** 2 * self.shape

    def leader_coriolis(self, x1: np.ndarray, v1: np.ndarray) -> np.ndarray:
        """H1(x, ẋ) from the Christoffel symbols of D1 (so Ḋ1 − 2H1 is skew)."""
        if not self.varying:
            return np.zeros((self.n, self.n))
        grad = 2.0 * (self.u @ x1) * np.einsum("k,ij->kij", self.u, self.shape)  # ∂D/∂x_k
        return 0.5 * (
            np.einsum("kij,k->ij", grad, v1)
            + np.einsum("jik,k->ij", grad, v1)
            - np.einsum("ijk,k->ij", grad, v1)
        )

    def sensor(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        return self.ks @ (x2 - x1 - self.length)

    def rhs(self, _t: float, state: np.ndarray) -> np.ndarray:
        n = self.n
        x1, v1, x2, v2 = state[:n], state[n : 2 * n], state[2 * n : 3 * n], state[3 * n :]
        gap = self.force - self.sensor(x1, x2)  # F_d − F_c
        force1 = -self.kv @ v1 - self.kp @ (x1 - self.target) - gap + self.w1  # eq 7
        force1 = force1 - self.leader_coriolis(x1, v1) @ v1
        force2 = (self.kf + 1.0) * gap - self.damping @ v2 + self.w2  # eq 8
        return np.concatenate(
            [
                v1,
                np.linalg.solve(self.leader_mass(x1), force1),
                v2,
                np.linalg.solve(self.mass2, force2),
            ]
        )

    def simulate(self, x1_0, x2_0, duration: float, samples: int):
        state0 = np.concatenate([x1_0, np.zeros(self.n), x2_0, np.zeros(self.n)])
        t = np.linspace(0.0, duration, samples)
        sol = solve_ivp(
            self.rhs, (0.0, duration), state0, t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12
        )
        assert sol.success
        n = self.n
        y = sol.y.T
        return t, y[:, :n], y[:, n : 2 * n], y[:, 2 * n : 3 * n], y[:, 3 * n :]

    def lyapunov(self, x1, v1, x2, v2) -> stab.LyapunovTerms:
        masses = np.array([self.leader_mass(x) for x in x1]) if self.varying else self.mass1
        return stab.point_lyapunov(
            x1, v1, x2, v2,
            mass_leader=masses, mass_follower=self.mass2, kp=self.kp, kf=self.kf, ks=self.ks,
            target_leader=self.target, length=self.length, desired_force=self.force,
        )  # fmt: skip

    def errors(self, x1, x2):
        x2d = stab.follower_target(self.target, self.length, self.force, self.ks)
        ef = stab.force_error(x1, x2, self.ks, self.length, self.force)
        return x1 - self.target, x2 - x2d, ef


def eq14_by_hand(loop: PointLoop, x1, v1, x2, v2) -> np.ndarray:
    """Eq 14 written out, sample by sample."""
    out = []
    mass2 = loop.mass2 / (loop.kf + 1.0)  # the same two matrices at every sample
    compliance = np.linalg.inv(loop.ks)
    for a, b, c, d in zip(x1, v1, x2, v2, strict=True):
        e1 = a - loop.target
        ef = loop.ks @ (c - a - loop.length) - loop.force
        mass1 = loop.leader_mass(a)
        value = 0.5 * (b @ mass1 @ b + e1 @ loop.kp @ e1)
        value += 0.5 * d @ mass2 @ d
        value += 0.5 * ef @ compliance @ ef
        out.append(value)
    return np.array(out)


def start(loop: PointLoop, rng: np.random.Generator):
    x1_0 = loop.target + rng.uniform(-0.2, 0.2, loop.n)
    x2_0 = x1_0 + loop.length + rng.uniform(-0.05, 0.05, loop.n)
    return x1_0, x2_0


# --- V (eq 14) ---------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(size=st.integers(1, 6), seed=st.integers(0, 2**32 - 1), varying=st.booleans())
def test_v_is_nonincreasing_and_matches_eq14_and_eq20(size, seed, varying):
    rng = np.random.default_rng(seed)
    loop = PointLoop(rng, size, varying=varying)
    t, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=1.5, samples=3001)
    terms = loop.lyapunov(x1, v1, x2, v2)
    values = terms.total
    np.testing.assert_allclose(values, eq14_by_hand(loop, x1, v1, x2, v2), rtol=1e-10, atol=1e-12)
    # V never rises beyond the integration tolerance
    rise = values - np.minimum.accumulate(values)
    assert rise.max() <= 1e-7 * values[0] + 1e-12
    # the numeric derivative of V is the V̇ of eq 20
    predicted = stab.predicted_vdot(v1, loop.kv)
    numeric = stab.numeric_vdot(t, values)
    scale = np.abs(predicted).max() + 1e-12
    assert np.abs(numeric - predicted)[1:-1].max() <= 2e-2 * scale
    assert (predicted <= 0.0).all()


def test_single_state_gives_float_and_trajectory_gives_array():
    rng = np.random.default_rng(1)
    loop = PointLoop(rng, 3)
    _, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=0.2, samples=11)
    whole = loop.lyapunov(x1, v1, x2, v2)
    one = loop.lyapunov(x1[4], v1[4], x2[4], v2[4])
    assert isinstance(one.total, float)
    assert whole.total.shape == (11,)
    assert one.total == pytest.approx(whole.total[4], rel=1e-12)
    assert set(one.as_dict()) == {
        "kinetic_leader",
        "potential_leader",
        "kinetic_follower",
        "sensor",
        "total",
    }


def test_energy_form_equals_point_form():
    rng = np.random.default_rng(2)
    loop = PointLoop(rng, 2)
    _, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=0.5, samples=51)
    e1, _, ef = loop.errors(x1, x2)
    kinetic1 = stab.kinetic_energy(v1, loop.mass1)
    kinetic2 = stab.kinetic_energy(v2, loop.mass2)
    energy_form = stab.lyapunov(kinetic1, kinetic2, e1, ef, loop.kp, loop.kf, loop.ks)
    np.testing.assert_allclose(energy_form, loop.lyapunov(x1, v1, x2, v2).total, rtol=1e-12)
    terms = stab.lyapunov_terms(kinetic1, kinetic2, e1, ef, loop.kp, loop.kf, loop.ks)
    np.testing.assert_allclose(terms.kinetic_follower, kinetic2 / (1.0 + loop.kf))


def test_joint_space_kinetic_energy_with_per_sample_mass():
    rng = np.random.default_rng(3)
    velocities = rng.normal(size=(5, 4))
    masses = np.array([random_spd(rng, 4, 0.1, 2.0) for _ in range(5)])
    expected = [0.5 * v @ m @ v for v, m in zip(velocities, masses, strict=True)]
    np.testing.assert_allclose(stab.kinetic_energy(velocities, masses), expected)
    assert stab.kinetic_energy([2.0], 3.0) == pytest.approx(6.0)


def test_scalar_gains_mean_scalar_times_identity():
    e1 = np.array([[0.1, -0.2]])
    ef = np.array([[3.0, 1.0]])
    scalar = stab.lyapunov([0.0], [0.0], e1, ef, 50.0, 0.5, 1000.0)
    matrix = stab.lyapunov(
        [0.0], [0.0], e1, ef, 50.0 * np.eye(2), 0.5 * np.eye(2), 1000.0 * np.eye(2)
    )
    assert scalar == pytest.approx(matrix)
    assert scalar[0] == pytest.approx(0.5 * 50 * 0.05 + 0.5 * 10.0 / 1000.0)


# --- kf: scalar, or a matrix where the proof holds --------------------------------------


def test_matrix_kf_accepted_with_constant_mass_and_symmetric_metric():
    mass2 = np.diag([1.0, 2.0])
    metric = np.array([[2.0, 0.3], [0.3, 1.0]])  # (I + kf)⁻¹ D2 = P, SPD
    kf = mass2 @ np.linalg.inv(metric) - np.eye(2)
    np.testing.assert_allclose(stab.follower_metric(kf, mass2), metric, atol=1e-12)
    v2 = np.array([0.3, -0.4])
    terms = stab.point_lyapunov(
        [0.0, 0.0], [0.0, 0.0], [0.5, 0.5], v2,
        mass_leader=1.0, mass_follower=mass2, kp=10.0, kf=kf, ks=100.0,
        target_leader=[0.0, 0.0], length=[0.5, 0.5], desired_force=[0.0, 0.0],
    )  # fmt: skip
    assert terms.kinetic_follower == pytest.approx(0.5 * v2 @ metric @ v2)


def test_matrix_kf_rejected_where_the_proof_breaks():
    mass2 = np.diag([1.0, 2.0])
    with pytest.raises(GainError, match="symmetric"):
        stab.follower_metric(np.array([[0.5, 0.4], [0.0, 0.5]]), mass2)
    with pytest.raises(GainError, match="varies with the configuration"):
        stab.follower_metric(np.diag([0.5, 1.0]), np.array([mass2, 2 * mass2]))
    with pytest.raises(GainError, match="scalar"):
        stab.lyapunov([0.0], [0.0], [[0.0, 0.0]], [[0.0, 0.0]], 1.0, np.diag([0.5, 1.0]), 1.0)
    # c·I is a scalar in disguise and is fine, also with a varying mass
    masses = np.array([mass2, 2 * mass2])
    np.testing.assert_allclose(stab.follower_metric(0.5 * np.eye(2), masses), masses / 1.5)


@pytest.mark.parametrize("kf", [-1.0, -1.5, np.nan])
def test_kf_at_or_below_minus_one_rejected(kf):
    with pytest.raises((GainError, NonFiniteError)):
        stab.lyapunov([0.0], [0.0], [[0.0]], [[0.0]], 1.0, kf, 1.0)


# --- V̇ with extra dissipation ------------------------------------------------------------


def test_follower_damping_keeps_vdot_at_eq20_plus_its_dissipation():
    rng = np.random.default_rng(4)
    loop = PointLoop(rng, 2)
    loop.damping = random_spd(rng, 2, 1.0, 20.0)
    t, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=1.0, samples=4001)
    values = loop.lyapunov(x1, v1, x2, v2).total
    extra = stab.follower_damping_power(v2, loop.damping, loop.kf)
    predicted = stab.predicted_vdot(v1, loop.kv, dissipation=[extra])
    numeric = stab.numeric_vdot(t, values)
    assert np.abs(numeric - predicted)[1:-1].max() <= 1e-2 * np.abs(predicted).max()
    assert (np.diff(values) <= 1e-9 * values[0]).all()
    # without the damping term the prediction is measurably wrong
    plain = stab.predicted_vdot(v1, loop.kv)
    assert np.abs(numeric - plain)[1:-1].max() > 1e-1 * np.abs(extra).max()


def test_damping_powers():
    v = np.array([[1.0, 2.0], [0.0, 1.0]])
    c = np.array([[2.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(stab.damping_power(v, c), [6.0, 1.0])
    np.testing.assert_allclose(stab.follower_damping_power(v, c, 1.0), [3.0, 0.5])
    projector = np.array([[1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(stab.null_space_damping_power(v, projector, 4.0), [4.0, 0.0])
    np.testing.assert_allclose(
        stab.null_space_damping_power(v, projector, 4.0, scale=0.5), [2.0, 0.0]
    )
    kf = np.diag([1.0, 3.0])
    np.testing.assert_allclose(stab.follower_damping_power(v[0], c, kf), 1.0 + 1.0)
    with pytest.raises(NotPositiveDefiniteError):
        stab.damping_power(v, -c)
    with pytest.raises(InputError):
        stab.predicted_vdot(v, 1.0, dissipation=[[-1.0, 0.0]])


# --- the certificate and the LaSalle step ------------------------------------------------


def certificate_of(loop: PointLoop, t, x1, v1, x2, v2, *, dissipation=(), **tolerances):
    values = loop.lyapunov(x1, v1, x2, v2).total
    e1, e2, ef = loop.errors(x1, x2)
    predicted = stab.predicted_vdot(v1, loop.kv, dissipation=dissipation)
    return stab.certify(t, values, predicted, e1, e2, ef, **tolerances)


def linear_matrix(loop: PointLoop) -> np.ndarray:
    """ż = A z for z = [e1, ė1, e2, ė2] of the constant-mass loop (n-D)."""
    n, eye, zero = loop.n, np.eye(loop.n), np.zeros((loop.n, loop.n))
    inv1, inv2 = np.linalg.inv(loop.mass1), np.linalg.inv(loop.mass2)
    gain = (loop.kf + 1.0) * inv2 @ loop.ks
    return np.block(
        [
            [zero, eye, zero, zero],
            [-inv1 @ (loop.kp + loop.ks), -inv1 @ loop.kv, inv1 @ loop.ks, zero],
            [zero, zero, zero, eye],
            [gain, zero, -gain, -inv2 @ loop.damping],
        ]
    )[: 4 * n, : 4 * n]


@settings(max_examples=60, deadline=None)
@given(size=st.integers(1, 6), seed=st.integers(0, 2**32 - 1))
def test_undamped_loop_is_asymptotically_stable_for_random_gains(size, seed):
    """LaSalle's conclusion for the linear loop: every eigenvalue in the open left
    half-plane, with no follower damping, for any SPD masses and gains and kf > −1."""
    loop = PointLoop(np.random.default_rng(seed), size)
    assert np.linalg.eigvals(linear_matrix(loop)).real.max() < 0.0


@pytest.mark.parametrize(("size", "seed"), [(1, 30), (3, 31)])
def test_undamped_follower_converges_as_lasalle_says(size, seed):
    rng = np.random.default_rng(seed)
    loop = PointLoop(rng, size)
    rate = -np.linalg.eigvals(linear_matrix(loop)).real.max()
    duration = 20.0 / rate  # e^{-20}: far below the tolerances
    assert duration < 200.0
    t, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=duration, samples=4001)
    cert = certificate_of(loop, t, x1, v1, x2, v2, rtol=1e-7)
    assert cert.passed, cert.failures
    summary = cert.summary()
    json.dumps(summary)
    for key in ("passed", "V0", "V_final", "max_Vdot", "final_position_error", "final_force_error"):
        assert key in summary


def test_light_follower_converges_slowly_and_follower_damping_speeds_it_up():
    """A light follower on a stiff sensor: the spring mode is mostly follower motion, and
    the leader's kv barely damps it. Convergence is still guaranteed, but not within
    10 s; the certificate says so, and the optional follower damping fixes it."""
    loop = PointLoop(np.random.default_rng(11), 1)
    loop.kf = 0.5
    x1_0, x2_0 = loop.target + 0.1, loop.target + 0.1 + loop.length + 0.02
    slow = -np.linalg.eigvals(linear_matrix(loop)).real.max()
    t, x1, v1, x2, v2 = loop.simulate(x1_0, x2_0, duration=10.0, samples=4001)
    cert = certificate_of(loop, t, x1, v1, x2, v2, rtol=1e-7)
    assert cert.V_nonincreasing and not cert.converged_ef and not cert.passed
    loop.damping = np.array([[10.0]])
    fast = -np.linalg.eigvals(linear_matrix(loop)).real.max()
    assert fast > 3.0 * slow
    t, x1, v1, x2, v2 = loop.simulate(x1_0, x2_0, duration=10.0, samples=4001)
    power = stab.follower_damping_power(v2, loop.damping, loop.kf)
    cert = certificate_of(loop, t, x1, v1, x2, v2, dissipation=[power], rtol=1e-7)
    assert cert.passed, cert.failures


def test_certificate_reports_a_run_too_short_to_converge():
    rng = np.random.default_rng(20)
    loop = PointLoop(rng, 1)
    t, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=0.05, samples=201)
    cert = certificate_of(loop, t, x1, v1, x2, v2)
    assert cert.V_nonincreasing
    assert not cert.converged and not cert.passed
    assert any("e1" in reason for reason in cert.failures)


def test_certificate_detects_a_rise_in_v():
    t = np.linspace(0.0, 1.0, 101)
    values = np.exp(-t)
    values[60:] += 1e-2  # a step up of 10 mJ
    zeros = np.zeros((101, 1))
    cert = stab.certify(t, values, -values, zeros, zeros, zeros)
    assert not cert.V_nonincreasing and not cert.passed
    assert cert.max_rise == pytest.approx(1e-2 - (np.exp(-0.59) - np.exp(-0.6)), rel=1e-6)
    assert cert.max_Vdot > 0.0
    # a slow creep that no single step would flag as large is caught by the running minimum
    creep = 1.0 + 1e-5 * t
    assert stab.certify(t, creep, -creep, zeros, zeros, zeros).max_rise == pytest.approx(1e-5)


def test_numeric_vdot_is_nonpositive_for_nonincreasing_v_on_uneven_grid():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.001, 0.1, 200))
    steps = rng.uniform(0.0, 1.0, 200) * (rng.uniform(size=200) < 0.7)  # flat stretches too
    values = 5.0 - np.cumsum(steps)  # non-increasing
    assert stab.numeric_vdot(t, values).max() <= 1e-12 * np.abs(values).max()
    # exact for quadratics in the interior
    quad = 3.0 * t**2 - t
    np.testing.assert_allclose(stab.numeric_vdot(t, quad)[1:-1], (6.0 * t - 1.0)[1:-1], rtol=1e-9)


def test_oscillation_crossing_zero_at_the_end_does_not_pass():
    t = np.linspace(0.0, 10.0, 1001)
    e1 = (0.1 * np.sin(np.pi * t))[:, None]  # zero at t = 10, but not settled
    values = np.full(t.shape, 1.0)
    cert = stab.certify(t, values, np.zeros_like(t), e1, np.zeros_like(e1), np.zeros_like(e1))
    assert abs(cert.final_e1) < 1e-12
    assert not cert.converged_e1


def test_null_space_motion_is_seen_by_v_and_damped_by_null_damping():
    """A redundant follower (2 joints, 1 task coordinate, x2 = q_a + q_b) moving in its
    null space: e1, e2, e_f settle, but V keeps the self-motion's kinetic energy until
    null-space damping removes it."""
    masses = np.diag([1.0, 2.0])  # joint-space D2
    jac = np.array([[1.0, 1.0]])
    lam = 1.0 / (jac @ np.linalg.inv(masses) @ jac.T)
    jac_pinv = np.linalg.inv(masses) @ jac.T @ lam  # dynamically consistent inverse
    null = np.eye(2) - jac_pinv @ jac  # N, with J N = 0
    m1, kp, kv, kf, ks, length, force, target = 2.0, 100.0, 20.0, 0.5, 1000.0, 0.5, 10.0, 0.2

    def run(k_null: float):
        def rhs(_t, s):
            x1, v1, q, qd = s[0], s[1], s[2:4], s[4:6]
            fc = ks * (q.sum() - x1 - length)
            a1 = (-kv * v1 - kp * (x1 - target) - (force - fc)) / m1
            torque = jac.T[:, 0] * ((kf + 1.0) * (force - fc)) - k_null * null.T @ null @ qd
            return np.concatenate([[v1, a1], qd, np.linalg.solve(masses, torque)])

        s0 = np.array([0.0, 0.0, 0.3, 0.2, 0.0, 0.0]) + np.r_[0, 0, 0, 0, 0.4, -0.4]
        t = np.linspace(0.0, 30.0, 3001)
        sol = solve_ivp(rhs, (0, 30), s0, t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12)
        x1, v1, q, qd = sol.y[0][:, None], sol.y[1][:, None], sol.y[2:4].T, sol.y[4:6].T
        x2 = q.sum(axis=1)[:, None]
        values = stab.lyapunov(
            stab.kinetic_energy(v1, m1), stab.kinetic_energy(qd, masses), x1 - target,
            stab.force_error(x1, x2, ks, length, [force]), kp, kf, ks,
        )  # fmt: skip
        power = stab.null_space_damping_power(qd, null, k_null, scale=1.0 / (1.0 + kf))
        predicted = stab.predicted_vdot(v1, kv, dissipation=[power])
        x2d = stab.follower_target([target], length, [force], ks)
        ef = stab.force_error(x1, x2, ks, length, [force])
        return stab.certify(t, values, predicted, x1 - target, x2 - x2d, ef, rtol=1e-7)

    drifting = run(0.0)
    assert drifting.converged_e1 and drifting.converged_e2 and drifting.converged_ef
    assert drifting.V_nonincreasing
    assert not drifting.converged_energy and not drifting.passed
    damped = run(5.0)
    assert damped.passed, damped.failures


def test_wrong_payload_is_reported_as_not_converged():
    rng = np.random.default_rng(6)
    loop = PointLoop(rng, 1)
    loop.w1, loop.w2 = np.array([-3.0]), np.array([-2.0])
    t, x1, v1, x2, v2 = loop.simulate(*start(loop, rng), duration=30.0, samples=3001)
    cert = certificate_of(loop, t, x1, v1, x2, v2)
    assert not cert.passed and not cert.converged_e1


# --- bad inputs ----------------------------------------------------------------------------


def test_bad_shapes_rejected():
    with pytest.raises(ShapeError, match="trailing axis"):
        stab.lyapunov(0.0, 0.0, 0.1, 0.1, 1.0, 0.5, 1.0)
    with pytest.raises(ShapeError, match="ef"):
        stab.lyapunov([0.0], [0.0], [[0.1]], [[0.1, 0.2]], 1.0, 0.5, 1.0)
    with pytest.raises(ShapeError, match="kinetic_leader"):
        stab.lyapunov([0.0, 1.0], [0.0], [[0.1]], [[0.1]], 1.0, 0.5, 1.0)
    with pytest.raises(ShapeError, match="kp"):
        stab.lyapunov([0.0], [0.0], [[0.1, 0.0]], [[0.1, 0.0]], np.eye(3), 0.5, 1.0)
    with pytest.raises(ShapeError, match="length"):
        stab.force_error([[0.0, 0.0]], [[0.5, 0.5]], 1.0, 0.5, [0.0, 0.0])
    with pytest.raises(ShapeError, match="mass"):
        stab.kinetic_energy([[1.0, 0.0]], np.ones((3, 2, 2)))


def test_bad_values_rejected():
    with pytest.raises(NotPositiveDefiniteError):
        stab.lyapunov([0.0], [0.0], [[0.1]], [[0.1]], -1.0, 0.5, 1.0)
    with pytest.raises(NotPositiveDefiniteError, match="ks"):
        stab.lyapunov(
            [0.0], [0.0], [[0.1, 0]], [[0.1, 0]], 1.0, 0.5, np.array([[1.0, 2.0], [2.0, 1.0]])
        )
    with pytest.raises(NotPositiveDefiniteError, match="symmetric"):
        stab.kinetic_energy([1.0, 0.0], np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(InputError, match="≥ 0"):
        stab.lyapunov([-1.0], [0.0], [[0.1]], [[0.1]], 1.0, 0.5, 1.0)
    with pytest.raises(NonFiniteError):
        stab.lyapunov([0.0], [0.0], [[np.nan]], [[0.1]], 1.0, 0.5, 1.0)


def test_bad_certificate_inputs_rejected():
    t = np.linspace(0.0, 1.0, 5)
    ok = np.zeros(5)
    errs = np.zeros((5, 1))
    with pytest.raises(InputError, match="increasing"):
        stab.certify(t[::-1], ok, ok, errs, errs, errs)
    with pytest.raises(ShapeError, match="lyapunov_values"):
        stab.certify(t, ok[:4], ok, errs, errs, errs)
    with pytest.raises(ShapeError, match="e2"):
        stab.certify(t, ok, ok, errs, errs[:3], errs)
    with pytest.raises(InputError, match="settle_fraction"):
        stab.certify(t, ok, ok, errs, errs, errs, settle_fraction=1.5)
    with pytest.raises(InputError, match="position_tol"):
        stab.certify(t, ok, ok, errs, errs, errs, position_tol=0.0)
    with pytest.raises(ShapeError, match="time"):
        stab.numeric_vdot([0.0], [1.0])
    with pytest.raises(NonFiniteError):
        stab.certify(t, np.full(5, np.inf), ok, errs, errs, errs)


def test_public_api_is_pinned():
    assert stab.__all__ == sorted(stab.__all__)
    assert set(stab.__all__) == {
        "CERTIFICATE_BOUNDS", "Certificate", "LinearLoop", "LyapunovTerms", "Premises",
        "ProofReport", "ProofSection", "ProofStep", "StarPremises", "StarReport",
        "TrackingPremises", "TrackingReport", "TrackingVdot", "certificate_tolerance",
        "certify", "damping_power", "tracking_kinetic_energy", "tracking_vdot",
        "load_imbalance", "reference_mismatch",
        "derive", "follower_damping_power", "follower_metric",
        "follower_target", "force_error", "kinetic_energy", "limits", "lyapunov",
        "lyapunov_terms", "margins", "null_space_damping_power", "numeric_vdot",
        "plot_limits", "point_lyapunov", "predicted_vdot", "prove",
    }  # fmt: skip
    for name in stab.__all__:
        assert getattr(stab, name) is not None


# --- certificates that can fail: bounded tolerances -----------------------------------------


def _rising_run():
    """V rises from 1 J to 2 J: no certificate may pass it."""
    t = np.linspace(0.0, 1.0, 11)
    values = 1.0 + t
    zeros = np.zeros((t.size, 1))
    return t, values, np.zeros_like(t), zeros, zeros, zeros


def test_a_run_whose_v_rose_fails_at_the_loosest_accepted_tolerances():
    bounds = stab.CERTIFICATE_BOUNDS
    cert = stab.certify(
        *_rising_run(),
        rtol=bounds["rtol"],
        atol=bounds["atol"],
        position_tol=bounds["position_tol"],
        force_tol=bounds["force_tol"],
        energy_rtol=bounds["energy_rtol"],
        settle_fraction=bounds["settle_fraction"],
    )
    assert not cert.passed and not cert.V_nonincreasing


@pytest.mark.parametrize("name", ["rtol", "atol", "position_tol", "force_tol", "energy_rtol"])
def test_each_certificate_tolerance_is_bounded(name):
    with pytest.raises(InputError, match=f"{name} must be ≤"):
        stab.certify(*_rising_run(), **{name: 1e30})
    bound = stab.CERTIFICATE_BOUNDS[name]
    assert stab.certificate_tolerance(name, bound) == bound
    with pytest.raises(InputError, match=f"certificate.{name} must be ≤"):
        stab.certificate_tolerance(name, 2.0 * bound, prefix="certificate.")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0, "x"])
def test_certificate_tolerances_must_be_finite_numbers(bad):
    with pytest.raises(InputError, match="rtol"):
        stab.certificate_tolerance("rtol", bad)


def test_unknown_certificate_tolerance_lists_the_valid_ones():
    with pytest.raises(InputError, match="valid: rtol, atol"):
        stab.certificate_tolerance("tolerance", 1e-6)


# --- tracking a moving reference: V and V̇ from sampled signals -----------------------------


def _star_carry(
    *,
    feed_forward: bool = True,
    inertial: bool = True,
    amplitude: float = 0.1,
    start: tuple[float, ...] = (0.002, -0.001, 0.0015),
    followers_damping: float = 0.0,
    masses: tuple[float, ...] = (2.0, 1.5, 1.5),
    duration: float = 2.0,
):
    """An independent 1-D model: a leader and two followers carry an object (mass 1.2 kg,
    load w) along y_d(t) = a sin(ωt) through wrist springs, under eqs 3, 4 with (or
    without) the feed-forward m_k ẍ_kd, F_d,k = θ_k (w − m_o ÿ_d) (or θ_k w), and
    x_kd = y_d + r_k − F_d,k / ks_k (eq 16 along the path)."""
    m = np.array(masses)
    mo, w, omega = 1.2, -11.8, 2.0
    ks = np.array([800.0, 600.0, 700.0])
    offsets = np.array([-0.2, 0.25, 0.1])
    theta = np.array([0.5, 0.3, 0.2])
    kp, kv, kf = 150.0, 25.0, np.array([0.5, 0.8])

    def reference(t: float) -> tuple[np.ndarray, ...]:
        # y_d and its derivatives up to the fourth (ẍ_kd needs F̈_d,k, hence y_d⁗)
        s, c = np.sin(omega * t), np.cos(omega * t)
        y = amplitude * np.array([s, omega * c, -(omega**2) * s, -(omega**3) * c, omega**4 * s])
        inertia = mo * y[2:] if inertial else np.zeros(3)
        fd = theta[None, :] * (np.array([w, 0.0, 0.0]) - inertia)[:, None]  # F_d, Ḟ_d, F̈_d
        xd = (
            y[None, :3] + np.array([1.0, 0.0, 0.0])[None, :] * offsets[:, None] - fd.T / ks[:, None]
        )
        return y, fd, xd  # xd (3 arms, [x, ẋ, ẍ])

    def rhs(t: float, state: np.ndarray) -> np.ndarray:
        x, v, y, vy = state[:3], state[3:6], state[6], state[7]
        _, fd, xd = reference(t)
        forces = ks * (y + offsets - x)
        ff = xd[:, 2] if feed_forward else np.zeros(3)
        acc = np.empty(3)
        acc[0] = (
            ff[0] + (-kv * (v[0] - xd[0, 1]) - kp * (x[0] - xd[0, 0]) + forces[0] - fd[0, 0]) / m[0]
        )
        brake = followers_damping * (v[1:] - xd[1:, 1])
        acc[1:] = ff[1:] + ((1 + kf) * (forces[1:] - fd[0, 1:]) - brake) / m[1:]
        return np.concatenate([v, acc, [vy, (w - forces.sum()) / mo]])

    y0, _, xd0 = reference(0.0)
    state0 = np.concatenate([xd0[:, 0] + np.array(start), xd0[:, 1], [y0[0], y0[1]]])
    t = np.linspace(0.0, duration, 2001)
    sol = solve_ivp(rhs, (0.0, duration), state0, t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853")
    x, v, y, vy = sol.y[:3].T, sol.y[3:6].T, sol.y[6], sol.y[7]
    refs = [reference(ti) for ti in t]
    yd = np.array([r[0] for r in refs])
    fd = np.array([r[1][0] for r in refs])  # (T, 3)
    fd_rate = np.array([r[1][1] for r in refs])
    xd = np.array([r[2] for r in refs])  # (T, 3, 3)
    velocity_error = v - xd[:, :, 1]
    forces = ks[None] * (y[:, None] + offsets[None] - x)
    inertia = mo * yd[:, 2]
    vdot = stab.tracking_vdot(
        t,
        kinetic=0.5 * m[None] * velocity_error**2,
        e1=(x[:, 0] - xd[:, 0, 0])[:, None],
        leader_velocity_error=velocity_error[:, :1],
        kp=kp, kv=kv, kf=kf,
        object_velocity_error=(vy - yd[:, 1])[:, None],
        object_mass=mo,
        spring_errors=(forces - fd)[..., None],
        stiffness=ks[:, None, None],
        imbalance=stab.load_imbalance([w], inertia[:, None], np.ones((3, 1, 1)), fd[..., None]),
        reference_mismatch=stab.reference_mismatch(
            ks[:, None, None], np.ones((3, 1, 1)), yd[:, 1:2], xd[:, :, 1, None], fd_rate[..., None]
        ),
        dissipation=[
            stab.follower_damping_power(velocity_error[:, k : k + 1], followers_damping, kf[k - 1])
            for k in (1, 2)
        ],
    )  # fmt: skip
    return vdot, velocity_error


def test_tracking_vdot_certifies_a_carry_with_feed_forward():
    vdot, _ = _star_carry()
    assert vdot.V.shape == (2001,) and vdot.V[0] > 0
    # the premises hold in this model: no load-balance work, no reference mismatch
    assert np.abs(vdot.load_balance).max() < 1e-9 and np.abs(vdot.reference).max() < 1e-9
    # V̇ is eq 20's −ė1ᵀ kv ė1: V falls, and the energy it does not explain is the
    # trapezoidal integral's error at 1 ms
    assert np.all(vdot.dissipation <= 0.0)
    assert np.all(np.diff(vdot.V) <= 1e-9 * vdot.V[0])
    assert vdot.max_unexplained_rise < 1e-4 * vdot.V[0]
    assert np.abs(vdot.numeric - vdot.predicted)[1:-1].max() < 1e-3 * np.abs(vdot.predicted).max()
    assert vdot.within(rtol=1e-4, atol=1e-9)
    summary = vdot.summary()
    assert summary["V0"] == pytest.approx(vdot.V[0]) and summary["max_unexplained_rise"] >= 0.0
    json.dumps(summary)


def test_tracking_vdot_sees_a_missing_feed_forward_or_inertial_wrench():
    # without the feed-forward eqs 7, 8 are not eqs 12, 13 in the tracking errors: V̇ is
    # not −ė1ᵀ kv ė1 and V rises by more than the certificate explains
    vdot, _ = _star_carry(feed_forward=False)
    assert vdot.max_unexplained_rise > 1e-2 * vdot.V[0] and not vdot.within()
    # F_d without the object's inertial wrench: the load-balance work is reported, and
    # with it in the prediction V̇ is explained again
    vdot, _ = _star_carry(inertial=False)
    assert np.abs(vdot.load_balance).max() > 1e-2
    assert vdot.max_unexplained_rise < 1e-4 * np.abs(vdot.V).max()
    # and V itself rises where that work is positive: it is no certificate then
    assert vdot.load_balance.max() > 0.0 and np.diff(vdot.V).max() > 1e-6 * vdot.V[0]


def test_balanced_antiphase_followers_keep_v_constant_and_damping_ends_it():
    """The counterexample of docs/stability.md, simulated: at rest (a = 0), two followers
    with equal (kf + 1) ks / m pushed apart in antiphase (their springs cancel on the
    object), the leader and the object at rest. V̇ = −ė1ᵀ kv ė1 = 0: V stays, the errors
    never converge. A follower damping on the velocity error ends it."""
    # equal frequencies: (1 + 0.5)·600/1.5 = 600 = (1 + 0.8)·700/2.1
    antiphase = dict(amplitude=0.0, masses=(2.0, 1.5, 2.1), duration=20.0)
    split = (0.0, 0.007, -0.006)  # 600·0.007 = 700·0.006: e_f,2 = −e_f,3, the object feels nothing
    vdot, velocity_error = _star_carry(start=split, **antiphase)
    assert vdot.V[0] > 0
    assert np.ptp(vdot.V) < 1e-6 * vdot.V[0]  # constant, to the integrator's tolerance
    assert np.abs(velocity_error[:, 0]).max() < 1e-9  # the damped leader never moves
    late = velocity_error[-200:, 1:]
    assert np.abs(late).max() > 0.5 * np.abs(velocity_error[:, 1:]).max()  # no decay
    assert vdot.within(rtol=1e-6, atol=1e-12)  # V̇ ≤ 0 holds: it just does not converge
    damped, _ = _star_carry(start=split, followers_damping=5.0, **antiphase)
    assert damped.V[-1] < 1e-3 * damped.V[0]
    assert damped.within()  # sampled at 10 ms: the trapezoid errs by ~0.2 % of V0


def test_tracking_kinetic_energy_splits_into_task_and_self_motion():
    rng = np.random.default_rng(3)
    samples, dof, size = 5, 7, 6
    mass = np.stack([random_spd(rng, dof, 0.5, 3.0) for _ in range(samples)])
    jac = rng.normal(size=(samples, size, dof))
    qd = rng.normal(size=(samples, dof))
    ref = rng.normal(size=(samples, size))
    energy = stab.tracking_kinetic_energy(qd, mass, jac, ref)
    for k in range(samples):
        inv = np.linalg.inv(mass[k])
        task = np.linalg.inv(jac[k] @ inv @ jac[k].T)  # Λ = D(x) of eq 2
        bar = inv @ jac[k].T @ task
        err = jac[k] @ qd[k] - ref[k]
        self_motion = (np.eye(dof) - bar @ jac[k]) @ qd[k]
        expected = 0.5 * err @ task @ err + 0.5 * self_motion @ mass[k] @ self_motion
        assert energy[k] == pytest.approx(expected, rel=1e-9)
    # a square Jacobian: ½ ėᵀ D(x) ė, the task-space form of eq 14
    square = stab.tracking_kinetic_energy(qd[:, :6], mass[:, :6, :6], jac[:, :, :6], ref)
    k = 0
    d_x = np.linalg.inv(jac[k, :, :6] @ np.linalg.inv(mass[k, :6, :6]) @ jac[k, :, :6].T)
    err = jac[k, :, :6] @ qd[k, :6] - ref[k]
    assert square[k] == pytest.approx(0.5 * err @ d_x @ err, rel=1e-9)


def test_tracking_vdot_rejects_bad_inputs():
    t = np.linspace(0.0, 1.0, 4)
    good = dict(
        kinetic=np.zeros((4, 2)), e1=np.zeros((4, 1)), leader_velocity_error=np.zeros((4, 1)),
        kp=1.0, kv=1.0, kf=[0.5], object_velocity_error=np.zeros((4, 1)), object_mass=1.0,
        spring_errors=np.zeros((4, 2, 1)), stiffness=np.ones((2, 1, 1)),
        imbalance=np.zeros((4, 1)), reference_mismatch=np.zeros((4, 2, 1)),
    )  # fmt: skip
    assert stab.tracking_vdot(t, **good).within()
    with pytest.raises(GainError):
        stab.tracking_vdot(t, **{**good, "kf": [-1.0]})
    with pytest.raises(ShapeError):
        stab.tracking_vdot(t, **{**good, "kf": [0.5, 0.5]})
    with pytest.raises(ShapeError):
        stab.tracking_vdot(t, **{**good, "spring_errors": np.zeros((4, 3, 1))})
    with pytest.raises(InputError):
        stab.tracking_vdot(t, **{**good, "kinetic": -np.ones((4, 2))})
    with pytest.raises(InputError):
        stab.tracking_vdot(t, **{**good, "dissipation": [-np.ones(4)]})
    with pytest.raises(NonFiniteError):
        stab.tracking_vdot(t, **{**good, "imbalance": np.full((4, 1), np.nan)})
    with pytest.raises(ShapeError):
        stab.tracking_kinetic_energy(
            np.zeros((2, 3)), np.eye(3), np.zeros((2, 4, 3)), np.zeros((2, 4))
        )


def test_load_imbalance_and_reference_mismatch_follow_their_formulas():
    rng = np.random.default_rng(5)
    samples, arms, size, n_o = 4, 3, 6, 6
    grasp = rng.normal(size=(samples, arms, n_o, size))
    desired = rng.normal(size=(samples, arms, size))
    load, inertial = rng.normal(size=n_o), rng.normal(size=(samples, n_o))
    springs = np.stack([random_spd(rng, size, 100.0, 900.0) for _ in range(arms)])
    ydot_d = rng.normal(size=(samples, n_o))
    xdot_d = rng.normal(size=(samples, arms, size))
    rate = rng.normal(size=(samples, arms, size))
    delta = stab.load_imbalance(load, inertial, grasp, desired)
    rho = stab.reference_mismatch(springs, grasp, ydot_d, xdot_d, rate)
    for t in range(samples):
        carried = sum(grasp[t, k] @ desired[t, k] for k in range(arms))
        np.testing.assert_allclose(delta[t], load - inertial[t] - carried, rtol=1e-12)
        for k in range(arms):
            expected = springs[k] @ (grasp[t, k].T @ ydot_d[t] - xdot_d[t, k]) - rate[t, k]
            np.testing.assert_allclose(rho[t, k], expected, rtol=1e-12, atol=1e-12)
    # constant grasp maps broadcast over the samples
    np.testing.assert_allclose(
        stab.load_imbalance(load, inertial, grasp[0], desired),
        stab.load_imbalance(load, inertial, np.broadcast_to(grasp[0], grasp.shape), desired),
    )
    with pytest.raises(ShapeError):
        stab.load_imbalance(load, inertial, grasp[:, :2], desired)
    with pytest.raises(ShapeError):
        stab.reference_mismatch(springs[:2], grasp, ydot_d, xdot_d, rate)
