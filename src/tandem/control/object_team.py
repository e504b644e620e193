"""N arms holding one object, each through its own wrist sensor: the star team.

One leader runs eq 3 on its end-effector position, and each of the N − 1 followers runs
eq 4 on its own sensor, with its own gain ``kf_k`` and its own desired wrench ``F_d,k``.
In tandem's convention ``F_k`` is the wrench the object exerts on end-effector k (what
its wrist sensor reads), so the laws are::

    f_1 = k_p (x1d − x1) − k_v ẋ1 − F_d,1      (eq 3; closed loop D1 ẍ1 = f_1 + F_1)
    f_k = k_f,k (F_k − F_d,k) − F_d,k          (eq 4; Dk ẍk = (1 + kf_k)(F_k − F_d,k))

(the follower of :class:`~tandem.control.Follower` in the paper's sign, which reads the
tension ``F_c = −F_k`` and wants ``−F_d,k``). The desired wrenches come from the load
distribution at the current state, recomputed at every control step from the current
Jacobians and biases: θ* of eq 37 (:func:`tandem.load.optimal_theta`) for two arms, the
exact N-arm shares (:func:`tandem.load.optimal_shares`) otherwise, or given by hand
(constant). With the shares θ_k, ``F_d,k = θ_k W_k⁻¹ F̂_o`` restricted to the task axes,
so ``Σ_k G_k F_d,k = F̂_o`` (eq 31 for N arms), ``F̂_o`` the modelled load.

``ObjectTeam`` is separate from :class:`~tandem.control.Team`, which stays the paper's
two-arm team (one spring between the tips, no object).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, matrix, read_only, shown, vector
from tandem.control.feedback import ArmFeedback
from tandem.control.follower import Follower
from tandem.control.leader import Leader
from tandem.errors import InputError
from tandem.load import grasp_matrix, optimal_shares, optimal_theta

__all__ = ["AXES", "ObjectTeam", "grasp_maps"]

AXES = ("x", "y", "z", "rx", "ry", "rz")
"""The task axes a star team may use, in the wrench order [force, torque]."""


def grasp_maps(offsets_object: ArrayLike, axes: Sequence[str]) -> FloatArray:
    """``G_k`` ``(N, n, n)``: eq 29's ``W_k`` restricted to the task axes.

    ``offsets_object`` ``(N, 3)`` are the grasp points from the object's reference point
    [m] (object frame = world at the reference orientation). For translational axes only,
    every ``G_k`` is the identity.
    """
    offsets = np.asarray(offsets_object, dtype=float)
    w = grasp_matrix(offsets).reshape(6, offsets.shape[0], 6).transpose(1, 0, 2)
    rows = [AXES.index(a) for a in axes]
    return np.ascontiguousarray(w[:, rows][:, :, rows])


@dataclass(frozen=True)
class _StarRecord:
    leader: Leader
    followers: tuple[Follower, ...]
    axes: tuple[str, ...]
    grasp: FloatArray  # (N, n, n)
    offsets: FloatArray  # (N, 3) [m]
    load: FloatArray  # F̂_o (n,) [N, N m]
    fixed: FloatArray | None  # (N, n) hand-given F_d,k


class ObjectTeam(_StarRecord):
    """A leader and N − 1 followers around one object (see the module docstring).

    Args:
        leader: eq 3's controller (its ``target`` is x1d [m]).
        followers: one :class:`Follower` per follower arm (their own ``desired_force`` is
            not used: the team computes ``F_d,k``).
        axes: the task axes, a subsequence of :data:`AXES` (``("x", "z")``, ...).
        offsets: ``(N, 3)`` grasp points from the object's reference point [m], leader first.
        load: ``F̂_o`` [N (, N m)] in the task axes, the load the team believes it carries
            (``m̂ g`` restricted to the axes).
        desired: ``(N, n)`` hand-given desired wrenches [N]; None to distribute ``load``.
    """

    def __init__(
        self,
        leader: Leader,
        followers: Sequence[Follower],
        axes: Sequence[str],
        offsets: ArrayLike,
        load: ArrayLike,
        desired: ArrayLike | None = None,
    ) -> None:
        names = tuple(axes) if isinstance(axes, Sequence) and not isinstance(axes, str) else ()
        if (
            not names
            or not all(isinstance(a, str) and a in AXES for a in names)
            or list(names) != sorted(set(names), key=AXES.index)
        ):
            raise InputError(f"axes must be distinct, in the order {AXES}, got {shown(axes)}")
        n = len(names)
        arms = 1 + len(followers)
        if arms < 2:
            raise InputError(f"a team needs one leader and at least one follower, got {arms} arm")
        sizes = [leader.dof, *(f.dof for f in followers)]
        for index, size in enumerate(sizes):
            if size != n:
                raise InputError(f"arm {index} has {size} task dimensions, expected {n}")
        offs = matrix(offsets, arms, 3, "offsets")
        maps = grasp_maps(offs, names)
        wrench = vector(load, n, "load")
        fixed = None if desired is None else matrix(desired, arms, n, "desired")
        super().__init__(
            leader,
            tuple(followers),
            names,
            read_only(maps),
            read_only(offs),
            read_only(wrench),
            None if fixed is None else read_only(fixed),
        )

    @property
    def arms(self) -> int:
        """N, the number of arms."""
        return 1 + len(self.followers)

    @property
    def dof(self) -> int:
        """Task dimensions n."""
        return len(self.axes)

    @property
    def rotational(self) -> bool:
        """Whether the task has rotational axes (then the grasp maps couple them)."""
        return any(a.startswith("r") for a in self.axes)

    def imbalance(self, desired: FloatArray, load: FloatArray | None = None) -> FloatArray:
        """``w − Σ_k G_k F_d,k`` [N (, N m)]: zero when the desired wrenches balance ``load``
        (by default the team's own ``F̂_o``)."""
        total = np.einsum("kij,kj->i", self.grasp, desired)
        return (self.load if load is None else load) - total

    def shares(self, arms: Sequence[ArmFeedback], biases: Sequence[FloatArray]) -> FloatArray:
        """θ_k (N,) of the energy-optimal split at this state (eq 37 for two arms)."""
        rows = [AXES.index(a) for a in self.axes]
        jacobians = []
        for fb in arms:
            full = np.zeros((6, fb.jacobian.shape[1]))
            full[rows] = fb.jacobian
            jacobians.append(full)
        wrench = np.zeros(6)
        wrench[rows] = self.load
        offsets = self.offsets if self.rotational else None
        if self.arms == 2:
            theta = float(optimal_theta(tuple(biases), tuple(jacobians), wrench, offsets=offsets))
            return np.array([theta, 1.0 - theta])
        return optimal_shares(list(biases), jacobians, wrench, offsets=offsets)

    def desired_wrenches(
        self, arms: Sequence[ArmFeedback], biases: Sequence[FloatArray]
    ) -> tuple[FloatArray, FloatArray]:
        """``(F_d (N, n), θ (N,))``: the desired wrenches and the shares behind them
        (θ is NaN for hand-given wrenches)."""
        if self.fixed is not None:
            return self.fixed, np.full(self.arms, np.nan)
        theta = self.shares(arms, biases)
        loads = np.broadcast_to(self.load, (self.arms, self.dof))[..., None]
        moved = np.linalg.solve(self.grasp, loads)[..., 0]  # G_k⁻¹ F̂_o
        return theta[:, None] * moved, theta

    def torques(
        self,
        arms: Sequence[ArmFeedback],
        readings: FloatArray,
        desired: FloatArray,
    ) -> list[FloatArray]:
        """Joint torques per arm [N·m] for the readings ``F_k`` (N, n) and ``F_d,k``."""
        out = [self.leader.torque(arms[0], desired[0])]
        for k, follower in enumerate(self.followers, start=1):
            out.append(follower.torque(arms[k], -readings[k], desired_force=-desired[k]))
        return out
