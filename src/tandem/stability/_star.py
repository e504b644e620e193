"""The N-arm object derivation (a star of wrist springs), checked by sympy (private).

One leader (eq 3), N − 1 followers (eq 4, each on its own sensor, gain ``kf_k``), an
object with generalised velocity ``ẏ`` (a rigid body in twist coordinates: inertia
``D_o(t)``, with ``Ḋ_o − 2H_o`` skew as for an arm) and one wrist spring per arm,
``F_k = K_s,k (g_k − x_k)`` with the grasp point's velocity ``ġ_k = G_kᵀ ẏ``. ``F_k`` is
the wrench the object exerts on end-effector k (tandem's convention), so the object feels
``−G_k F_k``. The closed loop, in the errors ``e_f,k = F_k − F_d,k``::

    D1 ë1 = −(H1 + kv) ė1 − kp e1 + e_f,1                   (eq 12, star)
    Dk ëk = −Hk ėk + (1 + kf_k) e_f,k        k = 2..N       (eq 13, star)
    Do ÿ  = −Ho ẏ − Σ_k G_k e_f,k + δ,       δ = w − Σ_k G_k F_d,k
    ė_f,k = K_s,k (G_kᵀ ẏ − ėk)                              (eq 19, star)

and the Lyapunov function (eq 14 plus the object and the extra arms and springs)::

    V = ½ ė1ᵀ D1 ė1 + ½ e1ᵀ kp e1 + Σ_k≥2 ½ ėkᵀ (kf_k+1)⁻¹ Dk ėk
        + ½ ẏᵀ Do ẏ + Σ_k ½ e_f,kᵀ K_s,k⁻¹ e_f,k

whose derivative is ``V̇ = −ė1ᵀ kv ė1 + ẏᵀ δ``: the load-balance work ``ẏᵀ δ`` vanishes
exactly when the desired wrenches balance the load (``δ = 0``). With
``Premises(follower_damping=True)`` each follower's loop gains ``−c_k ėk`` and V̇ gains
``−Σ_k ėkᵀ c_k ėk (kf_k+1)⁻¹`` (the ``damping`` step checks that its weight is positive).

**Tracking** (:class:`~tandem.stability.premises.TrackingPremises`): the same along a
reference path. Each arm's law feeds ``D_k ẍ_kd + H_k ẋ_kd`` forward, the errors are
``e_k = x_k − x_kd(t)``, ``e_y = y − y_d(t)``, ``e_f,k = F_k − F_d,k(t)``, the references
agree with the springs (``Ḟ_d,k = K_s,k(G_kᵀ ẏ_d − ẋ_kd)``, eq 16 along the path) and the
desired wrenches carry the object's inertial wrench (``δ = w − Do ÿ_d − Ho ẏ_d −
Σ_k G_k F_d,k = 0``); then V (in the tracking errors) has ``V̇ = −ė1ᵀ kv ė1`` again.

Two derivations, as for the two-arm proof: a dimension-free one on non-commutative
symbols (:class:`~tandem.stability._general.Algebra`), and an explicit 1-D one whose
entries are functions of t, differentiated by sympy, with the 1-D spring
``F_k = ks_k (y + r_k − x_k)`` written out (so eq 19 is derived, not assumed).

What V̇ ≤ 0 does not give for N ≥ 3 is convergence: two undamped followers can swing in
antiphase with the object and the leader at rest, V constant (docs/stability.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from tandem.errors import InputError
from tandem.stability._explicit import Explicit, rational_zero
from tandem.stability._general import Algebra, pretty
from tandem.stability.premises import Premises, TrackingPremises

__all__ = [
    "DAMPING_STEP",
    "STAR_STEPS",
    "STAR_TRACKING_STEPS",
    "StarPremises",
    "star_explicit",
    "star_general",
    "star_steps",
]

Step = tuple[str, str, str]

STAR_STEPS = (
    ("V", "eq 14, star", "V = eq 14 + ½ ẏᵀ Do ẏ + Σ followers + Σ sensors"),
    ("V_definite", "eq 14, star", "V's weights are positive: (kf_k + 1)⁻¹ > 0 for every follower"),
    ("closed_loop", "eqs 12, 13, star", "each arm's and the object's closed loop"),
    (
        "eq15",
        "eq 15, star",
        "with Ḋ − 2H skew: V̇ = −ė1ᵀ kv ė1 + Σ ėkᵀ e_f,k − ẏᵀ Σ G_k e_f,k + ẏᵀ δ"
        " + Σ ė_f,kᵀ ks⁻¹ e_f,k",
    ),
    ("work", "eq 19, star", "with ė_f,k = ks(G_kᵀ ẏ − ėk): V̇ = −ė1ᵀ kv ė1 + ẏᵀ(w − Σ G_k F_d,k)"),
    ("eq20", "eq 20, star", "V̇ = −ė1ᵀ kv ė1 ≤ 0 (the desired wrenches balance the load)"),
)

STAR_TRACKING_STEPS = (
    (
        "V",
        "eq 14, star, tracking",
        "V = eq 14, star, in the tracking errors e_k = x_k − x_kd(t), ė_y = ẏ − ẏ_d(t), "
        "e_f,k = F_k − F_d,k(t)",
    ),
    ("V_definite", "eq 14, star, tracking", "V's weights are positive: (kf_k + 1)⁻¹ > 0"),
    (
        "closed_loop",
        "eqs 7, 8, star + feed-forward",
        "each arm under eqs 3, 4 with D_k ẍ_kd + H_k ẋ_kd fed forward; the object under "
        "its load and the springs",
    ),
    (
        "error_loop",
        "eqs 12, 13, star, tracking",
        "the feed-forward cancels the reference, and F_d carries the object's inertial "
        "wrench: eqs 12, 13 and the object's loop hold in the tracking errors",
    ),
    (
        "eq15",
        "eq 15, star, tracking",
        "with Ḋ − 2H skew: V̇ = −ė1ᵀ kv ė1 + Σ ėkᵀ e_f,k − ė_yᵀ Σ G_k e_f,k + ė_yᵀ δ"
        " + Σ ė_f,kᵀ ks⁻¹ e_f,k",
    ),
    (
        "work",
        "eq 19, star, tracking",
        "with Ḟ_k = ks(G_kᵀ ẏ − ẋ_k) and Ḟ_d,k = ks(G_kᵀ ẏ_d − ẋ_kd): V̇ = −ė1ᵀ kv ė1 + ė_yᵀ δ, "
        "δ = w − Do ÿ_d − Ho ẏ_d − Σ G_k F_d,k",
    ),
    ("eq20", "eq 20, star, tracking", "V̇ = −ė1ᵀ kv ė1 ≤ 0 along the motion"),
)

#: The extra step when the followers are damped (``Premises(follower_damping=True)``).
DAMPING_STEP = (
    "damping",
    "eq 20, star, damping",
    "each follower's damping −c_k ė_k adds −ė_kᵀ c_k ė_k (kf_k + 1)⁻¹ ≤ 0 to V̇ (c_k PSD)",
)


@dataclass(frozen=True)
class StarPremises:
    """What the N-arm object derivation may assume, beyond the shared :class:`Premises`.

    Attributes:
        arms: the numbers of arms N to derive for (each ≥ 2).
        load_balance: ``Σ_k G_k F_d,k = w``: the desired wrenches balance the load.
        follower_kf: per follower, ``None`` for a symbolic ``kf > −1`` or a number used as
            that follower's gain (e.g. ``-1.5``: V is then not positive definite); missing
            entries are ``None``.
    """

    arms: tuple[int, ...] = (2, 3, 4)
    load_balance: bool = True
    follower_kf: tuple[float | None, ...] = ()

    def __post_init__(self) -> None:
        if any(int(n) < 2 or int(n) > 8 for n in self.arms):
            raise InputError(f"arms must be in 2..8, got {self.arms}")

    def gain(self, follower: int) -> sp.Expr:
        """``kf`` of follower ``follower`` (2..N): a symbol ``κ − 1`` with κ > 0, or the number."""
        index = follower - 2
        value = self.follower_kf[index] if index < len(self.follower_kf) else None
        if value is None:
            return sp.Symbol(f"κ{follower}", positive=True) - 1
        return sp.nsimplify(value)

    def describe(self) -> list[str]:
        return [
            f"N = {', '.join(str(n) for n in self.arms)} arms (one leader), an object with "
            "inertia, one wrist spring per arm",
            "Σ_k G_k F_d,k = w (the desired wrenches balance the load)"
            if self.load_balance
            else "the desired wrenches do NOT balance the load (δ = w − Σ G_k F_d,k ≠ 0)",
            *(
                f"follower {k + 2}: kf = {v}"
                for k, v in enumerate(self.follower_kf)
                if v is not None
            ),
        ]


def star_steps(premises: Premises, tracking: TrackingPremises | None) -> tuple[Step, ...]:
    """The steps of the N-arm derivation: at rest or tracking, with the damping step when
    the followers are damped."""
    steps = STAR_STEPS if tracking is None else STAR_TRACKING_STEPS
    return steps + ((DAMPING_STEP,) if premises.follower_damping else ())


def _definite(star: StarPremises, arms: int) -> tuple[bool, str]:
    bad = []
    for k in range(2, arms + 1):
        kf = star.gain(k)
        if (kf + 1).is_positive is not True:
            bad.append(f"follower {k}: kf + 1 = {kf + 1} is not > 0")
    return (not bad), "; ".join(bad) or "0"


def _dissipative(star: StarPremises, arms: int) -> tuple[bool, str]:
    """Each follower damping's weight in V̇, (kf_k + 1)⁻¹, is > 0 (c_k PSD is the premise)."""
    bad = []
    for k in range(2, arms + 1):
        weight = 1 / (star.gain(k) + 1)
        if weight.is_positive is not True:
            bad.append(
                f"follower {k}: (kf + 1)⁻¹ = {weight} is not > 0, so −ė{k}ᵀ c{k} ė{k} (kf + 1)⁻¹ "
                "adds energy"
            )
    return (not bad), "; ".join(bad) or "0"


