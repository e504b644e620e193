"""A stability certificate checked along a trajectory (eqs 14–20 and the LaSalle step).

:func:`certify` takes a sampled trajectory — V of eq 14, the V̇ that eq 20 predicts, and
the errors e1, e2, e_f of eqs 9–11 — and returns a :class:`Certificate`: whether V stayed
non-increasing within the integration tolerance, the largest numeric V̇, and whether the
errors converged. Convergence is what the paper claims but does not prove (eq 20 gives
only V̇ ≤ 0); the argument that does for two arms at rest, LaSalle's invariance
principle, is in the :class:`Certificate` docstring and in ``docs/stability.md``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._bounds import CERTIFICATE_BOUNDS
from tandem._checks import (
    FloatArray,
    as_array,
    check_finite,
    finite_result,
    per_sample,
    positive,
    time_grid,
)
from tandem.errors import InputError, ShapeError
from tandem.stability.vdot import numeric_vdot

__all__ = ["CERTIFICATE_BOUNDS", "Certificate", "certificate_tolerance", "certify"]

_ZERO_ALLOWED = frozenset({"rtol", "atol"})


def certificate_tolerance(name: str, value: float, *, prefix: str = "") -> float:
    """``value`` checked as the certificate tolerance ``name`` (a key of
    :data:`CERTIFICATE_BOUNDS`): finite, > 0 (≥ 0 for ``rtol``, ``atol``) and at most its
    bound. ``prefix`` goes before the name in the message (``"certificate."`` for a
    scenario key).

    Raises:
        InputError: out of range (ShapeError, NonFiniteError for a non-number).
    """
    if name not in CERTIFICATE_BOUNDS:
        raise InputError(
            f"unknown certificate tolerance {name!r}; valid: {', '.join(CERTIFICATE_BOUNDS)}"
        )
    label = prefix + name
    checked = positive(value, label, allow_zero=name in _ZERO_ALLOWED)
    bound = CERTIFICATE_BOUNDS[name]
    if checked > bound:
        raise InputError(
            f"{label} must be ≤ {bound:g}, got {checked:g}: a looser tolerance lets a run "
            f"whose V rose or whose errors did not converge pass"
        )
    return checked


@dataclass(frozen=True)
class Certificate:
    """What a trajectory shows about eq 20 and about convergence.

    **What "convergence of e1, e2 and e_f" means here.** The closed loop (eqs 12, 13)
    has one equilibrium: ė1 = ė2 = 0, e1 = 0, e_f = 0. The follower target the paper calls
    x2d is reachable only if it agrees with eq 16, ``x2d = x1d + L + ks⁻¹ F_d``
    (:func:`~tandem.stability.follower_target`); any other x2d contradicts F_d and e2 then
    settles at a constant, not at 0. So ``e2`` must be measured from the eq 16 target, and
    then e2 = e1 + ks⁻¹ e_f → 0 follows from e1 → 0 and e_f → 0 (eq 18). The certificate
    checks all three norms over the last ``settle_fraction`` of the run, and also that V
    itself has fallen to ``energy_rtol·V0`` there (``converged_energy``): V → 0 exactly
    when the whole state converges, so this catches motion the errors cannot see, such as
    a redundant arm's undamped null-space motion (e1, e2, e_f settle, V does not).

    **Why they converge (LaSalle; the step the paper skips).** V (eq 14) is positive
    definite and radially unbounded in (ė1, e1, ė2, e_f) — for kp, ks SPD and kf > −1 — and
    the closed loop is autonomous (constant targets and F_d), so every trajectory
    approaches the largest invariant set inside {V̇ = 0} = {ė1 = 0} (kv SPD). On that set:

    1. ė1 ≡ 0 gives ë1 ≡ 0 and H1 ė1 = 0, so eq 12 reads kp e1 = e_f: e_f is constant
       because e1 is.
    2. ė_f ≡ 0 and eq 19, ė_f = −ks(ė1 − ė2) with ks invertible, give ė2 ≡ 0 = ė1.
    3. ė2 ≡ 0 gives ë2 ≡ 0 and H2 ė2 = 0, so eq 13 reads (kf+1)⁻¹·0 + e_f = 0: e_f = 0.
    4. Back in step 1, kp e1 = 0 and kp is invertible: e1 = 0.

    The invariant set is the equilibrium alone, so it is globally asymptotically stable.
    No follower damping is needed: the follower's motion always stretches the sensor,
    which moves the damped leader. LaSalle gives no rate, though: a light follower on a
    stiff sensor can take long to settle, and a finite run then fails the convergence
    checks (the optional follower damping speeds it up). The argument fails — and so does
    convergence — when

    - kf ≤ −1 (V is not positive definite; for kf < −1 the loop is unstable, at kf = −1
      the follower floats: it has no restoring force);
    - a degree of freedom moves without changing ė1 or e_f: a redundant arm's null-space
      motion (V̇ = 0 while q̇ ≠ 0 in the null space of J), which therefore needs damping
      of its own;
    - the model of eqs 12, 13 is violated: a delayed or sampled force measurement, or a
      gravity compensation with the wrong payload (``tandem.stability.limits``).

    This is the argument for **two arms with constant targets**. For the N-arm object
    it carries over to N = 2 and to N ≥ 3 with every follower damped, but not to N ≥ 3
    undamped followers: two of them in antiphase (equal ``(kf + 1) ks / m``) keep V
    constant with the leader and the object at rest, for ever (docs/stability.md). Along
    a moving reference the loop is not autonomous and LaSalle does not apply as it
    stands. In those cases the convergence checks are a finding of the run, not a
    consequence of eq 20.

    Attributes:
        passed: V non-increasing, predicted V̇ ≤ 0, the errors converged and V fell to
            ``energy_rtol·V0`` (or ``atol``).
        V_nonincreasing: ``max_rise ≤ rise_tolerance``.
        vdot_nonpositive: the predicted V̇ (eq 20 with its extra terms) was ≤ 0 throughout.
        converged: e1, e2, e_f and V all converged.
        converged_e1, converged_e2, converged_ef: ``tail_* ≤`` its tolerance.
        converged_energy: ``tail_energy ≤ energy_tolerance``.
        V0, V_final: V at the first and last samples [J].
        max_rise: the largest rise of V above its running minimum, ``max_j (V_j −
            min_{i≤j} V_i)`` [J]: it also catches a slow creep over many samples.
        rise_tolerance: ``rtol·|V0| + atol`` [J].
        max_Vdot: the largest slope of V between consecutive samples, max ΔV/Δt [W]:
            > 0 exactly when V rose somewhere (a numeric V̇ of first order; the
            second-order :func:`~tandem.stability.numeric_vdot` is used for
            ``vdot_mismatch``).
        max_Vdot_predicted: the largest predicted V̇ [W] (≤ 0 by eq 20).
        vdot_mismatch: ``max |numeric V̇ − predicted V̇|`` [W], a check that the
            trajectory follows eqs 12, 13 (its size depends on the sampling).
        final_e1, final_e2: ``|e1|``, ``|e2|`` at the last sample [m].
        final_ef: ``|e_f|`` at the last sample [N].
        tail_e1, tail_e2, tail_ef: the largest norms over the settling window.
        tail_energy: the largest V over the settling window [J].
        position_tol [m], force_tol [N]: the convergence tolerances.
        energy_tolerance: ``max(energy_rtol·|V0|, atol)`` [J].
        settle_time: the start of the settling window [s].
        duration: t_end − t_0 [s]; samples: the number of samples.
    """

    passed: bool
    V_nonincreasing: bool
    vdot_nonpositive: bool
    converged: bool
    converged_e1: bool
    converged_e2: bool
    converged_ef: bool
    converged_energy: bool
    V0: float
    V_final: float
    max_rise: float
    rise_tolerance: float
    max_Vdot: float  # noqa: N815 (the name of the quantity, V̇)
    max_Vdot_predicted: float  # noqa: N815
    vdot_mismatch: float
    final_e1: float
    final_e2: float
    final_ef: float
    tail_e1: float
    tail_e2: float
    tail_ef: float
    tail_energy: float
    position_tol: float
    force_tol: float
    energy_tolerance: float
    settle_time: float
    duration: float
    samples: int

    @property
    def failures(self) -> list[str]:
        """One sentence for each check that failed (empty when ``passed``)."""
        reasons = []
        if not self.V_nonincreasing:
            reasons.append(
                f"V rose by {self.max_rise:.3g} J, more than the tolerance "
                f"{self.rise_tolerance:.3g} J"
            )
        if not self.vdot_nonpositive:
            reasons.append(f"the predicted V̇ reached {self.max_Vdot_predicted:.3g} W > 0")
        for name, ok, value, tol, unit in (
            ("e1", self.converged_e1, self.tail_e1, self.position_tol, "m"),
            ("e2", self.converged_e2, self.tail_e2, self.position_tol, "m"),
            ("e_f", self.converged_ef, self.tail_ef, self.force_tol, "N"),
        ):
            if not ok:
                reasons.append(
                    f"|{name}| is {value:.3g} {unit} after t = {self.settle_time:.3g} s, above "
                    f"the tolerance {tol:.3g} {unit}"
                )
        if not self.converged_energy:
            reasons.append(
                f"V is still {self.tail_energy:.3g} J after t = {self.settle_time:.3g} s (V0 = "
                f"{self.V0:.3g} J), above {self.energy_tolerance:.3g} J: something still moves"
            )
        return reasons

    def summary(self) -> dict[str, bool | float | int]:
        """The fields as a JSON-serialisable dict, plus ``final_position_error`` (= final
        |e1| [m]) and ``final_force_error`` (= final |e_f| [N])."""
        out: dict[str, bool | float | int] = asdict(self)
        out["final_position_error"] = self.final_e1
        out["final_force_error"] = self.final_ef
        return out


def _errors(value: ArrayLike, samples: int, name: str) -> FloatArray:
    """A trajectory of error vectors ``(T, n)``; ``(T,)`` is read as ``(T, 1)``."""
    arr = check_finite(as_array(value, name), name)
    if arr.ndim == 1 and arr.shape[0] == samples:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != samples:
        raise ShapeError(
            f"{name} must have shape ({samples}, n) (one row per sample), got {arr.shape}"
        )
    return arr


@finite_result
def certify(
    time: ArrayLike,
    lyapunov_values: ArrayLike,
    vdot_predicted: ArrayLike,
    e1: ArrayLike,
    e2: ArrayLike,
    ef: ArrayLike,
    *,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    position_tol: float = 1e-3,
    force_tol: float = 1e-2,
    energy_rtol: float = 1e-2,
    settle_fraction: float = 0.05,
) -> Certificate:
    """Check eq 20 and convergence along one sampled trajectory.

    Args:
        time: t [s], ``(T,)`` strictly increasing, T ≥ 2.
        lyapunov_values: V of eq 14 [J], ``(T,)`` (:func:`~tandem.stability.lyapunov`).
        vdot_predicted: V̇ of eq 20 with its extra dissipation [W], ``(T,)``
            (:func:`~tandem.stability.predicted_vdot`).
        e1: x1 − x1d [m] (eq 9), ``(T, n)`` (``(T,)`` for n = 1).
        e2: x2 − x2d [m] (eq 10) with x2d from eq 16
            (:func:`~tandem.stability.follower_target`), ``(T, n)``.
        ef: F_c − F_d [N] (eq 11), ``(T, n)``.
        rtol, atol: the integration tolerance on V [-, J]: V may rise above its running
            minimum by at most ``rtol·|V0| + atol``.
        position_tol: convergence tolerance on |e1| and |e2| [m].
        force_tol: convergence tolerance on |e_f| [N].
        energy_rtol: V must fall to ``energy_rtol·|V0|`` (or ``atol``) in the settling
            window [-].
        settle_fraction: the final fraction of the run (0 < f ≤ 1) over which the errors
            must stay within their tolerances (at least the last sample), so that an
            oscillation that happens to cross zero at the end does not pass.

        Each tolerance is bounded by :data:`CERTIFICATE_BOUNDS`, so that no choice of
        tolerances makes a certificate that cannot fail.

    Raises:
        ShapeError, NonFiniteError, InputError: bad shapes, values or tolerances.
    """
    t = time_grid(time)
    count = t.shape[0]
    values = per_sample(lyapunov_values, (count,), "lyapunov_values")
    predicted = per_sample(vdot_predicted, (count,), "vdot_predicted")
    err1 = _errors(e1, count, "e1")
    err2 = _errors(e2, count, "e2")
    errf = _errors(ef, count, "ef")
    rel = certificate_tolerance("rtol", rtol)
    abs_tol = certificate_tolerance("atol", atol)
    pos_tol = certificate_tolerance("position_tol", position_tol)
    frc_tol = certificate_tolerance("force_tol", force_tol)
    energy_rel = certificate_tolerance("energy_rtol", energy_rtol)
    fraction = certificate_tolerance("settle_fraction", settle_fraction)

    rise = values - np.minimum.accumulate(values)
    max_rise = float(rise.max())
    rise_tolerance = rel * abs(float(values[0])) + abs_tol
    vdot_numeric = numeric_vdot(t, values)

    settle_time = float(t[-1] - fraction * (t[-1] - t[0]))
    tail = t >= settle_time
    tail[-1] = True
    norms1 = np.linalg.norm(err1, axis=1)
    norms2 = np.linalg.norm(err2, axis=1)
    normsf = np.linalg.norm(errf, axis=1)
    tail_e1, tail_e2, tail_ef = (float(n[tail].max()) for n in (norms1, norms2, normsf))
    tail_v = float(values[tail].max())
    energy_tolerance = max(energy_rel * abs(float(values[0])), abs_tol)

    nonincreasing = max_rise <= rise_tolerance
    nonpositive = float(predicted.max()) <= abs_tol
    ok1, ok2, okf = tail_e1 <= pos_tol, tail_e2 <= pos_tol, tail_ef <= frc_tol
    ok_v = tail_v <= energy_tolerance
    converged = ok1 and ok2 and okf and ok_v
    return Certificate(
        passed=bool(nonincreasing and nonpositive and converged),
        V_nonincreasing=bool(nonincreasing),
        vdot_nonpositive=bool(nonpositive),
        converged=bool(converged),
        converged_e1=bool(ok1),
        converged_e2=bool(ok2),
        converged_ef=bool(okf),
        converged_energy=bool(ok_v),
        V0=float(values[0]),
        V_final=float(values[-1]),
        max_rise=max_rise,
        rise_tolerance=rise_tolerance,
        max_Vdot=float((np.diff(values) / np.diff(t)).max()),
        max_Vdot_predicted=float(predicted.max()),
        vdot_mismatch=float(np.abs(vdot_numeric - predicted).max()),
        final_e1=float(norms1[-1]),
        final_e2=float(norms2[-1]),
        final_ef=float(normsf[-1]),
        tail_e1=tail_e1,
        tail_e2=tail_e2,
        tail_ef=tail_ef,
        tail_energy=tail_v,
        position_tol=pos_tol,
        force_tol=frc_tol,
        energy_tolerance=energy_tolerance,
        settle_time=settle_time,
        duration=float(t[-1] - t[0]),
        samples=int(count),
    )
