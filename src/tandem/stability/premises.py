"""What the symbolic derivation of eq 14 → eq 20 may assume (:class:`Premises`), and
what its tracking case assumes on top (:class:`TrackingPremises`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from tandem.errors import InputError

__all__ = ["FollowerGain", "Premises", "TrackingPremises"]

FollowerGain = Literal["scalar", "matrix", "matrix_symmetric_metric"]
_FOLLOWER_GAINS = ("scalar", "matrix", "matrix_symmetric_metric")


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
            eq 15 and eq 20 then carry −ė2ᵀ (kf+1)⁻¹ c ė2 (and, for the N-arm object,
            −ėkᵀ (kf_k+1)⁻¹ c_k ėk for every follower k).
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
class TrackingPremises:
    """What the tracking case of the derivation assumes, beyond :class:`Premises`.

    The errors are taken against a reference path ``x_kd(t)`` (with known ``ẋ_kd``,
    ``ẍ_kd``) and reference wrenches ``F_d(t)`` (with known ``Ḟ_d``): ``e_k = x_k − x_kd``,
    ``e_f = F_c − F_d`` (eqs 9–11 with time-varying targets). The defaults make
    V̇ = −ė1ᵀ kv ė1 (eq 20) hold along the motion; each one dropped leaves a residual.

    Attributes:
        feed_forward: each arm's law adds its reference acceleration through its own
            task-space model, ``D_k(x) ẍ_kd + H_k ẋ_kd`` (eqs 3, 4 with feed-forward);
            without it eqs 7, 8 are not eqs 12, 13 in the tracking errors.
        consistent_references: the reference path and wrenches agree with the sensor
            (eq 16 along the path): ``Ḟ_d = ks (ẋ2d − ẋ1d)``; for the N-arm object
            ``Ḟ_d,k = K_s,k (G_kᵀ ẏ_d − ẋ_kd)``. Without it eq 19 does not hold in the
            tracking errors.
        damping_on_error: the optional follower damping acts on the velocity error,
            ``−c (ẋ2 − ẋ2d)``; on ``−c ẋ2`` it brakes the reference motion too.
        inertial_wrench: N-arm object: the desired wrenches also carry the object's
            inertial wrench along the path, ``Σ_k G_k F_d,k = w − Do ÿ_d − Ho ẏ_d``
            (the load balance in motion); without it only ``Σ_k G_k F_d,k = w``.
    """

    feed_forward: bool = True
    consistent_references: bool = True
    damping_on_error: bool = True
    inertial_wrench: bool = True

    def describe(self) -> list[str]:
        """The tracking premises in words, one a line."""
        return [
            "errors against a reference path x_d(t) and reference wrenches F_d(t)",
            "feed-forward D_k(x) ẍ_kd + H_k ẋ_kd in each arm's law"
            if self.feed_forward
            else "NO reference feed-forward in the laws",
            "Ḟ_d = ks (ẋ2d − ẋ1d), Ḟ_d,k = K_s,k (G_kᵀ ẏ_d − ẋ_kd) (eq 16 along the path)"
            if self.consistent_references
            else "reference wrenches NOT consistent with the reference path",
            "follower damping on the velocity error −c (ẋ_k − ẋ_kd)"
            if self.damping_on_error
            else "follower damping on the absolute velocity −c ẋ_k",
            "Σ_k G_k F_d,k = w − Do ÿ_d − Ho ẏ_d (the object's inertial wrench in F_d)"
            if self.inertial_wrench
            else "F_d balances only the static load: Σ_k G_k F_d,k = w",
        ]
