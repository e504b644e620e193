"""What the symbolic derivation of eq 14 → eq 20 may assume (:class:`Premises`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from tandem.errors import InputError

__all__ = ["FollowerGain", "Premises"]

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
