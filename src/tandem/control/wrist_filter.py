"""The controller's side of a real wrist sensor: a low-pass filter and a bias estimate.

A real sensor's reading is noisy and offset (:mod:`tandem.sim.mujoco.sensors` makes the
plant's so). What the controller does about it, before eqs 3 and 4 see a reading:

**The filter** (optional): a first-order low-pass of cutoff ``f_c`` [Hz] on every axis
of every reading, the exact discretisation of ``1/(1 + s/(2π f_c))`` for a reading held
over the control period Δt::

    y(k) = y(k−1) + α (x(k) − y(k−1)),   α = 1 − a,   a = exp(−2π f_c Δt)

started at the first reading (``y(0) = x(0)``: no start-up transient). Its step response
is ``1 − a^(m+1)`` m steps after the step, and it delays a slow signal by
``a/(1 − a)`` control periods (a ramp lags exactly that much), which is
``1/(2π f_c) − Δt/2`` to first order in ``f_c Δt``: the low-frequency group delay of
the continuous filter, ``1/(2π f_c)``, less half a period. That delay adds to the
sensor's own latency in the loop (:attr:`WristFilter.delay`): section (b) of the
stability limits (docs/stability.md) has the margin it is held to. The noise it leaves
is ``σ √(α / (2 − α))`` for white noise of rms σ.

**The bias estimate** (optional), where a real cell takes it: before the grasp closes.
While ``bias_time`` [s] before ``close_time`` the arms hold still at their grasps and
each wrist carries only its gripper; the controller averages the readings over that
window, and from ``close_time`` on subtracts the average less what the gripper alone
makes the sensor read at rest, ``m_h g`` held up in the sensor frame
(``−R_sᵀ m_h g``: its datasheet mass ``m_h``, its centre of mass at the sensor's origin,
the sensor's orientation ``R_s`` that of the planned grasp), so that the gripper stays in
the reading: it belongs to the load once the grasp closes.

What it removes: a constant offset, to within the white noise's ``σ/√n`` over the n
readings of the window. What it cannot: the drift after the window (a random walk's
spread grows as ``σ_d √t``, so a carry T seconds after the estimate carries an offset
of about ``σ_d √T`` per axis), an offset that depends on the load or the pose
(a gain or cross-talk error), and the gripper's weight if its datasheet mass is wrong
(the difference stays in the reading as a bias). Off (``bias_time = 0``), the readings
are used as they come.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tandem._checks import FloatArray

__all__ = ["WristFilter", "filter_delay", "gripper_reading"]

GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])  # [m/s²], the identification's


def filter_delay(cutoff: float | None, control_dt: float) -> float:
    """The first-order low-pass's delay of a slow signal [s]: ``Δt a / (1 − a)`` with
    ``a = exp(−2π f_c Δt)`` (0 without a filter, ``cutoff`` None)."""
    if cutoff is None:
        return 0.0
    a = math.exp(-2.0 * math.pi * cutoff * control_dt)
    return control_dt * a / (1.0 - a)


def gripper_reading(gripper_mass: float, rotation_world: FloatArray) -> FloatArray:
    """What a wrist sensor of orientation ``rotation_world`` reads at rest with only its
    gripper of ``gripper_mass`` [kg] on it, centre of mass at the sensor's origin: the
    flange holds the gripper up, ``[−R_sᵀ m_h g, 0]`` [N, N m]."""
    out = np.zeros(6)
    out[:3] = np.asarray(rotation_world, dtype=float).T @ (-gripper_mass * GRAVITY_WORLD)
    return out


class WristFilter:
    """The filter and the bias estimate on N wrists' readings (see the module docstring).

    Args:
        count: the number of wrists N.
        control_dt: the control period Δt [s].
        cutoff: the low-pass's cutoff ``f_c`` [Hz] (None: no filter).
        close_time: when the grasp closes [s].
        bias_time: the bias window's length before ``close_time`` [s] (0: no estimate).
        at_rest: per wrist, what its gripper alone makes it read at rest (N, 6), subtracted
            from the window's average (:func:`gripper_reading`).
    """

    def __init__(
        self,
        count: int,
        control_dt: float,
        cutoff: float | None = None,
        close_time: float = 0.0,
        bias_time: float = 0.0,
        at_rest: FloatArray | None = None,
    ) -> None:
        self.count = count
        self.control_dt = float(control_dt)
        self.cutoff = cutoff
        self.alpha = 1.0 if cutoff is None else 1.0 - math.exp(-2.0 * math.pi * cutoff * control_dt)
        self.delay = filter_delay(cutoff, control_dt)
        """The filter's delay of a slow signal [s] (0: none)."""
        self.close_time = float(close_time)
        self.bias_time = float(bias_time)
        self.at_rest = np.zeros((count, 6)) if at_rest is None else np.asarray(at_rest, float)
        self.bias = np.zeros((count, 6))
        """The bias subtracted (N, 6) [N, N m]: zero until the window ends."""
        self.samples = 0
        """The readings the bias estimate averaged."""
        self.estimated = False
        """Whether the bias estimate is in use (from the first reading at ``close_time``)."""
        self._sum = np.zeros((count, 6))
        self._state: FloatArray | None = None
        self.last = np.zeros((count, 6))
        """The readings last returned (N, 6), what the laws used [N, N m]."""

    def apply(self, t: float, readings: Sequence[FloatArray]) -> Sequence[FloatArray]:
        """The readings the laws use at time ``t`` [s], one per wrist, from the sensors'
        ``readings`` (returned as they are when they are not N finite 6-vectors: the
        step's own checks then name what is wrong)."""
        try:
            x = np.array(readings, dtype=float)
        except (TypeError, ValueError):
            return readings
        if x.shape != (self.count, 6) or not np.isfinite(x).all():
            return readings
        if self.bias_time > 0.0:
            if self.close_time - self.bias_time <= t < self.close_time:
                self._sum += x
                self.samples += 1
            elif t >= self.close_time and self.samples and not self.estimated:
                self.bias = self._sum / self.samples - self.at_rest
                self.estimated = True
        state = self._state
        if state is None:
            state = self._state = x
        else:
            state += self.alpha * (x - state)
        out = state - self.bias
        self.last = out
        return list(out)
