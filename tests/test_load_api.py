"""The public facade of tandem.load."""

from __future__ import annotations

import tandem.load

EXPECTED = {
    "Distribution",
    "DistributionProblem",
    "FrictionCone",
    "LoadEstimate",
    "OptimalSplit",
    "build_distribution",
    "distribute",
    "even_split_residual",
    "grasp_matrix",
    "identify_load",
    "internal_basis",
    "joint_torques",
    "optimal_shares",
    "optimal_split",
    "optimal_theta",
    "solve_distribution",
    "split",
    "split_shares",
}


def test_all_is_pinned():
    assert set(tandem.load.__all__) == EXPECTED
    assert sorted(tandem.load.__all__) == list(tandem.load.__all__)
    for name in EXPECTED:
        assert getattr(tandem.load, name).__doc__, name
