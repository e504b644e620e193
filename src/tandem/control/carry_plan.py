"""What a carry is asked to do, and what one of its control steps returns.

* :class:`CarryGains`: the gains of eq 3 (6-D) and eq 4, and the sensors' stiffness;
* :class:`CarryPlan`: the grasps, the object's path and the task's timing;
* :class:`CarryCommand`: one control step's torques and what the monitors log.

The controller that uses them is :class:`tandem.control.carry.CarryController`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_checks import check_gain_fields
from tandem.control.gains import follower_gain
from tandem.control.path import MinJerkPath
from tandem.errors import GainError

__all__ = ["CarryCommand", "CarryGains", "CarryPlan"]


@dataclass(frozen=True)
class CarryGains:
    """Gains of the two laws (the same PD serves both arms while they are positioned).

    Attributes:
        kp, kp_rot: ``K_p`` [N/m], [N m/rad].
        kv, kv_rot: ``K_v`` [N s/m], [N m s/rad].
        kf: the follower's force gain ``k_f`` > −1 (eq 4).
        stiffness, torsional_stiffness: the sensors' ``k_s`` [N/m], ``k_r`` [N m/rad]
            (for V's spring terms).
        feedforward: add what a careful engineer adds to eqs 3 and 4 for the motion: the
            path's acceleration through each arm's task-space model (eq 2) and a smooth
            blend of ``F_d`` at the switch from the identification hold to the split
            (:class:`~tandem.control.carry.CarryController`). False: the laws are eqs 3
            and 4 exactly.
        blend_force_rate, blend_moment_rate: the fastest the blend changes ``F_d`` [N/s],
            [N m/s] (its duration follows from the gap it closes).
        follower_damping, follower_damping_rot: each follower's damping ``k_d`` on its
            end-effector twist less the reference's [N s/m], [N m s/rad] (with
            ``feedforward``; the paper engine's follower damping, on the tracking error).
        blend_pose_time: how long the leader's target takes from where the leader held
            at the carry's start to the path's target [s] (0: no pose blend).
    """

    kp: float
    kp_rot: float
    kv: float
    kv_rot: float
    kf: float
    stiffness: float
    torsional_stiffness: float
    feedforward: bool = True
    blend_force_rate: float = 30.0
    blend_moment_rate: float = 4.0
    blend_pose_time: float = 0.2
    follower_damping: float = 200.0
    follower_damping_rot: float = 4.0

    def __post_init__(self) -> None:
        check_gain_fields(self)  # real numbers (a string, an array, a complex: GainError)
        for name in (
            "kp", "kp_rot", "kv", "kv_rot", "stiffness", "torsional_stiffness",
            "blend_force_rate", "blend_moment_rate",
        ):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise GainError(f"{name} must be a finite number > 0, got {value}")
        for name in ("blend_pose_time", "follower_damping", "follower_damping_rot"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise GainError(f"{name} must be a finite number ≥ 0, got {value}")
        follower_gain(self.kf, 1, "kf", unproven=False)


@dataclass(frozen=True)
class CarryPlan:
    """What the cell is asked to do, in the controller's terms.

    Attributes:
        grasp_offsets: per arm, the grasp point in the object frame [m].
        grasp_rotations: per arm, the end-effector orientation in the object frame.
        object_start: the object's planned start pose in the world (4×4).
        path: the object's centre-of-mass path in the world during the carry.
        approach_time: how long the arms take to move into the grasp [s].
        close_time: when the grippers close [s] (≥ approach_time).
        identify_time: how long the arms hold still after closing [s].
        internal_wrench: ``F_i`` [N, N m], arm 1's internal wrench (eq 31).
    """

    grasp_offsets: tuple[FloatArray, ...]
    grasp_rotations: tuple[FloatArray, ...]
    object_start: FloatArray
    path: MinJerkPath
    approach_time: float
    close_time: float
    identify_time: float
    internal_wrench: FloatArray

    @property
    def carry_time(self) -> float:
        """When the carry starts [s]."""
        return self.close_time + self.identify_time

    def grasp_pose(self, k: int, object_pose: FloatArray) -> FloatArray:
        """Arm k's end-effector pose (4×4) when the object is at ``object_pose``."""
        pose = np.eye(4)
        pose[:3, :3] = object_pose[:3, :3] @ self.grasp_rotations[k]
        pose[:3, 3] = object_pose[:3, :3] @ self.grasp_offsets[k] + object_pose[:3, 3]
        return pose


@dataclass
class CarryCommand:
    """One control step's output and what the monitors log."""

    torques: list[FloatArray]
    close_grasp: bool
    phase: str
    theta: float
    desired_wrenches: FloatArray  # (2, 6) [N, N m]
    load_wrench: FloatArray  # F̂_o (6) [N, N m]
    energy: float  # Σ|τ_k(θ*)|² of eqs 32–33 [N² m²]
    energy_even: float  # the same at θ = ½
    lyapunov: float  # V [J]
    position_error: float  # |x1d − x1| [m]
    force_error: float  # |F_k − F_d,k| force part, the worst follower's [N]
    wrenches: FloatArray  # (2, 6) F_k as the controller read them
    offsets: FloatArray  # (N, 3) grasp points relative to the estimated COM, world [m]
    shares: FloatArray  # (N,) θ_k, each arm's share of F̂_o (θ*, 1 − θ* for two arms)
    held_wrenches: FloatArray | None = None
    """(N, 6) the wrenches the arms are asked to hold [N, N m]: ``desired_wrenches`` (eq 31)
    plus the blend of the phase switch; None: ``desired_wrenches`` themselves."""
    grip: FloatArray | None = None
    """(N,) friction grasps: each gripper's grip command [N] (negative: held open); None
    for weld grasps."""

    @property
    def held(self) -> FloatArray:
        """:attr:`held_wrenches`, or ``desired_wrenches`` where there is no blend."""
        return self.desired_wrenches if self.held_wrenches is None else self.held_wrenches

    @classmethod
    def positioning(
        cls,
        torques: list[FloatArray],
        close: bool,
        phase: str,
        energy: float,
        position_error: float,
        wrenches: FloatArray,
    ) -> CarryCommand:
        """The command of a step before the carry (no load is shared yet: the shares are
        even, the desired wrenches, load and offsets zero, V and the force error NaN)."""
        count = len(torques)
        return cls(
            torques, close, phase, 1.0 / count, np.zeros((count, 6)), np.zeros(6), energy,
            energy, math.nan, position_error, math.nan, wrenches, np.zeros((count, 3)),
            np.full(count, 1.0 / count),
        )  # fmt: skip
