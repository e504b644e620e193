"""The derivation eq 14 → eq 15 → eq 20, checked by sympy.

Two independent derivations are run, and every step must reduce to zero in both:

- **general n** — matrix algebra without entries. Vectors and matrices are sympy
  non-commutative symbols (``ė1ᵀ``, ``D1``, ``kp``, ...); transposition is a table that
  encodes the premises (``D1ᵀ = D1``, ``(Ḋ1 − 2H1)ᵀ = −(Ḋ1 − 2H1)``, ...), and a scalar
  term equals its own transpose (a 1×1 matrix). The time derivative is the product rule
  applied word by word. Nothing depends on the dimension, so this is the proof for
  every n.
- **explicit n = 1, 2, 3** — sympy matrices of symbols whose entries are functions of t,
  differentiated by sympy itself. The accelerations of eqs 12, 13 are substituted through
  the adjugate (``D⁻¹ = adj D / det D``) and every denominator is cleared, so a step
  holds exactly when a polynomial is identically zero (sympy's sparse polynomial ring).

The premises (:class:`Premises`) are those the paper uses: D1, D2 symmetric; Ḋk − 2Hk
skew-symmetric; kp, ks symmetric; kf a scalar; eqs 18–19. Each can be dropped to see the
proof fail, which the tests do: a premise that is not needed would show up as a proof
that still holds.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Literal

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.rings import PolyElement, ring

from tandem.errors import InputError, ProofError

__all__ = ["Premises", "ProofReport", "ProofStep", "derive", "prove"]

FollowerGain = Literal["scalar", "matrix", "matrix_symmetric_metric"]
_FOLLOWER_GAINS = ("scalar", "matrix", "matrix_symmetric_metric")

_STEPS = (
    ("V", "eq 14", "V = ½ ė1ᵀ D1 ė1 + ½ e1ᵀ kp e1 + ½ ė2ᵀ (kf+1)⁻¹ D2 ė2 + ½ e_fᵀ ks⁻¹ e_f"),
    ("Vdot", "d/dt eq 14", "V̇ by the product rule"),
    ("closed_loop", "eqs 12, 13", "D1 ë1 and D2 ë2 replaced by the closed loop (eqs 12, 13)"),
    ("eq15", "eq 15", "with Ḋk − 2Hk skew: V̇ = −ė1ᵀ kv ė1 + (ė1 − ė2)ᵀ e_f + ė_fᵀ ks⁻¹ e_f"),
    ("eq19", "eq 19 in eq 15", "with ė_f = −ks(ė1 − ė2): eq 15's right side = −ė1ᵀ kv ė1"),
    ("eq20", "eq 20", "V̇ = −ė1ᵀ kv ė1 ≤ 0 along eqs 12, 13"),
)


@dataclass(frozen=True)
class Premises:
    """What the derivation may assume. The defaults are the paper's.

    Attributes:
        symmetric_inertia: D1, D2 (and so Ḋ1, Ḋ2) are symmetric.
        skew_symmetry: Ḋk − 2Hk is skew-symmetric, for each arm.
        symmetric_gains: kp and ks are symmetric.
        force_relation: e_f = −ks(e1 − e2) and ė_f = −ks(ė1 − ė2) (eqs 18, 19); without
            it e_f is an independent signal.
        follower_gain: ``"scalar"`` (kf a scalar > −1); ``"matrix"`` (a general matrix
            kf, V weighted by (I + kf)⁻¹ D2); ``"matrix_symmetric_metric"`` (a matrix kf
            with (I + kf)⁻¹ D2 symmetric, written kf = D2 P⁻¹ − I with P symmetric).
        constant_follower_inertia: D2 constant, hence Ḋ2 = 0 and H2 = 0 (the point model).
        follower_damping: the follower has the extra term −c ẋ2 of the optional damping;
            eq 15 and eq 20 then carry −ė2ᵀ (kf+1)⁻¹ c ė2.
    """

    symmetric_inertia: bool = True
    skew_symmetry: bool = True
    symmetric_gains: bool = True
    force_relation: bool = True
    follower_gain: FollowerGain = "scalar"
    constant_follower_inertia: bool = False
    follower_damping: bool = False

    def __post_init__(self) -> None:
        if self.follower_gain not in _FOLLOWER_GAINS:
            raise InputError(
                f"follower_gain must be one of {', '.join(_FOLLOWER_GAINS)}, got "
                f"{self.follower_gain!r}"
            )
        if self.follower_gain == "matrix_symmetric_metric" and not self.constant_follower_inertia:
            raise InputError(
                "follower_gain='matrix_symmetric_metric' needs constant_follower_inertia=True "
                "(kf = D2 P⁻¹ − I is a constant gain only for a constant D2)"
            )

    def describe(self) -> list[str]:
        """The premises in words, one a line."""
        gain = {
            "scalar": "kf is a scalar (kf > −1)",
            "matrix": "kf is a general matrix",
            "matrix_symmetric_metric": "kf is a matrix with (I + kf)⁻¹ D2 symmetric",
        }[self.follower_gain]
        return [
            ("D1, D2 symmetric" if self.symmetric_inertia else "D1, D2 NOT assumed symmetric"),
            ("Ḋk − 2Hk skew-symmetric" if self.skew_symmetry else "Ḋk − 2Hk NOT assumed skew"),
            ("kp, ks symmetric" if self.symmetric_gains else "kp, ks NOT assumed symmetric"),
            (
                "e_f = −ks(e1 − e2), ė_f = −ks(ė1 − ė2) (eqs 18, 19)"
                if self.force_relation
                else "e_f independent of e1, e2 (eqs 18, 19 NOT assumed)"
            ),
            gain,
            ("D2 constant (H2 = 0)" if self.constant_follower_inertia else "D2 = D2(q2) varies"),
            *(["follower damping −c ẋ2 included"] if self.follower_damping else []),
        ]


@dataclass(frozen=True)
class ProofStep:
    """One step of the derivation.

    Attributes:
        key: a short identifier (``"V"``, ``"Vdot"``, ``"closed_loop"``, ``"eq15"``,
            ``"eq19"``, ``"eq20"``).
        equation: the paper's equation the step stands for.
        claim: what the step asserts.
        expression: the expression at this step (general n, when it was run).
        residual: what is left of "claim − expression" (``"0"`` when it holds).
        holds: the residual is zero in every derivation that was run.
        failed_in: the derivations (``"general n"``, ``"n = 2"``, ...) where it did not.
    """

    key: str
    equation: str
    claim: str
    expression: str
    residual: str
    holds: bool
    failed_in: tuple[str, ...] = ()


@dataclass(frozen=True)
class ProofReport:
    """The outcome of :func:`derive` / :func:`prove`.

    Attributes:
        holds: every step reduced to zero in every derivation.
        premises: what was assumed.
        steps: the steps, in order.
        derivations: which derivations were run (``"general n"``, ``"n = 1"``, ...).
        seconds: the wall time of the run.
    """

    holds: bool
    premises: Premises
    steps: tuple[ProofStep, ...]
    derivations: tuple[str, ...]
    seconds: float = field(compare=False)

    @property
    def failures(self) -> tuple[ProofStep, ...]:
        """The steps that did not reduce to zero."""
        return tuple(step for step in self.steps if not step.holds)

    def text(self) -> str:
        """The report as printable text."""
        lines = ["Premises:", *(f"  - {p}" for p in self.premises.describe())]
        lines.append(f"Derivations: {', '.join(self.derivations)}")
        for index, step in enumerate(self.steps, start=1):
            mark = "holds" if step.holds else "FAILS in " + ", ".join(step.failed_in)
            lines.append(f"{index}. [{step.equation}] {step.claim} — {mark}")
            if step.expression:
                lines.append(f"     {step.expression}")
            if step.residual != "0":
                lines.append(f"     residual: {step.residual}")
        lines.append(
            f"Result: {'eq 14 → eq 20 holds' if self.holds else 'the derivation does NOT hold'} "
            f"({self.seconds:.2f} s)"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()


# --- general n: non-commutative matrix algebra ------------------------------------------


class _Algebra:
    """Non-commutative symbols with a transpose table that encodes the premises."""

    def __init__(self, premises: Premises) -> None:
        self.premises = premises
        self.symbols: dict[str, sp.Symbol] = {}
        self.transpose_of: dict[sp.Symbol, tuple[int, sp.Symbol]] = {}
        self.derivative_of: dict[sp.Symbol, sp.Expr] = {}
        self.row_vectors: set[sp.Symbol] = set()
        self.column_vectors: set[sp.Symbol] = set()

    def nc(self, name: str) -> sp.Symbol:
        if name not in self.symbols:
            self.symbols[name] = sp.Symbol(name, commutative=False)
        return self.symbols[name]

    def vector(self, name: str, dot: str, ddot: str) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
        """A column vector, its first and second derivatives, with their transposes."""
        names = (name, dot, ddot)
        cols = [self.nc(n) for n in names]
        rows = [self.nc(n + "ᵀ") for n in names]
        for col, row in zip(cols, rows, strict=True):
            self._pair(col, row, 1)
            self.column_vectors.add(col)
            self.row_vectors.add(row)
        for lower, higher in ((0, 1), (1, 2)):
            self.derivative_of[cols[lower]] = cols[higher]
            self.derivative_of[rows[lower]] = rows[higher]
        return cols[0], cols[1], cols[2]

    def matrix(
        self, name: str, *, symmetric: bool, derivative: str | None = None
    ) -> tuple[sp.Symbol, sp.Expr]:
        """A matrix (constant, or with a derivative symbol) and its derivative."""
        mat = self.nc(name)
        if symmetric:
            self._pair(mat, mat, 1)
        else:
            self._pair(mat, self.nc(name + "ᵀ"), 1)
        if derivative is None:
            rate: sp.Expr = sp.S.Zero
            rate_transposed: sp.Expr = sp.S.Zero
        else:
            rate = self.nc(derivative)
            rate_transposed = rate if symmetric else self.nc(derivative + "ᵀ")
            self._pair(rate, rate_transposed, 1)
        self.derivative_of[self.transpose_of[mat][1]] = rate_transposed
        self.derivative_of[mat] = rate
        return mat, rate

    def skew(self, name: str) -> sp.Symbol:
        mat = self.nc(name)
        self._pair(mat, mat, -1)
        return mat

    def _pair(self, first: sp.Symbol, second: sp.Symbol, sign: int) -> None:
        self.transpose_of[first] = (sign, second)
        self.transpose_of[second] = (sign, first)

    # -- operations on expressions --

    def transpose(self, expr: sp.Expr) -> sp.Expr:
        """The transpose of a matrix expression, using the premises' table."""
        expr = sp.sympify(expr)
        if expr.is_commutative:
            return expr
        if expr.is_Add:
            return sp.Add(*(self.transpose(arg) for arg in expr.args))
        if expr.is_Mul:
            commutative, factors = expr.args_cnc()
            return sp.Mul(*commutative) * sp.Mul(*(self.transpose(f) for f in reversed(factors)))
        if isinstance(expr, sp.Pow):
            return sp.Pow(self.transpose(expr.base), expr.exp)
        if expr in self.transpose_of:
            sign, flipped = self.transpose_of[expr]
            return sign * flipped
        raise ProofError(f"no transpose known for {expr}")

    def ddt(self, expr: sp.Expr) -> sp.Expr:
        """d/dt by the product rule, keeping the order of the factors."""
        expr = sp.sympify(expr)
        if expr.is_Add:
            return sp.Add(*(self.ddt(arg) for arg in expr.args))
        if expr.is_Mul:
            args = list(expr.args)
            total = sp.S.Zero
            for index, arg in enumerate(args):
                rate = self.ddt(arg)
                if rate != 0:
                    total += sp.Mul(*args[:index], rate, *args[index + 1 :])
            return total
        if isinstance(expr, sp.Pow) and expr.exp == -1:
            rate = self.ddt(expr.base)
            return -expr * rate * expr if rate != 0 else sp.S.Zero
        if expr.is_commutative:
            return sp.S.Zero
        if expr in self.derivative_of:
            return self.derivative_of[expr]
        raise ProofError(f"no time derivative known for {expr}")

    def canonical(self, expr: sp.Expr) -> sp.Expr:
        """A scalar (1×1) expression in canonical form: each word or its transpose.

        A scalar equals its transpose, so a word and its transpose are one term; the
        coefficients of equal words are collected and simplified. The result is zero
        exactly when the scalar identity holds under the premises.
        """
        collected: dict[tuple[sp.Expr, ...], sp.Expr] = {}
        for term in sp.Add.make_args(sp.expand(expr)):
            if term == 0:
                continue
            commutative, word = term.args_cnc()
            coefficient = sp.Mul(*commutative)
            if not word:
                raise ProofError(f"the term {term} is not a matrix word")
            if word[0] not in self.row_vectors or word[-1] not in self.column_vectors:
                raise ProofError(f"the term {term} is not a scalar (row · … · column)")
            flipped = sp.expand(self.transpose(sp.Mul(*word)))
            flip_coeff, flip_word = flipped.args_cnc()
            candidates = [
                (str(tuple(word)), tuple(word), sp.S.One),
                (str(tuple(flip_word)), tuple(flip_word), sp.Mul(*flip_coeff)),
            ]
            _, key, sign = min(candidates, key=lambda item: item[0])
            if candidates[0][0] == candidates[1][0] and candidates[1][2] == -1:
                continue  # a word equal to minus its own transpose: t = tᵀ = −t, so t = 0
            collected[key] = collected.get(key, sp.S.Zero) + coefficient * sign
        out = sp.S.Zero
        for key, coefficient in sorted(collected.items(), key=lambda item: str(item[0])):
            simplified = sp.factor(sp.cancel(coefficient))
            if simplified != 0:
                out += simplified * sp.Mul(*key)
        return out


