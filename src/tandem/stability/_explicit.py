"""The derivation of eq 14 → eq 20 for one explicit dimension n.

Sympy matrices of symbols whose entries are functions of t, differentiated by sympy
itself. The accelerations of eqs 12, 13 are substituted through the adjugate
(``D⁻¹ = adj D / det D``) and every denominator is cleared, so a step holds exactly when
a polynomial is identically zero (sympy's sparse polynomial ring). Used by
:func:`tandem.stability.proof.derive` (private).
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.rings import PolyElement, ring

from tandem.stability.premises import Premises

__all__ = ["Explicit", "explicit_derivation", "rational_zero", "zero_entries"]


class Explicit:
    """Matrices of symbols for one dimension n; denominators are cleared at the end."""

    def __init__(self, premises: Premises, size: int) -> None:
        self.premises = premises
        self.size = size
        self.t = sp.Symbol("t")
        self.rates: dict[sp.Expr, sp.Symbol] = {}  # time functions and derivatives → symbols
        self.inverses: dict[sp.Symbol, sp.Expr] = {}  # placeholder u = 1/den → den

    def _matrix(self, name: str, kind: str, entry: Callable[[str], sp.Expr]) -> sp.Matrix:
        """kind: ``"symmetric"``, ``"general"`` or ``"skew"``; ``entry`` makes one entry."""

        def element(i: int, j: int) -> sp.Expr:
            if kind == "general":
                return entry(f"{name}_{i}{j}")
            if kind == "symmetric":
                return entry(f"{name}_{min(i, j)}{max(i, j)}")
            if i == j:
                return sp.S.Zero
            return entry(f"{name}_{i}{j}") if i < j else -entry(f"{name}_{j}{i}")

        return sp.Matrix(self.size, self.size, element)

    def constant(self, name: str, kind: str) -> sp.Matrix:
        """A constant matrix of symbols (kind as in :meth:`_matrix`)."""
        return self._matrix(name, kind, sp.Symbol)

    def varying(self, name: str, kind: str) -> sp.Matrix:
        """A matrix whose entries are functions of t."""
        return self._matrix(name, kind, lambda label: sp.Function(label)(self.t))

    def vector(self, name: str) -> sp.Matrix:
        return sp.Matrix([sp.Function(f"{name}_{i}")(self.t) for i in range(self.size)])

    def inverse(self, mat: sp.Matrix, name: str) -> sp.Matrix:
        """adj(M)·u with a placeholder u = 1/det(M) (cleared by :meth:`is_zero`)."""
        placeholder = sp.Symbol(f"u_{name}")
        self.inverses[placeholder] = mat.det()
        return mat.adjugate() * placeholder

    def to_symbols(self, expr: sp.Expr) -> sp.Expr:
        """Replace functions of t and their derivatives by plain symbols."""
        for order in (2, 1):
            derivs = [d for d in expr.atoms(sp.Derivative) if d.derivative_count == order]
            expr = expr.xreplace({d: self._rate_symbol(d, order) for d in derivs})
        funcs = expr.atoms(sp.core.function.AppliedUndef)
        return expr.xreplace({f: sp.Symbol(str(f.func)) for f in funcs})

    def _rate_symbol(self, deriv: sp.Derivative, order: int) -> sp.Symbol:
        base = str(deriv.expr.func)
        return sp.Symbol(f"{base}{'_dd' if order == 2 else '_d'}")

    def cleared(self, expr: sp.Expr) -> PolyElement:
        """The polynomial expr·Π den, with each placeholder u replaced by 1/den."""
        expr = sp.expand(self.to_symbols(expr))
        dens = {u: sp.expand(self.to_symbols(d)) for u, d in self.inverses.items()}
        gens = sorted(
            expr.free_symbols | set().union(*(d.free_symbols for d in dens.values())) | set(dens),
            key=str,
        )
        if not gens:
            gens = [sp.Symbol("t")]
        poly_ring, *_ = ring(gens, QQ)
        index = {s: g for s, g in zip(gens, poly_ring.gens, strict=True)}
        poly = poly_ring.from_expr(expr)
        for placeholder, den in dens.items():
            if poly == 0:
                break
            u = index[placeholder]
            degree = poly.degree(u)
            den_poly = poly_ring.from_expr(den)
            # poly = Σ_k c_k u^k  →  Σ_k c_k den^(degree − k)
            total = poly_ring.zero
            for k in range(degree, -1, -1):
                total += poly.coeff_wrt(u, k) * den_poly ** (degree - k)
            poly = total
        return poly

    def is_zero(self, expr: sp.Expr) -> bool:
        """Whether ``expr`` is identically zero (its cleared polynomial is)."""
        return bool(self.cleared(expr) == 0)


def follower_gain_terms(
    premises: Premises, ex: Explicit, size: int, d2: sp.Matrix
) -> tuple[sp.Matrix, sp.Matrix]:
    """The follower's closed-loop gain ``1 + k_f`` and V's weight ``(1 + k_f)⁻¹`` on its
    kinetic term (eqs 13, 14), for a scalar k_f, a matrix one, or a metric P (with the
    follower's inertia D2)."""
    kf = sp.Symbol("kf")
    if premises.follower_gain == "scalar":
        gain = (kf + 1) * sp.eye(size)
        weight = sp.eye(size) * ex.inverse(sp.Matrix([[kf + 1]]), "kf")[0, 0]
    elif premises.follower_gain == "matrix":
        gain = sp.eye(size) + ex.constant("kf", "general")
        weight = ex.inverse(gain, "K")
    else:
        metric = ex.constant("P", "symmetric")
        gain = d2 * ex.inverse(metric, "P")
        weight = metric * ex.inverse(d2, "D2c")
    return gain, weight


def explicit_derivation(premises: Premises, size: int) -> dict[str, bool]:
    """Run the derivation for one explicit dimension. Returns, per step, whether it holds."""
    ex = Explicit(premises, size)
    t = ex.t
    sym_i = "symmetric" if premises.symmetric_inertia else "general"
    sym_g = "symmetric" if premises.symmetric_gains else "general"
    e1, e2 = ex.vector("e1"), ex.vector("e2")
    d1 = ex.varying("D1", sym_i)
    d2 = ex.constant("D2", sym_i) if premises.constant_follower_inertia else ex.varying("D2", sym_i)
    kp, ks, kv = ex.constant("kp", sym_g), ex.constant("ks", sym_g), ex.constant("kv", "general")
    damping = ex.constant("c", "general")
    zero = sp.zeros(size, size)
    if premises.skew_symmetry:
        h1 = (d1.diff(t) - ex.varying("S1", "skew")) / 2
        h2 = (
            zero
            if premises.constant_follower_inertia
            else (d2.diff(t) - ex.varying("S2", "skew")) / 2
        )
    else:
        h1 = ex.varying("H1", "general")
        h2 = zero if premises.constant_follower_inertia else ex.varying("H2", "general")
    gain, weight = follower_gain_terms(premises, ex, size, d2)
    # eq 18, or an independent signal when eqs 18–19 are not assumed
    ef = ks * (e2 - e1) if premises.force_relation else ex.vector("ef")
    e1d, e2d, efd = e1.diff(t), e2.diff(t), ef.diff(t)
    follower_force = damping * e2d if premises.follower_damping else sp.zeros(size, 1)

    def scalar(mat: sp.Matrix) -> sp.Expr:
        return mat[0, 0]

    ks_inverse = ex.inverse(ks, "ks")
    lyap = sp.Rational(1, 2) * scalar(
        e1d.T * d1 * e1d + e1.T * kp * e1 + e2d.T * weight * d2 * e2d + ef.T * ks_inverse * ef
    )
    vdot = sp.diff(lyap, t)
    rhs1 = -(h1 + kv) * e1d - kp * e1 + ef  # eq 12: D1 ë1 = rhs1
    rhs2 = -h2 * e2d - gain * ef - follower_force  # eq 13: D2 ë2 = rhs2
    accel1, accel2 = ex.inverse(d1, "D1") * rhs1, ex.inverse(d2, "D2") * rhs2
    substitution = {e1d[i].diff(t): accel1[i] for i in range(size)}
    substitution.update({e2d[i].diff(t): accel2[i] for i in range(size)})
    closed = vdot.xreplace(substitution)
    dissipation = -scalar(e2d.T * weight * damping * e2d) if premises.follower_damping else 0
    eq15 = (
        -scalar(e1d.T * kv * e1d)
        + scalar((e1d - e2d).T * ef)
        + scalar(efd.T * ks_inverse * ef)
        + dissipation
    )
    eq20 = -scalar(e1d.T * kv * e1d) + dissipation
    return {
        "V": True,
        "Vdot": True,
        "closed_loop": zero_entries(ex, d1 * accel1 - rhs1)
        and zero_entries(ex, d2 * accel2 - rhs2),
        "eq15": ex.is_zero(closed - eq15),
        "eq19": ex.is_zero(eq15 - eq20),
        "eq20": ex.is_zero(closed - eq20),
    }


def zero_entries(ex: Explicit, mat: sp.Matrix) -> bool:
    return all(ex.is_zero(entry) for entry in mat)


def rational_zero(expr: sp.Expr) -> bool:
    """Whether a rational function of plain symbols whose denominators are products of
    symbols is identically zero: each ``b⁻ⁿ`` becomes ``uⁿ`` with a placeholder u = 1/b,
    and the polynomial is cleared of the placeholders as in :meth:`Explicit.cleared`
    (sympy's sparse polynomial ring; no expansion of the expression tree)."""
    inverses: dict[sp.Symbol, sp.Symbol] = {}
    mapping = {}
    for power in expr.atoms(sp.Pow):
        if power.exp.is_Integer and power.exp < 0:
            if not isinstance(power.base, sp.Symbol):
                return bool(sp.simplify(expr) == 0)
            u = inverses.setdefault(power.base, sp.Symbol(f"u_{power.base}"))
            mapping[power] = u ** (-power.exp)
    plain = expr.xreplace(mapping)
    gens = sorted(plain.free_symbols | set(inverses), key=str)
    if not gens:
        return bool(plain == 0)
    poly_ring, *_ = ring(gens, QQ)
    index = {s: g for s, g in zip(gens, poly_ring.gens, strict=True)}
    poly = poly_ring.from_expr(plain)
    for base, placeholder in inverses.items():
        if poly == 0:
            break
        u, den = index[placeholder], index[base]
        degree = poly.degree(u)
        total = poly_ring.zero
        for k in range(degree, -1, -1):
            total += poly.coeff_wrt(u, k) * den ** (degree - k)
        poly = total
    return bool(poly == 0)
