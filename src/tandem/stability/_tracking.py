"""The tracking case of eq 14 → eq 20, two arms: a moving reference, with feed-forward.

The targets move: a reference path ``x1d(t)``, ``x2d(t)`` with known ``ẋ_kd``, ``ẍ_kd``
and reference wrenches ``F_d(t)`` with known ``Ḟ_d``. The errors are those of eqs 9–11
against them, ``e_k = x_k − x_kd(t)``, ``e_f = F_c − F_d(t)``. Each arm's law (eqs 3, 4)
adds its reference acceleration through its own task-space model (eq 2), so that the
closed loops of eqs 7, 8 read, gravity compensated::

    D1 ẍ1 + H1 ẋ1 = D1 ẍ1d + H1 ẋ1d − kv ė1 − kp e1 + e_f
    D2 ẍ2 + H2 ẋ2 = D2 ẍ2d + H2 ẋ2d − (kf + 1) e_f − c ė2      (c: optional damping)

Written in the tracking errors, these are eqs 12, 13 exactly; V is eq 14 in the same
errors, and with the sensor (eq 17, ``Ḟ_c = ks(ẋ2 − ẋ1)``) and references that agree with
it (eq 16 along the path, ``Ḟ_d = ks(ẋ2d − ẋ1d)``), eq 19 holds in the tracking errors
and ``V̇ = −ė1ᵀ kv ė1 (− ė2ᵀ (kf+1)⁻¹ c ė2)`` (eq 20). The derivation starts from the
plant in absolute coordinates (``ẍ_k = ë_k + ẍ_kd``), so a missing feed-forward, an
inconsistent reference or a damping on ``ẋ2`` instead of ``ė2`` leaves its residual
(:class:`~tandem.stability.premises.TrackingPremises`).

Two derivations, as for the case at rest: dimension-free on non-commutative symbols
(:class:`~tandem.stability._general.Algebra`), and explicit for n = 1, 2 with the
positions, the references and the sensor written out (eq 19 derived by sympy). Used by
:func:`tandem.stability.proof.derive` (private).
"""

from __future__ import annotations

import sympy as sp

from tandem.stability._explicit import Explicit, follower_gain_terms, zero_entries
from tandem.stability._general import Algebra, pretty, two_arms
from tandem.stability.premises import Premises, TrackingPremises

__all__ = ["TRACKING_STEPS", "tracking_explicit", "tracking_general"]

TRACKING_STEPS = (
    (
        "V",
        "eq 14, tracking",
        "V = eq 14 in the tracking errors e_k = x_k − x_kd(t), e_f = F_c − F_d(t)",
    ),
    ("Vdot", "d/dt eq 14, tracking", "V̇ by the product rule"),
    (
        "closed_loop",
        "eqs 7, 8 + feed-forward",
        "D_k ẍ_k replaced by the plant under eqs 3, 4 with the feed-forward D_k ẍ_kd + H_k ẋ_kd",
    ),
    (
        "error_loop",
        "eqs 12, 13, tracking",
        "the feed-forward cancels the reference: eqs 12, 13 hold in the tracking errors",
    ),
    (
        "eq15",
        "eq 15, tracking",
        "with Ḋk − 2Hk skew: V̇ = −ė1ᵀ kv ė1 + (ė1 − ė2)ᵀ e_f + ė_fᵀ ks⁻¹ e_f",
    ),
    (
        "eq19",
        "eq 19, tracking",
        "with Ḟ_c = ks(ẋ2 − ẋ1) and Ḟ_d = ks(ẋ2d − ẋ1d): ė_f = −ks(ė1 − ė2), eq 15 → eq 20",
    ),
    ("eq20", "eq 20, tracking", "V̇ = −ė1ᵀ kv ė1 ≤ 0 along the motion"),
)


