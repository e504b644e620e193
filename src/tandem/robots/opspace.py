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
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg.lapack as lapack
from numpy.typing import ArrayLike, NDArray

from tandem import _checks
from tandem._native import kernel
from tandem.errors import InputError

if TYPE_CHECKING:
    from tandem.robots.model import ArmModel

FloatArray = NDArray[np.float64]
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_dsyevd = lapack.dsyevd
_empty = np.empty
_opspace_core = kernel("opspace_core")
_dposv = lapack.dposv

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


def opspace(
    arm: ArmModel,
    q: ArrayLike,
    qd: ArrayLike,
    *,
    rows: Sequence[int] | None = None,
    singular_threshold: float = SINGULAR_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> OpSpace:
    """The operational-space model (eq 2) of ``arm`` at ``(q, q̇)``.

    Args:
        arm: the arm.
        q, qd: its state.
        rows: the Jacobian rows that form the task (default: ``arm.task_rows``).
        singular_threshold: σ_min(J)/σ_max(J) below which Λ is damped.
        max_damping: λ² at σ_min = 0, relative to the mean eigenvalue of J D⁻¹ Jᵀ.
    """
    q, qd = arm._state(q, qd)
    model, data, fid = arm._model, arm._data, arm._frame_id
    coriolis = pin.computeCoriolisMatrix(model, data, q, qd)
    jac = pin.getFrameJacobian(model, data, fid, _LWA)
    jdot = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
    if arm.nv == 1:  # Pinocchio returns a 6×1 matrix as a vector
        jac, jdot = jac.reshape(6, 1), jdot.reshape(6, 1)
    gravity = pin.computeGeneralizedGravity(model, data, q)
    mass_inv = pin.computeMinverse(model, data, q)
    task = arm.task_rows if rows is None else _checks.task_rows(rows, "rows")
    if task != (0, 1, 2, 3, 4, 5):
        jac = jac[task, :]
        jdot = jdot[task, :]
    m = jac.shape[0]

    if _opspace_core is not None:  # the same algebra in C (None: take the NumPy path)
        n = arm.nv
        lam, h_x, mu, p = _empty((m, m)), _empty((m, m)), _empty(m), _empty(m)
        jbar, nullspace = _empty((n, m)), _empty((n, n))
        core = _opspace_core(
            jac, mass_inv, coriolis, jdot, qd, gravity, singular_threshold, max_damping,
            lam, h_x, mu, p, jbar, nullspace,
        )  # fmt: skip
        if core is not None:
            return OpSpace(lam, h_x, mu, p, jac, jbar, nullspace, core[0], core[1])

    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
        jm = jac.dot(mass_inv)  # J D⁻¹
        lam_inv = jm.dot(jac.T)  # Λ⁻¹ = J D⁻¹ Jᵀ
        sv2 = _dsyevd(jac.dot(jac.T), 0)[0]  # σ(J)², ascending (positional args: f2py is faster)
        sigma_min = math.sqrt(max(float(sv2[0]), 0.0)) if m <= arm.nv else 0.0
        sigma_max = math.sqrt(max(float(sv2[-1]), 0.0))
        if m <= arm.nv and sigma_min < 1e-3 * sigma_max:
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
        _, lam, info = _dposv(lam_inv, _eye(m))  # Cholesky solve: symmetric to rounding
        if info != 0:  # only reachable with damping disabled
            lam = np.linalg.pinv(lam_inv, hermitian=True)
        jbar = jm.T.dot(lam)  # J̄ = D⁻¹ Jᵀ Λ
        nullspace = _eye(arm.nv) - jbar.dot(jac)
        k = jbar.T.dot(coriolis) - lam.dot(jdot)  # J̄ᵀ C − Λ J̇, so H = k J̄ and μ = k q̇
        h_x = k.dot(jbar)
        mu = k.dot(qd)
        p = jbar.T.dot(gravity)
    if not math.isfinite(lam.sum() + h_x.sum() + mu.sum() + p.sum() + nullspace.sum()):
        raise InputError(
            "opspace: the inputs are finite but so large that the result overflows; "
            "check their units and magnitudes"
        )
    return OpSpace(lam, h_x, mu, p, jac, jbar, nullspace, sigma_min, damping)
