"""The joint-torque offset a cell measures at rest before the grasp: its model's error.

The laws compensate gravity with the controller's model, ``G(q)`` of eq 1. When that
model is off (a link's mass, its centre of mass) or the joints hold by friction, an arm
at rest needs a torque its model does not give, and its PD supplies it: the leader sits
off its target by ``K_p⁻¹`` of it (in the task space), and a follower, which has no
position loop, turns it into a force error, ``(1 + k_f)⁻¹`` of it (eq 4's closed loop
``(1 + k_f)(F_2 − F_d,2)`` = the unmodelled wrench).

Where a real cell measures it: in the rest before the grasp closes, when the arms hold
still at their grasps with only their grippers on. Over the last ``window`` seconds
before ``close_time`` the controller averages, per arm, its command less its model's
gravity, ``τ − G(q)``: at rest that is the torque the model lacks, ``G_true(q) − G(q)``
(plus the joints' static friction, whatever part of it holds the arm). From
``close_time`` on it adds that average to every command, ramped in linearly over
:data:`RAMP_TIME` (a step of a newton metre in one control period would ask a motor for
a torque rate of 1000 N m/s at 1 kHz, the Panda's limit).

What it removes: the model's error at the grasp pose (and the friction held there).
What it cannot: how that error changes away from the pose (the carry's path moves the
arms; the residual is ``G_true(q) − G(q) − (G_true(q_g) − G(q_g))``), the load's own
model error (the load is identified from the wrist readings, not from the joints), and
friction that acts in another direction once the arms move. Off (``window = 0``):
nothing is added.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from tandem._checks import FloatArray

__all__ = ["RAMP_TIME", "TorqueOffset"]

RAMP_TIME = 0.1
"""[s] the offset's linear ramp from ``close_time``: 0 at it, all of it this long after."""


class TorqueOffset:
    """The per-arm joint-torque offset estimate (see the module docstring).

    Args:
        count: the number of arms.
        close_time: when the grasp closes [s].
        window: the averaging window's length before ``close_time`` [s] (> 0).
    """

    def __init__(self, count: int, close_time: float, window: float) -> None:
        self.count = count
        self.close_time = float(close_time)
        self.window = float(window)
        self.samples = 0
        """The control steps averaged."""
        self.offsets: list[FloatArray] | None = None
        """Per arm, the offset added [N m] (None until ``close_time``)."""
        self._sums: list[FloatArray] | None = None

    def apply(
        self,
        t: float,
        joint_states: Sequence[tuple[FloatArray, FloatArray]],
        torques: list[FloatArray],
        gravity: Callable[[int, FloatArray, FloatArray], FloatArray],
    ) -> list[FloatArray]:
        """The torques [N m] to command at ``t`` [s] for the laws' ``torques``: the same
        (and, in the window, their excess over ``gravity(k, q, q̇)``, the model's G of
        arm k, averaged) before ``close_time``, those plus the offsets (ramped in) after."""
        if self.offsets is not None:
            share = min(1.0, (t - self.close_time) / RAMP_TIME)
            return [tau + share * o for tau, o in zip(torques, self.offsets, strict=True)]
        if t >= self.close_time:
            if self._sums is None:  # no reading in the window (a run starting after it)
                self.offsets = [np.zeros_like(tau) for tau in torques]
            else:
                self.offsets = [total / self.samples for total in self._sums]
            return self.apply(t, joint_states, torques, gravity)
        if t >= self.close_time - self.window:
            excess = [
                tau - gravity(k, q, qd)
                for k, (tau, (q, qd)) in enumerate(zip(torques, joint_states, strict=True))
            ]
            if self._sums is None:
                self._sums = excess
            else:
                self._sums = [total + e for total, e in zip(self._sums, excess, strict=True)]
            self.samples += 1
        return torques