def _pretty(expr: sp.Expr) -> str:
    return "0" if expr == 0 else str(expr).replace("**(-1)", "⁻¹").replace("*", "·")


def _general(premises: Premises) -> dict[str, tuple[str, sp.Expr]]:
    """Run the general-n derivation. Returns, per step, (expression, residual)."""
    alg = _Algebra(premises)
    e1, e1d, e1dd = alg.vector("e1", "ė1", "ë1")
    _, e2d, e2dd = alg.vector("e2", "ė2", "ë2")  # e2 itself enters only through e_f
    ef, efd, _ = alg.vector("e_f", "ė_f", "ë_f")
    sym_i, sym_g = premises.symmetric_inertia, premises.symmetric_gains
    d1, d1d = alg.matrix("D1", symmetric=sym_i, derivative="Ḋ1")
    if premises.constant_follower_inertia:
        d2, d2d = alg.matrix("D2", symmetric=sym_i)
    else:
        d2, d2d = alg.matrix("D2", symmetric=sym_i, derivative="Ḋ2")
    kp, _ = alg.matrix("kp", symmetric=sym_g)
    ks, _ = alg.matrix("ks", symmetric=sym_g)
    kv, _ = alg.matrix("kv", symmetric=False)
    damping, _ = alg.matrix("c", symmetric=False)
    if premises.skew_symmetry:
        h1 = (d1d - alg.skew("S1")) / 2  # S1 = Ḋ1 − 2 H1
        h2 = (d2d - alg.skew("S2")) / 2 if d2d != 0 else sp.S.Zero
    else:
        h1, _ = alg.matrix("H1", symmetric=False)
        h2 = alg.matrix("H2", symmetric=False)[0] if d2d != 0 else sp.S.Zero
    kf = sp.Symbol("kf")
    if premises.follower_gain == "scalar":
        gain: sp.Expr = (kf + 1) * sp.S.One
        weight: sp.Expr = 1 / (kf + 1)  # (kf+1)⁻¹, V's weight of the follower
    elif premises.follower_gain == "matrix":
        gain, _ = alg.matrix("K", symmetric=False)  # K = I + kf
        weight = gain**-1
    else:
        metric, _ = alg.matrix("P", symmetric=True)  # P = (I + kf)⁻¹ D2
        gain = d2 * metric**-1
        weight = metric * d2**-1
    follower_force = damping * e2d if premises.follower_damping else sp.S.Zero

    def half_quadratic(row: sp.Expr, mid: sp.Expr, col: sp.Expr) -> sp.Expr:
        return sp.Rational(1, 2) * row * mid * col

    e1dT, e2dT, e1T, efT = (alg.transpose(v) for v in (e1d, e2d, e1, ef))
    lyap = (
        half_quadratic(e1dT, d1, e1d)
        + half_quadratic(e1T, kp, e1)
        + half_quadratic(e2dT, weight * d2, e2d)
        + half_quadratic(efT, ks**-1, ef)
    )
    vdot = alg.ddt(lyap)
    accel1 = d1**-1 * (-(h1 + kv) * e1d - kp * e1 + ef)  # eq 12
    accel2 = d2**-1 * (-h2 * e2d - gain * ef - follower_force)  # eq 13 (+ damping)
    substitution = {
        e1dd: accel1,
        alg.transpose(e1dd): alg.transpose(accel1),
        e2dd: accel2,
        alg.transpose(e2dd): alg.transpose(accel2),
    }
    closed = sp.expand(vdot.xreplace(substitution))
    check12 = sp.expand(d1 * accel1 + (h1 + kv) * e1d + kp * e1 - ef)
    check13 = sp.expand(d2 * accel2 + h2 * e2d + gain * ef + follower_force)
    dissipation = -e2dT * weight * damping * e2d if premises.follower_damping else sp.S.Zero
    eq15 = -e1dT * kv * e1d + (e1dT - e2dT) * ef + alg.transpose(efd) * ks**-1 * ef + dissipation
    eq20 = -e1dT * kv * e1d + dissipation
    eq19 = {efd: -ks * (e1d - e2d), alg.transpose(efd): alg.transpose(-ks * (e1d - e2d))}
    if premises.force_relation:
        eq15_after_19 = sp.expand(eq15.xreplace(eq19))
        closed_after_19 = sp.expand(closed.xreplace(eq19))
    else:
        eq15_after_19, closed_after_19 = eq15, closed
    return {
        "V": (_pretty(alg.canonical(lyap)), sp.S.Zero),
        "Vdot": (_pretty(alg.canonical(vdot)), sp.S.Zero),
        "closed_loop": (_pretty(alg.canonical(closed)), check12 + check13),
        "eq15": (_pretty(alg.canonical(eq15)), alg.canonical(closed - eq15)),
        "eq19": (_pretty(alg.canonical(eq15_after_19)), alg.canonical(eq15_after_19 - eq20)),
        "eq20": (_pretty(alg.canonical(eq20)), alg.canonical(closed_after_19 - eq20)),
    }


