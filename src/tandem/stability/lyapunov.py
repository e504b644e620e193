"""The Lyapunov function of eq 14 and its derivative (eqs 15–20), over arrays.

Everything here is a pure function of arrays. A *state* is one sample; a *trajectory*
is a stack of samples along a leading time axis. The trailing axis of a vector is the
task-space dimension ``n`` (so a 1-D trajectory has shape ``(T, 1)``), and a per-sample
scalar such as a kinetic energy has the vector's shape without that axis.

The function is evaluated in its joint-space kinetic-energy form::

    V = ½ q̇1ᵀ D1(q1) q̇1 + ½ e1ᵀ kp e1 + ½ (kf+1)⁻¹ q̇2ᵀ D2(q2) q̇2 + ½ e_fᵀ ks⁻¹ e_f

which is eq 14 when the Jacobian is square (``½ q̇ᵀ D(q) q̇ = ½ ẋᵀ D(x) ẋ`` by eq 2) and
stays a valid Lyapunov function for redundant arms. For the paper's point model q̇ = ẋ
and D is the operational-space mass; the targets are constant, so ė1 = ẋ1 and ė2 = ẋ2.

The follower's gain ``kf`` enters V as ``(kf+1)⁻¹``. It must be a scalar > −1 in
general. A matrix ``kf`` keeps the proof valid only when D2 is constant and
``(I + kf)⁻¹ D2`` is symmetric positive definite (see :func:`follower_metric` and
``docs/stability.md``); :func:`point_lyapunov` accepts that case, the energy form
:func:`lyapunov` (which only sees the kinetic energy, not D2) does not. The rules
themselves are :mod:`tandem.control.gains`'; V̇ (eqs 15–20) is :mod:`tandem.stability.vdot`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import (
    FloatArray,
    as_array,
    check_finite,
    finite_result,
    mass_matrices,
    nonnegative,
    per_sample,
    same_shape,
    spd,
    task_vectors,
    vector,
)
from tandem.control import gains
from tandem.errors import GainError, ShapeError
from tandem.stability._quadratic import as_output, quadratic, quadratic_inverse

__all__ = [
    "LyapunovTerms",
    "follower_metric",
    "follower_target",
    "force_error",
    "kinetic_energy",
    "lyapunov",
    "lyapunov_terms",
    "point_lyapunov",
]


# --- gains (the rules themselves are tandem.control.gains') ---------------------------


def _scalar_kf(kf: ArrayLike) -> float:
    """The follower gain as a scalar > −1 (or ``c·I``), or a :class:`GainError`."""
    arr = check_finite(as_array(kf, "kf"), "kf")
    square = arr.ndim == 2 and arr.shape[0] == arr.shape[1] and arr.size > 0
    value = float(arr) if arr.ndim == 0 else gains.scalar_multiple(arr) if square else None
    if value is None:
        raise GainError(
            f"kf must be a scalar here, got shape {arr.shape}. A matrix kf keeps eq 20 only "
            f"when D2 is constant and (I + kf)⁻¹ D2 is symmetric positive definite; use "
            f"point_lyapunov (which sees D2) or follower_metric for that case"
        )
    return gains.scalar_kf(value, "kf", unproven=None)


@finite_result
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
    mass = mass_matrices(mass_arr, size, mass_arr.shape[:-2], "mass_follower")
    return gains.follower_metric(gains.kf_matrix(kf_arr, size), mass)


# --- errors of eqs 9–11, 16–18 ---------------------------------------------------------


@finite_result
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
    x1 = task_vectors(position_leader, "position_leader")
    x2 = task_vectors(position_follower, "position_follower")
    same_shape(x2, x1, "position_follower", "position_leader")
    size = x1.shape[-1]
    stiffness = spd(ks, size, "ks")
    offset = vector(length, size, "length")
    force_d = vector(desired_force, size, "desired_force")
    return (x2 - x1 - offset) @ stiffness.T - force_d


@finite_result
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
    target = task_vectors(target_leader, "target_leader")
    if target.ndim != 1:
        raise ShapeError(f"target_leader must be one vector (n,), got shape {target.shape}")
    size = target.shape[0]
    stiffness = spd(ks, size, "ks")
    force_d = vector(desired_force, size, "desired_force")
    return target + vector(length, size, "length") + np.linalg.solve(stiffness, force_d)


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
        return as_output(total)

    def as_dict(self) -> dict[str, FloatArray | float]:
        """The terms and their total, by name (for logs and plots)."""
        return {
            "kinetic_leader": self.kinetic_leader,
            "potential_leader": self.potential_leader,
            "kinetic_follower": self.kinetic_follower,
            "sensor": self.sensor,
            "total": self.total,
        }


@finite_result
def kinetic_energy(velocity: ArrayLike, mass: ArrayLike) -> FloatArray | float:
    """½ vᵀ M v per sample [J].

    Args:
        velocity: q̇ (joint space) or ẋ (point model), ``(n,)`` or ``(..., n)``.
        mass: the matching SPD mass matrix: a positive scalar, ``(n, n)`` (constant) or one
            matrix per sample ``(..., n, n)`` (configuration-dependent, D(q)).
    """
    v = task_vectors(velocity, "velocity")
    weight = mass_matrices(mass, v.shape[-1], v.shape[:-1], "mass")
    return as_output(0.5 * quadratic(v, weight))


@finite_result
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
    err1 = task_vectors(e1, "e1")
    errf = task_vectors(ef, "ef")
    same_shape(errf, err1, "ef", "e1")
    size, batch = err1.shape[-1], err1.shape[:-1]
    kin1 = nonnegative(per_sample(kinetic_leader, batch, "kinetic_leader"), "kinetic_leader")
    kin2 = nonnegative(per_sample(kinetic_follower, batch, "kinetic_follower"), "kinetic_follower")
    gain_p = spd(kp, size, "kp")
    stiffness = spd(ks, size, "ks")
    scale = 1.0 / (1.0 + _scalar_kf(kf))
    return LyapunovTerms(
        kinetic_leader=as_output(kin1),
        potential_leader=as_output(0.5 * quadratic(err1, gain_p)),
        kinetic_follower=as_output(scale * kin2),
        sensor=as_output(0.5 * quadratic_inverse(errf, stiffness)),
    )


@finite_result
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


@finite_result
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
    x1 = task_vectors(position_leader, "position_leader")
    v1 = task_vectors(velocity_leader, "velocity_leader")
    x2 = task_vectors(position_follower, "position_follower")
    v2 = task_vectors(velocity_follower, "velocity_follower")
    for arr, name in ((v1, "velocity_leader"), (x2, "position_follower")):
        same_shape(arr, x1, name, "position_leader")
    same_shape(v2, x1, "velocity_follower", "position_leader")
    size, batch = x1.shape[-1], x1.shape[:-1]
    mass1 = mass_matrices(mass_leader, size, batch, "mass_leader")
    metric = follower_metric(kf, mass_matrices(mass_follower, size, batch, "mass_follower"))
    target = vector(target_leader, size, "target_leader")
    err1 = x1 - target
    errf = force_error(x1, x2, ks, length, desired_force)
    gain_p = spd(kp, size, "kp")
    stiffness = spd(ks, size, "ks")
    return LyapunovTerms(
        kinetic_leader=as_output(0.5 * quadratic(v1, mass1)),
        potential_leader=as_output(0.5 * quadratic(err1, gain_p)),
        kinetic_follower=as_output(0.5 * quadratic(v2, metric)),
        sensor=as_output(0.5 * quadratic_inverse(errf, stiffness)),
    )
