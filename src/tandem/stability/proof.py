"""The derivation eq 14 → eq 15 → eq 20, checked by sympy.

Four cases are derived: two arms at rest (the paper's), the N-arm object at rest (a star
of wrist springs, :mod:`tandem.stability._star`), and both again along a moving reference
with feed-forward (:mod:`tandem.stability._tracking`, :class:`TrackingPremises`). For each,
two independent derivations are run, and every step must reduce to zero in both:

- **general n** (:mod:`tandem.stability._general`) — matrix algebra without entries, on
  sympy non-commutative symbols with a transpose table that encodes the premises; nothing
  depends on the dimension, so this is the proof for every n.
- **explicit n = 1, 2, 3** (:mod:`tandem.stability._explicit`) — sympy matrices of
  symbols whose entries are functions of t, differentiated by sympy itself; every
  denominator is cleared, so a step holds exactly when a polynomial is identically zero.

The premises (:class:`Premises`, :mod:`tandem.stability.premises`) are those the paper
uses: D1, D2 symmetric; Ḋk − 2Hk skew-symmetric; kp, ks symmetric; kf a scalar; eqs
18–19; the tracking case adds its own (:class:`TrackingPremises`: the feed-forward, the
references consistent with the sensor, the object's inertial wrench in F_d). Each can be
dropped to see the proof fail, which the tests do: a premise that is not needed would show
up as a proof that still holds. This module holds the steps, the report and the two entry
points :func:`derive` and :func:`prove`.

What the proof gives is V̇ ≤ 0. Convergence is a further step: LaSalle's argument at rest
for two arms (docs/stability.md); for N ≥ 3 undamped followers V̇ ≤ 0 does not give it
(two followers in antiphase keep V constant), and along a moving reference the loop is
not autonomous, so LaSalle does not apply as it stands.
"""

from __future__ import annotations

import functools
import time as _time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import sympy as sp

from tandem._checks import count, shown
from tandem.errors import InputError, ProofError
from tandem.stability._explicit import explicit_derivation
from tandem.stability._general import general_derivation, pretty
from tandem.stability._star import StarPremises, star_explicit, star_general, star_steps
from tandem.stability._tracking import TRACKING_STEPS, tracking_explicit, tracking_general
from tandem.stability.premises import Premises, TrackingPremises

__all__ = [
    "Premises",
    "ProofReport",
    "ProofSection",
    "ProofStep",
    "StarPremises",
    "StarReport",
    "TrackingPremises",
    "TrackingReport",
    "derive",
    "prove",
]

#: The explicit dimensions the tracking case runs (of those asked for): n = 3 with the
#: references written out takes several times the case at rest.
TRACKING_DIMENSIONS = (1, 2)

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
            ``"eq19"``, ``"eq20"``; the N-arm object adds ``"V_definite"``, ``"work"`` and,
            with damped followers, ``"damping"``; the tracking case ``"error_loop"``).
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
        steps: the steps (V, V_definite, closed_loop, eq15, work, eq20; the tracking case
            adds error_loop; damped followers add damping).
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

    def lines(self, title: str = "N-arm object (a star of wrist springs):") -> list[str]:
        """The report as printable lines."""
        out = [title]
        out += [f"  - {p}" for p in self.premises.describe()]
        out.append(f"Derivations: {', '.join(self.derivations)}")
        return out + _step_lines(self.steps)


def _star_report(
    premises: Premises, star: StarPremises, general: bool, tracking: TrackingPremises | None
) -> StarReport:
    names: list[str] = []
    results: dict[str, dict[str, tuple[str, str, bool]]] = {}
    explicit: dict[str, dict[str, bool]] = {}
    for arms in star.arms:
        if general:
            results[f"general n, N = {arms}"] = star_general(premises, star, arms, tracking)
            names.append(f"general n, N = {arms}")
        explicit[f"n = 1, N = {arms}"] = star_explicit(premises, star, arms, tracking)
        names.append(f"n = 1, N = {arms}")
    steps = []
    for key, equation, claim in star_steps(premises, tracking):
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
class TrackingReport:
    """The tracking case (:mod:`tandem.stability._tracking`): V of eq 14 in the errors
    against a moving reference, with each arm's reference acceleration fed forward.

    Attributes:
        holds: every step of the two-arm and (when run) the N-arm case holds.
        premises: the tracking premises (the shared ones are the report's).
        steps: the two-arm steps (V, Vdot, closed_loop, error_loop, eq15, eq19, eq20).
        derivations: ``"general n"``, ``"n = 1"``, ``"n = 2"`` (of those asked for).
        star: the N-arm object along the reference (:class:`StarReport`), or None.
    """

    holds: bool
    premises: TrackingPremises
    steps: tuple[ProofStep, ...]
    derivations: tuple[str, ...]
    star: StarReport | None = None

    @property
    def failures(self) -> tuple[ProofStep, ...]:
        """The two-arm tracking steps that did not hold (the star's are ``star.failures``)."""
        return tuple(step for step in self.steps if not step.holds)


