"""V and V̇ of the N-arm object (a star of wrist springs; docs/stability.md).

    V = ½ q̇1ᵀ D1 q̇1 + ½ e1ᵀ kp e1 + Σ_k≥2 (1 + kf_k)⁻¹ ½ q̇kᵀ Dk q̇k
        + ½ ẏᵀ Do ẏ + Σ_k ½ e_f,kᵀ K_s,k⁻¹ e_f,k                        (eq 14, star)

    V̇ = −ė1ᵀ kv ė1 − (extra dissipation)                                 (eq 20, star)
        + ẏᵀ (w − Σ_k G_k F_d,k)                                          (load-balance work)
        − Σ_k e_f,kᵀ K_s,k⁻¹ Ḟ_d,k                                        (share rate)

Pure functions on arrays: samples on the leading axis, arms next, task dimension last.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray
from tandem.control.gains import kf_in_proof, kf_matrix
from tandem.errors import GainError

__all__ = ["StarTerms", "StarVdot", "star_lyapunov_terms", "star_vdot"]


@dataclass(frozen=True)
class StarTerms:
    """The terms of V (eq 14, star) per sample [J].

    Attributes:
        leader: ``½ q̇1ᵀ D1 q̇1 + ½ e1ᵀ kp e1`` (T,).
        followers: ``(1 + kf_k)⁻¹ ½ q̇kᵀ Dk q̇k`` (T, N − 1).
        object: ``½ ẏᵀ Do ẏ`` (T,).
        springs: ``½ e_f,kᵀ K_s,k⁻¹ e_f,k`` (T, N), leader first.
    """

    leader: FloatArray
    followers: FloatArray
    object: FloatArray
    springs: FloatArray

    @property
    def total(self) -> FloatArray:
        """V [J] (T,)."""
        return self.leader + self.followers.sum(axis=1) + self.object + self.springs.sum(axis=1)


@dataclass(frozen=True)
class StarVdot:
    """The predicted V̇ per sample [W], term by term.

    Attributes:
        dissipation: ``−ė1ᵀ kv ė1`` less the extra dissipated powers (≤ 0).
        load_balance: ``ẏᵀ (w − Σ_k G_k F_d,k)``: zero when the desired wrenches balance
            the load.
        share_rate: ``−Σ_k e_f,kᵀ K_s,k⁻¹ Ḟ_d,k``: zero for constant desired wrenches.
    """

    dissipation: FloatArray
    load_balance: FloatArray
    share_rate: FloatArray

    @property
    def total(self) -> FloatArray:
        """V̇ [W] (T,)."""
        return self.dissipation + self.load_balance + self.share_rate


def _scalar_gains(kf: Sequence[float]) -> FloatArray:
    gains = np.asarray(kf, dtype=float).reshape(-1)
    for k, value in enumerate(gains):
        if not kf_in_proof(kf_matrix(value, 1)):
            raise GainError(f"follower {k + 1}: kf = {value} ≤ −1 is outside the proof")
    return gains


def star_lyapunov_terms(
    kinetic: ArrayLike,
    e1: ArrayLike,
    kp: ArrayLike,
    kf: Sequence[float],
    object_velocity: ArrayLike,
    object_mass: ArrayLike,
    spring_errors: ArrayLike,
    stiffness: ArrayLike,
) -> StarTerms:
    """The terms of V (eq 14, star).

    Args:
        kinetic: ``½ q̇kᵀ Dk q̇k`` per arm (T, N) [J], leader first.
        e1: the leader's position error (T, n) [m].
        kp: the leader's stiffness (n, n) [N/m].
        kf: the followers' scalar gains (N − 1), each > −1.
        object_velocity: ẏ (T, n) [m/s (, rad/s)].
        object_mass: Do (n, n) [kg (, kg m²)].
        spring_errors: ``e_f,k = F_k − F_d,k`` (T, N, n) [N].
        stiffness: ``K_s,k`` (N, n, n) [N/m].

    Raises:
        GainError: a follower's kf ≤ −1 (V is then not positive definite).
    """
    gains = _scalar_gains(kf)
    energy = np.asarray(kinetic, dtype=float)
    err = np.asarray(e1, dtype=float)
    ydot = np.asarray(object_velocity, dtype=float)
    ef = np.asarray(spring_errors, dtype=float)
    solved = np.linalg.solve(np.asarray(stiffness, dtype=float)[None], ef[..., None])[..., 0]
    leader = energy[:, 0] + 0.5 * np.einsum("ti,ij,tj->t", err, np.asarray(kp, dtype=float), err)
    return StarTerms(
        leader=leader,
        followers=energy[:, 1:] / (1.0 + gains[None, :]),
        object=0.5 * np.einsum("ti,ij,tj->t", ydot, np.asarray(object_mass, dtype=float), ydot),
        springs=0.5 * np.einsum("tki,tki->tk", ef, solved),
    )


def star_vdot(
    leader_velocity: ArrayLike,
    kv: ArrayLike,
    object_velocity: ArrayLike,
    imbalance: ArrayLike,
    spring_errors: ArrayLike,
    stiffness: ArrayLike,
    desired_rate: ArrayLike,
    *,
    dissipation: Sequence[ArrayLike] = (),
) -> StarVdot:
    """The predicted V̇ (eq 20, star), term by term.

    Args:
        leader_velocity: ė1 (T, n) [m/s].
        kv: the leader's damping (n, n) [N s/m].
        object_velocity: ẏ (T, n).
        imbalance: ``w − Σ_k G_k F_d,k`` (T, n) [N]: the true load less what the desired
            wrenches balance.
        spring_errors: ``e_f,k`` (T, N, n) [N].
        stiffness: ``K_s,k`` (N, n, n) [N/m].
        desired_rate: ``Ḟ_d,k`` (T, N, n) [N/s].
        dissipation: extra dissipated powers (T,) [W], each ≥ 0 (null-space, follower
            damping), subtracted.
    """
    v1 = np.asarray(leader_velocity, dtype=float)
    base = -np.einsum("ti,ij,tj->t", v1, np.asarray(kv, dtype=float), v1)
    for power in dissipation:
        base = base - np.asarray(power, dtype=float)
    ef = np.asarray(spring_errors, dtype=float)
    rate = np.linalg.solve(
        np.asarray(stiffness, dtype=float)[None], np.asarray(desired_rate, dtype=float)[..., None]
    )[..., 0]
    return StarVdot(
        dissipation=base,
        load_balance=np.einsum(
            "ti,ti->t", np.asarray(object_velocity, float), np.asarray(imbalance, float)
        ),
        share_rate=-np.einsum("tki,tki->t", ef, rate),
    )
