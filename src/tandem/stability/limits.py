"""Limits of the claim "always stable": where eqs 7–8 stop describing the robots.

The paper's proof (eqs 14–20) holds for the idealised loop of eqs 7–8. This module
computes, for the 1-D point model, exactly how far each idealisation can be pushed
before stability or accuracy is lost:

(a) **kf ≤ −1** — the eigenvalues of the linear closed loop as kf crosses −1
    (:func:`critical_kf`, :func:`kf_sweep`);
(b) **a delay τ in the force measurement** — the follower uses F_c(t − τ) while the
    spring acts at once; the delay margin of the characteristic quasi-polynomial
    ``χ(s) = a(s) + b(s) e^{−sτ}`` (:func:`delay_margin`);
(c) **a sampled controller** (zero-order hold, period dt) on a continuous plant with the
    sensor spring — the largest stiffness before the spectral radius of the discrete
    closed loop reaches 1 (:func:`discrete_stiffness_margin`);
(d) **gravity compensation with a wrong payload** — a constant unmodelled force per arm:
    the loop stays stable but converges to a biased point (:func:`payload_offset`).

The model, in deviations from the equilibrium (e1 = x1 − x1d, e2 = x2 − x2d with x2d of
eq 16, e_f = ks (e2 − e1))::

    m1 ë1 + kv ė1 + kp e1 − e_f = w1                     (eq 7 / 12)
    m2 ë2 + c ė2 + (kf + 1) e_f = w2                     (eq 8 / 13, c: optional damping)

w1 = w2 = 0 except in (d). The model and its matrices are :mod:`tandem.stability.loop`
(re-exported here); :func:`margins` gathers (a)–(d) in a JSON-serialisable dict, and
:func:`tandem.stability.limits_figure.plot_limits` draws them. Reproduce the numbers in
``docs/stability.md`` with ``python -m tandem.stability``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import (
    FloatArray,
    as_array,
    check_finite,
    count,
    finite_result,
    positive,
    scalar,
    spd,
)
from tandem.control.gains import kf_matrix, scalar_kf
from tandem.errors import InputError
from tandem.stability.loop import (
    LinearLoop,
    closed_loop_matrix,
    critical_kf,
    discrete_closed_loop,
    kf_sweep,
    overflow,
    spectral_abscissa,
    spectral_radius,
)

__all__ = [
    "DelayMargin",
    "LinearLoop",
    "PayloadOffset",
    "StiffnessMargin",
    "characteristic_quasipolynomial",
    "closed_loop_matrix",
    "critical_kf",
    "delay_margin",
    "discrete_closed_loop",
    "discrete_stiffness_margin",
    "kf_sweep",
    "margins",
    "payload_offset",
    "spectral_abscissa",
    "spectral_radius",
    "wrong_payload_forces",
]


# --- (b) delay ------------------------------------------------------------------------


@dataclass(frozen=True)
class DelayMargin:
    """The smallest force-measurement delay that makes the loop unstable.

    Attributes:
        delay: τ* [s]; ``inf`` when the loop is stable for every delay.
        frequency: ω* [rad/s] of the root that crosses the imaginary axis at τ* (``nan``
            for ``inf``).
        kf_delay_independent: the |kf| below which every delay is tolerated, for these
            masses and gains: min over ω of |a(jω)| / (ks |P0(jω)|).
    """

    delay: float
    frequency: float
    kf_delay_independent: float


def characteristic_quasipolynomial(loop: LinearLoop) -> tuple[FloatArray, FloatArray]:
    """(a, b), polynomial coefficients (highest power first) with χ(s) = a(s) + b(s) e^{−sτ}.

    The follower's law uses the delayed reading F_c(t − τ); the spring, the leader and the
    follower's own damping act without delay. With P0 = m1 s² + kv s + kp::

        a(s) = (m2 s² + c s)(P0 + ks) + ks P0,     b(s) = kf ks P0.

    For τ = 0, χ(s) is the characteristic polynomial of :func:`closed_loop_matrix` times
    m1 m2.
    """
    p0 = np.array([loop.mass_leader, loop.kv, loop.kp])
    p1 = np.polyadd(p0, [loop.ks])
    follower = np.array([loop.mass_follower, loop.follower_damping, 0.0])
    a = np.polyadd(np.polymul(follower, p1), loop.ks * p0)
    b = loop.kf * loop.ks * p0
    return np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)


def _on_imaginary_axis(coefficients: FloatArray) -> np.ndarray:
    """The coefficients of p(jω) as a polynomial in ω (highest first, complex)."""
    degree = coefficients.size - 1
    return np.array([c * (1j) ** (degree - i) for i, c in enumerate(coefficients)])


def _crossings(a: FloatArray, b: FloatArray) -> list[float]:
    """The frequencies ω > 0 where |a(jω)| = |b(jω)| (real roots of a polynomial)."""
    aw, bw = _on_imaginary_axis(a), _on_imaginary_axis(b)
    with np.errstate(all="ignore"):
        magnitude = np.polysub(np.polymul(aw, np.conj(aw)), np.polymul(bw, np.conj(bw))).real
    if not np.isfinite(magnitude).all():
        raise overflow("delay_margin")
    return [
        float(root.real)
        for root in np.roots(magnitude)
        if root.real > 1e-9 and abs(root.imag) <= 1e-7 * max(1.0, abs(root))
    ]


def _delay_independent_kf(loop: LinearLoop) -> float:
    """The largest |kf| with no crossing frequency (bisection on the root test)."""
    a, unit_b = characteristic_quasipolynomial(loop.replace(kf=1.0))
    lower, upper = 0.0, 1.0
    while not _crossings(a, upper * unit_b):
        lower, upper = upper, 2.0 * upper
        if upper > 1e12:
            return math.inf
    while upper - lower > 1e-10 * upper:
        middle = 0.5 * (lower + upper)
        if _crossings(a, middle * unit_b):
            upper = middle
        else:
            lower = middle
    return lower


def delay_margin(loop: LinearLoop) -> DelayMargin:
    """The delay margin τ* of the force measurement (exact, by the frequency sweep).

    A root of χ(s) = a(s) + b(s) e^{−sτ} can reach the imaginary axis s = jω only where
    |a(jω)| = |b(jω)|, the real roots of a polynomial in ω; there e^{−jωτ} = −a/b fixes
    the delays τ = (−arg(−a/b) mod 2π)/ω + 2πk/ω. All roots start in the left half-plane
    (τ = 0, kf > −1), and χ is of retarded type, so the loop first loses stability at the
    smallest such τ. No crossing frequency means stability for every delay: that is the
    case for |kf| < ``kf_delay_independent`` (the delayed term is then weaker than the
    rest at every frequency).

    Returns:
        :class:`DelayMargin`; ``delay = 0`` when the loop is unstable without delay.
    """
    independent = _delay_independent_kf(loop)
    if spectral_abscissa(loop) >= 0.0:
        return DelayMargin(0.0, math.nan, independent)
    a, b = characteristic_quasipolynomial(loop)
    best = DelayMargin(math.inf, math.nan, independent)
    if not np.any(b):
        return best
    for omega in _crossings(a, b):
        ratio = -np.polyval(a, 1j * omega) / np.polyval(b, 1j * omega)
        delay = float((-np.angle(ratio)) % (2.0 * math.pi) / omega)
        if delay < best.delay:
            best = DelayMargin(delay, omega, independent)
    return best


# --- (c) sampled controller -------------------------------------------------------------

MAX_POINTS = 100_000
"""The most stiffness values :func:`discrete_stiffness_margin` scans."""


@dataclass(frozen=True)
class StiffnessMargin:
    """How much stiffer the sensor may get before a sampled controller goes unstable.

    Attributes:
        ks: ks* [N/m], the first stiffness above the loop's own at which the spectral
            radius reaches 1; ``0`` if the loop's own ks is already unstable, ``inf`` if
            none is found up to the search limit.
        dimensionless: ks*·dt²/μ with μ the reduced mass (= (ω dt)² of the bare spring
            mode).
        stiffness_time: ks*·dt [N s/m]. With the gains fixed this is what stays constant
            as dt changes (the sampled force loop acts like a delay of about dt/2, whose
            destabilising effect grows with kf·ks·dt and is opposed by the damping kv).
        control_dt: the sample time dt [s].
    """

    ks: float
    dimensionless: float
    stiffness_time: float
    control_dt: float


def discrete_stiffness_margin(
    loop: LinearLoop,
    control_dt: float,
    *,
    highest: float = 1e2,
    points: int = 300,
    tolerance: float = 1e-9,
) -> StiffnessMargin:
    """The sensor stiffness ks* ≥ loop.ks at which a sampled controller goes unstable.

    Scans ks·dt²/μ from the loop's own value up to ``highest`` (log-spaced, ``points``
    values) and bisects the first bracket where the spectral radius of
    :func:`discrete_closed_loop` crosses 1. The stable set need not be an interval
    (aliasing can make a very stiff spring look soft again, and for |kf| ≥ 1 a very soft
    one is unstable too); the first crossing above the given ks is the margin.

    Returns:
        :class:`StiffnessMargin`.
    """
    dt = positive(control_dt, "control_dt")
    top = positive(highest, "highest")
    width = positive(tolerance, "tolerance")
    points = count(points, "points", 2, MAX_POINTS)
    square = dt * dt
    scale = loop.reduced_mass / square if square > 0.0 else math.inf  # ks = kappa · scale
    if not 0.0 < scale < math.inf:
        raise InputError(
            f"control_dt = {dt:g} s is too large or too small for this loop (ks·dt²/μ "
            "overflows); check its units"
        )

    def unstable(kappa: float) -> bool:
        return spectral_radius(loop.replace(ks=kappa * scale), dt) >= 1.0

    def result(kappa: float) -> StiffnessMargin:
        return StiffnessMargin(kappa * scale, kappa, kappa * scale * dt, dt)

    start = loop.ks / scale
    if unstable(start):
        return result(0.0)
    if start >= top:
        return result(math.inf)
    previous = start
    for kappa in np.geomspace(start, top, points)[1:]:
        if unstable(float(kappa)):
            lower, upper = previous, float(kappa)
            while upper - lower > width * upper:
                middle = math.sqrt(lower * upper)
                if not lower < middle < upper:  # the bracket is as narrow as floats get
                    break
                if unstable(middle):
                    upper = middle
                else:
                    lower = middle
            return result(upper)
        previous = float(kappa)
    return result(math.inf)


# --- (d) wrong payload ----------------------------------------------------------------


@dataclass(frozen=True)
class PayloadOffset:
    """The equilibrium an unmodelled constant force moves the loop to.

    Attributes:
        e1: leader position error x1 − x1d [m] at the new equilibrium.
        ef: force error F_c − F_d [N].
        e2: follower error x2 − x2d [m] (x2d of eq 16).
    """

    e1: FloatArray
    ef: FloatArray
    e2: FloatArray


def wrong_payload_forces(
    payload_mass: float,
    payload_mass_model: float,
    leader_share: float,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
) -> tuple[FloatArray, FloatArray]:
    """The unmodelled forces (w1, w2) [N] of a payload whose mass is modelled wrongly.

    Each arm compensates its share of the modelled payload weight; what is left on arm k
    is its share of (m − m̂)·g: w1 = θ (m − m̂) g, w2 = (1 − θ)(m − m̂) g.

    Args:
        payload_mass: the true mass m [kg] ≥ 0.
        payload_mass_model: the mass m̂ [kg] ≥ 0 the gravity compensation assumes.
        leader_share: θ in [0, 1], the leader's share of the payload (section 3).
        gravity: g [m/s²] in the task coordinates (``(−9.81,)`` for a vertical 1-D axis).
    """
    true_mass = positive(payload_mass, "payload_mass", allow_zero=True)
    model_mass = positive(payload_mass_model, "payload_mass_model", allow_zero=True)
    share = scalar(leader_share, "leader_share")
    if not 0.0 <= share <= 1.0:
        raise InputError(f"leader_share must be in [0, 1], got {leader_share}")
    g = check_finite(as_array(gravity, "gravity"), "gravity")
    if g.ndim != 1:
        raise InputError(f"gravity must be a vector, got shape {g.shape}")
    excess = (true_mass - model_mass) * g
    return share * excess, (1.0 - share) * excess


def payload_offset(
    kp: ArrayLike,
    kf: ArrayLike,
    ks: ArrayLike,
    force_leader: ArrayLike,
    force_follower: ArrayLike,
) -> PayloadOffset:
    """The steady state of eqs 12–13 with constant unmodelled forces w1, w2 (n-D).

    At rest eq 13 gives (I + kf) e_f = w2 and eq 12 gives kp e1 = e_f + w1, so::

        e_f = (I + kf)⁻¹ w2,   e1 = kp⁻¹ (w1 + e_f),   e2 = e1 + ks⁻¹ e_f.

    The matrix A of the loop does not change, so it stays stable (kf > −1): it converges,
    but to this point, not to e1 = 0, e_f = 0. V of eq 14 (built around the desired
    point) is then not a Lyapunov function: it can rise, and the certificate reports it.

    Args:
        kp: leader position gain [N/m], positive scalar or SPD (n, n).
        kf: follower force gain [-], a scalar > −1 or an (n, n) matrix with I + kf invertible.
        ks: sensor stiffness [N/m], positive scalar or SPD (n, n).
        force_leader: w1 [N], (n,); force_follower: w2 [N], (n,).
    """
    w1 = check_finite(as_array(force_leader, "force_leader"), "force_leader").reshape(-1)
    w2 = check_finite(as_array(force_follower, "force_follower"), "force_follower").reshape(-1)
    size = w1.size
    if w2.size != size:
        raise InputError(
            f"force_follower must have {size} entries like force_leader, got {w2.size}"
        )
    gain_p, stiffness = spd(kp, size, "kp"), spd(ks, size, "ks")
    kf_arr = check_finite(as_array(kf, "kf"), "kf")
    if kf_arr.ndim == 0:  # the one k_f rule (GainError); V is undefined at k_f ≤ −1
        scalar_kf(float(kf_arr), "kf", unproven=None)
    follower_gain = np.eye(size) + kf_matrix(kf_arr, size, "kf")
    try:
        force_error = np.linalg.solve(follower_gain, w2)
    except np.linalg.LinAlgError:
        raise InputError("I + kf must be invertible") from None
    e1 = np.asarray(np.linalg.solve(gain_p, w1 + force_error), dtype=np.float64)
    e2 = np.asarray(e1 + np.linalg.solve(stiffness, force_error), dtype=np.float64)
    return PayloadOffset(e1=e1, ef=np.asarray(force_error, dtype=np.float64), e2=e2)


# --- all of it ----------------------------------------------------------------------------


@finite_result
def margins(
    loop: LinearLoop,
    *,
    control_dt: float,
    payload_mass_error: float = 0.5,
    leader_share: float = 0.5,
    gravity: float = -9.81,
) -> dict[str, float | dict[str, float] | None]:
    """(a)–(d) for one set of parameters, as a JSON-serialisable dict.

    Args:
        loop: the 1-D point model.
        control_dt: the controller's sample time [s] for (c).
        payload_mass_error: m − m̂ [kg] for (d).
        leader_share: θ for (d).
        gravity: g along the task axis [m/s²] for (d) (−9.81: the axis is vertical).

    Keys: ``parameters``; ``spectral_abscissa`` [1/s]; ``kf_critical`` [-];
    ``delay_margin`` [s] and ``delay_crossover_frequency`` [rad/s] (``None`` when the
    loop tolerates every delay); ``kf_delay_independent`` [-]; ``discrete_spectral_radius``
    [-] at this ks; ``discrete_ks_critical`` [N/m], ``discrete_ks_dt2_over_mu`` [-] and
    ``discrete_ks_dt`` [N s/m] (``None`` when no instability is found);
    ``payload_e1_offset`` [m], ``payload_ef_offset`` [N], ``payload_e2_offset`` [m].
    """
    w1, w2 = wrong_payload_forces(payload_mass_error, 0.0, leader_share, (gravity,))
    offset = payload_offset(loop.kp, loop.kf, loop.ks, w1, w2)
    delay = delay_margin(loop)
    stiff = discrete_stiffness_margin(loop, control_dt)

    def finite(value: float) -> float | None:
        return value if math.isfinite(value) else None

    return {
        "parameters": {
            **asdict(loop),
            "control_dt": float(control_dt),
            "payload_mass_error": float(payload_mass_error),
            "leader_share": float(leader_share),
            "gravity": float(gravity),
        },
        "spectral_abscissa": spectral_abscissa(loop),
        "kf_critical": critical_kf(loop),
        "delay_margin": finite(delay.delay),
        "delay_crossover_frequency": finite(delay.frequency),
        "kf_delay_independent": finite(delay.kf_delay_independent),
        "discrete_spectral_radius": spectral_radius(loop, control_dt),
        "discrete_ks_critical": finite(stiff.ks),
        "discrete_ks_dt2_over_mu": finite(stiff.dimensionless),
        "discrete_ks_dt": finite(stiff.stiffness_time),
        "payload_e1_offset": float(offset.e1[0]),
        "payload_ef_offset": float(offset.ef[0]),
        "payload_e2_offset": float(offset.e2[0]),
    }
