"""Grasp geometry: the grasp matrix W of eq 28/29 and its null space (the internal wrenches).

Conventions (tandem's, binding): a wrench is ``[force(3), torque(3)]``; ``F_k`` is the wrench the
object exerts on end-effector ``k``, world-aligned at the grasp point; the object's total
wrench on the arms, at the object's reference point, is ``F_o = Σ_k W_k F_k``.

With ``offsets=None`` every grasp point is taken at the reference point and
``W = [I6 I6 …]`` (eq 28). With ``offsets`` (``r_k``, the position of grasp point ``k``
relative to the object's reference point, world frame [m]) the block of arm ``k`` is

    W_k = [[I3, 0], [S_k, I3]],   S_k = [r_k ×]                                  (eq 29)

which moves a wrench from the grasp point to the reference point. ``W_k`` is always
invertible, ``W_k⁻¹ = [[I3, 0], [−S_k, I3]]``, and ``W_k⁻¹ F_o`` is ``F_o`` moved to grasp
point ``k`` (the same force, the torque about the grasp point).

The internal wrenches are the null space of ``W``. tandem parametrises them with the *star*
basis: arms ``0 … N−2`` carry free internal wrenches ``y_j`` at their own grasp points and
the last arm carries the wrench that balances them, ``−W_{N−1}⁻¹ Σ_j W_j y_j``. For two
arms and ``offsets=None`` this is eq 24 and eq 31: ``F_i2 = −F_i1``.
"""

from __future__ import annotations

import operator
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, matrix, shown
from tandem.errors import InputError

__all__ = ["MAX_ARMS", "cross_matrix", "grasp_matrix", "internal_basis"]

MAX_ARMS = 64
"""The most arms a grasp may have. A grasp's :class:`Geometry` holds ``(6N)²`` matrices
(the projector onto null(W), the star basis): 1.2 MB each at 64 arms, 29 GB at 10⁴; and
``np.repeat`` overflows past 2⁶³; a larger count is refused before anything is built."""


def cross_matrix(vector_world: FloatArray) -> FloatArray:
    """``[r ×]``, the 3×3 matrix with ``[r ×] v = r × v`` (the S_k of eq 29)."""
    x, y, z = (float(c) for c in vector_world)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True, eq=False)
class Geometry:
    """Everything the load functions need about one grasp, computed once and cached.

    All arrays are read-only. ``arms`` is N.
    """

    arms: int
    offsets: FloatArray | None  # (N, 3) [m], or None for eq 28
    blocks: FloatArray  # (N, 6, 6): W_k
    inverse_blocks: FloatArray  # (N, 6, 6): W_k⁻¹ (moves F_o to grasp point k)
    grasp: FloatArray  # (6, 6N): W
    basis: FloatArray  # (6N, 6(N−1)): the star basis of null(W)
    pseudo_inverse: FloatArray  # (6N, 6): W⁺ = Wᵀ (W Wᵀ)⁻¹
    projector: FloatArray  # (6N, 6N): I − W⁺ W, onto null(W)

    def shift(self, wrench: FloatArray) -> FloatArray:
        """``W_k⁻¹ F_o`` for every arm: ``(..., 6) -> (..., N, 6)``."""
        if self.offsets is None:
            return np.broadcast_to(wrench[..., None, :], (*wrench.shape[:-1], self.arms, 6))
        return np.matmul(self.inverse_blocks, wrench[..., None, :, None])[..., 0]

    def internal_from_coordinates(self, coordinates: FloatArray) -> FloatArray:
        """Star coordinates ``(..., N−1, 6)`` -> per-arm internal wrenches ``(..., N, 6)``."""
        batch = coordinates.shape[:-2]
        flat = coordinates.reshape(*batch, 6 * (self.arms - 1))
        return np.matmul(self.basis, flat[..., None])[..., 0].reshape(*batch, self.arms, 6)


