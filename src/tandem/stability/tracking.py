"""V and V̇ along a moving reference (the tracking case of eqs 14–20), from sampled signals.

The errors are taken against the reference path and wrenches: ``e_k = x_k − x_kd(t)``,
``ė_y = ẏ − ẏ_d(t)`` for the object, ``e_f,k = F_k − F_d,k(t)``. With each arm's reference
acceleration fed forward through its task-space model (``D_k ẍ_kd + H_k ẋ_kd``), ``prove()``
derives (its ``tracking`` report, two arms and the N-arm star)::

    V = ½ ė1ᵀ D1 ė1 + ½ e1ᵀ kp e1 + Σ_k≥2 (kf_k+1)⁻¹ ½ ėkᵀ Dk ėk
        + ½ ė_yᵀ Do ė_y + Σ_k ½ e_f,kᵀ K_s,k⁻¹ e_f,k                    (eq 14, tracking)

    V̇ = −ė1ᵀ kv ė1 − (extra dissipation)                               (eq 20, tracking)
        + ė_yᵀ δ,          δ = w − Do ÿ_d − Ho ẏ_d − Σ_k G_k F_d,k      (load balance in motion)
        + Σ_k e_f,kᵀ K_s,k⁻¹ ρ_k,  ρ_k = K_s,k (G_kᵀ ẏ_d − ẋ_kd) − Ḟ_d,k  (reference mismatch)

The last two terms are zero under the proof's premises (the desired wrenches carry the
object's inertial wrench; the references agree with the springs, eq 16 along the path);
on a real plant they are what is left of them, and the engine reports them. At rest
(``ẏ_d = ẋ_kd = 0``) ``ρ_k = −Ḟ_d,k`` is the share-rate term of
:func:`tandem.stability.star.star_vdot`.

:func:`tracking_vdot` evaluates V, its numeric derivative and this prediction along a run,
and the energy the prediction does not account for; :func:`tracking_kinetic_energy` gives
an arm's kinetic term from joint-space signals, :func:`load_imbalance` and
:func:`reference_mismatch` the two residual signals. Pure functions on arrays: samples on the
leading axis, arms next, the task dimension last.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import cumulative_trapezoid

from tandem._checks import (
    FloatArray,
    batched,
    finite_result,
    mass_matrices,
    nonnegative,
    per_sample,
    spd,
    time_grid,
)
from tandem.errors import InputError, ShapeError
from tandem.stability.star import StarTerms, _scalar_gains
from tandem.stability.vdot import numeric_vdot

__all__ = [
    "TrackingVdot",
    "load_imbalance",
    "reference_mismatch",
    "tracking_kinetic_energy",
    "tracking_vdot",
]


@dataclass(frozen=True)
class TrackingVdot:
    """V (eq 14, tracking) and V̇ (eq 20, tracking) along a run, term by term.

    Attributes:
        time: t [s] (T,).
        terms: V's terms [J] (:class:`~tandem.stability.star.StarTerms`).
        numeric: dV/dt by finite differences [W] (T,) (:func:`numeric_vdot`).
        dissipation: ``−ė1ᵀ kv ė1`` less the extra dissipated powers [W] (T,), ≤ 0.
        load_balance: ``ė_yᵀ δ`` [W] (T,): zero when F_d carries the load and the object's
            inertial wrench along the path.
        reference: ``Σ_k e_f,kᵀ K_s,k⁻¹ ρ_k`` [W] (T,): zero when the references agree
            with the springs (eq 16 along the path).
    """

    time: FloatArray
    terms: StarTerms
    numeric: FloatArray
    dissipation: FloatArray
    load_balance: FloatArray
    reference: FloatArray

    @property
    def V(self) -> FloatArray:  # noqa: N802 (the paper's name)
        """V [J] (T,)."""
        return self.terms.total

    @property
    def predicted(self) -> FloatArray:
        """The predicted V̇ [W] (T,): dissipation + load balance + reference mismatch."""
        return self.dissipation + self.load_balance + self.reference

    @property
    def unexplained(self) -> FloatArray:
        """``V(t) − V(0) − ∫₀ᵗ V̇_predicted dt`` [J] (T,): the energy the certificate does
        not account for (trapezoidal integral of the prediction between samples)."""
        integral = cumulative_trapezoid(self.predicted, self.time, initial=0.0)
        return np.asarray(self.V - self.V[0] - integral, dtype=float)

    @property
    def max_unexplained_rise(self) -> float:
        """``max_j (u_j − min_{i≤j} u_i)`` of :attr:`unexplained` [J]: the largest gain of
        energy that the predicted V̇ does not explain, over any stretch of the run."""
        gap = self.unexplained
        return float((gap - np.minimum.accumulate(gap)).max())

    def within(self, *, rtol: float = 1e-2, atol: float = 1e-6) -> bool:
        """Whether V̇ stayed within the certificate: the unexplained rise is at most
        ``rtol · max(V) + atol`` [J] and the dissipation term is ≤ 0 (it is by
        construction; checked against round-off)."""
        scale = float(np.abs(self.V).max())
        return bool(
            self.max_unexplained_rise <= rtol * scale + atol
            and float(self.dissipation.max()) <= atol
        )

    def summary(self) -> dict[str, float]:
        """The worst figures, JSON-ready: the unexplained rise [J] and when it peaked [s],
        the largest predicted and numeric V̇ [W], the largest |load-balance| and
        |reference| powers [W], V at the start and the end [J]."""
        gap = self.unexplained
        rise = gap - np.minimum.accumulate(gap)
        worst = int(np.argmax(rise))
        return {
            "max_unexplained_rise": float(rise[worst]),
            "max_unexplained_rise_time": float(self.time[worst]),
            "max_Vdot_predicted": float(self.predicted.max()),
            "max_Vdot_numeric": float(self.numeric.max()),
            "max_load_balance_power": float(np.abs(self.load_balance).max()),
            "max_reference_power": float(np.abs(self.reference).max()),
            "V0": float(self.V[0]),
            "V_final": float(self.V[-1]),
        }


@finite_result
def tracking_kinetic_energy(
    joint_velocity: ArrayLike,
    mass: ArrayLike,
    jacobian: ArrayLike,
    reference_velocity: ArrayLike,
) -> FloatArray:
    """An arm's kinetic term of V (eq 14, tracking) from joint-space signals [J] (T,).

    ``½ (q̇ − J̄ ẋ_d)ᵀ M (q̇ − J̄ ẋ_d)`` with ``J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹`` the dynamically
    consistent inverse: it is ``½ ėᵀ Λ ė + ½ (N q̇)ᵀ M (N q̇)`` with ``ė = J q̇ − ẋ_d``,
    ``Λ = (J M⁻¹ Jᵀ)⁻¹`` the task-space inertia D(x) of eq 2 and ``N = I − J̄ J``: the
    task-space form of eq 14 plus a redundant arm's self-motion energy (zero for a
    square J).

    Args:
        joint_velocity: q̇ [rad/s] (T, m).
        mass: M(q) [kg m²] (T, m, m).
        jacobian: J(q) (T, n, m), n ≤ m, full row rank.
        reference_velocity: ẋ_d [m/s, rad/s] (T, n), in J's coordinates.
    """
    qd = batched(joint_velocity, (None,), "joint_velocity")
    if qd.ndim != 2:
        raise ShapeError(f"joint_velocity must be (T, m), got {qd.shape}")
    samples, dof = qd.shape
    jac = batched(jacobian, (None, dof), "jacobian")
    if jac.ndim != 3 or jac.shape[0] != samples:
        raise ShapeError(f"jacobian must be ({samples}, n, {dof}), got {jac.shape}")
    size = jac.shape[1]
    if size > dof:
        raise ShapeError(f"jacobian has {size} rows for {dof} joints: n ≤ m is needed")
    inertia = mass_matrices(mass, dof, (samples,), "mass")
    ref = batched(reference_velocity, (size,), "reference_velocity")
    if ref.shape != (samples, size):
        raise ShapeError(f"reference_velocity must be ({samples}, {size}), got {ref.shape}")
    inv_mjt = np.linalg.solve(inertia, np.swapaxes(jac, 1, 2))  # M⁻¹ Jᵀ (T, m, n)
    task_inertia_inv = jac @ inv_mjt  # J M⁻¹ Jᵀ (T, n, n)
    # q̇_r = J̄ ẋ_d = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹ ẋ_d
    q_ref = np.einsum(
        "tmn,tn->tm", inv_mjt, np.linalg.solve(task_inertia_inv, ref[..., None])[..., 0]
    )
    error = qd - q_ref
    return np.asarray(0.5 * np.einsum("ti,tij,tj->t", error, inertia, error), dtype=float)


def _grasps(grasp_maps: ArrayLike, samples: int, arms: int, n_o: int, size: int) -> FloatArray:
    """The grasp maps G_k as (T, N, n_o, n): constant (N, n_o, n) or one per sample."""
    grasp = batched(grasp_maps, (arms, n_o, size), "grasp_maps")
    if grasp.ndim == 3:
        return np.broadcast_to(grasp, (samples, arms, n_o, size))
    if grasp.shape[0] != samples or grasp.ndim != 4:
        raise ShapeError(
            f"grasp_maps must be ({arms}, {n_o}, {size}) or ({samples}, {arms}, {n_o}, {size}), "
            f"got {grasp.shape}"
        )
    return grasp


@finite_result
def load_imbalance(
    load: ArrayLike,
    inertial: ArrayLike,
    grasp_maps: ArrayLike,
    desired: ArrayLike,
) -> FloatArray:
    """δ = w − (Do ÿ_d + Ho ẏ_d) − Σ_k G_k F_d,k [N, N m] (T, n_o): the load and the
    object's inertial wrench along the path that the desired wrenches do not carry (zero
    under the tracking proof's load balance in motion).

    Args:
        load: w, the object's load (gravity, a disturbance) [N, N m] (T, n_o) or (n_o,).
        inertial: ``Do ÿ_d + Ho ẏ_d`` along the path [N, N m] (T, n_o) (for a rigid body,
            ``[m a_d; I α_d + ω_d × I ω_d]``).
        grasp_maps: G_k [-, m] (N, n_o, n) or (T, N, n_o, n) (eq 29's W_k for a pose).
        desired: F_d,k [N, N m] (T, N, n).
    """
    fd = batched(desired, (None, None), "desired")
    if fd.ndim != 3:
        raise ShapeError(f"desired must be (T, N, n), got {fd.shape}")
    samples, arms, size = fd.shape
    wrench = batched(inertial, (None,), "inertial")
    if wrench.ndim != 2 or wrench.shape[0] != samples:
        raise ShapeError(f"inertial must be ({samples}, n_o), got {wrench.shape}")
    n_o = wrench.shape[1]
    weight = batched(load, (n_o,), "load")
    if weight.shape not in ((n_o,), (samples, n_o)):
        raise ShapeError(f"load must be ({n_o},) or ({samples}, {n_o}), got {weight.shape}")
    grasp = _grasps(grasp_maps, samples, arms, n_o, size)
    return np.asarray(weight - wrench - np.einsum("tkij,tkj->ti", grasp, fd), dtype=float)


@finite_result
def reference_mismatch(
    stiffness: ArrayLike,
    grasp_maps: ArrayLike,
    object_reference_velocity: ArrayLike,
    reference_velocity: ArrayLike,
    desired_rate: ArrayLike,
) -> FloatArray:
    """ρ_k = K_s,k (G_kᵀ ẏ_d − ẋ_kd) − Ḟ_d,k [N/s, N m/s] (T, N, n): how far the
    reference rates disagree with the springs (zero when eq 16 holds along the path:
    ``x_kd = g_kd − K_s,k⁻¹ F_d,k``).

    Args:
        stiffness: K_s,k (N, n, n).
        grasp_maps: G_k (N, n_o, n) or (T, N, n_o, n), at the current pose.
        object_reference_velocity: ẏ_d [m/s, rad/s] (T, n_o).
        reference_velocity: each arm's ẋ_kd [m/s, rad/s] (T, N, n).
        desired_rate: Ḟ_d,k [N/s, N m/s] (T, N, n).
    """
    rate = batched(desired_rate, (None, None), "desired_rate")
    if rate.ndim != 3:
        raise ShapeError(f"desired_rate must be (T, N, n), got {rate.shape}")
    samples, arms, size = rate.shape
    springs = _stack(stiffness, (arms, size, size), "stiffness")
    yd = batched(object_reference_velocity, (None,), "object_reference_velocity")
    if yd.ndim != 2 or yd.shape[0] != samples:
        raise ShapeError(f"object_reference_velocity must be ({samples}, n_o), got {yd.shape}")
    xd = _stack(reference_velocity, (samples, arms, size), "reference_velocity")
    grasp = _grasps(grasp_maps, samples, arms, yd.shape[1], size)
    grasp_velocity = np.einsum("tkij,ti->tkj", grasp, yd)  # G_kᵀ ẏ_d
    return np.asarray(np.einsum("kij,tkj->tki", springs, grasp_velocity - xd) - rate, dtype=float)


def _stack(value: ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    arr = batched(value, shape[1:], name)
    if arr.shape != shape:
        raise ShapeError(f"{name} must be {shape}, got {arr.shape}")
    return arr


@finite_result
def tracking_vdot(
    time: ArrayLike,
    *,
    kinetic: ArrayLike,
    e1: ArrayLike,
    leader_velocity_error: ArrayLike,
    kp: ArrayLike,
    kv: ArrayLike,
    kf: Sequence[float],
    object_velocity_error: ArrayLike,
    object_mass: ArrayLike,
    spring_errors: ArrayLike,
    stiffness: ArrayLike,
    imbalance: ArrayLike,
    reference_mismatch: ArrayLike,
    dissipation: Sequence[ArrayLike] = (),
) -> TrackingVdot:
    """V (eq 14, tracking), its numeric V̇ and the V̇ predicted by eq 20 (tracking) along a
    sampled run of N ≥ 2 arms carrying one object.

    Args:
        time: t [s] (T,), strictly increasing, T ≥ 2.
        kinetic: each arm's kinetic term [J] (T, N), leader first, unscaled (the
            followers' (kf_k + 1)⁻¹ is applied here): ``½ ė_kᵀ D_k(x) ė_k`` with
            ``ė_k = ẋ_k − ẋ_kd``, or :func:`tracking_kinetic_energy` from q̇, M, J, ẋ_kd.
        e1: the leader's pose error x1 − x1d(t) [m, rad] (T, n).
        leader_velocity_error: ė1 = ẋ1 − ẋ1d [m/s, rad/s] (T, n).
        kp, kv: the leader's gains [N/m, N s/m], SPD (n, n) (a positive scalar means s·I).
        kf: the followers' scalar force gains (N − 1,), each > −1.
        object_velocity_error: ė_y = ẏ − ẏ_d [m/s, rad/s] (T, n_o).
        object_mass: Do [kg, kg m²], SPD (n_o, n_o), or one per sample (T, n_o, n_o) (a
            rotating body's inertia in the world frame).
        spring_errors: e_f,k = F_k − F_d,k(t) [N, N m] (T, N, n), leader first.
        stiffness: K_s,k [N/m, N m/rad] (N, n, n), SPD.
        imbalance: δ = w − Do ÿ_d − Ho ẏ_d − Σ_k G_k F_d,k [N, N m] (T, n_o): the load
            and inertial wrench along the path that the desired wrenches do not carry
            (:func:`load_imbalance`).
        reference_mismatch: ρ_k = K_s,k (G_kᵀ ẏ_d − ẋ_kd) − Ḟ_d,k [N/s, N m/s]
            (T, N, n): how far the reference rates disagree with the springs (eq 16
            along the path; :func:`reference_mismatch`).
        dissipation: extra dissipated powers [W], each (T,) and ≥ 0: a follower damping
            on the velocity error (:func:`~tandem.stability.follower_damping_power` of
            ė_k), null-space damping (:func:`~tandem.stability.null_space_damping_power`).

    Returns:
        :class:`TrackingVdot`; ``within()`` is the check "V̇ within the certificate".

    Raises:
        ShapeError, NonFiniteError, NotPositiveDefiniteError, InputError (a negative
        energy or power), GainError (a follower's kf ≤ −1).
    """
    t = time_grid(time)
    samples = t.shape[0]
    energy = batched(kinetic, (None,), "kinetic")
    if energy.ndim != 2 or energy.shape[0] != samples or energy.shape[1] < 2:
        raise ShapeError(f"kinetic must be ({samples}, N) with N ≥ 2, got {energy.shape}")
    arms = energy.shape[1]
    nonnegative(energy, "kinetic")
    gains = _scalar_gains(kf)
    if gains.shape != (arms - 1,):
        raise ShapeError(f"kf must hold {arms - 1} followers' gains, got {gains.shape[0]}")
    err1 = batched(e1, (None,), "e1")
    if err1.ndim != 2 or err1.shape[0] != samples:
        raise ShapeError(f"e1 must be ({samples}, n), got {err1.shape}")
    size = err1.shape[1]
    v1 = _stack(leader_velocity_error, (samples, size), "leader_velocity_error")
    gain_p, gain_v = spd(kp, size, "kp"), spd(kv, size, "kv")
    ey = batched(object_velocity_error, (None,), "object_velocity_error")
    if ey.ndim != 2 or ey.shape[0] != samples:
        raise ShapeError(f"object_velocity_error must be ({samples}, n_o), got {ey.shape}")
    n_o = ey.shape[1]
    inertia = mass_matrices(object_mass, n_o, (samples,), "object_mass")
    ef = _stack(spring_errors, (samples, arms, size), "spring_errors")
    springs = _stack(stiffness, (arms, size, size), "stiffness")
    for k in range(arms):
        spd(springs[k], size, f"stiffness[{k}]", allow_scalar=False)
    delta = _stack(imbalance, (samples, n_o), "imbalance")
    rho = _stack(reference_mismatch, (samples, arms, size), "reference_mismatch")
    solved = np.linalg.solve(springs[None], ef[..., None])[..., 0]  # K_s,k⁻¹ e_f,k
    object_weight = inertia if inertia.ndim == 3 else inertia[None]
    terms = StarTerms(
        leader=energy[:, 0] + 0.5 * np.einsum("ti,ij,tj->t", err1, gain_p, err1),
        followers=energy[:, 1:] / (1.0 + gains[None, :]),
        object=0.5
        * np.einsum("ti,tij,tj->t", ey, np.broadcast_to(object_weight, (samples, n_o, n_o)), ey),
        springs=0.5 * np.einsum("tki,tki->tk", ef, solved),
    )
    base = -np.einsum("ti,ij,tj->t", v1, gain_v, v1)
    for index, power in enumerate(dissipation):
        name = f"dissipation[{index}]"
        base = base - nonnegative(per_sample(power, (samples,), name), name)
    values = terms.total
    if not np.all(np.isfinite(values)):
        raise InputError("V is not finite along the run")
    return TrackingVdot(
        time=t,
        terms=terms,
        numeric=numeric_vdot(t, values),
        dissipation=base,
        load_balance=np.einsum("ti,ti->t", ey, delta),
        reference=np.einsum("tki,tki->t", solved, rho),
    )
