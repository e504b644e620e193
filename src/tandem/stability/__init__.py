"""tandem.stability: the paper's Lyapunov argument (eqs 14–20), as code that runs.

- :func:`lyapunov` / :func:`lyapunov_terms` / :func:`point_lyapunov`: V of eq 14 in its
  joint-space kinetic-energy form, for one state or a trajectory.
- :func:`predicted_vdot` (eq 20 plus extra dissipation) and :func:`numeric_vdot`.
- :func:`tracking_vdot` → :class:`TrackingVdot`: V and V̇ along a moving reference (the
  tracking case, N arms and an object), with the energy the prediction does not explain;
  :func:`tracking_kinetic_energy` gives an arm's term from q̇, M, J and ẋ_d, and
  :func:`load_imbalance`, :func:`reference_mismatch` the two residual signals.
- :func:`certify` → :class:`Certificate`: V non-increasing, the largest V̇, and
  convergence of e1, e2, e_f (the LaSalle step the paper leaves out); its tolerances are
  bounded by :data:`CERTIFICATE_BOUNDS` (:func:`certificate_tolerance` checks one).
- :func:`prove` / :func:`derive` → :class:`ProofReport`: eq 14 → 15 → 20 with sympy,
  for general n and explicit n = 1, 2, 3, under stated :class:`Premises`; the N-arm
  object case (a star of wrist springs, N = 2, 3, 4; :class:`StarPremises`,
  :class:`StarReport`); and both along a moving reference with feed-forward
  (:class:`TrackingPremises`, :class:`TrackingReport`). All of it proves V̇ ≤ 0;
  convergence is argued separately, and for N ≥ 3 undamped followers it does not hold
  (docs/stability.md).
- :mod:`tandem.stability.limits`: where "always stable" stops holding (kf ≤ −1, a
  delayed force measurement, a sampled controller, a wrong payload) for the 1-D point
  model: :func:`margins` (the model itself is :mod:`tandem.stability.loop`), and
  :func:`plot_limits` (:mod:`tandem.stability.limits_figure`, also the CLI).

The functions are pure and work on arrays, so any engine can call them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from tandem.stability import limits
from tandem.stability.certificate import (
    CERTIFICATE_BOUNDS,
    Certificate,
    certificate_tolerance,
    certify,
)
from tandem.stability.limits import LinearLoop, margins
from tandem.stability.limits_figure import plot_limits
from tandem.stability.lyapunov import (
    LyapunovTerms,
    follower_metric,
    follower_target,
    force_error,
    kinetic_energy,
    lyapunov,
    lyapunov_terms,
    point_lyapunov,
)
from tandem.stability.tracking import (
    TrackingVdot,
    load_imbalance,
    reference_mismatch,
    tracking_kinetic_energy,
    tracking_vdot,
)
from tandem.stability.vdot import (
    damping_power,
    follower_damping_power,
    null_space_damping_power,
    numeric_vdot,
    predicted_vdot,
)

if TYPE_CHECKING:
    from tandem.stability.proof import (
        Premises,
        ProofReport,
        ProofSection,
        ProofStep,
        StarPremises,
        StarReport,
        TrackingPremises,
        TrackingReport,
        derive,
        prove,
    )

_PROOF_NAMES = frozenset(
    {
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
    }
)


def __getattr__(name: str) -> object:
    # The symbolic proof needs sympy (about a quarter of a second to import): load it
    # only when asked for, so that simulations and the CLI start fast.
    if name in _PROOF_NAMES:
        from tandem.stability import proof

        return getattr(proof, name)
    raise AttributeError(f"module 'tandem.stability' has no attribute {name!r}")


__all__ = [
    "CERTIFICATE_BOUNDS",
    "Certificate",
    "LinearLoop",
    "LyapunovTerms",
    "Premises",
    "ProofReport",
    "ProofSection",
    "ProofStep",
    "StarPremises",
    "StarReport",
    "TrackingPremises",
    "TrackingReport",
    "TrackingVdot",
    "certificate_tolerance",
    "certify",
    "damping_power",
    "derive",
    "follower_damping_power",
    "follower_metric",
    "follower_target",
    "force_error",
    "kinetic_energy",
    "limits",
    "load_imbalance",
    "lyapunov",
    "lyapunov_terms",
    "margins",
    "null_space_damping_power",
    "numeric_vdot",
    "plot_limits",
    "point_lyapunov",
    "predicted_vdot",
    "prove",
    "reference_mismatch",
    "tracking_kinetic_energy",
    "tracking_vdot",
]
