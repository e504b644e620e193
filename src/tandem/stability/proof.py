"""The derivation eq 14 → eq 15 → eq 20, checked by sympy.

Two independent derivations are run, and every step must reduce to zero in both:

- **general n** (:mod:`tandem.stability._general`) — matrix algebra without entries, on
  sympy non-commutative symbols with a transpose table that encodes the premises; nothing
  depends on the dimension, so this is the proof for every n.
- **explicit n = 1, 2, 3** (:mod:`tandem.stability._explicit`) — sympy matrices of
  symbols whose entries are functions of t, differentiated by sympy itself; every
  denominator is cleared, so a step holds exactly when a polynomial is identically zero.

The premises (:class:`Premises`, :mod:`tandem.stability.premises`) are those the paper
uses: D1, D2 symmetric; Ḋk − 2Hk skew-symmetric; kp, ks symmetric; kf a scalar; eqs
18–19. Each can be dropped to see the proof fail, which the tests do: a premise that is
not needed would show up as a proof that still holds. This module holds the steps, the
report and the two entry points :func:`derive` and :func:`prove`.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import sympy as sp

from tandem._checks import count, shown
from tandem.errors import InputError, ProofError
from tandem.stability._explicit import explicit_derivation
from tandem.stability._general import general_derivation, pretty
from tandem.stability._star import STAR_STEPS, StarPremises, star_explicit, star_general
from tandem.stability.premises import Premises

__all__ = ["Premises", "ProofReport", "ProofStep", "StarPremises", "StarReport", "derive", "prove"]

_STEPS = (
    ("V", "eq 14", "V = ½ ė1ᵀ D1 ė1 + ½ e1ᵀ kp e1 + ½ ė2ᵀ (kf+1)⁻¹ D2 ė2 + ½ e_fᵀ ks⁻¹ e_f"),
    ("Vdot", "d/dt eq 14", "V̇ by the product rule"),
    ("closed_loop", "eqs 12, 13", "D1 ë1 and D2 ë2 replaced by the closed loop (eqs 12, 13)"),
    ("eq15", "eq 15", "with Ḋk − 2Hk skew: V̇ = −ė1ᵀ kv ė1 + (ė1 − ė2)ᵀ e_f + ė_fᵀ ks⁻¹ e_f"),
    ("eq19", "eq 19 in eq 15", "with ė_f = −ks(ė1 − ė2): eq 15's right side = −ė1ᵀ kv ė1"),
    ("eq20", "eq 20", "V̇ = −ė1ᵀ kv ė1 ≤ 0 along eqs 12, 13"),
)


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


def _step_lines(steps: tuple[ProofStep, ...]) -> list[str]:
    """Each step as printable lines: its claim, whether it holds, its expression and residual."""
    out = []
    for index, step in enumerate(steps, start=1):
        mark = "holds" if step.holds else "FAILS in " + ", ".join(step.failed_in)
        out.append(f"{index}. [{step.equation}] {step.claim} — {mark}")
        if step.expression:
            out.append(f"     {step.expression}")
        if step.residual != "0":
            out.append(f"     residual: {step.residual}")
    return out


@dataclass(frozen=True)
class StarReport:
    """The N-arm object derivation (:mod:`tandem.stability._star`): one leader, N − 1
    followers, an object with inertia and one wrist spring per arm.

    Attributes:
        holds: every step reduced to zero in every derivation, and V is positive definite.
        premises: the star's own premises (the shared ones are the report's).
        steps: the steps (V, V_definite, closed_loop, eq15, work, eq20).
        derivations: ``"general n, N = 3"``, ``"n = 1, N = 3"``, ...
    """

    holds: bool
    premises: StarPremises
    steps: tuple[ProofStep, ...]
    derivations: tuple[str, ...]

    @property
    def failures(self) -> tuple[ProofStep, ...]:
        """The steps that did not hold."""
        return tuple(step for step in self.steps if not step.holds)

    def lines(self) -> list[str]:
        """The report as printable lines."""
        out = ["N-arm object (a star of wrist springs):"]
        out += [f"  - {p}" for p in self.premises.describe()]
        out.append(f"Derivations: {', '.join(self.derivations)}")
        return out + _step_lines(self.steps)


def _star_report(premises: Premises, star: StarPremises, general: bool) -> StarReport:
    names: list[str] = []
    results: dict[str, dict[str, tuple[str, str, bool]]] = {}
    explicit: dict[str, dict[str, bool]] = {}
    for arms in star.arms:
        if general:
            results[f"general n, N = {arms}"] = star_general(premises, star, arms)
            names.append(f"general n, N = {arms}")
        explicit[f"n = 1, N = {arms}"] = star_explicit(premises, star, arms)
        names.append(f"n = 1, N = {arms}")
    steps = []
    for key, equation, claim in STAR_STEPS:
        failed = [name for name, result in results.items() if not result[key][2]]
        failed += [name for name, result in explicit.items() if not result[key]]
        shown = next(iter(results.values()), {}).get(key, ("", "0" if not failed else "non-zero"))
        residual = next((results[name][key][1] for name in failed if name in results), shown[1])
        steps.append(
            ProofStep(
                key=key,
                equation=equation,
                claim=claim,
                expression=shown[0],
                residual=residual if failed else "0",
                holds=not failed,
                failed_in=tuple(failed),
            )
        )
    return StarReport(
        holds=all(step.holds for step in steps),
        premises=star,
        steps=tuple(steps),
        derivations=tuple(names),
    )


@dataclass(frozen=True)
class ProofReport:
    """The outcome of :func:`derive` / :func:`prove`.

    Attributes:
        holds: every step reduced to zero in every derivation.
        premises: what was assumed.
        steps: the steps, in order.
        derivations: which derivations were run (``"general n"``, ``"n = 1"``, ...).
        seconds: the wall time of the run.
        star: the N-arm object derivation (:class:`StarReport`), or None when not run;
            ``holds`` covers it too.
    """

    holds: bool
    premises: Premises
    steps: tuple[ProofStep, ...]
    derivations: tuple[str, ...]
    seconds: float = field(compare=False)
    star: StarReport | None = None

    @property
    def failures(self) -> tuple[ProofStep, ...]:
        """The steps of the two-arm derivation that did not reduce to zero (the N-arm
        object's are ``star.failures``)."""
        return tuple(step for step in self.steps if not step.holds)

    def text(self) -> str:
        """The report as printable text."""
        lines = ["Premises:", *(f"  - {p}" for p in self.premises.describe())]
        lines.append(f"Derivations: {', '.join(self.derivations)}")
        lines += _step_lines(self.steps)
        if self.star is not None:
            lines += self.star.lines()
        lines.append(
            f"Result: {'eq 14 → eq 20 holds' if self.holds else 'the derivation does NOT hold'} "
            f"({self.seconds:.2f} s)"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()


def derive(
    premises: Premises | None = None,
    *,
    dimensions: Iterable[int] = (1, 2, 3),
    general: bool = True,
    verbose: bool = False,
    echo: Callable[[str], None] = print,
    star: StarPremises | bool = True,
) -> ProofReport:
    """Derive eq 15 and eq 20 from eq 14 under ``premises``; report, do not raise.

    Args:
        premises: what may be assumed (default: the paper's, :class:`Premises`).
        dimensions: the explicit dimensions n to check (each in 1..6; 3 takes about a
            second).
        general: also run the dimension-free (non-commutative) derivation.
        star: also derive the N-arm object case (:class:`StarPremises`; ``True`` for its
            defaults, N = 2, 3, 4; ``False`` to skip it), under the shared ``premises``.
        verbose: print the report through ``echo``.
        echo: where ``verbose`` output goes.
    """
    chosen = Premises() if premises is None else premises
    if not isinstance(dimensions, Iterable) or isinstance(dimensions, str | bytes):
        raise InputError(f"dimensions must be whole numbers in 1..6, got {shown(dimensions)}")
    sizes = tuple(count(n, "dimensions", 1, 6) for n in dimensions)
    if not sizes and not general:
        raise InputError("nothing to derive: give dimensions or general=True")
    start = _time.perf_counter()
    names: list[str] = []
    general_steps: dict[str, tuple[str, sp.Expr]] = {}
    if general:
        general_steps = general_derivation(chosen)
        names.append("general n")
    explicit = {}
    for n in sizes:
        explicit[f"n = {n}"] = explicit_derivation(chosen, n)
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
                residual=pretty(residual) if general else ("0" if not failed else "non-zero"),
                holds=not failed,
                failed_in=tuple(failed),
            )
        )
    star_report = None
    if star is not False:
        star_premises = StarPremises() if star is True else star
        star_report = _star_report(chosen, star_premises, general)
    report = ProofReport(
        holds=all(step.holds for step in steps) and (star_report is None or star_report.holds),
        premises=chosen,
        steps=tuple(steps),
        derivations=tuple(names),
        seconds=_time.perf_counter() - start,
        star=star_report,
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
    star: StarPremises | bool = True,
) -> ProofReport:
    """Prove eq 14 → eq 15 → eq 20 with sympy, printing each step; raise if it fails.

    Runs :func:`derive` (a dimension-free derivation and explicit ones for
    ``dimensions``, and the N-arm object case of ``star``: N = 2, 3, 4 by default) and
    returns its report when every step reduces to zero and V is positive definite.

    Raises:
        ProofError: some step did not reduce to zero; ``error.report`` holds the
            :class:`ProofReport` with the residuals.
    """
    report = derive(premises, dimensions=dimensions, general=general, verbose=verbose, star=star)
    if not report.holds:
        failing = list(report.failures) + list(report.star.failures if report.star else ())
        failed = "; ".join(
            f"{step.equation} ({', '.join(step.failed_in)}): residual {step.residual}"
            for step in failing
        )
        raise ProofError(f"the Lyapunov derivation does not hold: {failed}", report=report)
    return report