# --- explicit n: matrices of functions of t ----------------------------------------------


class _Explicit:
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


def _explicit(premises: Premises, size: int) -> dict[str, bool]:
    """Run the derivation for one explicit dimension. Returns, per step, whether it holds."""
    ex = _Explicit(premises, size)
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
        "closed_loop": _zero_entries(ex, d1 * accel1 - rhs1)
        and _zero_entries(ex, d2 * accel2 - rhs2),
        "eq15": ex.is_zero(closed - eq15),
        "eq19": ex.is_zero(eq15 - eq20),
        "eq20": ex.is_zero(closed - eq20),
    }


def _zero_entries(ex: _Explicit, mat: sp.Matrix) -> bool:
    return all(ex.is_zero(entry) for entry in mat)


# --- public ---------------------------------------------------------------------------


def derive(
    premises: Premises | None = None,
    *,
    dimensions: Iterable[int] = (1, 2, 3),
    general: bool = True,
    verbose: bool = False,
    echo: Callable[[str], None] = print,
) -> ProofReport:
    """Derive eq 15 and eq 20 from eq 14 under ``premises``; report, do not raise.

    Args:
        premises: what may be assumed (default: the paper's, :class:`Premises`).
        dimensions: the explicit dimensions n to check (each in 1..6; 3 takes about a
            second).
        general: also run the dimension-free (non-commutative) derivation.
        verbose: print the report through ``echo``.
        echo: where ``verbose`` output goes.
    """
    chosen = Premises() if premises is None else premises
    sizes = tuple(int(n) for n in dimensions)
    if any(n < 1 or n > 6 for n in sizes):
        raise InputError(f"dimensions must be in 1..6, got {sizes}")
    if not sizes and not general:
        raise InputError("nothing to derive: give dimensions or general=True")
    start = _time.perf_counter()
    names: list[str] = []
    general_steps: dict[str, tuple[str, sp.Expr]] = {}
    if general:
        general_steps = _general(chosen)
        names.append("general n")
    explicit = {}
    for n in sizes:
        explicit[f"n = {n}"] = _explicit(chosen, n)
        names.append(f"n = {n}")
    steps = []
    for key, equation, claim in _STEPS:
        failed = []
        expression, residual = general_steps.get(key, ("", sp.S.Zero))
        if general and residual != 0:
            failed.append("general n")
        failed.extend(name for name, result in explicit.items() if not result[key])
        steps.append(
            ProofStep(
                key=key,
                equation=equation,
                claim=claim,
                expression=expression,
                residual=_pretty(residual) if general else ("0" if not failed else "non-zero"),
                holds=not failed,
                failed_in=tuple(failed),
            )
        )
    report = ProofReport(
        holds=all(step.holds for step in steps),
        premises=chosen,
        steps=tuple(steps),
        derivations=tuple(names),
        seconds=_time.perf_counter() - start,
    )
    if verbose:
        echo(report.text())
    return report


def prove(
    verbose: bool = True,
    *,
    premises: Premises | None = None,
    dimensions: Iterable[int] = (1, 2, 3),
    general: bool = True,
) -> ProofReport:
    """Prove eq 14 → eq 15 → eq 20 with sympy, printing each step; raise if it fails.

    Runs :func:`derive` (a dimension-free derivation and explicit ones for
    ``dimensions``) and returns its report when every step reduces to zero.

    Raises:
        ProofError: some step did not reduce to zero; ``error.report`` holds the
            :class:`ProofReport` with the residuals.
    """
    report = derive(premises, dimensions=dimensions, general=general, verbose=verbose)
    if not report.holds:
        failed = "; ".join(
            f"{step.equation} ({', '.join(step.failed_in)}): residual {step.residual}"
            for step in report.failures
        )
        raise ProofError(f"the Lyapunov derivation does not hold: {failed}", report=report)
    return report