def _build(arms: int, offsets: FloatArray | None) -> Geometry:
    eye = np.eye(6)
    blocks = np.repeat(eye[None], arms, axis=0)
    inverse = blocks.copy()
    if offsets is not None:
        for k in range(arms):
            skew = cross_matrix(offsets[k])
            blocks[k, 3:, :3] = skew
            inverse[k, 3:, :3] = -skew
    grasp = np.concatenate(list(blocks), axis=1)
    basis = np.zeros((6 * arms, 6 * (arms - 1)))
    last = 6 * (arms - 1)
    for j in range(arms - 1):
        basis[6 * j : 6 * j + 6, 6 * j : 6 * j + 6] = eye
        basis[last:, 6 * j : 6 * j + 6] = -(inverse[-1] @ blocks[j])
    with np.errstate(all="ignore"):  # offsets so large that W Wᵀ overflows: refused below
        try:
            pinv = grasp.T @ np.linalg.inv(grasp @ grasp.T)
        except np.linalg.LinAlgError:
            pinv = np.full((6 * arms, 6), np.nan)
        projector = np.eye(6 * arms) - pinv @ grasp
        exact = float(np.abs(grasp @ pinv - eye).max()) < 1e-6  # W W⁺ = I (False for NaN)
    if not (exact and np.isfinite(projector).all()):
        peak = float(np.abs(offsets).max()) if offsets is not None else 0.0
        raise InputError(
            f"offsets are too large (up to {peak:.3g} m): the grasp matrix W Wᵀ of eq 29 "
            "cannot be inverted accurately in floating point; give the grasp points in metres"
        )
    arrays = [blocks, inverse, grasp, basis, pinv, projector]
    if offsets is not None:
        offsets = offsets.copy()
        arrays.append(offsets)
    for arr in arrays:
        arr.setflags(write=False)
    return Geometry(arms, offsets, blocks, inverse, grasp, basis, pinv, projector)


_bare: dict[int, Geometry] = {}
_with_offsets: OrderedDict[tuple[int, bytes], Geometry] = OrderedDict()
_CACHE_SIZE = 64


def geometry(offsets: ArrayLike | None, arms: int | None = None) -> Geometry:
    """The cached :class:`Geometry` of a grasp.

    Args:
        offsets: ``(N, 3)`` grasp-point positions relative to the object's reference
            point, world frame [m]; None for ``W = [I6 …]``.
        arms: N; required when ``offsets`` is None, checked against it otherwise.
    """
    if offsets is None:
        count = 2 if arms is None else arms
        found = _bare.get(count) if type(count) is int else None
        if found is not None:
            return found
        try:
            number = operator.index(count)  # ints and NumPy integers, not floats or bools
        except TypeError:
            number = -1
        if isinstance(count, bool) or not 2 <= number <= MAX_ARMS:
            raise InputError(
                f"the number of arms must be an integer ≥ 2 and ≤ {MAX_ARMS} (MAX_ARMS), "
                f"got {shown(count)}"
            )
        found = _bare[number] = _build(number, None)
        return found
    given = as_array(offsets, "offsets")  # ragged nesting is a ShapeError here
    rows = given.shape[0] if given.ndim == 2 else -1
    if arms is not None and rows != arms:
        raise InputError(f"offsets must have shape ({arms}, 3), one row per arm, got {given.shape}")
    if rows < 2:
        raise InputError(
            f"offsets must have shape (N, 3) with N ≥ 2 grasp points, got {given.shape}"
        )
    if rows > MAX_ARMS:
        raise InputError(
            f"offsets must have at most {MAX_ARMS} rows (MAX_ARMS grasp points), got {given.shape}"
        )
    arr = matrix(given, rows, 3, "offsets")
    key = (rows, arr.tobytes())
    found = _with_offsets.get(key)
    if found is None:
        found = _build(rows, arr)
        _with_offsets[key] = found
        if len(_with_offsets) > _CACHE_SIZE:
            _with_offsets.popitem(last=False)
    return found


def grasp_matrix(offsets: ArrayLike | None = None, *, arms: int = 2) -> FloatArray:
    """The grasp matrix W, ``(6, 6N)``, with ``F_o = W [F_1; …; F_N]``.

    ``offsets=None`` gives ``[I6 I6 …]`` for ``arms`` arms (eq 28). ``offsets`` of shape
    ``(N, 3)`` (grasp points relative to the object's reference point, world frame [m])
    gives the full form of eq 29, ``W_k = [[I3, 0], [[r_k ×], I3]]``; N is then the number
    of rows and ``arms`` is ignored.
    """
    geo = geometry(offsets, None if offsets is not None else arms)
    return geo.grasp.copy()


def internal_basis(offsets: ArrayLike | None = None, *, arms: int = 2) -> FloatArray:
    """A basis of W's null space, ``(6N, 6(N−1))``: the internal wrenches.

    Column block ``j`` puts the identity on arm ``j`` and ``−W_{N−1}⁻¹ W_j`` on the last
    arm (the star basis; see the module docstring). For two arms with ``offsets=None``
    it is ``[I6; −I6]``, the internal term of eq 31. ``W @ internal_basis(...) = 0``.
    """
    geo = geometry(offsets, None if offsets is not None else arms)
    return geo.basis.copy()
