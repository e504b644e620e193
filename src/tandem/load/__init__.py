"""Load distribution between arms holding one object (the paper's section 3, and beyond).

Conventions (binding, across tandem): a wrench is ``[force(3), torque(3)]``; ``F_k`` is
the wrench the object exerts on end-effector k, world-aligned at the grasp point, so
``τ_k = B_k − J_kᵀ F_k`` (eq 32, 33); ``F_o = Σ_k W_k F_k`` (eq 28/29); θ is arm 1's
(index 0's) share of ``F_o``; Jacobians are 6×n and world-aligned.

* :func:`grasp_matrix`, :func:`internal_basis`: the grasp matrix W (eq 28, 29) and its
  null space.
* :func:`split`, :func:`split_shares`, :func:`joint_torques`: eq 31 and eqs 32–33.
* :func:`optimal_theta`, :func:`optimal_split`, :func:`even_split_residual`: eq 37 (exact,
  batched), eq 38 and the true form of eq 39.
* :func:`optimal_shares`: the exact optimum on the simplex for N arms.
* :func:`distribute`: every wrench component free, with torque limits, internal-wrench
  bounds and friction cones (a QP, DAQP by default); :func:`build_distribution` then
  :func:`solve_distribution` do the same in two steps. Failures raise.
* :func:`identify_load`: mass and centre of mass from static wrist readings.
"""

from tandem.load.build import build_distribution
from tandem.load.distribute import Distribution, distribute, solve_distribution
from tandem.load.grasp import grasp_matrix, internal_basis
from tandem.load.identify import LoadEstimate, identify_load
from tandem.load.limits import FrictionCone
from tandem.load.problem import DistributionProblem
from tandem.load.shares import optimal_shares
from tandem.load.split import joint_torques, split, split_shares
from tandem.load.theta import OptimalSplit, even_split_residual, optimal_split, optimal_theta

__all__ = [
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
]
