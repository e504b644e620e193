"""The operational-space model of the paper's eq 2, for square and redundant arms.

For a square, non-singular J (as many task directions as joints) eq 2 reads

    D(x) = J⁻ᵀ D J⁻¹,   H(x, ẋ) = J⁻ᵀ (C − D J⁻¹ J̇) J⁻¹,   G(x) = J⁻ᵀ G          (eq 2)

(the paper prints ``J̈⁻¹`` where ``J⁻¹ J̇ J⁻¹`` is meant). For a redundant arm J has no
inverse and the dynamically consistent form takes its place (Khatib):

    Λ = (J D⁻¹ Jᵀ)⁻¹,   J̄ = D⁻¹ Jᵀ Λ,   N = I − J̄ J,
    μ = J̄ᵀ C q̇ − Λ J̇ q̇,   p = J̄ᵀ G,   H(x, ẋ) = J̄ᵀ C J̄ − Λ J̇ J̄.

(μ = H ẋ holds for a square J; for a redundant one μ also carries the null-space
velocity, since J̄ J ≠ I.)

With a square J, J̄ = J⁻¹ and these are exactly eq 2. Near a singularity (the
ratio ρ = σ_min/σ_max of J's extreme singular values below ``singular_threshold``) Λ is
damped,

    Λ = (J D⁻¹ Jᵀ + λ² I)⁻¹,   λ² = max_damping · tr(J D⁻¹ Jᵀ)/m · (1 − (ρ/threshold)²),

so that it stays finite; ``damping`` reports λ² and ``sigma_min`` the measure. The
result is never NaN or infinite for finite inputs.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import scipy.linalg.lapack as lapack
from numpy.typing import NDArray

from tandem._native import kernel
from tandem.errors import InputError

FloatArray = NDArray[np.float64]
_opspace_core = kernel("opspace_core")

SINGULAR_THRESHOLD = 1e-5
"""σ_min(J)/σ_max(J) below which Λ is damped (J mixes metres and radians, so the
threshold is relative). Random configurations of the Panda, UR5 and planar arm fall below
it in well under 0.1 % of draws, and there the exact inverse would already have lost
most of its digits."""
MAX_DAMPING = 1e-6
"""λ² at σ_min = 0, relative to the mean eigenvalue of J D⁻¹ Jᵀ."""
MIN_DAMPING = 1e-12
"""The floor of λ² at a singularity (for task rows that J cannot move at all)."""


class OpSpace(NamedTuple):
    """The operational-space model at one state (eq 2). m is the number of task rows."""

    mass: FloatArray
    """Λ = D(x), the task-space inertia (m×m) [kg, kg m²]."""
    coriolis: FloatArray
    """H(x, ẋ), the task-space Coriolis matrix (m×m)."""
    coriolis_force: FloatArray
    """μ = J̄ᵀ C q̇ − Λ J̇ q̇, the task-space Coriolis and centrifugal force (m)."""
    gravity: FloatArray
    """p = G(x) = J̄ᵀ G, the task-space gravity force (m)."""
    jacobian: FloatArray
    """J, the task rows of the world-aligned end-effector Jacobian (m×nv)."""
    jacobian_inverse: FloatArray
    """J̄ = D⁻¹ Jᵀ Λ, the dynamically consistent inverse (nv×m); J⁻¹ for a square J."""
    nullspace: FloatArray
    """N = I − J̄ J, the dynamically consistent null-space projector (nv×nv)."""
    sigma_min: float
    """The smallest singular value of J: the distance to a singularity (0 when J has more
    task rows than joints)."""
    damping: float
    """λ², the damping added to J D⁻¹ Jᵀ (0 away from singularities)."""

    @property
    def singular(self) -> bool:
        """True when the damped form was used."""
        return self.damping > 0.0


@lru_cache(maxsize=16)
def _eye(n: int) -> FloatArray:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def operational_space(
    jacobian: FloatArray,
    jacobian_dot: FloatArray,
    mass_inverse: FloatArray,
    coriolis: FloatArray,
    qd: FloatArray,
    gravity: FloatArray,
    singular_threshold: float = SINGULAR_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> OpSpace:
    """Eq 2 from the joint-space terms at one state: J and J̇ (task rows, m×n), D⁻¹, C
    (n×n), q̇ and G (n).

    The arrays are trusted: :meth:`tandem.robots.ArmModel.opspace` checks the state and
    builds them, and is the way to call this.
    """
    m, n = jacobian.shape
    if _opspace_core is not None:  # the same algebra in C (None: take the NumPy path)
        lam, h_x, mu, p = np.empty((m, m)), np.empty((m, m)), np.empty(m), np.empty(m)
        jbar, nullspace = np.empty((n, m)), np.empty((n, n))
        core = _opspace_core(
            jacobian, mass_inverse, coriolis, jacobian_dot, qd, gravity, singular_threshold,
            max_damping, lam, h_x, mu, p, jbar, nullspace,
        )  # fmt: skip
        if core is not None:
            return OpSpace(lam, h_x, mu, p, jacobian, jbar, nullspace, core[0], core[1])
    return _operational_space_numpy(
        jacobian, jacobian_dot, mass_inverse, coriolis, qd, gravity, singular_threshold, max_damping
    )


def _operational_space_numpy(
    jac: FloatArray,
    jdot: FloatArray,
    mass_inv: FloatArray,
    coriolis: FloatArray,
    qd: FloatArray,
    gravity: FloatArray,
    singular_threshold: float,
    max_damping: float,
) -> OpSpace:
    m, n = jac.shape
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
        jm = jac.dot(mass_inv)  # J D⁻¹
        lam_inv = jm.dot(jac.T)  # Λ⁻¹ = J D⁻¹ Jᵀ
        # σ(J)², ascending (positional arguments: f2py is faster)
        sv2 = lapack.dsyevd(jac.dot(jac.T), 0)[0]
        sigma_min = math.sqrt(max(float(sv2[0]), 0.0)) if m <= n else 0.0
        sigma_max = math.sqrt(max(float(sv2[-1]), 0.0))
        if m <= n and sigma_min < 1e-3 * sigma_max:
            # eig(J Jᵀ) has lost the small singular values' digits: recompute them from J
            sv = np.linalg.svd(jac, compute_uv=False)
            sigma_min, sigma_max = float(sv[-1]), float(sv[0])
        relative = sigma_min / sigma_max if sigma_max > 0.0 else 0.0
        damping = 0.0
        if relative < singular_threshold:
            ratio = relative / singular_threshold
            scale = max(max_damping * float(np.trace(lam_inv)) / m, MIN_DAMPING)
            damping = scale * (1.0 - ratio * ratio)
            lam_inv = lam_inv + damping * _eye(m)
        _, lam, info = lapack.dposv(lam_inv, _eye(m))  # Cholesky solve: symmetric to rounding
        if info != 0:  # only reachable with damping disabled
            lam = np.linalg.pinv(lam_inv, hermitian=True)
        jbar = jm.T.dot(lam)  # J̄ = D⁻¹ Jᵀ Λ
        nullspace = _eye(n) - jbar.dot(jac)
        k = jbar.T.dot(coriolis) - lam.dot(jdot)  # J̄ᵀ C − Λ J̇, so H = k J̄ and μ = k q̇
        h_x = k.dot(jbar)
        mu = k.dot(qd)
        p = jbar.T.dot(gravity)
        finite = math.isfinite(lam.sum() + h_x.sum() + mu.sum() + p.sum() + nullspace.sum())
    if not finite:
        raise InputError(
            "opspace: the inputs are finite but so large that the result overflows; "
            "check their units and magnitudes"
        )
    return OpSpace(lam, h_x, mu, p, jac, jbar, nullspace, sigma_min, damping)