@dataclass(frozen=True)
class ProofSection:
    """One derived case, for listing: its title, derivations and steps."""

    title: str
    derivations: tuple[str, ...]
    steps: tuple[ProofStep, ...]

    @property
    def holds(self) -> bool:
        """Every step of this case holds."""
        return all(step.holds for step in self.steps)


@dataclass(frozen=True)
class ProofReport:
    """The outcome of :func:`derive` / :func:`prove`.

    Attributes:
        holds: every step reduced to zero in every derivation, of every case run.
        premises: what was assumed.
        steps: the steps of the two-arm case at rest, in order.
        derivations: which derivations were run (``"general n"``, ``"n = 1"``, ...).
        seconds: the wall time of the run.
        star: the N-arm object derivation (:class:`StarReport`), or None when not run;
            ``holds`` covers it too.
        tracking: the tracking case (:class:`TrackingReport`, two arms and its own
            ``star``), or None when not run; ``holds`` covers it too.
    """

    holds: bool
    premises: Premises
    steps: tuple[ProofStep, ...]
    derivations: tuple[str, ...]
    seconds: float = field(compare=False)
    star: StarReport | None = None
    tracking: TrackingReport | None = None

    @property
    def failures(self) -> tuple[ProofStep, ...]:
        """The steps of the two-arm derivation that did not reduce to zero (the N-arm
        object's are ``star.failures``; every case's, :attr:`all_failures`)."""
        return tuple(step for step in self.steps if not step.holds)

    @property
    def sections(self) -> tuple[ProofSection, ...]:
        """Every case that was run, in order: two arms at rest, the N-arm object at rest,
        two arms tracking, the N-arm object tracking (what ``holds`` covers)."""
        out = [ProofSection("two arms, at rest", self.derivations, self.steps)]
        if self.star is not None:
            out.append(
                ProofSection("N-arm object, at rest", self.star.derivations, self.star.steps)
            )
        if self.tracking is not None:
            track = self.tracking
            out.append(ProofSection("two arms, tracking", track.derivations, track.steps))
            if track.star is not None:
                out.append(
                    ProofSection("N-arm object, tracking", track.star.derivations, track.star.steps)
                )
        return tuple(out)

    @property
    def all_failures(self) -> tuple[ProofStep, ...]:
        """The steps that did not hold, of every case run."""
        return tuple(step for section in self.sections for step in section.steps if not step.holds)

    def text(self) -> str:
        """The report as printable text."""
        lines = ["Premises:", *(f"  - {p}" for p in self.premises.describe())]
        lines.append(f"Derivations: {', '.join(self.derivations)}")
        lines += _step_lines(self.steps)
        if self.star is not None:
            lines += self.star.lines()
        if self.tracking is not None:
            track = self.tracking
            lines.append("Tracking a moving reference, with feed-forward (two arms):")
            lines += [f"  - {p}" for p in track.premises.describe()]
            lines.append(f"Derivations: {', '.join(track.derivations)}")
            lines += _step_lines(track.steps)
            if track.star is not None:
                lines += track.star.lines("N-arm object, tracking a moving reference:")
        lines.append(
            f"Result: {'eq 14 → eq 20 holds' if self.holds else 'the derivation does NOT hold'} "
            f"({self.seconds:.2f} s)"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()


def _steps(
    table: tuple[tuple[str, str, str], ...],
    general: dict[str, tuple[str, sp.Expr]] | None,
    explicit: dict[str, dict[str, bool]],
) -> tuple[ProofStep, ...]:
    """The steps of a table from a general-n result (or None) and explicit ones."""
    steps = []
    for key, equation, claim in table:
        failed = []
        expression, residual = (general or {}).get(key, ("", sp.S.Zero))
        if general is not None and residual != 0:
            failed.append("general n")
        failed.extend(name for name, result in explicit.items() if not result[key])
        steps.append(
            ProofStep(
                key=key,
                equation=equation,
                claim=claim,
                expression=expression,
                residual=(
                    pretty(residual) if general is not None else ("0" if not failed else "non-zero")
                ),
                holds=not failed,
                failed_in=tuple(failed),
            )
        )
    return tuple(steps)


def _tracking_report(
    premises: Premises,
    tracking: TrackingPremises,
    sizes: tuple[int, ...],
    general: bool,
    star: StarPremises | None,
) -> TrackingReport:
    names = ["general n"] if general else []
    explicit = {}
    for n in sizes:
        if n in TRACKING_DIMENSIONS:
            explicit[f"n = {n}"] = tracking_explicit(premises, tracking, n)
            names.append(f"n = {n}")
    result = tracking_general(premises, tracking) if general else None
    steps = _steps(TRACKING_STEPS, result, explicit)
    star_report = None if star is None else _star_report(premises, star, general, tracking)
    return TrackingReport(
        holds=all(step.holds for step in steps) and (star_report is None or star_report.holds),
        premises=tracking,
        steps=steps,
        derivations=tuple(names),
        star=star_report,
    )


def derive(
    premises: Premises | None = None,
    *,
    dimensions: Iterable[int] = (1, 2, 3),
    general: bool = True,
    verbose: bool = False,
    echo: Callable[[str], None] = print,
    star: StarPremises | bool = True,
    tracking: TrackingPremises | bool = True,
) -> ProofReport:
    """Derive eq 15 and eq 20 from eq 14 under ``premises``; report, do not raise.

    Args:
        premises: what may be assumed (default: the paper's, :class:`Premises`).
        dimensions: the explicit dimensions n to check (each in 1..6; 3 takes about a
            second); the tracking case runs those of them in :data:`TRACKING_DIMENSIONS`.
        general: also run the dimension-free (non-commutative) derivation.
        star: also derive the N-arm object case (:class:`StarPremises`; ``True`` for its
            defaults, N = 2, 3, 4; ``False`` to skip it), under the shared ``premises``.
        tracking: also derive the tracking case with feed-forward, for two arms and (with
            ``star``) the N-arm object (:class:`TrackingPremises`; ``True`` for its
            defaults, ``False`` to skip it).
        verbose: print the report through ``echo``.
        echo: where ``verbose`` output goes.
    """
    chosen = Premises() if premises is None else premises
    if not isinstance(dimensions, Iterable) or isinstance(dimensions, str | bytes):
        raise InputError(f"dimensions must be whole numbers in 1..6, got {shown(dimensions)}")
    sizes = tuple(count(n, "dimensions", 1, 6) for n in dimensions)
    if not sizes and not general:
        raise InputError("nothing to derive: give dimensions or general=True")
    report = _derived(chosen, sizes, general, star, tracking)
    if verbose:
        echo(report.text())
    return report


@functools.lru_cache(maxsize=16)
def _derived(
    chosen: Premises,
    sizes: tuple[int, ...],
    general: bool,
    star: StarPremises | bool,
    tracking: TrackingPremises | bool,
) -> ProofReport:
    """:func:`derive`'s report, kept per question (symbolic, deterministic, frozen)."""
    start = _time.perf_counter()
    names: list[str] = ["general n"] if general else []
    explicit = {}
    for n in sizes:
        explicit[f"n = {n}"] = explicit_derivation(chosen, n)
        names.append(f"n = {n}")
    steps = _steps(_STEPS, general_derivation(chosen) if general else None, explicit)
    star_premises = None if star is False else StarPremises() if star is True else star
    star_report = None
    if star_premises is not None:
        star_report = _star_report(chosen, star_premises, general, None)
    tracking_report = None
    if tracking is not False:
        tracking_premises = TrackingPremises() if tracking is True else tracking
        tracking_report = _tracking_report(chosen, tracking_premises, sizes, general, star_premises)
    report = ProofReport(
        holds=all(step.holds for step in steps)
        and (star_report is None or star_report.holds)
        and (tracking_report is None or tracking_report.holds),
        premises=chosen,
        steps=steps,
        derivations=tuple(names),
        seconds=_time.perf_counter() - start,
        star=star_report,
        tracking=tracking_report,
    )
    return report


def prove(
    verbose: bool = True,
    *,
    premises: Premises | None = None,
    dimensions: Iterable[int] = (1, 2, 3),
    general: bool = True,
    star: StarPremises | bool = True,
    tracking: TrackingPremises | bool = True,
) -> ProofReport:
    """Prove eq 14 → eq 15 → eq 20 with sympy, printing each step; raise if it fails.

    Runs :func:`derive` (a dimension-free derivation and explicit ones for
    ``dimensions``, the N-arm object case of ``star``: N = 2, 3, 4 by default, and both
    again along a moving reference with feed-forward, ``tracking``) and returns its report
    when every step reduces to zero and V is positive definite. It proves V̇ ≤ 0, not
    convergence (see :mod:`tandem.stability.proof`).

    Raises:
        ProofError: some step did not reduce to zero; ``error.report`` holds the
            :class:`ProofReport` with the residuals.
    """
    report = derive(
        premises,
        dimensions=dimensions,
        general=general,
        verbose=verbose,
        star=star,
        tracking=tracking,
    )
    if not report.holds:
        failed = "; ".join(
            f"{step.equation} ({', '.join(step.failed_in)}): residual {step.residual}"
            for step in report.all_failures
        )
        raise ProofError(f"the Lyapunov derivation does not hold: {failed}", report=report)
    return report