def tracking_general(
    premises: Premises, tracking: TrackingPremises
) -> dict[str, tuple[str, sp.Expr]]:
    """The dimension-free tracking derivation: per step, (expression, residual)."""
    alg = Algebra(premises)
    T = alg.transpose
    e1, e1d, e1dd = alg.vector("e1", "ė1", "ë1")
    _, e2d, e2dd = alg.vector("e2", "ė2", "ë2")
    ef, efd, _ = alg.vector("e_f", "ė_f", "ë_f")
    _, r1d, r1dd = alg.vector("x1d", "ẋ1d", "ẍ1d")
    _, r2d, r2dd = alg.vector("x2d", "ẋ2d", "ẍ2d")
    _, fdd, _ = alg.vector("F_d", "Ḟ_d", "F̈_d")
    m = two_arms(alg)
    ff = 1 if tracking.feed_forward else 0
    damped = premises.follower_damping
    braked = e2d if tracking.damping_on_error else e2d + r2d  # what the damping acts on
    # eqs 7, 8 with the feed-forward, in absolute velocities ẋ_k = ė_k + ẋ_kd
    law1 = ff * (m.d1 * r1dd + m.h1 * r1d) - m.kv * e1d - m.kp * e1 + ef
    law2 = ff * (m.d2 * r2dd + m.h2 * r2d) - m.gain * ef - (m.damping * braked if damped else 0)
    accel1 = m.d1**-1 * (law1 - m.h1 * (e1d + r1d)) - r1dd  # ë1 = ẍ1 − ẍ1d
    accel2 = m.d2**-1 * (law2 - m.h2 * (e2d + r2d)) - r2dd
    closed_check = sp.expand(m.d1 * (accel1 + r1dd) + m.h1 * (e1d + r1d) - law1) + sp.expand(
        m.d2 * (accel2 + r2dd) + m.h2 * (e2d + r2d) - law2
    )
    follower_force = m.damping * e2d if damped else sp.S.Zero
    error_check = sp.expand(m.d1 * accel1 + (m.h1 + m.kv) * e1d + m.kp * e1 - ef) + sp.expand(
        m.d2 * accel2 + m.h2 * e2d + m.gain * ef + follower_force
    )

    def half(row: sp.Expr, mid: sp.Expr, col: sp.Expr) -> sp.Expr:
        return sp.Rational(1, 2) * row * mid * col

    lyap = (
        half(T(e1d), m.d1, e1d)
        + half(T(e1), m.kp, e1)
        + half(T(e2d), m.weight * m.d2, e2d)
        + half(T(ef), m.ks**-1, ef)
    )
    vdot = alg.ddt(lyap)
    substitution = {e1dd: accel1, T(e1dd): T(accel1), e2dd: accel2, T(e2dd): T(accel2)}
    closed = sp.expand(vdot.xreplace(substitution))
    dissipation = -T(e2d) * m.weight * m.damping * e2d if damped else sp.S.Zero
    eq15 = -T(e1d) * m.kv * e1d + (T(e1d) - T(e2d)) * ef + T(efd) * m.ks**-1 * ef + dissipation
    eq20 = -T(e1d) * m.kv * e1d + dissipation
    # eq 17 differentiated, Ḟ_c = ks(ẋ2 − ẋ1), and eq 16 along the path (or a free Ḟ_d)
    reference_rate = m.ks * (r2d - r1d) if tracking.consistent_references else fdd
    rate = m.ks * (e2d + r2d - e1d - r1d) - reference_rate
    relation = {efd: rate, T(efd): T(rate)}
    if premises.force_relation:
        eq15_after = sp.expand(eq15.xreplace(relation))
        closed_after = sp.expand(closed.xreplace(relation))
    else:
        eq15_after, closed_after = eq15, closed
    return {
        "V": (pretty(alg.canonical(lyap)), sp.S.Zero),
        "Vdot": (pretty(alg.canonical(vdot)), sp.S.Zero),
        "closed_loop": (pretty(alg.canonical(closed)), closed_check),
        "error_loop": ("", error_check),
        "eq15": (pretty(alg.canonical(eq15)), alg.canonical(closed - eq15)),
        "eq19": (pretty(alg.canonical(eq15_after)), alg.canonical(eq15_after - eq20)),
        "eq20": (pretty(alg.canonical(eq20)), alg.canonical(closed_after - eq20)),
    }


