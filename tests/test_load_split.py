"""Eq 31 (split, split_shares) and eqs 32–33 (joint_torques)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import InputError, NonFiniteError, ShapeError
from tandem.load import internal_basis, joint_torques, split, split_shares
from test_load_reference import grasp, random_arms, random_wrench, split_ref, torques_ref

SEEDS = st.integers(0, 2**32 - 1)


@settings(max_examples=80, deadline=None)
@given(
    seed=SEEDS, theta=st.floats(-2.0, 3.0), with_offsets=st.booleans(), with_internal=st.booleans()
)
def test_split_sums_to_the_object_wrench(seed, theta, with_offsets, with_internal):
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0.0, 0.5, (2, 3)) if with_offsets else None
    f_o = random_wrench(rng)
    f_i = random_wrench(rng) if with_internal else None
    f = split(f_o, theta, f_i, offsets)
    assert f.shape == (2, 6)
    np.testing.assert_allclose(grasp(offsets) @ f.reshape(-1), f_o, atol=1e-10)
    np.testing.assert_allclose(f, split_ref(f_o, theta, f_i, offsets), atol=1e-10)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, theta=st.floats(0.0, 1.0), with_offsets=st.booleans())
def test_internal_part_lies_in_the_null_space(seed, theta, with_offsets):
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0.0, 0.5, (2, 3)) if with_offsets else None
    f_o, f_i = random_wrench(rng), random_wrench(rng)
    part = split(f_o, theta, f_i, offsets) - split(f_o, theta, None, offsets)
    np.testing.assert_allclose(grasp(offsets) @ part.reshape(-1), 0.0, atol=1e-10)
    np.testing.assert_allclose(part[0], f_i, atol=1e-12)  # F_i is arm 1's, at its grasp point
    coords = np.linalg.lstsq(internal_basis(offsets), part.reshape(-1), rcond=None)[0]
    np.testing.assert_allclose(internal_basis(offsets) @ coords, part.reshape(-1), atol=1e-10)


def test_eq31_without_offsets_is_the_paper_form():
    f_o = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    f_i = np.array([0.5, -1.0, 0.0, 0.0, 2.0, 0.0])
    f = split(f_o, 0.25, f_i)
    np.testing.assert_allclose(f[0], 0.25 * f_o + f_i)
    np.testing.assert_allclose(f[1], 0.75 * f_o - f_i)  # eq 24: F_i2 = −F_i1


def test_offsets_shift_the_share_to_the_grasp_point():
    offsets = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    f_o = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])  # a weight at the reference point
    f = split(f_o, 0.5, None, offsets)
    # each arm carries 5 N down, and the torque of that half of the weight about its grasp
    np.testing.assert_allclose(f[0], [0, 0, -5, 0, -5, 0])
    np.testing.assert_allclose(f[1], [0, 0, -5, 0, 5, 0])


def test_split_broadcasts_over_batches():
    rng = np.random.default_rng(3)
    f_o = rng.normal(size=(4, 6))
    theta = rng.uniform(size=(5, 1))
    f_i = rng.normal(size=6)
    f = split(f_o, theta, f_i)
    assert f.shape == (5, 4, 2, 6)
    np.testing.assert_allclose(f[2, 3], split_ref(f_o[3], theta[2, 0], f_i, None))


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS, arms=st.integers(2, 5), with_offsets=st.booleans())
def test_split_shares_sums_to_the_object_wrench(seed, arms, with_offsets):
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0.0, 0.5, (arms, 3)) if with_offsets else None
    shares = rng.dirichlet(np.ones(arms))
    f_o = random_wrench(rng)
    internal = rng.normal(size=(arms - 1, 6))
    f = split_shares(f_o, shares, internal, offsets)
    np.testing.assert_allclose(grasp(offsets, arms) @ f.reshape(-1), f_o, atol=1e-10)
    np.testing.assert_allclose(
        f[:-1] - split_shares(f_o, shares, None, offsets)[:-1], internal, atol=1e-12
    )


def test_split_shares_with_two_arms_is_split():
    rng = np.random.default_rng(4)
    offsets = rng.normal(size=(2, 3))
    f_o, f_i = random_wrench(rng), random_wrench(rng)
    np.testing.assert_allclose(
        split_shares(f_o, [0.3, 0.7], f_i, offsets), split(f_o, 0.3, f_i, offsets), atol=1e-12
    )


def test_split_shares_accepts_per_arm_internal_wrenches_in_the_null_space():
    rng = np.random.default_rng(5)
    f_o = random_wrench(rng)
    per_arm = internal_basis(arms=3) @ rng.normal(size=12)
    f = split_shares(f_o, [0.2, 0.3, 0.5], per_arm.reshape(3, 6))
    np.testing.assert_allclose(f.sum(axis=0), f_o, atol=1e-12)
    with pytest.raises(InputError, match="null space"):
        split_shares(f_o, [0.2, 0.3, 0.5], np.ones((3, 6)))


def test_split_shares_must_sum_to_one():
    with pytest.raises(InputError, match="sum to 1"):
        split_shares(np.ones(6), [0.2, 0.2])
    with pytest.raises(ShapeError):
        split_shares(np.ones(6), [1.0])


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS, arms=st.integers(2, 4))
def test_joint_torques_are_eq32_eq33(seed, arms):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(3, 8, arms)
    bs, js = random_arms(rng, sizes)
    f = rng.normal(size=(arms, 6))
    taus = joint_torques(bs, js, f)
    for got, want in zip(taus, torques_ref(bs, js, f), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-12)
    as_list = joint_torques(bs, js, list(f))
    for got, want in zip(as_list, taus, strict=True):
        np.testing.assert_array_equal(got, want)


def test_joint_torques_batched():
    rng = np.random.default_rng(6)
    bs, js = random_arms(rng, [7, 6])
    f = rng.normal(size=(10, 2, 6))
    b_batch = [np.broadcast_to(bs[0], (10, 7)), bs[1]]
    taus = joint_torques(b_batch, js, f)
    assert taus[0].shape == (10, 7) and taus[1].shape == (10, 6)
    np.testing.assert_allclose(taus[1][4], bs[1] - js[1].T @ f[4, 1])


def test_split_bad_inputs():
    with pytest.raises(ShapeError, match="wrench"):
        split(np.ones(5), 0.5)
    with pytest.raises(NonFiniteError, match="theta"):
        split(np.ones(6), np.nan)
    with pytest.raises(NonFiniteError, match="internal"):
        split(np.ones(6), 0.5, [np.inf, 0, 0, 0, 0, 0])
    with pytest.raises(InputError, match="offsets"):
        split(np.ones(6), 0.5, None, np.zeros((3, 3)))


def test_joint_torques_bad_inputs():
    rng = np.random.default_rng(7)
    bs, js = random_arms(rng, [7, 7])
    with pytest.raises(ShapeError, match="jacobians\\[1\\]"):
        joint_torques(bs, [js[0], js[1][:, :6]], np.zeros((2, 6)))
    with pytest.raises(ShapeError, match="wrenches"):
        joint_torques(bs, js, np.zeros((3, 6)))
    with pytest.raises(NonFiniteError, match="biases\\[0\\]"):
        joint_torques([np.full(7, np.nan), bs[1]], js, np.zeros((2, 6)))
    with pytest.raises(ShapeError, match="at least 2"):
        joint_torques([bs[0]], [js[0]], np.zeros((1, 6)))


def test_batch_shapes_that_do_not_broadcast_are_a_shape_error():
    with pytest.raises(ShapeError, match="broadcast"):
        split(np.ones((3, 6)), np.array([0.1, 0.2]))


def test_complex_wrenches_are_refused():
    with pytest.raises(ShapeError, match="complex"):
        split(np.ones(6) * (1 + 1j), 0.5)
