"""The shared input checks: every bad value gets the right error, good values pass."""

from __future__ import annotations

import numpy as np
import pytest

from tandem import _checks
from tandem.errors import InputError, NonFiniteError, NotPositiveDefiniteError, ShapeError


def test_vector_accepts_lists_and_ints() -> None:
    out = _checks.vector([1, 2, 3], 3, "v")
    assert out.dtype == np.float64 and out.tolist() == [1.0, 2.0, 3.0]


def test_vector_wrong_length_names_the_argument() -> None:
    with pytest.raises(ShapeError, match=r"speed must have shape \(3,\)"):
        _checks.vector([1, 2], 3, "speed")


def test_nan_is_reported_with_its_index() -> None:
    with pytest.raises(NonFiniteError, match="index 1"):
        _checks.vector([0.0, np.nan, 1.0], 3, "v")


def test_huge_but_finite_values_are_not_called_infinite() -> None:
    big = np.array([1e200, -1e200])
    assert _checks.vector(big, 2, "v") is not None


def test_matrix_wrong_shape() -> None:
    with pytest.raises(ShapeError, match=r"\(2, 2\)"):
        _checks.matrix(np.zeros((2, 3)), 2, 2, "m")


def test_batched_trailing_shape() -> None:
    assert _checks.batched(np.zeros((4, 5, 6, 7)), (6, None), "J").shape == (4, 5, 6, 7)
    with pytest.raises(ShapeError, match="J"):
        _checks.batched(np.zeros((4, 5, 7)), (6, None), "J")


def test_spd_scalar_becomes_a_multiple_of_the_identity() -> None:
    np.testing.assert_array_equal(_checks.spd(2.0, 3, "k"), 2.0 * np.eye(3))


def test_spd_rejects_a_negative_scalar() -> None:
    with pytest.raises(NotPositiveDefiniteError, match="positive"):
        _checks.spd(-1.0, 3, "k")


def test_spd_rejects_an_asymmetric_matrix() -> None:
    with pytest.raises(NotPositiveDefiniteError, match="symmetric"):
        _checks.spd([[1.0, 0.5], [0.0, 1.0]], 2, "k")


def test_spd_rejects_an_indefinite_matrix() -> None:
    with pytest.raises(NotPositiveDefiniteError, match="eigenvalue"):
        _checks.spd([[1.0, 0.0], [0.0, -1.0]], 2, "k")


def test_pose_rejects_a_reflection() -> None:
    with pytest.raises(ShapeError, match="rotation"):
        _checks.pose(np.diag([1.0, 1.0, -1.0, 1.0]), "T")


def test_pose_rejects_a_bad_last_row() -> None:
    bad = np.eye(4)
    bad[3, 0] = 1.0
    with pytest.raises(ShapeError, match="last row"):
        _checks.pose(bad, "T")


def test_positive_rejects_zero_unless_allowed() -> None:
    assert _checks.positive(0.0, "x", allow_zero=True) == 0.0
    with pytest.raises(InputError, match="> 0"):
        _checks.positive(0.0, "x")


def test_scalar_rejects_text() -> None:
    with pytest.raises(ShapeError, match="number"):
        _checks.scalar("fast", "x")  # type: ignore[arg-type]


def test_task_rows_rejects_duplicates() -> None:
    with pytest.raises(InputError, match="distinct"):
        _checks.task_rows((0, 0))


def test_complex_values_are_refused() -> None:
    with pytest.raises(ShapeError, match="complex"):
        _checks.vector([1.0 + 2.0j, 0.0], 2, "v")
