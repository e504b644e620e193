"""The Lyapunov function of eq 14 and its derivative (eqs 15–20), over arrays.

Everything here is a pure function of arrays. A *state* is one sample; a *trajectory*
is a stack of samples along a leading time axis. The trailing axis of a vector is the
task-space dimension ``n`` (so a 1-D trajectory has shape ``(T, 1)``), and a per-sample
scalar such as a kinetic energy has the vector's shape without that axis.

The function is evaluated in its joint-space kinetic-energy form (``DESIGN.md``)::

    V = ½ q̇1ᵀ D1(q1) q̇1 + ½ e1ᵀ kp e1 + ½ (kf+1)⁻¹ q̇2ᵀ D2(q2) q̇2 + ½ e_fᵀ ks⁻¹ e_f

which is eq 14 when the Jacobian is square (``½ q̇ᵀ D(q) q̇ = ½ ẋᵀ D(x) ẋ`` by eq 2) and
stays a valid Lyapunov function for redundant arms. For the paper's point model q̇ = ẋ
and D is the operational-space mass; the targets are constant, so ė1 = ẋ1 and ė2 = ẋ2.

The follower's gain ``kf`` enters V as ``(kf+1)⁻¹``. It must be a scalar > −1 in
general. A matrix ``kf`` keeps the proof valid only when D2 is constant and
``(I + kf)⁻¹ D2`` is symmetric positive definite (see :func:`follower_metric` and
``docs/stability.md``); :func:`point_lyapunov` accepts that case, the energy form
:func:`lyapunov` (which only sees the kinetic energy, not D2) does not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import (
    FloatArray,
    as_array,
    batched,
    check_finite,
    matrix,
    spd,
    spd_stack,
    vector,
)
from tandem.errors import GainError, InputError, NotPositiveDefiniteError, ShapeError

__all__ = [
    "LyapunovTerms",
    "damping_power",
    "follower_damping_power",
    "follower_metric",
    "follower_target",
    "force_error",
    "kinetic_energy",
    "lyapunov",
    "lyapunov_terms",
    "null_space_damping_power",
    "numeric_vdot",
    "point_lyapunov",
    "predicted_vdot",
]

# Relative size below which a negative energy or power is taken as round-off.
_ROUNDOFF = 1e-12


# --- small array helpers (private) ---------------------------------------------------


def _task_vectors(value: ArrayLike, name: str) -> FloatArray:
    """A state ``(n,)`` or a trajectory ``(..., n)`` of task-space vectors."""
    arr = as_array(value, name)
    if arr.ndim == 0:
        raise ShapeError(
            f"{name} must be a vector (n,) or a trajectory (T, n); the trailing axis is "
            f"the task dimension (a 1-D trajectory has shape (T, 1)), got a scalar"
        )
    return check_finite(arr, name)


def _per_sample(value: ArrayLike, batch: tuple[int, ...], name: str) -> FloatArray:
    """A per-sample scalar with the batch shape ``batch``."""
    arr = check_finite(as_array(value, name), name)
    if arr.shape != batch:
        raise ShapeError(f"{name} must have shape {batch} (one value per sample), got {arr.shape}")
    return arr


def _same_shape(arr: FloatArray, reference: FloatArray, name: str, reference_name: str) -> None:
    if arr.shape != reference.shape:
        raise ShapeError(
            f"{name} must have the shape of {reference_name}, {reference.shape}, got {arr.shape}"
        )


def _gain(value: ArrayLike, size: int, name: str) -> FloatArray:
    """A constant SPD gain (a positive scalar means scalar·I)."""
    return spd(value, size, name)


def _mass(value: ArrayLike, size: int, batch: tuple[int, ...], name: str) -> FloatArray:
    """An SPD mass matrix: a positive scalar, ``(n, n)``, or one per sample ``(..., n, n)``."""
    arr = as_array(value, name)
    if arr.ndim <= 2:
        return spd(arr, size, name)
    if arr.shape != (*batch, size, size):
        raise ShapeError(
            f"{name} must be a positive scalar, a ({size}, {size}) matrix or one matrix per "
            f"sample {(*batch, size, size)}, got shape {arr.shape}"
        )
    return spd_stack(arr, size, name)


def _quadratic(vectors: FloatArray, weight: FloatArray) -> FloatArray:
    """``vᵀ W v`` per sample; ``weight`` is ``(n, n)`` or one matrix per sample."""
    if weight.ndim == 2:
        return np.einsum("...i,ij,...j->...", vectors, weight, vectors)
    return np.einsum("...i,...ij,...j->...", vectors, weight, vectors)


def _quadratic_inverse(vectors: FloatArray, weight: FloatArray) -> FloatArray:
    """``vᵀ W⁻¹ v`` per sample, for a constant SPD ``weight``."""
    flat = vectors.reshape(-1, vectors.shape[-1])
    solved = np.linalg.solve(weight, flat.T).T
    return np.einsum("ki,ki->k", flat, solved).reshape(vectors.shape[:-1])


def _nonnegative(arr: FloatArray, name: str) -> FloatArray:
    """Reject entries that are negative beyond round-off."""
    if arr.size:
        floor = -_ROUNDOFF * max(1.0, float(np.abs(arr).max()))
        if float(arr.min()) < floor:
            raise InputError(
                f"{name} must be ≥ 0 (an energy or a dissipated power), but its smallest entry "
                f"is {float(arr.min()):.6g}"
            )
    return arr


def _as_output(arr: FloatArray) -> FloatArray | float:
    return float(arr) if arr.ndim == 0 else arr


# --- gains ---------------------------------------------------------------------------


def _kf_if_scalar(kf_arr: FloatArray) -> float | None:
    """The follower gain as a scalar > −1 if it is one (or a multiple of I), else None."""
    check_finite(kf_arr, "kf")
    if kf_arr.ndim == 2 and kf_arr.shape[0] == kf_arr.shape[1] and kf_arr.size:
        diagonal = float(kf_arr[0, 0])
        tolerance = 1e-12 * max(1.0, abs(diagonal))
        if np.allclose(kf_arr, diagonal * np.eye(kf_arr.shape[0]), rtol=0.0, atol=tolerance):
            kf_arr = np.asarray(diagonal)
    if kf_arr.ndim != 0:
        return None
    value = float(kf_arr)
    if not value > -1.0:
        raise GainError(
            f"kf must be > −1 (V of eq 14 contains (kf+1)⁻¹ and the follower's force loop "
            f"changes sign at kf = −1), got {value}"
        )
    return value


def _scalar_kf(kf: ArrayLike) -> float:
    """The follower gain as a scalar > −1, or a :class:`GainError`."""
    kf_arr = as_array(kf, "kf")
    value = _kf_if_scalar(kf_arr)
    if value is None:
        raise GainError(
            f"kf must be a scalar here, got shape {kf_arr.shape}. A matrix kf keeps eq 20 only "
            f"when D2 is constant and (I + kf)⁻¹ D2 is symmetric positive definite; use "
            f"point_lyapunov (which sees D2) or follower_metric for that case"
        )
    return value


def follower_metric(kf: ArrayLike, mass_follower: ArrayLike) -> FloatArray:
    """The follower's kinetic weight ``(I + kf)⁻¹ D2`` of eq 14, checked.

    For a scalar ``kf > −1`` (or a multiple of the identity) this is ``D2 / (kf + 1)``,
    and ``D2`` may vary with the configuration (shape ``(..., n, n)``). A matrix ``kf``
    keeps eq 20 only if

    - D2 is constant (then H2 = 0 in the point model), because
      ``(I + kf)⁻¹ (Ḋ2 − 2 H2)`` is skew-symmetric for every skew ``Ḋ2 − 2 H2`` only when
      ``I + kf`` is a multiple of the identity; and
    - ``M = (I + kf)⁻¹ D2`` is symmetric positive definite, so that ``½ ẋ2ᵀ M ẋ2`` is a
      kinetic-energy-like term whose derivative along eq 13 is ``−ẋ2ᵀ e_f``.

    Args:
        kf: the follower's force gain [-], a scalar or an ``(n, n)`` matrix.
        mass_follower: D2 [kg], ``(n, n)``, or one matrix per sample ``(..., n, n)``
            (a positive scalar is a 1×1 mass unless ``kf`` is an ``(n, n)`` matrix).

    Returns:
        ``M`` with the shape of the mass matrix.

    Raises:
        GainError: ``kf`` breaks the proof (see above), or ``kf ≤ −1``.
    """
    mass_arr = as_array(mass_follower, "mass_follower")
    kf_arr = as_array(kf, "kf")
    size = kf_arr.shape[0] if kf_arr.ndim == 2 else 1
    if mass_arr.ndim >= 2:
        size = mass_arr.shape[-1]
    mass = _mass(mass_arr, size, mass_arr.shape[:-2], "mass_follower")
    scalar = _kf_if_scalar(kf_arr)
    if scalar is not None:
        return mass / (1.0 + scalar)
    if kf_arr.shape != (size, size):
        raise ShapeError(f"kf must be a scalar or a ({size}, {size}) matrix, got {kf_arr.shape}")
    if mass.ndim > 2:
        raise GainError(
            "kf must be a scalar when D2 varies with the configuration: the proof needs "
            "(I + kf)⁻¹ (Ḋ2 − 2 H2) to be skew-symmetric, which holds for every skew matrix "
            "only if I + kf is a multiple of the identity. Valid: a scalar kf > −1, or a matrix "
            "kf with a constant D2 and (I + kf)⁻¹ D2 symmetric positive definite"
        )
    try:
        metric = np.linalg.solve(np.eye(size) + kf_arr, mass)
    except np.linalg.LinAlgError:
        raise GainError("I + kf must be invertible (kf has an eigenvalue −1)") from None
    try:
        return spd(metric, size, "(I + kf)⁻¹ D2")
    except NotPositiveDefiniteError as exc:
        raise GainError(
            f"a matrix kf keeps eq 20 only if (I + kf)⁻¹ D2 is symmetric positive definite: {exc}"
        ) from None


# --- errors of eqs 9–11, 16–18 ---------------------------------------------------------


def force_error(
    position_leader: ArrayLike,
    position_follower: ArrayLike,
    ks: ArrayLike,
    length: ArrayLike,
    desired_force: ArrayLike,
) -> FloatArray:
    """e_f = F_c − F_d with F_c = ks (x2 − x1 − L) (eqs 11, 17 with L).

    Args:
        position_leader: x1 [m], ``(n,)`` or ``(..., n)``.
        position_follower: x2 [m], same shape.
        ks: sensor stiffness [N/m], a positive scalar or an SPD ``(n, n)`` matrix.
        length: L [m], ``(n,)`` (a scalar is accepted when n = 1).
        desired_force: F_d [N], ``(n,)`` (tension positive).
    """
    x1 = _task_vectors(position_leader, "position_leader")
    x2 = _task_vectors(position_follower, "position_follower")
    _same_shape(x2, x1, "position_follower", "position_leader")
    size = x1.shape[-1]
    stiffness = _gain(ks, size, "ks")
    offset = _length(length, size)
    force_d = vector(desired_force, size, "desired_force")
    return (x2 - x1 - offset) @ stiffness.T - force_d


def _length(length: ArrayLike, size: int) -> FloatArray:
    arr = as_array(length, "length")
    if arr.ndim == 0 and size == 1:
        return check_finite(arr.reshape(1), "length")
    return vector(arr, size, "length")


def follower_target(
    target_leader: ArrayLike, length: ArrayLike, desired_force: ArrayLike, ks: ArrayLike
) -> FloatArray:
    """x2d = x1d + L + ks⁻¹ F_d, the follower position that eq 16 (with L) implies.

    This is the only follower target the closed loop can reach: its one equilibrium has
    e1 = 0 and e_f = 0, and then e2 = e1 + ks⁻¹ e_f = 0 (eq 18). Measure e2 from it.

    Args:
        target_leader: x1d [m], ``(n,)``.
        length: L [m], ``(n,)`` (a scalar when n = 1).
        desired_force: F_d [N], ``(n,)``.
        ks: sensor stiffness [N/m], a positive scalar or SPD ``(n, n)``.
    """
    target = _task_vectors(target_leader, "target_leader")
    if target.ndim != 1:
        raise ShapeError(f"target_leader must be one vector (n,), got shape {target.shape}")
    size = target.shape[0]
    stiffness = _gain(ks, size, "ks")
    force_d = vector(desired_force, size, "desired_force")
    return target + _length(length, size) + np.linalg.solve(stiffness, force_d)


# --- V (eq 14) ---------------------------------------------------------------------------


@dataclass(frozen=True)
class LyapunovTerms:
    """The four terms of eq 14, per sample [J]; their sum is V.

    Attributes:
        kinetic_leader: ½ q̇1ᵀ D1 q̇1 (= ½ ė1ᵀ D1 ė1).
        potential_leader: ½ e1ᵀ kp e1.
        kinetic_follower: ½ (kf+1)⁻¹ q̇2ᵀ D2 q̇2, already scaled by (kf+1)⁻¹.
        sensor: ½ e_fᵀ ks⁻¹ e_f, the spring energy of the force error.
    """

    kinetic_leader: FloatArray | float
    potential_leader: FloatArray | float
    kinetic_follower: FloatArray | float
    sensor: FloatArray | float

    @property
    def total(self) -> FloatArray | float:
        """V of eq 14 [J]."""
        total = (
            np.asarray(self.kinetic_leader)
            + np.asarray(self.potential_leader)
            + np.asarray(self.kinetic_follower)
            + np.asarray(self.sensor)
        )
        return _as_output(total)

    def as_dict(self) -> dict[str, FloatArray | float]:
        """The terms and their total, by name (for logs and plots)."""
        return {
            "kinetic_leader": self.kinetic_leader,
            "potential_leader": self.potential_leader,
            "kinetic_follower": self.kinetic_follower,
            "sensor": self.sensor,
            "total": self.total,
        }


def kinetic_energy(velocity: ArrayLike, mass: ArrayLike) -> FloatArray | float:
    """½ vᵀ M v per sample [J].

    Args:
        velocity: q̇ (joint space) or ẋ (point model), ``(n,)`` or ``(..., n)``.
        mass: the matching SPD mass matrix: a positive scalar, ``(n, n)`` (constant) or one
            matrix per sample ``(..., n, n)`` (configuration-dependent, D(q)).
    """
    v = _task_vectors(velocity, "velocity")
    weight = _mass(mass, v.shape[-1], v.shape[:-1], "mass")
    return _as_output(0.5 * _quadratic(v, weight))


def lyapunov_terms(
    kinetic_leader: ArrayLike,
    kinetic_follower: ArrayLike,
    e1: ArrayLike,
    ef: ArrayLike,
    kp: ArrayLike,
    kf: ArrayLike,
    ks: ArrayLike,
) -> LyapunovTerms:
    """The terms of V (eq 14) from the arms' kinetic energies.

    Args:
        kinetic_leader: ½ q̇1ᵀ D1(q1) q̇1 [J], one value per sample (shape ``e1.shape[:-1]``).
        kinetic_follower: ½ q̇2ᵀ D2(q2) q̇2 [J], unscaled (this function applies (kf+1)⁻¹).
        e1: leader position error x1 − x1d [m] (eq 9), ``(n,)`` or ``(..., n)``.
        ef: force error F_c − F_d [N] (eq 11), same shape as ``e1``.
        kp: leader position gain [N/m], a positive scalar or SPD ``(n, n)``.
        kf: follower force gain [-], a scalar > −1 (a matrix needs D2: use
            :func:`point_lyapunov`).
        ks: sensor stiffness [N/m], a positive scalar or SPD ``(n, n)``.

    Raises:
        ShapeError, NonFiniteError, NotPositiveDefiniteError, GainError, InputError
        (a negative kinetic energy).
    """
    err1 = _task_vectors(e1, "e1")
    errf = _task_vectors(ef, "ef")
    _same_shape(errf, err1, "ef", "e1")
    size, batch = err1.shape[-1], err1.shape[:-1]
    kin1 = _nonnegative(_per_sample(kinetic_leader, batch, "kinetic_leader"), "kinetic_leader")
    kin2 = _nonnegative(
        _per_sample(kinetic_follower, batch, "kinetic_follower"), "kinetic_follower"
    )
    gain_p = _gain(kp, size, "kp")
    stiffness = _gain(ks, size, "ks")
    scale = 1.0 / (1.0 + _scalar_kf(kf))
    return LyapunovTerms(
        kinetic_leader=_as_output(kin1),
        potential_leader=_as_output(0.5 * _quadratic(err1, gain_p)),
        kinetic_follower=_as_output(scale * kin2),
        sensor=_as_output(0.5 * _quadratic_inverse(errf, stiffness)),
    )


def lyapunov(
    kinetic_leader: ArrayLike,
    kinetic_follower: ArrayLike,
    e1: ArrayLike,
    ef: ArrayLike,
    kp: ArrayLike,
    kf: ArrayLike,
    ks: ArrayLike,
) -> FloatArray | float:
    """V of eq 14 [J] in its joint-space kinetic-energy form; see :func:`lyapunov_terms`.

    Returns a float for a single state and an array ``e1.shape[:-1]`` for a trajectory.
    """
    return lyapunov_terms(kinetic_leader, kinetic_follower, e1, ef, kp, kf, ks).total


def point_lyapunov(
    position_leader: ArrayLike,
    velocity_leader: ArrayLike,
    position_follower: ArrayLike,
    velocity_follower: ArrayLike,
    *,
    mass_leader: ArrayLike,
    mass_follower: ArrayLike,
    kp: ArrayLike,
    kf: ArrayLike,
    ks: ArrayLike,
    target_leader: ArrayLike,
    length: ArrayLike,
    desired_force: ArrayLike,
) -> LyapunovTerms:
    """The terms of V (eq 14) for the paper's point model (eqs 7–8), from its states.

    ė1 = ẋ1, ė2 = ẋ2 (the targets are constant), e1 = x1 − x1d, and
    e_f = ks (x2 − x1 − L) − F_d. Here a matrix ``kf`` is accepted where the proof holds
    (constant D2 and (I + kf)⁻¹ D2 SPD, see :func:`follower_metric`).

    Args:
        position_leader, velocity_leader: x1 [m], ẋ1 [m/s], ``(n,)`` or ``(..., n)``.
        position_follower, velocity_follower: x2 [m], ẋ2 [m/s], same shape.
        mass_leader, mass_follower: D1, D2 [kg]: positive scalars, ``(n, n)``, or one
            matrix per sample ``(..., n, n)`` when D depends on the configuration.
        kp: leader position gain [N/m]; kf: follower force gain [-]; ks: sensor stiffness
            [N/m] (scalars or matrices, as in :func:`lyapunov_terms`).
        target_leader: x1d [m], ``(n,)``.
        length: L [m], ``(n,)``.
        desired_force: F_d [N], ``(n,)``.
    """
    x1 = _task_vectors(position_leader, "position_leader")
    v1 = _task_vectors(velocity_leader, "velocity_leader")
    x2 = _task_vectors(position_follower, "position_follower")
    v2 = _task_vectors(velocity_follower, "velocity_follower")
    for arr, name in ((v1, "velocity_leader"), (x2, "position_follower")):
        _same_shape(arr, x1, name, "position_leader")
    _same_shape(v2, x1, "velocity_follower", "position_leader")
    size, batch = x1.shape[-1], x1.shape[:-1]
    mass1 = _mass(mass_leader, size, batch, "mass_leader")
    metric = follower_metric(kf, _mass(mass_follower, size, batch, "mass_follower"))
    target = vector(target_leader, size, "target_leader")
    err1 = x1 - target
    errf = force_error(x1, x2, ks, length, desired_force)
    gain_p = _gain(kp, size, "kp")
    stiffness = _gain(ks, size, "ks")
    return LyapunovTerms(
        kinetic_leader=_as_output(0.5 * _quadratic(v1, mass1)),
        potential_leader=_as_output(0.5 * _quadratic(err1, gain_p)),
        kinetic_follower=_as_output(0.5 * _quadratic(v2, metric)),
        sensor=_as_output(0.5 * _quadratic_inverse(errf, stiffness)),
    )


# --- V̇ (eqs 15–20) ------------------------------------------------------------------------


def damping_power(
    velocity: ArrayLike, damping: ArrayLike, *, scale: float = 1.0
) -> FloatArray | float:
    """scale · vᵀ c v per sample [W]: the power a damping term ``−c v`` removes.

    Only the symmetric part of ``c`` dissipates; it must be positive semi-definite.

    Args:
        velocity: ``(n,)`` or ``(..., n)``.
        damping: c, a scalar ≥ 0, ``(n, n)`` or one matrix per sample ``(..., n, n)``.
        scale: a factor ≥ 0 (e.g. (kf+1)⁻¹ for a follower term).
    """
    v = _task_vectors(velocity, "velocity")
    factor = float(scale)
    if not np.isfinite(factor) or factor < 0.0:
        raise InputError(f"scale must be finite and ≥ 0, got {scale}")
    size = v.shape[-1]
    arr = check_finite(as_array(damping, "damping"), "damping")
    if arr.ndim == 0:
        if float(arr) < 0.0:
            raise InputError(f"damping must be ≥ 0, got {float(arr)}")
        weight = float(arr) * np.eye(size)
    elif arr.shape == (size, size) or arr.shape == (*v.shape[:-1], size, size):
        weight = arr
    else:
        raise ShapeError(
            f"damping must be a scalar, ({size}, {size}) or {(*v.shape[:-1], size, size)}, got "
            f"{arr.shape}"
        )
    symmetric = 0.5 * (weight + np.swapaxes(weight, -1, -2))
    lowest = float(np.linalg.eigvalsh(symmetric).min())
    if lowest < -_ROUNDOFF * max(1.0, float(np.abs(symmetric).max())):
        raise NotPositiveDefiniteError(
            f"damping must be positive semi-definite (its symmetric part has eigenvalue "
            f"{lowest:.3g}); a negative damping adds energy and breaks V̇ ≤ 0"
        )
    return _as_output(factor * _quadratic(v, weight))


def follower_damping_power(
    velocity_follower: ArrayLike, damping: ArrayLike, kf: ArrayLike
) -> FloatArray | float:
    """ė2ᵀ (I + kf)⁻¹ c ė2 [W]: the dissipation of the optional follower damping.

    With the follower's closed loop ``D2 ë2 + H2 ė2 + c ė2 = −(I + kf) e_f`` (the law
    ``T2 = J2ᵀ[kf(F_d − F_c) + F_d − c ẋ2] + G2``), eq 13 gains ``(I + kf)⁻¹ c ė2`` and
    V̇ gains ``−ė2ᵀ (I + kf)⁻¹ c ė2 ≤ 0`` (``docs/stability.md``); for a scalar kf that is
    ``−(kf+1)⁻¹ ė2ᵀ c ė2``. Pass the result to :func:`predicted_vdot` as a dissipation.

    Args:
        velocity_follower: ė2 = ẋ2 [m/s], ``(n,)`` or ``(..., n)``.
        damping: c [N s/m], a scalar ≥ 0 or ``(n, n)``.
        kf: the follower's force gain, a scalar > −1 or an ``(n, n)`` matrix (then the
            symmetric part of ``(I + kf)⁻¹ c`` must be positive semi-definite).
    """
    kf_arr = as_array(kf, "kf")
    scalar = _kf_if_scalar(kf_arr)
    if scalar is not None:
        return damping_power(velocity_follower, damping, scale=1.0 / (1.0 + scalar))
    size = kf_arr.shape[0]
    c = check_finite(as_array(damping, "damping"), "damping")
    c_matrix = float(c) * np.eye(size) if c.ndim == 0 else matrix(c, size, size, "damping")
    try:
        weighted = np.linalg.solve(np.eye(size) + matrix(kf_arr, size, size, "kf"), c_matrix)
    except np.linalg.LinAlgError:
        raise GainError("I + kf must be invertible (kf has an eigenvalue −1)") from None
    return damping_power(velocity_follower, weighted)


def null_space_damping_power(
    joint_velocity: ArrayLike, projector: ArrayLike, gain: ArrayLike, *, scale: float = 1.0
) -> FloatArray | float:
    """scale · (N q̇)ᵀ k_null (N q̇) [W]: the dissipation of null-space joint damping.

    A redundant arm's torque ``τ_null = −Nᵀ k_null N q̇`` (N a null-space projector of its
    task Jacobian) does no work on the task but removes ``q̇ᵀ Nᵀ k_null N q̇`` from the
    arm's kinetic energy. For the follower pass ``scale = (kf+1)⁻¹`` (its kinetic energy
    is weighted by (kf+1)⁻¹ in eq 14).

    Args:
        joint_velocity: q̇ [rad/s], ``(m,)`` or ``(..., m)``.
        projector: N, ``(m, m)`` or one per sample ``(..., m, m)``.
        gain: k_null [N m s/rad], a scalar ≥ 0 or ``(m, m)`` PSD.
    """
    qd = _task_vectors(joint_velocity, "joint_velocity")
    size = qd.shape[-1]
    proj = batched(projector, (size, size), "projector")
    if proj.ndim > 2 and proj.shape[:-2] != qd.shape[:-1]:
        raise ShapeError(
            f"projector must be ({size}, {size}) or {(*qd.shape[:-1], size, size)}, "
            f"got {proj.shape}"
        )
    projected = np.einsum("...ij,...j->...i", proj, qd)
    return damping_power(projected, gain, scale=scale)


def predicted_vdot(
    velocity_leader: ArrayLike, kv: ArrayLike, *, dissipation: Sequence[ArrayLike] = ()
) -> FloatArray | float:
    """V̇ predicted by eq 20, V̇ = −ė1ᵀ kv ė1, minus any extra dissipated powers [W].

    Args:
        velocity_leader: ė1 = ẋ1 [m/s], the leader's task velocity, ``(n,)`` or ``(..., n)``.
        kv: leader velocity gain [N s/m], a positive scalar or SPD ``(n, n)``.
        dissipation: powers ≥ 0 [W], one value per sample each, that extra damping removes
            (see :func:`follower_damping_power`, :func:`null_space_damping_power`,
            :func:`damping_power`).
    """
    v1 = _task_vectors(velocity_leader, "velocity_leader")
    gain_v = _gain(kv, v1.shape[-1], "kv")
    vdot = -_quadratic(v1, gain_v)
    for index, power in enumerate(dissipation):
        name = f"dissipation[{index}]"
        vdot = vdot - _nonnegative(_per_sample(power, v1.shape[:-1], name), name)
    return _as_output(vdot)


def numeric_vdot(time: ArrayLike, lyapunov_values: ArrayLike) -> FloatArray:
    """dV/dt along a sampled trajectory [W], by finite differences.

    Interior samples use :func:`numpy.gradient`'s second-order formula, which is exact
    for quadratics on non-uniform grids; the two end samples use one-sided first-order
    differences. Both are positively weighted sums of the differences between adjacent
    samples, so the result is ≤ 0 (up to round-off) wherever V does not rise from one
    sample to the next: a positive value marks a real rise, not an artefact of the
    formula (a second-order one-sided end formula would report ``V̇(0) > 0`` for a V that
    starts flat, as it does from rest). The converse does not hold: a short rise next to
    a larger fall can average out; :func:`~tandem.stability.certify` therefore checks the
    samples themselves.

    Args:
        time: t [s], ``(T,)`` strictly increasing, T ≥ 2.
        lyapunov_values: V [J], ``(T,)``.
    """
    t = _time(time)
    values = _per_sample(lyapunov_values, t.shape, "lyapunov_values")
    return np.gradient(values, t, edge_order=1)


def _time(time: ArrayLike) -> FloatArray:
    t = check_finite(as_array(time, "time"), "time")
    if t.ndim != 1 or t.size < 2:
        raise ShapeError(f"time must have shape (T,) with T ≥ 2, got {t.shape}")
    if not np.all(np.diff(t) > 0.0):
        raise InputError("time must be strictly increasing")
    return t