def star_general(
    premises: Premises,
    star: StarPremises,
    arms: int,
    tracking: TrackingPremises | None = None,
) -> dict[str, tuple[str, str, bool]]:
    """The dimension-free derivation for ``arms`` arms, at rest or (``tracking``) along a
    reference path: per step (expression, residual, holds)."""
    definite, why = _definite(star, arms)
    keys = [key for key, _, _ in star_steps(premises, tracking)]
    if any(star.gain(k) + 1 == 0 for k in range(2, arms + 1)):
        # kf = −1 makes a weight of V infinite: no step after V means anything
        undefined = "(kf + 1)⁻¹ is undefined at kf = −1"
        known = {"V": "0", "V_definite": why}
        return {key: ("", known.get(key, undefined), key == "V") for key in keys}
    alg = Algebra(premises)
    T = alg.transpose
    moving = tracking is not None
    ff = 1 if tracking is None or tracking.feed_forward else 0
    sym_i, sym_g = premises.symmetric_inertia, premises.symmetric_gains
    damped = premises.follower_damping
    e1, e1d, e1dd = alg.vector("e1", "ė1", "ë1")
    if moving:
        _, yd, ydd = alg.vector("e_y", "ė_y", "ë_y")  # the object's error against y_d(t)
        _, ref_yd, ref_ydd = alg.vector("y_d", "ẏ_d", "ÿ_d")
    else:
        _, yd, ydd = alg.vector("y", "ẏ", "ÿ")
        ref_yd = ref_ydd = sp.S.Zero
    delta = alg.vector("δ", "δ̇", "δ̈")[0] if not star.load_balance else sp.S.Zero
    kp, _ = alg.matrix("kp", symmetric=sym_g)
    kv, _ = alg.matrix("kv", symmetric=False)

    def body(name: str) -> tuple[sp.Expr, sp.Expr]:
        mass, rate = alg.matrix(f"D{name}", symmetric=sym_i, derivative=f"Ḋ{name}")
        if premises.skew_symmetry:
            return mass, (rate - alg.skew(f"S{name}")) / 2
        return mass, alg.matrix(f"H{name}", symmetric=False)[0]

    def reference(k: int) -> tuple[sp.Expr, sp.Expr]:
        """Arm k's reference velocity and acceleration (zero at rest)."""
        if not moving:
            return sp.S.Zero, sp.S.Zero
        _, rate, accel = alg.vector(f"x{k}d", f"ẋ{k}d", f"ẍ{k}d")
        return rate, accel

    def half(row: sp.Expr, mid: sp.Expr, col: sp.Expr) -> sp.Expr:
        return sp.Rational(1, 2) * row * mid * col

    d1, h1 = body("1")
    do, ho = body("o")
    lyap = half(T(e1d), d1, e1d) + half(T(e1), kp, e1) + half(T(yd), do, yd)
    sensors = []
    for k in range(1, arms + 1):
        ef, efd, _ = alg.vector(f"e_f{k}", f"ė_f{k}", f"ë_f{k}")
        ks, _ = alg.matrix(f"ks{k}", symmetric=sym_g)
        grasp, _ = alg.matrix(f"G{k}", symmetric=False)
        sensors.append((ef, efd, ks, grasp))
        lyap += half(T(ef), ks**-1, ef)
    followers = []
    for k in range(2, arms + 1):
        _, ed, edd = alg.vector(f"e{k}", f"ė{k}", f"ë{k}")
        dk, hk = body(str(k))
        damping = alg.matrix(f"c{k}", symmetric=False)[0] if damped else sp.S.Zero
        followers.append((ed, edd, dk, hk, star.gain(k), damping))
        lyap += half(T(ed), dk / (star.gain(k) + 1), ed)
    vdot = alg.ddt(lyap)
    # the plant under eqs 3, 4 (with the feed-forward D ẍ_d + H ẋ_d when moving), in the
    # absolute velocities ẋ_k = ė_k + ẋ_kd; the object under the springs and its load
    r1d, r1dd = reference(1)
    law1 = ff * (d1 * r1dd + h1 * r1d) - kv * e1d - kp * e1 + sensors[0][0]
    loops = {e1dd: d1**-1 * (law1 - h1 * (e1d + r1d)) - r1dd}
    plant = [d1 * (loops[e1dd] + r1dd) + h1 * (e1d + r1d) - law1]
    errors = [d1 * loops[e1dd] + (h1 + kv) * e1d + kp * e1 - sensors[0][0]]
    inertial = do * ref_ydd + ho * ref_yd  # Do ÿ_d + Ho ẏ_d: zero at rest
    carried = inertial if tracking is None or tracking.inertial_wrench else sp.S.Zero
    spring_force = -sum((grasp * ef for ef, _, _, grasp in sensors), sp.S.Zero)
    # w − Σ G_k F_k = (w − Σ G_k F_d,k) − Σ G_k e_f,k, and w − Σ G_k F_d,k = carried + δ0;
    # the imbalance left in the errors' loop is δ = w − Do ÿ_d − Ho ẏ_d − Σ G_k F_d,k
    object_force = spring_force + carried + delta
    delta = sp.expand(delta + carried - inertial)
    loops[ydd] = do**-1 * (object_force - ho * (yd + ref_yd)) - ref_ydd
    plant.append(do * (loops[ydd] + ref_ydd) + ho * (yd + ref_yd) - object_force)
    errors.append(do * loops[ydd] + ho * yd - spring_force - delta)
    rates = [r1d]
    for k, ((ed, edd, dk, hk, kf, damping), (ef, _, _, _)) in enumerate(
        zip(followers, sensors[1:], strict=True), start=2
    ):
        rkd, rkdd = reference(k)
        rates.append(rkd)
        braked = ed if tracking is None or tracking.damping_on_error else ed + rkd
        law = ff * (dk * rkdd + hk * rkd) + (kf + 1) * ef - damping * braked
        loops[edd] = dk**-1 * (law - hk * (ed + rkd)) - rkdd
        plant.append(dk * (loops[edd] + rkdd) + hk * (ed + rkd) - law)
        errors.append(dk * loops[edd] + hk * ed - (kf + 1) * ef + damping * ed)
    substitution = {}
    for key, value in loops.items():
        substitution[key] = value
        substitution[T(key)] = T(value)
    closed = sp.expand(vdot.xreplace(substitution))
    velocities = [e1d, *(f[0] for f in followers)]
    dissipation = sp.S.Zero
    for ed, _, _, _, kf, damping in followers:
        dissipation += -T(ed) * damping * ed / (kf + 1)
    work = T(yd) * delta if delta != 0 else sp.S.Zero
    eq20 = -T(e1d) * kv * e1d + dissipation
    with_work = eq20 + work
    eq15 = with_work
    for vel, (ef, efd, ks, grasp) in zip(velocities, sensors, strict=True):
        eq15 += T(vel) * ef - T(yd) * grasp * ef + T(efd) * ks**-1 * ef
    relation = {}
    for k, (vel, rate_kd, (_, efd, ks, grasp)) in enumerate(
        zip(velocities, rates, sensors, strict=True), start=1
    ):
        # Ḟ_k = K_s,k(G_kᵀ ẏ − ẋ_k) (eq 17 at grasp k), less Ḟ_d,k: eq 16 along the
        # path, or a free rate when the references are not consistent
        sensed = ks * (T(grasp) * (yd + ref_yd) - (vel + rate_kd))
        if tracking is None:
            desired: sp.Expr = sp.S.Zero
        elif tracking.consistent_references:
            desired = ks * (T(grasp) * ref_yd - rate_kd)
        else:
            desired = alg.vector(f"F_d{k}", f"Ḟ_d{k}", f"F̈_d{k}")[1]
        rate = sensed - desired
        relation[efd] = rate
        relation[T(efd)] = T(rate)
    if premises.force_relation:
        eq15_after = sp.expand(eq15.xreplace(relation))
        closed_after = sp.expand(closed.xreplace(relation))
    else:
        eq15_after, closed_after = eq15, closed
    residuals = {
        "closed_loop": sp.expand(sum(plant, sp.S.Zero)),
        "error_loop": sp.expand(sum(errors, sp.S.Zero)),
        "eq15": alg.canonical(closed - eq15),
        "work": alg.canonical(eq15_after - with_work),
        "eq20": alg.canonical(closed_after - eq20),
    }
    shown = {"closed_loop": closed, "eq15": eq15, "work": with_work, "eq20": eq20}
    out = {"V": (pretty(alg.canonical(lyap)), "0", True), "V_definite": ("", why, definite)}
    for key in keys:
        if key in residuals:
            expression = pretty(alg.canonical(shown[key])) if key in shown else ""
            residual = residuals[key]
            out[key] = (expression, pretty(residual), residual == 0)
    if damped:
        holds, text = _dissipative(star, arms)
        out["damping"] = (pretty(alg.canonical(dissipation)), text, holds)
    return out


