"""What the carry's plan holds at the switch from the identification hold, and where it
places the grasps: :class:`HeldPlan`, a base of
:class:`~tandem.control.carry_motion.CarryMotion`.

The plan (eq 31's F_d with the blend of the phase switch) takes no single reading, so that
the wrist sensors' noise stays out of it: the blend starts from F_h, each arm's mean
wrench over the hold's last :data:`HELD_MEAN_TIME`, and the split's grasp points (eq 29's
levers ``r_k``) are each end-effector deflected through its sensor's compliance by the
last carry step's held wrench, not by the reading (docs/mujoco.md, *The verdict under
noise*).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_plan import CarryCommand, CarryPlan
from tandem.control.path import rotation_exp

__all__ = ["HELD_MEAN_TIME", "HeldPlan"]

HELD_MEAN_TIME = 0.1
"""[s] the tail of the identification's reading window whose mean wrench per arm is F_h,
what the arms held when the carry starts (the blend's start, :meth:`HeldPlan.hold_reading`):
a mean over n = HELD_MEAN_TIME/Δt readings leaves a white noise of σ per axis as σ/√n
in F_h (a first-order low-pass of unit gain does not change that mean's variance), where
one reading would put all of σ into the plan; and the tail is short enough that the
object's settling in the hold moves the mean little (2.2 mN against the hold's last
reading on a 0.6 s hold, 0.8 mN on a 1 s one, where the whole 0.3 s window's mean is
25 mN off)."""


class HeldPlan:
    """The hold's mean F_h and the plan's grasp wrenches (see the module docstring)."""

    plan: CarryPlan
    count: int
    _fused: Any
    _kr_inv: float
    _ks_lin_inv: float
    _held_sum: FloatArray | None = None
    _held_rows: int = 0
    _plan_own: FloatArray | None = None
    split: Any = None
    """Friction grasps' constrained split (None: welded grasps)."""

    def hold_reading(self, t: float, wrenches: FloatArray) -> None:
        """One step of the identification hold: the wrenches ``F_k`` (N, 6) the readings
        gave at ``t`` [s], added to F_h's mean when ``t`` is in the reading window's last
        :data:`HELD_MEAN_TIME` (the MuJoCo loop's C path hands its hold steps here too);
        the mean so far places the plan's grasp points at the carry's first step."""
        plan = self.plan
        window = plan.close_time + 0.5 * plan.identify_time
        if max(window, plan.carry_time - HELD_MEAN_TIME) - 1e-9 <= t < plan.carry_time:
            total = self._held_sum
            self._held_sum = wrenches.copy() if total is None else total + wrenches
            self._held_rows += 1
            self._plan_from_hold()

    def _plan_from_hold(self) -> None:
        """The plan's grasp wrenches := F_h (:meth:`held_mean`), when the hold has one: at
        the carry's first step (both its commands) the grasp points are the hold's."""
        mean = self.held_mean()
        if mean is not None:
            block = self._plan_block()
            block[:-1], block[-1] = mean.reshape(-1), 1.0

    def _plan_block(self) -> FloatArray:
        """The plan's grasp wrenches F_p (N × 6, then 1 when set): the fused step's own
        parameters (:attr:`~tandem.control.carry_step.CarryStep.plan_wrenches`), so
        that its C path and this NumPy path share them, else this controller's."""
        block = getattr(self._fused, "plan_wrenches", None)
        if block is None:
            if self._plan_own is None:
                self._plan_own = np.zeros(6 * self.count + 1)
            block = self._plan_own
        return block

    def _plan_grasps(self, dyns: list, grasps: tuple | None) -> tuple:
        """The grasp poses (4×4 each) that place the split's grasp points at a carry step:
        each end-effector deflected through its sensor's compliance by the last carry
        step's held wrench F_p,k (the hold's mean F_h at the first), ``R_ee exp(k_r⁻¹
        R_eeᵀ M_p,k)`` and ``p_ee + k_s⁻¹ f_p,k``, rather than by the reading: the plan
        takes no reading, so that the sensors' noise stays out of F_d (in steady tracking
        a follower's reading is F_p). Friction grasps (a split) keep the readings'."""
        assert grasps is not None
        block = self._plan_block()
        if self.split is not None or block[-1] == 0.0:
            return grasps
        out = []
        for d, w in zip(dyns, block[:-1].reshape(self.count, 6), strict=True):
            pose = d.ee_pose
            grasp = np.eye(4)
            grasp[:3, :3] = pose[:3, :3] @ rotation_exp(self._kr_inv * (pose[:3, :3].T @ w[3:]))
            grasp[:3, 3] = pose[:3, 3] + w[:3] * self._ks_lin_inv
            out.append(grasp)
        return tuple(out)

    def _keep_plan(self, command: CarryCommand) -> CarryCommand:
        """``command``, its held wrenches kept for the next step's grasp points (as the
        fused C step keeps them; not with friction grasps, nor before the hold gave F_h:
        a carry without a hold, from :meth:`~tandem.control.carry.CarryController.
        assume_load`, places them by its readings)."""
        block = self._plan_block()
        if self.split is None and block[-1] != 0.0:  # once the hold set them (as in C)
            held = command.held_wrenches
            block[:-1] = (command.desired_wrenches if held is None else held).reshape(-1)
            block[-1] = 1.0
        return command

    def held_mean(self) -> FloatArray | None:
        """F_h (N, 6): the mean wrench per arm over the hold's tail (:meth:`hold_reading`),
        or None before any."""
        total = self._held_sum
        return None if total is None else total / self._held_rows
