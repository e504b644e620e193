"""N-arm energy-optimal shares on the simplex."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import InputError, ShapeError, SingularityError
from tandem.load import internal_basis, optimal_shares, optimal_theta, split_shares
from tandem.load.shares import simplex_shares
from test_load_reference import block, energy_ref, random_arms, random_spd, random_wrench

SEEDS = st.integers(0, 2**32 - 1)


def _cvxpy_shares(bs, js, f_o, internal_per_arm=None, offsets=None, weights=None):
    """The simplex QP in cvxpy over the reference torques (an independent solver).

    With τ_k = c_k − θ_k a_k the energy is Σ_k (α_k θ_k² − 2 β_k θ_k) + const, with
    α_k = a_kᵀQ_k a_k and β_k = a_kᵀQ_k c_k: written so, it is well scaled for clarabel
    (the affine quad_form of the torques left it "inaccurate", 0.5 % off, on badly scaled
    five-arm cases).
    """
    arms = len(bs)
    alpha, beta = np.empty(arms), np.empty(arms)
    for k in range(arms):
        shifted = np.linalg.solve(block(None if offsets is None else offsets[k]), f_o)
        extra = np.zeros(6) if internal_per_arm is None else internal_per_arm[k]
        c = bs[k] - js[k].T @ extra
        a = js[k].T @ shifted
        q = np.eye(len(bs[k])) if weights is None else weights[k]
        alpha[k], beta[k] = a @ q @ a, a @ q @ c
    scale = max(float(np.abs(alpha).max()), float(np.abs(beta).max()), 1e-300)
    theta = cp.Variable(arms)
    objective = cp.sum(
        cp.multiply(alpha / scale, cp.square(theta)) - 2 * cp.multiply(beta / scale, theta)
    )
    problem = cp.Problem(cp.Minimize(objective), [theta >= 0, cp.sum(theta) == 1])
    problem.solve(solver=cp.CLARABEL)
    return np.asarray(theta.value)


def _energy(bs, js, f_o, shares, internal=None, offsets=None, weights=None):
    return energy_ref(bs, js, split_shares(f_o, shares, internal, offsets), weights)


@settings(max_examples=50, deadline=None)
@given(
    seed=SEEDS,
    arms=st.integers(2, 5),
    internal=st.booleans(),
    offsets=st.booleans(),
    weights=st.booleans(),
)
def test_shares_match_an_independent_solver(seed, arms, internal, offsets, weights):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(3, 8, arms)
    bs, js = random_arms(rng, sizes, bias_scale=rng.uniform(0.5, 20.0))
    f_o = random_wrench(rng, rng.uniform(1.0, 40.0))
    off = rng.normal(0.0, 0.4, (arms, 3)) if offsets else None
    coords = rng.normal(0.0, 3.0, (arms - 1, 6)) if internal else None
    per_arm = (
        None
        if coords is None
        else (internal_basis(off, arms=arms) @ coords.reshape(-1)).reshape(arms, 6)
    )
    ws = [random_spd(rng, n) for n in sizes] if weights else None
    got = optimal_shares(bs, js, f_o, coords, weights=ws, offsets=off)
    assert got.shape == (arms,)
    assert np.all(got >= 0.0) and got.sum() == pytest.approx(1.0, abs=1e-12)
    ref = _cvxpy_shares(bs, js, f_o, per_arm, off, ws)
    e_got = _energy(bs, js, f_o, got, coords, off, ws)
    e_ref = _energy(
        bs, js, f_o, np.clip(ref, 0, None) / np.clip(ref, 0, None).sum(), coords, off, ws
    )
    assert e_got <= e_ref * (1 + 1e-9) + 1e-9  # never worse than the reference solver
    assert e_got == pytest.approx(e_ref, rel=1e-6)  # and as good, to clarabel's accuracy
    _assert_kkt(bs, js, f_o, got, coords, off, ws)  # exactly optimal: the KKT conditions


def _assert_kkt(bs, js, f_o, theta, internal, offsets, weights):
    """KKT of min Σ τ_kᵀQτ_k on the simplex, from the reference torques.

    τ_k = c_k − θ_k a_k with a_k = J_kᵀ W_k⁻¹ F_o, so dE/dθ_k = −2 a_kᵀQ_k τ_k: the same
    value (−λ) for every share > 0, and ≥ −λ where the share is 0.
    """
    wrenches = split_shares(f_o, theta, internal, offsets)
    grads = []
    for k in range(len(bs)):
        a = js[k].T @ np.linalg.solve(block(None if offsets is None else offsets[k]), f_o)
        tau = bs[k] - js[k].T @ wrenches[k]
        q = np.eye(len(bs[k])) if weights is None else weights[k]
        grads.append(-2.0 * a @ q @ tau)
    grads = np.array(grads)
    tol = 1e-8 * (1.0 + np.abs(grads).max())
    positive = theta > 1e-12
    lam = -grads[positive].mean()
    np.testing.assert_allclose(grads[positive], -lam, atol=tol)
    assert np.all(grads[~positive] >= -lam - tol)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, internal=st.booleans())
def test_two_arms_equal_optimal_theta(seed, internal):
    rng = np.random.default_rng(seed)
    bs, js = random_arms(rng, rng.integers(2, 8, 2), bias_scale=rng.uniform(0.1, 40.0))
    f_o = random_wrench(rng, rng.uniform(0.5, 50.0))
    f_i = random_wrench(rng, 5.0) if internal else None
    shares = optimal_shares(bs, js, f_o, f_i)
    theta = optimal_theta(bs, js, f_o, f_i)
    assert shares[0] == pytest.approx(theta, abs=1e-12)
    assert shares[1] == pytest.approx(1.0 - theta, abs=1e-12)


def test_shares_beat_every_vertex_and_random_point():
    rng = np.random.default_rng(3)
    bs, js = random_arms(rng, [7, 6, 7, 5])
    f_o = random_wrench(rng)
    best = optimal_shares(bs, js, f_o)
    e_best = _energy(bs, js, f_o, best)
    for candidate in list(np.eye(4)) + list(rng.dirichlet(np.ones(4), 200)):
        assert e_best <= _energy(bs, js, f_o, candidate) + 1e-9


def test_zero_load_gives_equal_shares():
    rng = np.random.default_rng(4)
    bs, js = random_arms(rng, [7, 7, 7])
    np.testing.assert_array_equal(optimal_shares(bs, js, np.zeros(6)), np.full(3, 1 / 3))


def test_annihilated_load_is_singular():
    rng = np.random.default_rng(5)
    bs, _ = random_arms(rng, [7, 7, 7])
    with pytest.raises(SingularityError, match="every Jacobian"):
        optimal_shares(bs, [np.zeros((6, 7))] * 3, random_wrench(rng))


def test_an_arm_that_cannot_feel_its_share_takes_the_rest():
    rng = np.random.default_rng(6)
    bs, js = random_arms(rng, [7, 7, 7])
    js[2] = np.zeros((6, 7))  # arm 3 is free to take any share at no cost
    f_o = random_wrench(rng)
    got = optimal_shares(bs, js, f_o)
    assert got.sum() == pytest.approx(1.0) and np.all(got >= 0)
    e_got = _energy(bs, js, f_o, got)
    for candidate in rng.dirichlet(np.ones(3), 300):
        assert e_got <= _energy(bs, js, f_o, candidate) + 1e-9


def test_simplex_solver_cases():
    # interior optimum: α θ = β − ν with Σ θ = 1
    np.testing.assert_allclose(simplex_shares([1.0, 1.0], [0.7, 0.3]), [0.7, 0.3])
    # one share pushed to the boundary
    np.testing.assert_allclose(simplex_shares([1.0, 1.0, 1.0], [2.0, 0.0, -5.0]), [1.0, 0.0, 0.0])
    # ties
    np.testing.assert_allclose(simplex_shares([2.0, 2.0, 2.0], [1.0, 1.0, 1.0]), np.full(3, 1 / 3))
    # costless arms absorb the slack evenly (ν = 0)
    np.testing.assert_allclose(simplex_shares([1.0, 0.0, 0.0], [0.4, 0.0, 0.0]), [0.4, 0.3, 0.3])
    # ... unless the costed arms want more than everything (ν > 0)
    np.testing.assert_allclose(simplex_shares([1.0, 1.0, 0.0], [0.9, 0.9, 0.0]), [0.5, 0.5, 0.0])


def test_bad_inputs():
    rng = np.random.default_rng(7)
    bs, js = random_arms(rng, [7, 7, 7])
    f_o = random_wrench(rng)
    with pytest.raises(ShapeError, match="internal"):
        optimal_shares(bs, js, f_o, np.ones(6))  # (6,) is only for two arms
    with pytest.raises(InputError, match="null space"):
        optimal_shares(bs, js, f_o, np.ones((3, 6)))
    with pytest.raises(ShapeError, match="no batch"):
        optimal_shares([np.ones((2, 7))] * 3, [np.ones((2, 6, 7))] * 3, f_o)
    with pytest.raises(ShapeError, match="wrench"):
        optimal_shares(bs, js, f_o[:3])
    with pytest.raises(InputError, match="offsets"):
        optimal_shares(bs, js, f_o, offsets=np.zeros((2, 3)))


def test_a_wrench_so_large_the_energy_overflows_is_an_input_error():
    rng = np.random.default_rng(5)
    with pytest.raises(InputError, match="too large"):
        optimal_shares(
            [np.ones(7)] * 3, [rng.normal(size=(6, 7)) for _ in range(3)], np.ones(6) * 1e160
        )


@pytest.mark.parametrize("tiny", [(1e-160, 1.0, 1e-160), (1e-160, 1e-160, 1.0), (0.0, 1.0, 1e-160)])
def test_tiny_inputs_keep_their_exact_shares(tiny):
    # (biases, Jacobians, wrench) scales whose squares underflow: E is homogeneous in the
    # torques, so the shares are those of the same instance at unit scale
    import warnings

    s_b, s_j, s_f = tiny
    rng = np.random.default_rng(6)
    bs = [rng.normal(0, 5, 7) for _ in range(3)]
    js = [rng.normal(0, 0.4, (6, 7)) for _ in range(3)]
    f_o = rng.normal(0, 20, 6)
    if s_b == 0.0:
        want = optimal_shares([0.0 * b for b in bs], js, f_o)
    else:
        want = optimal_shares(bs, [j * (s_j / s_f * s_f) for j in js], f_o * (s_f / s_b))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = optimal_shares([b * s_b for b in bs], [j * s_j for j in js], f_o * s_f)
    assert got.sum() == pytest.approx(1.0, abs=1e-12) and (got >= 0).all()
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_huge_inputs_name_the_largest_argument_without_warnings():
    import warnings

    rng = np.random.default_rng(7)
    bs = [rng.normal(0, 5, 7) for _ in range(2)]
    js = [rng.normal(0, 0.4, (6, 7)) for _ in range(2)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"jacobians\[\d\] reaches"):
            optimal_shares(bs, [j * 1e300 for j in js], rng.normal(0, 20, 6))


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(st.one_of(st.just(0.0), st.floats(1e-6, 1e3)), st.floats(-1e3, 1e3)),
        min_size=1,
        max_size=12,
    )
)
def test_the_few_arm_simplex_path_equals_the_numpy_one(pairs) -> None:
    from tandem.load.shares import _simplex_numpy, _simplex_small

    alpha = np.array([a for a, _ in pairs])
    beta = np.array([0.0 if a == 0.0 else b for a, b in pairs])  # α = 0 arms have β = 0
    small = np.array(_simplex_small(alpha.tolist(), beta.tolist()))
    reference = _simplex_numpy(alpha, beta)
    assert small == pytest.approx(reference, rel=1e-12, abs=1e-14)
    assert small.sum() == pytest.approx(1.0, abs=1e-12)


def test_more_than_max_arms_are_refused_by_every_n_arm_function():
    from tandem.load import distribute
    from tandem.load.grasp import MAX_ARMS

    bs, js = random_arms(np.random.default_rng(1), [7] * MAX_ARMS)
    assert distribute(bs, js, np.ones(6), torque_limits=None).found
    assert optimal_shares(bs, js, np.ones(6)).shape == (MAX_ARMS,)
    more_bs, more_js = [*bs, bs[0]], [*js, js[0]]
    calls = [
        lambda: distribute(more_bs, more_js, np.ones(6), torque_limits=None),
        lambda: optimal_shares(more_bs, more_js, np.ones(6)),
        lambda: split_shares(np.ones(6), np.full(MAX_ARMS + 1, 1.0 / (MAX_ARMS + 1))),
    ]
    for call in calls:
        with pytest.raises(InputError, match="MAX_ARMS"):
            call()
