"""Eq 31 (with eq 29) and eq 36 for one pair of arms, in the form a 1 kHz loop calls.

The inputs are trusted float arrays (checked once, where they were built: the controller's
own model and sensor); :func:`tandem.load.split` and :func:`tandem.load.optimal_split`
are the checked, batched forms, and the tests hold these equal to them.
"""

from __future__ import annotations

import numpy as np

from tandem._checks import FloatArray
from tandem._so3 import cross3

__all__ = ["pair_basis", "pair_energy", "split_pair"]


def pair_basis(
    load: FloatArray, internal: FloatArray, offsets: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(W_k⁻¹ F_o for k = 1, 2; −W_2⁻¹ W_1 F_i)``: the pieces of eq 31 with eq 29.

    ``W_k⁻¹ [f; n] = [f; n − r_k × f]`` moves the load to grasp point k, and
    ``−W_2⁻¹ W_1 F_i = −[f_i; n_i + (r_1 − r_2) × f_i]`` is arm 2's internal wrench.
    """
    force = load[:3]
    moved = np.empty((2, 6))
    moved[:, :3] = force
    moved[0, 3:] = load[3:] - cross3(offsets[0], force)
    moved[1, 3:] = load[3:] - cross3(offsets[1], force)
    internal2 = np.empty(6)
    internal2[:3] = -internal[:3]
    internal2[3:] = -(internal[3:] + cross3(offsets[0] - offsets[1], internal[:3]))
    return moved, internal2


def split_pair(
    load: FloatArray, theta: float, internal: FloatArray, offsets: FloatArray
) -> FloatArray:
    """Eq 31 with eq 29 for one pair, the 1 kHz form of :func:`tandem.load.split`::

    F_1 = θ W_1⁻¹ F_o + F_i,   F_2 = (1 − θ) W_2⁻¹ F_o − W_2⁻¹ W_1 F_i
    """
    moved, internal2 = pair_basis(load, internal, offsets)
    return np.stack((theta * moved[0] + internal, (1.0 - theta) * moved[1] + internal2))


def pair_energy(
    c1: FloatArray, a1: FloatArray, c2: FloatArray, a2: FloatArray, theta: float
) -> float:
    """``|c_1 − θ a_1|² + |c_2 − (1 − θ) a_2|²``: Σ|τ_k|² of eqs 32–33 (eq 36's E(θ))."""
    t1 = c1 - theta * a1
    t2 = c2 - (1.0 - theta) * a2
    return float(t1 @ t1) + float(t2 @ t2)