def star_explicit(
    premises: Premises,
    star: StarPremises,
    arms: int,
    tracking: TrackingPremises | None = None,
) -> dict[str, bool]:
    """The explicit 1-D derivation for ``arms`` arms, at rest or (``tracking``) along a
    reference path: per step, whether it holds."""
    t = sp.Symbol("t")
    moving = tracking is not None
    ff = 1 if tracking is None or tracking.feed_forward else 0

    def fn(name: str) -> sp.Expr:
        return sp.Function(name)(t)

    def ref(name: str) -> sp.Expr:
        """A reference: a function of t when moving, a constant at rest."""
        return fn(name) if moving else sp.Symbol(name)

    x = [fn(f"x{k}") for k in range(1, arms + 1)]
    xr = [ref(f"x{k}d") for k in range(1, arms + 1)]
    y, yr = fn("y"), ref("yd")
    ks = [sp.Symbol(f"ks{k}", positive=True) for k in range(1, arms + 1)]
    offsets = [sp.Symbol(f"r{k}") for k in range(1, arms + 1)]
    masses = [fn(f"D{k}") for k in range(1, arms + 1)]
    mass_o = fn("Do")
    skew = premises.skew_symmetry
    # in 1-D a skew matrix is zero: H = Ḋ/2 exactly when Ḋ − 2H is skew
    coriolis = [m.diff(t) / 2 if skew else fn(f"H{k}") for k, m in enumerate(masses, 1)]
    coriolis_o = mass_o.diff(t) / 2 if skew else fn("Ho")
    if premises.force_relation:
        forces = [ks[k] * (y + offsets[k] - x[k]) for k in range(arms)]
    else:
        forces = [fn(f"F{k + 1}") for k in range(arms)]
    if tracking is None:
        fd = [sp.Symbol(f"Fd{k}") for k in range(1, arms + 1)]
    elif tracking.consistent_references:
        fd = [ks[k] * (yr + offsets[k] - xr[k]) for k in range(arms)]  # eq 16 along the path
    else:
        fd = [fn(f"Fd{k}") for k in range(1, arms + 1)]
    inertial = mass_o * yr.diff(t, 2) + coriolis_o * yr.diff(t)  # zero at rest
    carried = inertial if tracking is None or tracking.inertial_wrench else sp.S.Zero
    # w = Σ F_d,k + the inertial wrench in F_d (in 1-D every G_k = 1), or a free load
    load = sum(fd, sp.S.Zero) + carried if star.load_balance else sp.Symbol("w")
    kp, kv = sp.Symbol("kp", positive=True), sp.Symbol("kv")
    damping = [sp.Symbol(f"c{k}", nonnegative=True) for k in range(2, arms + 1)]
    ef = [forces[k] - fd[k] for k in range(arms)]
    gains = [star.gain(k) for k in range(2, arms + 1)]
    e = [x[k] - xr[k] for k in range(arms)]
    v = [ek.diff(t) for ek in e]
    ey = y - yr
    vy = ey.diff(t)
    lyap = masses[0] * v[0] ** 2 / 2 + kp * e[0] ** 2 / 2 + mass_o * vy**2 / 2
    for k in range(1, arms):
        lyap += masses[k] * v[k] ** 2 / (2 * (gains[k - 1] + 1))
    lyap += sum((ef[k] ** 2 / (2 * ks[k]) for k in range(arms)), sp.S.Zero)
    laws = [
        ff * (masses[0] * xr[0].diff(t, 2) + coriolis[0] * xr[0].diff(t))
        - kv * v[0] - kp * e[0] + ef[0]
    ]  # fmt: skip
    for k in range(1, arms):
        braked = v[k] if tracking is None or tracking.damping_on_error else x[k].diff(t)
        brake = damping[k - 1] * braked if premises.follower_damping else 0
        feed = ff * (masses[k] * xr[k].diff(t, 2) + coriolis[k] * xr[k].diff(t))
        laws.append(feed + (gains[k - 1] + 1) * ef[k] - brake)
    accel = {y.diff(t, 2): (load - sum(forces, sp.S.Zero) - coriolis_o * y.diff(t)) / mass_o}
    for k in range(arms):
        accel[x[k].diff(t, 2)] = (laws[k] - coriolis[k] * x[k].diff(t)) / masses[k]
    closed = sp.diff(lyap, t).xreplace(accel)
    dissipation = sp.S.Zero
    if premises.follower_damping:
        for k in range(1, arms):
            dissipation += -damping[k - 1] * v[k] ** 2 / (gains[k - 1] + 1)
    eq20 = -kv * v[0] ** 2 + dissipation
    with_work = eq20 + vy * (load - sum(fd, sp.S.Zero) - inertial)
    eq15 = with_work + sum(
        ((v[k] - vy) * ef[k] + ef[k].diff(t) * ef[k] / ks[k] for k in range(arms)), sp.S.Zero
    )
    definite, _ = _definite(star, arms)
    finite = all(gain + 1 != 0 for gain in gains)

    plain = Explicit(premises, 1)

    def zero(expr: sp.Expr) -> bool:
        # a rational function of plain symbols, zero exactly when its numerator is
        return rational_zero(plain.to_symbols(expr))

    def error_loops() -> bool:
        # eqs 12, 13 and the object's loop in the tracking errors, along the plant
        leader = masses[0] * v[0].diff(t) + (coriolis[0] + kv) * v[0] + kp * e[0] - ef[0]
        body = mass_o * vy.diff(t) + coriolis_o * vy + sum(ef, sp.S.Zero)
        body -= load - sum(fd, sp.S.Zero) - inertial
        rows = [leader, body]
        for k in range(1, arms):
            brake = damping[k - 1] * v[k] if premises.follower_damping else 0
            rows.append(
                masses[k] * v[k].diff(t) + coriolis[k] * v[k] - (gains[k - 1] + 1) * ef[k] + brake
            )
        return all(zero(row.xreplace(accel)) for row in rows)

    out = {
        "V": True,
        "V_definite": definite,
        "closed_loop": True,
        "error_loop": finite and error_loops(),
        "eq15": finite and zero(closed - eq15),
        "work": finite and zero(eq15 - with_work),
        "eq20": finite and zero(closed - eq20),
    }
    if premises.follower_damping:
        out["damping"] = finite and all(
            (damping[k - 1] / (gains[k - 1] + 1)).is_nonnegative is True for k in range(1, arms)
        )
    return {key: out[key] for key, _, _ in star_steps(premises, tracking)}
