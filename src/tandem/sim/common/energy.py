"""The one place where the engine evaluates V (eq 14) and the predicted V̇ (eq 20).

It takes the quantities the recorder logged along a run and hands them to
:mod:`tandem.stability`, which owns the formulas; nothing here re-derives them.
"""

from __future__ import annotations

import numpy as np

from tandem._checks import FloatArray
from tandem.control import Team, gains
from tandem.errors import InputError
from tandem.stability import (
    damping_power,
    follower_damping_power,
    follower_metric,
    lyapunov,
    point_lyapunov,
    predicted_vdot,
)


def proven(team: Team) -> bool:
    """Whether eq 14 can be a Lyapunov function for this team's ``k_f``
    (:func:`tandem.control.gains.kf_in_proof`; the mass is checked with V)."""
    return gains.kf_in_proof(team.follower.kf)


def lyapunov_values(team: Team, log: dict[str, FloatArray]) -> FloatArray:
    """V of eq 14 [J] per sample, in its joint-space kinetic-energy form.

    ``log`` holds the recorder's arrays: ``x1, x2, v1, v2`` (T, m), ``kinetic1``,
    ``kinetic2`` (T,) = ½ q̇ᵀ D(q) q̇, and ``mass2`` (T, n, n) = D2. Returns NaN when
    ``k_f`` is outside the proof (eq 14 then is no Lyapunov function).
    """
    if not proven(team):
        return np.full(log["t"].shape, np.nan)
    e1 = log["x1"] - team.leader.target
    ef = log["fc"] - team.desired_force
    kp, kf, ks = team.leader.kp, team.follower.kf, team.stiffness
    if team.follower.kf_scalar is not None:
        return np.asarray(lyapunov(log["kinetic1"], log["kinetic2"], e1, ef, kp, kf, ks))
    # A matrix k_f: only with a constant point mass, where (I + k_f)⁻¹ D2 is the weight.
    # An unproven one (or a real arm's mass) has no such weight: there is nothing to
    # certify, as for k_f ≤ −1.
    if "mass2" not in log or log["mass2"].shape[-1] != team.dof:
        return np.full(log["t"].shape, np.nan)
    try:
        follower_metric(kf, log["mass2"][0])
    except InputError:
        return np.full(log["t"].shape, np.nan)
    terms = point_lyapunov(
        log["x1"],
        log["v1"],
        log["x2"],
        log["v2"],
        mass_leader=log["mass1"][0],
        mass_follower=log["mass2"][0],
        kp=kp,
        kf=kf,
        ks=ks,
        target_leader=team.leader.target,
        length=team.sensor.length_vector(team.dof),
        desired_force=team.desired_force,
    )
    return np.asarray(terms.total)


def predicted_vdots(
    team: Team, log: dict[str, FloatArray], lyapunov: FloatArray | None = None
) -> FloatArray:
    """V̇ of eq 20 plus the extra dissipation [W] per sample::

    V̇ = −ė1ᵀ k_v ė1 − k_null|N1 q̇1|² − ė2ᵀ(I + k_f)⁻¹ k_d ė2 − k_null|N2 q̇2|²/(1 + k_f)

    ``self1``, ``self2`` in ``log`` are the self-motions ``N q̇``; a log without them (a
    point arm, which has none) has no null-space terms. NaN outside the proof, that is
    where V (:func:`lyapunov_values`) is NaN: the gains (and D2 for a matrix ``k_f``)
    decide it, so the first sample of ``lyapunov`` (V along the same log, when the caller
    has it) or of V evaluated there alone tells.
    """
    first = (
        lyapunov_values(team, {key: values[:1] for key, values in log.items()})
        if lyapunov is None
        else lyapunov[:1]
    )
    if not proven(team) or not np.isfinite(first).all():
        return np.full(log["t"].shape, np.nan)
    follower = team.follower
    dissipation = []
    if "self1" in log:
        dissipation.append(damping_power(log["self1"], team.leader.null_damping))
    c = follower.kf_scalar
    if c is not None and "self2" in log:
        dissipation.append(
            damping_power(log["self2"], follower.null_damping, scale=1.0 / (1.0 + c))
        )
    if follower.damping is not None:
        dissipation.append(follower_damping_power(log["v2"], follower.damping, follower.kf))
    return np.asarray(predicted_vdot(log["v1"], team.leader.kv, dissipation=dissipation))
