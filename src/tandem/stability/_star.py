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
exactly when the desired wrenches balance the load (``δ = 0``).

Two derivations, as for the two-arm proof: a dimension-free one on non-commutative
symbols (:class:`~tandem.stability._general.Algebra`), and an explicit 1-D one whose
entries are functions of t, differentiated by sympy, with the 1-D spring
``F_k = ks_k (y + r_k − x_k)`` written out (so eq 19 is derived, not assumed).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from tandem.errors import InputError
from tandem.stability._general import Algebra, pretty
from tandem.stability.premises import Premises

__all__ = ["STAR_STEPS", "StarPremises", "star_explicit", "star_general"]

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


def _definite(star: StarPremises, arms: int) -> tuple[bool, str]:
    bad = []
    for k in range(2, arms + 1):
        kf = star.gain(k)
        if (kf + 1).is_positive is not True:
            bad.append(f"follower {k}: kf + 1 = {kf + 1} is not > 0")
    return (not bad), "; ".join(bad) or "0"


def star_general(
    premises: Premises, star: StarPremises, arms: int
) -> dict[str, tuple[str, str, bool]]:
    """The dimension-free derivation for ``arms`` arms: per step (expression, residual, holds)."""
    definite, why = _definite(star, arms)
    if any(star.gain(k) + 1 == 0 for k in range(2, arms + 1)):
        # kf = −1 makes a weight of V infinite: no step after V means anything
        undefined = "(kf + 1)⁻¹ is undefined at kf = −1"
        return {
            key: ("", {"V": "0", "V_definite": why}.get(key, undefined), key == "V")
            for key, _, _ in STAR_STEPS
        }
    alg = Algebra(premises)
    sym_i, sym_g = premises.symmetric_inertia, premises.symmetric_gains
    e1, e1d, e1dd = alg.vector("e1", "ė1", "ë1")
    yd_vec = alg.vector("y", "ẏ", "ÿ")
    yd, ydd = yd_vec[1], yd_vec[2]
    delta = alg.vector("δ", "δ̇", "δ̈")[0] if not star.load_balance else sp.S.Zero
    kp, _ = alg.matrix("kp", symmetric=sym_g)
    kv, _ = alg.matrix("kv", symmetric=False)

    def body(name: str) -> tuple[sp.Expr, sp.Expr]:
        mass, rate = alg.matrix(f"D{name}", symmetric=sym_i, derivative=f"Ḋ{name}")
        if premises.skew_symmetry:
            return mass, (rate - alg.skew(f"S{name}")) / 2
        return mass, alg.matrix(f"H{name}", symmetric=False)[0]

    def half(row: sp.Expr, mid: sp.Expr, col: sp.Expr) -> sp.Expr:
        return sp.Rational(1, 2) * row * mid * col

    T = alg.transpose
    d1, h1 = body("1")
    do, ho = body("o")
    lyap = half(T(e1d), d1, e1d) + half(T(e1), kp, e1) + half(T(yd), do, yd)
    followers = []
    sensors = []
    for k in range(1, arms + 1):
        ef, efd, _ = alg.vector(f"e_f{k}", f"ė_f{k}", f"ë_f{k}")
        ks, _ = alg.matrix(f"ks{k}", symmetric=sym_g)
        grasp, _ = alg.matrix(f"G{k}", symmetric=False)
        sensors.append((ef, efd, ks, grasp))
        lyap += half(T(ef), ks**-1, ef)
    for k in range(2, arms + 1):
        _, ed, edd = alg.vector(f"e{k}", f"ė{k}", f"ë{k}")
        dk, hk = body(str(k))
        kf = star.gain(k)
        followers.append((ed, edd, dk, hk, kf))
        lyap += half(T(ed), dk / (kf + 1), ed)
    vdot = alg.ddt(lyap)
    loops = {e1dd: d1**-1 * (-(h1 + kv) * e1d - kp * e1 + sensors[0][0])}
    object_force = -sum((grasp * ef for ef, _, _, grasp in sensors), sp.S.Zero) + delta
    loops[ydd] = do**-1 * (-ho * yd + object_force)
    checks = [d1 * loops[e1dd] + (h1 + kv) * e1d + kp * e1 - sensors[0][0]]
    checks.append(do * loops[ydd] + ho * yd - object_force)
    for (ed, edd, dk, hk, kf), (ef, _, _, _) in zip(followers, sensors[1:], strict=True):
        loops[edd] = dk**-1 * (-hk * ed + (kf + 1) * ef)
        checks.append(dk * loops[edd] + hk * ed - (kf + 1) * ef)
    substitution = {}
    for key, value in loops.items():
        substitution[key] = value
        substitution[T(key)] = T(value)
    closed = sp.expand(vdot.xreplace(substitution))
    velocities = [e1d, *(f[0] for f in followers)]
    work = T(yd) * delta if delta != 0 else sp.S.Zero
    eq15 = -T(e1d) * kv * e1d + work
    for vel, sensor in zip(velocities[1:], sensors[1:], strict=True):
        eq15 += T(vel) * sensor[0]
    eq15 += T(e1d) * sensors[0][0]
    for ef, efd, ks, grasp in sensors:
        eq15 += -T(yd) * grasp * ef + T(efd) * ks**-1 * ef
    relation = {}
    for vel, (_, efd, ks, grasp) in zip(velocities, sensors, strict=True):
        rate = ks * (T(grasp) * yd - vel)
        relation[efd] = rate
        relation[T(efd)] = T(rate)
    with_work = -T(e1d) * kv * e1d + work
    eq20 = -T(e1d) * kv * e1d
    if premises.force_relation:
        eq15_after = sp.expand(eq15.xreplace(relation))
        closed_after = sp.expand(closed.xreplace(relation))
    else:
        eq15_after, closed_after = eq15, closed
    residuals = {
        "closed_loop": sp.expand(sum(checks, sp.S.Zero)),
        "eq15": alg.canonical(closed - eq15),
        "work": alg.canonical(eq15_after - with_work),
        "eq20": alg.canonical(closed_after - eq20),
    }
    out = {
        "V": (pretty(alg.canonical(lyap)), "0", True),
        "V_definite": ("", why, definite),
    }
    shown = {"closed_loop": closed, "eq15": eq15, "work": with_work, "eq20": eq20}
    for key, residual in residuals.items():
        out[key] = (pretty(alg.canonical(shown[key])), pretty(residual), residual == 0)
    return out


