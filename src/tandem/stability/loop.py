"""The 1-D point model of eqs 7–8 as a linear system, continuous and sampled.

In deviations from the equilibrium (e1 = x1 − x1d, e2 = x2 − x2d with x2d of eq 16,
e_f = ks (e2 − e1))::

    m1 ë1 + kv ė1 + kp e1 − e_f = w1                     (eq 7 / 12)
    m2 ë2 + c ė2 + (kf + 1) e_f = w2                     (eq 8 / 13, c: optional damping)

:class:`LinearLoop` holds the parameters; :func:`closed_loop_matrix` and
:func:`discrete_closed_loop` are its state matrices, continuous and under a zero-order
hold. :mod:`tandem.stability.limits` measures the margins with them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

from tandem._checks import FloatArray, as_array, check_finite, positive, scalar
from tandem.errors import InputError

__all__ = [
    "LinearLoop",
    "closed_loop_matrix",
    "critical_kf",
    "discrete_closed_loop",
    "kf_sweep",
    "spectral_abscissa",
    "spectral_radius",
]


@dataclass(frozen=True)
class _LinearLoopRecord:
    """The checked parameters (built only by :class:`LinearLoop`)."""

    mass_leader: float
    mass_follower: float
    kp: float
    kv: float
    kf: float
    ks: float
    follower_damping: float


class LinearLoop(_LinearLoopRecord):
    """The 1-D point model of eqs 7–8 (its parameters; it does not simulate itself).

    Attributes:
        mass_leader: D1 = m1 [kg] > 0.
        mass_follower: D2 = m2 [kg] > 0.
        kp: leader position gain [N/m] > 0.
        kv: leader velocity gain [N s/m] > 0.
        kf: follower force gain [-]; any finite value (the study crosses −1 on purpose).
        ks: sensor stiffness [N/m] > 0.
        follower_damping: c [N s/m] ≥ 0, the optional follower damping (0: the paper).
    """

    def __init__(
        self,
        mass_leader: float,
        mass_follower: float,
        kp: float,
        kv: float,
        kf: float,
        ks: float,
        follower_damping: float = 0.0,
    ) -> None:
        kf_value = scalar(kf, "kf")
        super().__init__(
            mass_leader=positive(mass_leader, "mass_leader"),
            mass_follower=positive(mass_follower, "mass_follower"),
            kp=positive(kp, "kp"),
            kv=positive(kv, "kv"),
            kf=kf_value,
            ks=positive(ks, "ks"),
            follower_damping=positive(follower_damping, "follower_damping", allow_zero=True),
        )

    def replace(
        self,
        *,
        kf: float | None = None,
        ks: float | None = None,
        follower_damping: float | None = None,
    ) -> LinearLoop:
        """A copy with some parameters changed."""
        return LinearLoop(
            self.mass_leader,
            self.mass_follower,
            self.kp,
            self.kv,
            self.kf if kf is None else kf,
            self.ks if ks is None else ks,
            self.follower_damping if follower_damping is None else follower_damping,
        )

    @property
    def reduced_mass(self) -> float:
        """μ = m1 m2 / (m1 + m2) [kg]: the sensor-spring mode has ω² = ks/μ (kf = 0)."""
        return self.mass_leader * self.mass_follower / (self.mass_leader + self.mass_follower)


def _eigenvalues(matrix: FloatArray, what: str) -> np.ndarray:
    """The eigenvalues of a loop's state matrix, which must be finite: parameters so large
    or so small that it overflows are an :class:`InputError`, not a LinAlgError."""
    if not np.isfinite(matrix).all():
        raise overflow(what)
    with np.errstate(all="ignore"):
        eig = np.linalg.eigvals(matrix)
    if not np.isfinite(eig).all():
        raise overflow(what)
    return eig


def overflow(what: str) -> InputError:
    """The error for a loop whose matrices or polynomials overflow (private to stability)."""
    return InputError(
        f"{what}: the loop's parameters are so large or so small (masses, gains, ks, "
        "control_dt) that its matrices overflow; check their units and magnitudes"
    )


# --- (a) kf ---------------------------------------------------------------------------


def closed_loop_matrix(loop: LinearLoop) -> FloatArray:
    """A of ż = A z for z = [e1, ė1, e2, ė2] (eqs 12–13, 1-D, H = 0)."""
    m1, m2, ks = loop.mass_leader, loop.mass_follower, loop.ks
    gain = loop.kf + 1.0
    with np.errstate(all="ignore"):  # an overflow is refused where the matrix is used
        return np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [-(loop.kp + ks) / m1, -loop.kv / m1, ks / m1, 0.0],
                [0.0, 0.0, 0.0, 1.0],
                [gain * ks / m2, 0.0, -gain * ks / m2, -loop.follower_damping / m2],
            ]
        )


def spectral_abscissa(loop: LinearLoop) -> float:
    """max Re λ(A) [1/s]: < 0 exactly when the continuous loop is asymptotically stable."""
    return float(_eigenvalues(closed_loop_matrix(loop), "spectral_abscissa").real.max())


def kf_sweep(loop: LinearLoop, kf_values: ArrayLike) -> np.ndarray:
    """The eigenvalues of A for each kf, shape ``(len(kf_values), 4)``, sorted by real part."""
    values = check_finite(as_array(kf_values, "kf_values"), "kf_values").reshape(-1)
    out = np.empty((values.size, 4), dtype=complex)
    for index, kf in enumerate(values):
        eig = _eigenvalues(closed_loop_matrix(loop.replace(kf=float(kf))), "kf_sweep")
        out[index] = eig[np.argsort(-eig.real)]
    return out


def critical_kf(loop: LinearLoop, *, lowest: float = -10.0, tolerance: float = 1e-10) -> float:
    """The kf below which the loop is unstable, found by bisection on the eigenvalues.

    LaSalle (``docs/stability.md``) proves stability for every kf > −1, and for kf < −1
    the follower's force loop is positive feedback ((kf+1) ks < 0 is a negative spring);
    this function finds the boundary numerically, without using that argument. At kf = −1
    the follower has no restoring force at all: A has a double eigenvalue 0.

    Args:
        loop: the parameters (its kf must be stable: it is the upper end of the search).
        lowest: an unstable kf below the boundary.
        tolerance: the width of the final bracket.
    """
    upper = loop.kf
    if spectral_abscissa(loop) >= 0.0:
        raise InputError(f"the loop is not stable at kf = {upper}; give a stable kf to start from")
    lower = scalar(lowest, "lowest")
    width = positive(tolerance, "tolerance")
    if spectral_abscissa(loop.replace(kf=lower)) < 0.0:
        raise InputError(f"the loop is still stable at kf = {lower}; give a lower 'lowest'")
    while upper - lower > width:
        middle = 0.5 * (lower + upper)
        if not lower < middle < upper:  # the bracket is as narrow as floats get
            break
        if spectral_abscissa(loop.replace(kf=middle)) < 0.0:
            upper = middle
        else:
            lower = middle
    return 0.5 * (lower + upper)


# --- sampled: a zero-order hold every control_dt ---------------------------------------


def discrete_closed_loop(loop: LinearLoop, control_dt: float) -> FloatArray:
    """Φ_cl = Φ + Γ K: the loop sampled every ``control_dt`` with a zero-order hold.

    The plant is continuous (the sensor spring acts between samples); the controller
    reads x1, ẋ1, F_c (and ẋ2 for the damping) at the samples and holds its forces:
    leader −kp e1 − kv ė1, follower −kf e_f − c ė2 (the constant feed-forwards cancel at
    the equilibrium). Φ, Γ come from the matrix exponential of [[A_p, B_p], [0, 0]]·dt.
    """
    dt = positive(control_dt, "control_dt")
    m1, m2, ks = loop.mass_leader, loop.mass_follower, loop.ks
    plant = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-ks / m1, 0.0, ks / m1, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [ks / m2, 0.0, -ks / m2, 0.0],
        ]
    )
    inputs = np.array([[0.0, 0.0], [1.0 / m1, 0.0], [0.0, 0.0], [0.0, 1.0 / m2]])
    feedback = np.array(
        [
            [-loop.kp, -loop.kv, 0.0, 0.0],
            [loop.kf * ks, 0.0, -loop.kf * ks, -loop.follower_damping],
        ]
    )
    block = np.zeros((6, 6))
    block[:4, :4] = plant
    block[:4, 4:] = inputs
    with np.errstate(all="ignore"):  # an overflow is refused where the matrix is used
        scaled = block * dt
        if not np.isfinite(scaled).all() or not np.isfinite(feedback).all():
            return np.full((4, 4), np.nan)
        sampled = expm(scaled)
        return sampled[:4, :4] + sampled[:4, 4:] @ feedback


def spectral_radius(loop: LinearLoop, control_dt: float) -> float:
    """max |λ(Φ_cl)|: < 1 exactly when the sampled loop is asymptotically stable."""
    eig = _eigenvalues(discrete_closed_loop(loop, control_dt), "spectral_radius")
    return float(np.abs(eig).max())
