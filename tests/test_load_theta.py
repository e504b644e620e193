"""Eq 37 (optimal θ), eq 38 (it is a minimum), eq 39 (the even split)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import (
    InputError,
    NonFiniteError,
    NotPositiveDefiniteError,
    ShapeError,
    SingularityError,
)
from tandem.load import even_split_residual, optimal_split, optimal_theta
from test_load_reference import (
    random_arms,
    random_spd,
    random_wrench,
    split_ref,
    theta_energy,
    torques_ref,
)

SEEDS = st.integers(0, 2**32 - 1)


def _instance(seed, *, internal=False, offsets=False, weights=False, sizes=None):
    rng = np.random.default_rng(seed)
    sizes = sizes or tuple(rng.integers(2, 8, 2))
    bs, js = random_arms(rng, sizes, bias_scale=rng.uniform(0.1, 30.0))
    f_o = random_wrench(rng, rng.uniform(0.5, 50.0))
    kw = {
        "internal": random_wrench(rng, 5.0) if internal else None,
        "offsets": rng.normal(0.0, 0.4, (2, 3)) if offsets else None,
        "weights": tuple(random_spd(rng, n) for n in sizes) if weights else None,
    }
    return bs, js, f_o, kw


def _energy(bs, js, f_o, theta, kw):
    return theta_energy(bs, js, f_o, theta, kw["internal"], kw["offsets"], kw["weights"])


def _vertex(bs, js, f_o, kw):
    """The exact minimiser of the (quadratic) reference energy, from three samples."""
    e_m, e_0, e_p = (_energy(bs, js, f_o, t, kw) for t in (-1.0, 0.0, 1.0))
    return 0.5 * (e_m - e_p) / (e_m - 2.0 * e_0 + e_p)


@settings(max_examples=80, deadline=None)
@given(seed=SEEDS, internal=st.booleans(), offsets=st.booleans(), weights=st.booleans())
def test_unclamped_theta_is_the_true_minimiser(seed, internal, offsets, weights):
    bs, js, f_o, kw = _instance(seed, internal=internal, offsets=offsets, weights=weights)
    theta = optimal_theta(
        bs, js, f_o, kw["internal"], clamp=False, weights=kw["weights"], offsets=kw["offsets"]
    )
    assert isinstance(theta, float)
    # dense scan around the optimum: nothing on the grid is lower, the grid's best is next to it
    grid = theta + np.linspace(-1.0, 1.0, 401)
    energies = np.array([_energy(bs, js, f_o, t, kw) for t in grid])
    e_star = _energy(bs, js, f_o, theta, kw)
    assert e_star <= energies.min() * (1 + 1e-12) + 1e-9
    assert abs(grid[np.argmin(energies)] - theta) <= 0.005
    # and exactly: the vertex of the quadratic E(θ)
    assert theta == pytest.approx(_vertex(bs, js, f_o, kw), rel=1e-8, abs=1e-9)


@settings(max_examples=80, deadline=None)
@given(seed=SEEDS, internal=st.booleans(), offsets=st.booleans())
def test_clamping_happens_exactly_outside_the_unit_interval(seed, internal, offsets):
    bs, js, f_o, kw = _instance(seed, internal=internal, offsets=offsets)
    free = optimal_theta(bs, js, f_o, kw["internal"], clamp=False, offsets=kw["offsets"])
    clamped = optimal_theta(bs, js, f_o, kw["internal"], offsets=kw["offsets"])
    if 0.0 <= free <= 1.0:
        assert clamped == free
    else:
        assert clamped == (0.0 if free < 0.0 else 1.0)
    grid = np.linspace(0.0, 1.0, 201)
    energies = [_energy(bs, js, f_o, t, kw) for t in grid]
    assert _energy(bs, js, f_o, clamped, kw) <= min(energies) * (1 + 1e-12) + 1e-9


def test_clamping_both_ways_on_constructed_instances():
    rng = np.random.default_rng(11)
    _bs, js = random_arms(rng, [7, 7])
    f_o = random_wrench(rng)
    a1, a2 = js[0].T @ f_o, js[1].T @ f_o
    # B_1 = 3 a_1, B_2 = 0: arm 1 would like θ ≈ 3, beyond the leader's whole load
    over = optimal_theta([3.0 * a1, 0.0 * a2], js, f_o, clamp=False)
    assert over > 1.0 and optimal_theta([3.0 * a1, 0.0 * a2], js, f_o) == 1.0
    under = optimal_theta([-3.0 * a1, 0.0 * a2], js, f_o, clamp=False)
    assert under < 0.0 and optimal_theta([-3.0 * a1, 0.0 * a2], js, f_o) == 0.0


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS)
def test_eq37_as_printed_with_internal_force(seed):
    bs, js, f_o, kw = _instance(seed, internal=True, sizes=(7, 7))
    b1, b2 = bs
    j1, j2 = js
    f_i = kw["internal"]
    a1, a2 = j1.T @ f_o, j2.T @ f_o
    b = a1 @ (b1 - j1.T @ f_i) + a2 @ a2 - a2 @ (b2 + j2.T @ f_i)  # the paper's b (eq 36)
    paper = b / (a1 @ a1 + a2 @ a2)
    assert optimal_theta(bs, js, f_o, f_i, clamp=False) == pytest.approx(
        paper, rel=1e-10, abs=1e-12
    )


def test_reduces_to_zheng_and_luh_without_internal_force():
    bs, js, f_o, _ = _instance(5, sizes=(7, 6))
    none = optimal_theta(bs, js, f_o, clamp=False)
    zero = optimal_theta(bs, js, f_o, np.zeros(6), clamp=False)
    assert none == pytest.approx(zero, rel=1e-14)
    a1, a2 = js[0].T @ f_o, js[1].T @ f_o
    zl = (a1 @ bs[0] - a2 @ bs[1] + a2 @ a2) / (a1 @ a1 + a2 @ a2)
    assert none == pytest.approx(zl, rel=1e-12)


def test_the_minimum_has_the_curvature_of_eq38():
    bs, js, f_o, kw = _instance(8, sizes=(7, 7))
    theta = optimal_theta(bs, js, f_o, clamp=False)
    h = 1e-2
    second = (
        _energy(bs, js, f_o, theta + h, kw)
        - 2 * _energy(bs, js, f_o, theta, kw)
        + _energy(bs, js, f_o, theta - h, kw)
    ) / h**2
    a1, a2 = js[0].T @ f_o, js[1].T @ f_o
    assert second == pytest.approx(2 * (a1 @ a1 + a2 @ a2), rel=1e-6)


@pytest.mark.parametrize("clamp", [True, False])
def test_zero_load_gives_one_half(clamp):
    bs, js, _, _ = _instance(9)
    assert optimal_theta(bs, js, np.zeros(6), clamp=clamp) == 0.5
    assert optimal_theta(bs, js, np.zeros(6), np.ones(6), clamp=clamp) == 0.5
    batch = optimal_theta(bs, js, np.zeros((3, 6)), clamp=clamp)
    np.testing.assert_array_equal(batch, [0.5, 0.5, 0.5])
    # a load so small that it changes no torque by an ulp counts as zero too
    assert optimal_theta(bs, js, np.full(6, 1e-200), clamp=clamp) == 0.5


def test_zero_load_in_a_batch_leaves_the_others_alone():
    bs, js, f_o, _ = _instance(10)
    loads = np.array([f_o, np.zeros(6), 2 * f_o])
    got = optimal_theta(bs, js, loads, clamp=False)
    assert got[1] == 0.5
    assert got[0] == pytest.approx(optimal_theta(bs, js, f_o, clamp=False), rel=1e-12)
    assert got[2] == pytest.approx(optimal_theta(bs, js, 2 * f_o, clamp=False), rel=1e-12)


def test_zero_jacobians_are_singular():
    bs, _, f_o, _ = _instance(12, sizes=(7, 7))
    zeros = [np.zeros((6, 7)), np.zeros((6, 7))]
    with pytest.raises(SingularityError, match="annihilate"):
        optimal_theta(bs, zeros, f_o)
    with pytest.raises(SingularityError, match="batch index \\(1,\\)"):
        optimal_theta(bs, [np.stack([np.ones((6, 7)), zeros[0]]), zeros[1]], f_o)


def test_singular_jacobians_that_annihilate_the_load_are_singular():
    rng = np.random.default_rng(13)
    bs, js = random_arms(rng, [7, 7])
    for j in js:
        j[2] = 0.0  # neither arm can push along z
    with pytest.raises(SingularityError):
        optimal_theta(bs, js, np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0]))
    # a load the arms can feel is fine with the same singular Jacobians
    theta = optimal_theta(bs, js, np.array([5.0, 0.0, -20.0, 0.0, 0.0, 0.0]), clamp=False)
    assert np.isfinite(theta)


def test_one_zero_jacobian_still_has_an_optimum():
    bs, js, f_o, kw = _instance(14, sizes=(7, 7))
    js = [np.zeros((6, 7)), js[1]]
    theta = optimal_theta(bs, js, f_o, clamp=False)
    assert theta == pytest.approx(_vertex(bs, js, f_o, kw), rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS, internal=st.booleans(), offsets=st.booleans(), weights=st.booleans())
def test_batched_equals_one_by_one(seed, internal, offsets, weights):
    rng = np.random.default_rng(seed)
    count = 7
    sizes = (7, 5)
    b = [rng.normal(0, 10, (count, n)) for n in sizes]
    j = [rng.normal(0, 0.5, (count, 6, n)) for n in sizes]
    f_o = rng.normal(0, 20, (count, 6))
    f_i = rng.normal(0, 3, (count, 6)) if internal else None
    off = rng.normal(0, 0.4, (2, 3)) if offsets else None
    w = tuple(random_spd(rng, n) for n in sizes) if weights else None
    got = optimal_theta(b, j, f_o, f_i, clamp=False, weights=w, offsets=off)
    assert got.shape == (count,)
    for i in range(count):
        one = optimal_theta(
            [b[0][i], b[1][i]],
            [j[0][i], j[1][i]],
            f_o[i],
            None if f_i is None else f_i[i],
            clamp=False,
            weights=w,
            offsets=off,
        )
        assert got[i] == pytest.approx(one, rel=1e-10, abs=1e-12)


def test_large_batches_are_chunked_without_changing_the_result(monkeypatch):
    monkeypatch.setattr("tandem.load.theta._CHUNK", 512)
    rng = np.random.default_rng(15)
    count = 10_000
    b = [rng.normal(0, 10, (count, 7)) for _ in range(2)]
    j = [rng.normal(0, 0.5, (count, 6, 7)) for _ in range(2)]
    f_o = rng.normal(0, 20, (count, 6))
    got = optimal_theta(b, j, f_o, clamp=False)
    a1 = np.einsum("bi,bij->bj", f_o, j[0])
    a2 = np.einsum("bi,bij->bj", f_o, j[1])
    want = (np.sum(a1 * b[0], 1) - np.sum(a2 * b[1], 1) + np.sum(a2 * a2, 1)) / (
        np.sum(a1 * a1, 1) + np.sum(a2 * a2, 1)
    )
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    # a batch that broadcasts (shared Jacobian of arm 2, shared wrench) over 2-D batch dims
    grid = optimal_theta(
        [b[0].reshape(100, 100, 7), b[1][0]], [j[0].reshape(100, 100, 6, 7), j[1][0]], f_o[0]
    )
    assert grid.shape == (100, 100)
    assert grid[3, 7] == pytest.approx(
        optimal_theta([b[0][307], b[1][0]], [j[0][307], j[1][0]], f_o[0])
    )


def test_fast_path_agrees_with_the_validating_path():
    for seed in range(20):
        bs, js, f_o, _ = _instance(seed, sizes=(7, 7))
        fast = optimal_theta(bs, js, f_o, clamp=False)
        slow = optimal_theta(
            [list(b) for b in bs], [j.tolist() for j in js], list(f_o), clamp=False
        )
        assert fast == pytest.approx(slow, rel=1e-12, abs=1e-14)
    assert optimal_theta(tuple(bs), tuple(js), f_o) == optimal_theta(
        np.array(bs), np.array(js), f_o
    )


def test_weights_change_the_optimum_and_scalars_scale_it():
    bs, js, f_o, kw = _instance(16, weights=True)
    plain = optimal_theta(bs, js, f_o, clamp=False)
    same = optimal_theta(bs, js, f_o, clamp=False, weights=(3.0, 3.0))
    assert same == pytest.approx(plain, rel=1e-12)
    weighted = optimal_theta(bs, js, f_o, clamp=False, weights=kw["weights"])
    assert weighted == pytest.approx(_vertex(bs, js, f_o, kw), rel=1e-8)
    assert abs(weighted - plain) > 1e-6


def test_batched_weights():
    rng = np.random.default_rng(17)
    bs, js = random_arms(rng, [4, 4])
    f_o = random_wrench(rng)
    ws = np.stack([random_spd(rng, 4) for _ in range(3)])
    got = optimal_theta(bs, js, f_o, clamp=False, weights=(ws, np.eye(4)))
    for i in range(3):
        assert got[i] == pytest.approx(
            optimal_theta(bs, js, f_o, clamp=False, weights=(ws[i], np.eye(4)))
        )


# --- eq 39 --------------------------------------------------------------------------


def test_eq39_residual_locates_the_optimum():
    for seed in range(10):
        bs, js, f_o, kw = _instance(seed, internal=True, offsets=seed % 2 == 0)
        theta = optimal_theta(bs, js, f_o, kw["internal"], clamp=False, offsets=kw["offsets"])
        res = even_split_residual(bs, js, f_o, kw["internal"], offsets=kw["offsets"])
        # W_k⁻¹ F_o, per arm: arm 1's wrench at θ = 1 and arm 2's at θ = 0
        shifted = [
            split_ref(f_o, 1.0, None, kw["offsets"])[0],
            split_ref(f_o, 0.0, None, kw["offsets"])[1],
        ]
        den = sum(float((j.T @ s) @ (j.T @ s)) for j, s in zip(js, shifted, strict=True))
        assert theta == pytest.approx(0.5 + res / den, rel=1e-10, abs=1e-12)


def test_printed_eq39_implies_an_even_split():
    rng = np.random.default_rng(21)
    _, js = random_arms(rng, [7, 7])
    f_o = random_wrench(rng)
    b1 = rng.normal(0, 10, 7)
    tau1 = b1 - 0.5 * js[0].T @ f_o
    v = js[0] @ tau1  # J_1 T_1 at θ = ½
    tau2 = np.linalg.pinv(js[1]) @ v + (np.eye(7) - np.linalg.pinv(js[1]) @ js[1]) @ rng.normal(
        size=7
    )
    b2 = tau2 + 0.5 * js[1].T @ f_o
    t1, t2 = torques_ref([b1, b2], js, split_ref(f_o, 0.5, None, None))
    np.testing.assert_allclose(js[0] @ t1, js[1] @ t2, atol=1e-9)  # eq 39 as printed holds
    assert optimal_theta([b1, b2], js, f_o, clamp=False) == pytest.approx(0.5, abs=1e-12)


def test_an_even_split_does_not_need_printed_eq39():
    rng = np.random.default_rng(22)
    bs, js = random_arms(rng, [7, 7])
    f_o = random_wrench(rng)
    a1 = js[0].T @ f_o
    res = even_split_residual(bs, js, f_o)
    b1 = bs[0] - res / (a1 @ a1) * a1  # move B_1 along a_1 until the true condition holds
    assert even_split_residual([b1, bs[1]], js, f_o) == pytest.approx(0.0, abs=1e-9)
    assert optimal_theta([b1, bs[1]], js, f_o, clamp=False) == pytest.approx(0.5, abs=1e-12)
    t1, t2 = torques_ref([b1, bs[1]], js, split_ref(f_o, 0.5, None, None))
    assert np.linalg.norm(js[0] @ t1 - js[1] @ t2) > 1.0  # but J_1 T_1 ≠ J_2 T_2


def test_symmetric_arms_split_evenly():
    bs, js, f_o, _ = _instance(23, sizes=(7, 7))
    same_b, same_j = [bs[0], bs[0]], [js[0], js[0]]
    assert optimal_theta(same_b, same_j, f_o) == pytest.approx(0.5, abs=1e-14)
    assert even_split_residual(same_b, same_j, f_o) == pytest.approx(0.0, abs=1e-9)


# --- optimal_split ------------------------------------------------------------------


@pytest.mark.parametrize("offsets", [False, True])
def test_optimal_split_carries_everything(offsets):
    bs, js, f_o, kw = _instance(24, internal=True, offsets=offsets, weights=True)
    out = optimal_split(bs, js, f_o, kw["internal"], weights=kw["weights"], offsets=kw["offsets"])
    free = optimal_theta(
        bs, js, f_o, kw["internal"], clamp=False, weights=kw["weights"], offsets=kw["offsets"]
    )
    assert out.theta_unclamped == pytest.approx(free, rel=1e-12)
    assert out.theta == min(max(free, 0.0), 1.0)
    np.testing.assert_allclose(
        out.wrenches, split_ref(f_o, out.theta, kw["internal"], kw["offsets"]), atol=1e-10
    )
    for got, want in zip(out.torques, torques_ref(bs, js, out.wrenches), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-10)
    assert out.energy == pytest.approx(_energy(bs, js, f_o, out.theta, kw), rel=1e-12)


def test_optimal_split_batched():
    rng = np.random.default_rng(25)
    b = [rng.normal(0, 10, (4, 7)), rng.normal(0, 10, 6)]
    j = [rng.normal(0, 0.5, (4, 6, 7)), rng.normal(0, 0.5, (6, 6))]
    out = optimal_split(b, j, rng.normal(0, 20, 6))
    assert out.theta.shape == (4,) and out.wrenches.shape == (4, 2, 6)
    assert out.torques[0].shape == (4, 7) and out.torques[1].shape == (4, 6)
    assert out.energy.shape == (4,)


# --- bad inputs -----------------------------------------------------------------------


def test_wrong_shapes():
    bs, js, f_o, _ = _instance(30, sizes=(7, 7))
    with pytest.raises(ShapeError, match="jacobians\\[0\\]"):
        optimal_theta(bs, [js[0][:5], js[1]], f_o)
    with pytest.raises(ShapeError, match="jacobians\\[1\\]"):
        optimal_theta(bs, [js[0], js[1][:, :6]], f_o)
    with pytest.raises(ShapeError, match="wrench"):
        optimal_theta(bs, js, f_o[:5])
    with pytest.raises(ShapeError, match="internal"):
        optimal_theta(bs, js, f_o, np.ones(5))
    with pytest.raises(ShapeError, match="2 entries"):
        optimal_theta([*bs, bs[0]], [*js, js[0]], f_o)
    with pytest.raises(InputError, match="broadcast"):
        optimal_theta([np.ones((3, 7)), bs[1]], [np.ones((4, 6, 7)), js[1]], f_o)
    with pytest.raises(InputError, match="offsets"):
        optimal_theta(bs, js, f_o, offsets=np.zeros((3, 3)))


@pytest.mark.parametrize("where", ["b0", "b1", "j0", "j1", "wrench", "internal"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_inputs(where, bad):
    bs, js, f_o, _ = _instance(31, sizes=(7, 7))
    bs, js, f_o, f_i = [b.copy() for b in bs], [j.copy() for j in js], f_o.copy(), np.ones(6)
    target = {"b0": bs[0], "b1": bs[1], "j0": js[0], "j1": js[1], "wrench": f_o, "internal": f_i}[
        where
    ]
    target.flat[3] = bad
    with pytest.raises(NonFiniteError):
        optimal_theta(bs, js, f_o, f_i if where == "internal" else None)


def test_weights_must_be_spd():
    bs, js, f_o, _ = _instance(32, sizes=(4, 4))
    with pytest.raises(NotPositiveDefiniteError, match="weights\\[1\\]"):
        optimal_theta(bs, js, f_o, weights=(np.eye(4), -np.eye(4)))
    with pytest.raises(NotPositiveDefiniteError, match="symmetric"):
        optimal_theta(bs, js, f_o, weights=(np.eye(4), np.triu(np.ones((4, 4)))))
    with pytest.raises(NotPositiveDefiniteError):
        optimal_theta(bs, js, f_o, weights=(0.0, 1.0))
    with pytest.raises(ShapeError, match="weights\\[0\\]"):
        optimal_theta(bs, js, f_o, weights=(np.eye(3), np.eye(4)))
    with pytest.raises(NotPositiveDefiniteError, match="every sample"):
        optimal_theta(bs, js, f_o, weights=(np.stack([np.eye(4), -np.eye(4)]), np.eye(4)))


def test_overflow_is_reported():
    bs, js, f_o, _ = _instance(33, sizes=(7, 7))
    with pytest.raises(InputError, match="too large"):
        optimal_theta(bs, [j * 1e160 for j in js], f_o * 1e160)


def test_integer_inputs_are_computed_in_floating_point():
    b = [np.full(7, 3 * 10**9), np.full(7, 10**9)]
    j = [np.full((6, 7), 3, dtype=np.int64), np.ones((6, 7), dtype=np.int64)]
    f_o = np.arange(1, 7)
    expected = optimal_theta([x.astype(float) for x in b], [x.astype(float) for x in j], f_o * 1.0)
    assert optimal_theta(b, j, f_o, clamp=False) == pytest.approx(
        optimal_theta(
            [x.astype(float) for x in b], [x.astype(float) for x in j], f_o * 1.0, clamp=False
        )
    )
    assert 0.0 <= expected <= 1.0


@pytest.mark.parametrize("clamp", ["no", 1, None, 0.0])
def test_clamp_must_be_a_bool(clamp):
    bs, js, f_o, _ = _instance(34, sizes=(7, 7))
    with pytest.raises(InputError, match="clamp must be True or False"):
        optimal_theta(bs, js, f_o, clamp=clamp)
    with pytest.raises(InputError, match="clamp must be True or False"):
        optimal_theta(bs, js, f_o, np.ones(6), clamp=clamp)
    numpy_false = optimal_theta(bs, js, f_o, clamp=np.False_)
    assert numpy_false == pytest.approx(optimal_theta(bs, js, f_o, clamp=False), rel=1e-12)


def test_optimal_split_clamp_must_be_a_bool_too():
    bs, js, f_o, _ = _instance(35, sizes=(7, 7))
    with pytest.raises(InputError, match="clamp must be True or False"):
        optimal_split(bs, js, f_o, clamp="no")


@pytest.mark.parametrize("clamp", [np.ones((2, 2)), "no", 1, None])
def test_a_clamp_that_is_not_a_bool_is_named_on_one_line(clamp):
    bs, js = [np.ones(2), np.ones(2)], [np.eye(6)[:, :2], np.eye(6)[:, :2]]
    with pytest.raises(InputError, match="clamp must be True or False") as info:
        optimal_theta(bs, js, np.ones(6), clamp=clamp)
    assert "\n" not in str(info.value)