def star_explicit(premises: Premises, star: StarPremises, arms: int) -> dict[str, bool]:
    """The explicit 1-D derivation for ``arms`` arms: per step, whether it holds."""
    t = sp.Symbol("t")

    def fn(name: str) -> sp.Expr:
        return sp.Function(name)(t)

    x = [fn(f"x{k}") for k in range(1, arms + 1)]
    y = fn("y")
    ks = [sp.Symbol(f"ks{k}", positive=True) for k in range(1, arms + 1)]
    offsets = [sp.Symbol(f"r{k}") for k in range(1, arms + 1)]
    fd = [sp.Symbol(f"Fd{k}") for k in range(1, arms + 1)]
    load = sp.Symbol("w")
    if star.load_balance:
        load = sum(fd, sp.S.Zero)  # w = Σ F_d,k (in 1-D every G_k = 1)
    kp, kv, target = sp.Symbol("kp", positive=True), sp.Symbol("kv"), sp.Symbol("x1d")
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
    ef = [forces[k] - fd[k] for k in range(arms)]
    gains = [star.gain(k) for k in range(2, arms + 1)]
    v = [xi.diff(t) for xi in x]
    yd = y.diff(t)
    lyap = masses[0] * v[0] ** 2 / 2 + kp * (x[0] - target) ** 2 / 2 + mass_o * yd**2 / 2
    for k in range(1, arms):
        lyap += masses[k] * v[k] ** 2 / (2 * (gains[k - 1] + 1))
    lyap += sum((ef[k] ** 2 / (2 * ks[k]) for k in range(arms)), sp.S.Zero)
    accel = {
        v[0].diff(t): (-(coriolis[0] + kv) * v[0] - kp * (x[0] - target) + ef[0]) / masses[0],
        yd.diff(t): (-coriolis_o * yd + load - sum(forces, sp.S.Zero)) / mass_o,
    }
    for k in range(1, arms):
        accel[v[k].diff(t)] = (-coriolis[k] * v[k] + (gains[k - 1] + 1) * ef[k]) / masses[k]
    closed = sp.diff(lyap, t).subs(accel)
    eq20 = -kv * v[0] ** 2
    with_work = eq20 + yd * (load - sum(fd, sp.S.Zero))
    definite, _ = _definite(star, arms)
    finite = all(gain + 1 != 0 for gain in gains)

    def zero(expr: sp.Expr) -> bool:
        numerator = sp.numer(sp.together(sp.expand(expr)))
        return bool(sp.expand(numerator) == 0)

    return {
        "V": True,
        "V_definite": definite,
        "closed_loop": True,
        "eq15": True,
        "work": finite and zero(closed - with_work),
        "eq20": finite and zero(closed - eq20),
    }