def tracking_explicit(premises: Premises, tracking: TrackingPremises, size: int) -> dict[str, bool]:
    """The tracking derivation for one explicit dimension: per step, whether it holds.

    Positions ``x_k = e_k + x_kd`` with the reference ``x_kd(t)`` a function of t; with the
    force relation, ``F_c = ks(x2 − x1 − L)`` and (consistent references)
    ``F_d = ks(x2d − x1d − L)``, otherwise ``F_d(t)`` is a free function of t.
    """
    ex = Explicit(premises, size)
    t = ex.t
    sym_i = "symmetric" if premises.symmetric_inertia else "general"
    sym_g = "symmetric" if premises.symmetric_gains else "general"
    e1, e2 = ex.vector("e1"), ex.vector("e2")
    r1, r2 = ex.vector("r1"), ex.vector("r2")
    constant_d2 = premises.constant_follower_inertia
    d1 = ex.varying("D1", sym_i)
    d2 = ex.constant("D2", sym_i) if constant_d2 else ex.varying("D2", sym_i)
    kp, ks, kv = ex.constant("kp", sym_g), ex.constant("ks", sym_g), ex.constant("kv", "general")
    damping = ex.constant("c", "general")
    zero = sp.zeros(size, size)
    if premises.skew_symmetry:
        h1 = (d1.diff(t) - ex.varying("S1", "skew")) / 2
        h2 = zero if constant_d2 else (d2.diff(t) - ex.varying("S2", "skew")) / 2
    else:
        h1 = ex.varying("H1", "general")
        h2 = zero if constant_d2 else ex.varying("H2", "general")
    gain, weight = follower_gain_terms(premises, ex, size, d2)
    length = sp.Matrix([sp.Symbol(f"L_{i}") for i in range(size)])
    x1, x2 = e1 + r1, e2 + r2
    if premises.force_relation:
        sensed = ks * (x2 - x1 - length)  # eq 17 with L
        desired = ks * (r2 - r1 - length) if tracking.consistent_references else ex.vector("Fd")
        ef = sensed - desired
    else:
        ef = ex.vector("ef")
    e1d, e2d, r1d, r2d = e1.diff(t), e2.diff(t), r1.diff(t), r2.diff(t)
    ff = 1 if tracking.feed_forward else 0
    braked = e2d if tracking.damping_on_error else e2d + r2d
    brake = damping * braked if premises.follower_damping else sp.zeros(size, 1)

    def scalar(mat: sp.Matrix) -> sp.Expr:
        return mat[0, 0]

    lyap = sp.Rational(1, 2) * scalar(
        e1d.T * d1 * e1d
        + e1.T * kp * e1
        + e2d.T * weight * d2 * e2d
        + ef.T * ex.inverse(ks, "ks") * ef
    )
    vdot = sp.diff(lyap, t)
    law1 = ff * (d1 * r1.diff(t, 2) + h1 * r1d) - kv * e1d - kp * e1 + ef
    law2 = ff * (d2 * r2.diff(t, 2) + h2 * r2d) - gain * ef - brake
    accel1 = ex.inverse(d1, "D1") * (law1 - h1 * (e1d + r1d)) - r1.diff(t, 2)
    accel2 = ex.inverse(d2, "D2") * (law2 - h2 * (e2d + r2d)) - r2.diff(t, 2)
    substitution = {e1d[i].diff(t): accel1[i] for i in range(size)}
    substitution.update({e2d[i].diff(t): accel2[i] for i in range(size)})
    closed = vdot.xreplace(substitution)
    follower_force = damping * e2d if premises.follower_damping else sp.zeros(size, 1)
    dissipation = -scalar(e2d.T * weight * damping * e2d) if premises.follower_damping else 0
    ks_inverse = ex.inverse(ks, "ks")
    eq15 = (
        -scalar(e1d.T * kv * e1d)
        + scalar((e1d - e2d).T * ef)
        + scalar(ef.diff(t).T * ks_inverse * ef)
        + dissipation
    )
    eq20 = -scalar(e1d.T * kv * e1d) + dissipation
    return {
        "V": True,
        "Vdot": True,
        "closed_loop": zero_entries(ex, d1 * (accel1 + r1.diff(t, 2)) + h1 * (e1d + r1d) - law1)
        and zero_entries(ex, d2 * (accel2 + r2.diff(t, 2)) + h2 * (e2d + r2d) - law2),
        "error_loop": zero_entries(ex, d1 * accel1 + (h1 + kv) * e1d + kp * e1 - ef)
        and zero_entries(ex, d2 * accel2 + h2 * e2d + gain * ef + follower_force),
        "eq15": ex.is_zero(closed - eq15),
        "eq19": ex.is_zero(eq15 - eq20),
        "eq20": ex.is_zero(closed - eq20),
    }
