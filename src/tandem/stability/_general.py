"""The dimension-free derivation of eq 14 → eq 20: non-commutative matrix algebra.

Vectors and matrices are sympy non-commutative symbols (``ė1ᵀ``, ``D1``, ``kp``, ...);
transposition is a table that encodes the :class:`~tandem.stability.Premises`
(``D1ᵀ = D1``, ``(Ḋ1 − 2H1)ᵀ = −(Ḋ1 − 2H1)``, ...), and a scalar term equals its own
transpose (a 1×1 matrix). The time derivative is the product rule applied word by word.
Nothing depends on the dimension, so this is the proof for every n. Used by
:func:`tandem.stability.proof.derive` (private).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from tandem.errors import ProofError
from tandem.stability.premises import Premises

__all__ = ["Algebra", "TwoArms", "general_derivation", "pretty", "two_arms"]


class Algebra:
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


def pretty(expr: sp.Expr) -> str:
    return "0" if expr == 0 else str(expr).replace("**(-1)", "⁻¹").replace("*", "·")


@dataclass(frozen=True)
class TwoArms:
    """The matrices of the two-arm loop (eqs 12, 13) as symbols of one :class:`Algebra`.

    ``h1``, ``h2`` are ``(Ḋk − Sk)/2`` with ``Sk`` skew when ``Ḋk − 2Hk`` is skew;
    ``gain`` is ``(I + kf)`` and ``weight`` V's ``(I + kf)⁻¹`` (eq 14).
    """

    d1: sp.Expr
    d2: sp.Expr
    kp: sp.Expr
    ks: sp.Expr
    kv: sp.Expr
    damping: sp.Expr
    h1: sp.Expr
    h2: sp.Expr
    gain: sp.Expr
    weight: sp.Expr


def two_arms(alg: Algebra) -> TwoArms:
    """The two-arm loop's matrices under ``alg.premises`` (shared with the tracking case)."""
    premises = alg.premises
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
    return TwoArms(d1, d2, kp, ks, kv, damping, h1, h2, gain, weight)


def general_derivation(premises: Premises) -> dict[str, tuple[str, sp.Expr]]:
    """Run the general-n derivation. Returns, per step, (expression, residual)."""
    alg = Algebra(premises)
    e1, e1d, e1dd = alg.vector("e1", "ė1", "ë1")
    _, e2d, e2dd = alg.vector("e2", "ė2", "ë2")  # e2 itself enters only through e_f
    ef, efd, _ = alg.vector("e_f", "ė_f", "ë_f")
    arms = two_arms(alg)
    d1, d2, kp, ks, kv = arms.d1, arms.d2, arms.kp, arms.ks, arms.kv
    damping, h1, h2, gain, weight = arms.damping, arms.h1, arms.h2, arms.gain, arms.weight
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
        "V": (pretty(alg.canonical(lyap)), sp.S.Zero),
        "Vdot": (pretty(alg.canonical(vdot)), sp.S.Zero),
        "closed_loop": (pretty(alg.canonical(closed)), check12 + check13),
        "eq15": (pretty(alg.canonical(eq15)), alg.canonical(closed - eq15)),
        "eq19": (pretty(alg.canonical(eq15_after_19)), alg.canonical(eq15_after_19 - eq20)),
        "eq20": (pretty(alg.canonical(eq20)), alg.canonical(closed_after_19 - eq20)),
    }
