"""When is the load zero, and when do the arms annihilate it? (private)

Shared by :mod:`tandem.load.theta` and :mod:`tandem.load.shares` so that the two-arm θ
and the N-arm shares agree on degenerate inputs.

* The load counts as zero when ``Σ_k a_kᵀQ_k a_k ≤ ZERO_RATIO · Σ_k c_kᵀQ_k c_k``
  (``a_k = J_kᵀ W_k⁻¹ F_o``, ``c_k`` the share-independent torques), i.e. when no share
  changes any torque by more than 2⁻⁵⁰ of the torques themselves. This includes
  ``a_k = 0`` exactly. Every share is then equally good to working precision.
* Among those, the load is *annihilated* (``F_o`` is not negligible but every Jacobian
  maps it to nothing) when ``Σ a_kᵀQ_k a_k ≤ NULL_RATIO · Σ_k |W_k⁻¹F_o|² ‖J_k‖²_F ‖Q_k‖``,
  evaluated with ``W_k⁻¹F_o`` scaled to unit max-norm so that a tiny load cannot underflow.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tandem._checks import FloatArray
from tandem.load._inputs import vecdot, vecmat, weighted

ZERO_RATIO = 2.0**-100
NULL_RATIO = 2.0**-80


def annihilated(
    shifted: FloatArray, jacobians: Sequence[FloatArray], weights: Sequence[FloatArray] | None
) -> FloatArray:
    """Whether both/all Jacobians annihilate a non-zero load, over batch dimensions.

    Args:
        shifted: ``W_k⁻¹ F_o`` per arm, ``(..., N, 6)``.
        jacobians: ``J_k`` ``(..., 6, n_k)``.
        weights: ``Q_k`` ``(..., n_k, n_k)``, or None for identities.
    """
    scale = np.abs(shifted).max(axis=(-2, -1))
    nonzero = scale > 0.0
    unit = shifted / np.where(nonzero, scale, 1.0)[..., None, None]
    den = np.zeros(scale.shape)
    load = np.zeros(scale.shape)
    for k, jk in enumerate(jacobians):
        qk = None if weights is None else weights[k]
        ak = vecmat(unit[..., k, :], jk)
        den = den + vecdot(ak, weighted(qk, ak))
        q_norm = 1.0 if qk is None else np.abs(qk).max(axis=(-2, -1))
        load = (
            load
            + vecdot(unit[..., k, :], unit[..., k, :]) * np.sum(jk * jk, axis=(-2, -1)) * q_norm
        )
    return nonzero & (den <= NULL_RATIO * load)
