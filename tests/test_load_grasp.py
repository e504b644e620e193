"""Grasp matrix (eq 28, 29) and the internal-wrench basis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import InputError, NonFiniteError, ShapeError
from tandem.load import grasp_matrix, internal_basis
from test_load_reference import grasp, skew

SEEDS = st.integers(0, 2**32 - 1)


def test_eq28_is_identities_side_by_side():
    np.testing.assert_array_equal(grasp_matrix(), np.hstack([np.eye(6), np.eye(6)]))
    np.testing.assert_array_equal(grasp_matrix(arms=3), np.hstack([np.eye(6)] * 3))


def test_eq29_puts_the_cross_matrix_below_the_force_block():
    offsets = np.array([[0.5, 0.0, 0.1], [-0.5, 0.2, 0.0]])
    w = grasp_matrix(offsets)
    assert w.shape == (6, 12)
    np.testing.assert_array_equal(w[:3, :3], np.eye(3))
    np.testing.assert_array_equal(w[:3, 3:6], np.zeros((3, 3)))
    np.testing.assert_allclose(w[3:, :3], skew(offsets[0]))
    np.testing.assert_allclose(w[3:, 6:9], skew(offsets[1]))
    np.testing.assert_array_equal(w[3:, 9:], np.eye(3))


def test_the_torque_row_is_the_moment_about_the_reference_point():
    offsets = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    up = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    f_o = grasp_matrix(offsets) @ np.concatenate([up, np.zeros(6)])
    np.testing.assert_allclose(f_o, [0, 0, 5, 0, -5, 0])  # r × f = (1,0,0) × (0,0,5)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, arms=st.integers(2, 5), with_offsets=st.booleans())
def test_basis_spans_the_null_space(seed, arms, with_offsets):
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0.0, 0.5, (arms, 3)) if with_offsets else None
    w = grasp_matrix(offsets, arms=arms)
    z = internal_basis(offsets, arms=arms)
    np.testing.assert_allclose(w, grasp(offsets, arms), atol=0)
    assert z.shape == (6 * arms, 6 * (arms - 1))
    np.testing.assert_allclose(w @ z, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(z) == 6 * (arms - 1)  # a basis: dim null(W) = 6N − 6


def test_two_arm_basis_is_eq31_internal_term():
    np.testing.assert_array_equal(internal_basis(), np.vstack([np.eye(6), -np.eye(6)]))


def test_returned_arrays_are_copies():
    w = grasp_matrix()
    w[0, 0] = 99.0
    assert grasp_matrix()[0, 0] == 1.0


@pytest.mark.parametrize(
    ("offsets", "error"),
    [
        (np.zeros((1, 3)), InputError),
        (np.zeros((2, 2)), ShapeError),
        (np.zeros(3), InputError),
        (np.array([[0.0, 0.0, np.nan], [0.0, 0.0, 0.0]]), NonFiniteError),
    ],
)
def test_bad_offsets(offsets, error):
    with pytest.raises(error):
        grasp_matrix(offsets)


def test_bad_arm_count():
    with pytest.raises(InputError, match="≥ 2"):
        grasp_matrix(arms=1)
    with pytest.raises(InputError):
        internal_basis(arms=2.5)  # type: ignore[arg-type]


def test_numpy_integer_arm_counts_are_accepted_and_floats_refused():
    np.testing.assert_array_equal(grasp_matrix(arms=np.int64(3)), grasp_matrix(arms=3))
    for bad in (2.0, 3.0, True):
        with pytest.raises(InputError, match="integer"):
            grasp_matrix(arms=bad)


@pytest.mark.parametrize("size", [1e50, 1e150, 1e300])
def test_offsets_too_large_for_eq29_name_the_argument_without_warnings(size):
    import warnings

    from tandem.errors import InputError
    from tandem.load import grasp_matrix

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="offsets are too large"):
            grasp_matrix(np.array([[size, 0.0, 0.0], [-size, 1.0, 0.0]]))


def test_max_arms_is_accepted_and_one_more_is_refused_before_anything_is_built():
    from tandem.load.grasp import MAX_ARMS

    assert internal_basis(arms=MAX_ARMS).shape == (6 * MAX_ARMS, 6 * (MAX_ARMS - 1))
    for bad in (MAX_ARMS + 1, 2**40, 2**63, np.int64(2**62)):
        with pytest.raises(InputError, match="MAX_ARMS") as info:
            internal_basis(arms=bad)
        assert "\n" not in str(info.value)
    with pytest.raises(InputError, match="MAX_ARMS"):
        grasp_matrix(np.zeros((MAX_ARMS + 1, 3)))


@pytest.mark.parametrize(
    "offsets",
    [[[0.1, 0.0, 0.0], [0.2, [0.0], 0.0]], [[0.1, 0.0, 0.0], [0.2, 0.0]], [["a", 0, 0], [0, 0, 0]]],
)
def test_ragged_or_non_numeric_offsets_are_a_shape_error_naming_offsets(offsets):
    with pytest.raises(ShapeError, match="offsets") as info:
        grasp_matrix(offsets)
    assert "\n" not in str(info.value)


def test_an_arm_count_that_is_an_array_is_named_on_one_line():
    with pytest.raises(InputError, match="number of arms") as info:
        internal_basis(arms=np.ones((3, 3)))  # type: ignore[arg-type]
    assert "\n" not in str(info.value)
