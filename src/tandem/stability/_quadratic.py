"""Quadratic forms per sample, shared by V (eq 14) and V̇ (eq 20) (private)."""

from __future__ import annotations

import numpy as np

from tandem._checks import FloatArray


def quadratic(vectors: FloatArray, weight: FloatArray) -> FloatArray:
    """``vᵀ W v`` per sample; ``weight`` is ``(n, n)`` or one matrix per sample."""
    if weight.ndim == 2:
        return np.einsum("...i,ij,...j->...", vectors, weight, vectors)
    return np.einsum("...i,...ij,...j->...", vectors, weight, vectors)


def quadratic_inverse(vectors: FloatArray, weight: FloatArray) -> FloatArray:
    """``vᵀ W⁻¹ v`` per sample, for a constant SPD ``weight``."""
    flat = vectors.reshape(-1, vectors.shape[-1])
    solved = np.linalg.solve(weight, flat.T).T
    return np.einsum("ki,ki->k", flat, solved).reshape(vectors.shape[:-1])


def as_output(arr: FloatArray) -> FloatArray | float:
    """A float for a single state, the array for a trajectory."""
    return float(arr) if arr.ndim == 0 else arr
