"""The MuJoCo loop's divergence bounds: the joint speeds, the torques and the wrist forces
of every logged row (:mod:`tandem.sim.mujoco.loop`; its C path,
:mod:`tandem.sim.mujoco.fastloop`, tests the same limits in ``_kernels_loop.c``)."""

from __future__ import annotations

import numpy as np

from tandem._checks import FloatArray

__all__ = ["MAX_JOINT_SPEED", "MAX_WRENCH_FACTOR", "Bounds", "diverged"]

MAX_JOINT_SPEED = 50.0  # [rad/s]: far above any arm's rating
MAX_WRENCH_FACTOR = 100.0  # a sensor reading above this many times the load's weight


class Bounds:
    """One vectorised test of the step's joint speeds, torques and wrist forces against
    their limits (NaN fails it); :func:`diverged` says what crossed, when one did."""

    def __init__(self, sizes: list[int], force_limit: float) -> None:
        count = len(sizes)
        huge = np.finfo(np.float64).max  # a torque need only be finite
        limits = [np.full(n, MAX_JOINT_SPEED) for n in sizes]
        limits += [np.full(n, huge) for n in sizes]
        limits.append(np.full(3 * count, force_limit))
        self._limits = np.concatenate(limits)
        self._values = np.empty_like(self._limits)
        self._ok = np.empty(self._limits.shape, dtype=bool)

    def within(self, row: FloatArray, columns: np.ndarray) -> bool:
        """The test on a recorded row of the log: ``columns`` are the row's joint speeds,
        torques and wrist forces, in the order of the limits."""
        values = self._values
        np.take(row, columns, out=values)
        np.abs(values, out=values)
        np.less_equal(values, self._limits, out=self._ok)
        return bool(self._ok.all())


def diverged(
    states: list[tuple[FloatArray, FloatArray]],
    wrenches: FloatArray,
    torques: list[FloatArray],
    limit: float,
) -> str | None:
    """What blew up, or None. A NaN fails every comparison, so ``not x <= limit`` is
    true for it too."""
    for k, tau in enumerate(torques):
        if not np.isfinite(tau).all():
            return f"the controller commanded a non-finite torque to arm {k}"
    for k, (_, qd) in enumerate(states):
        speed = float(np.abs(qd).max())
        if not speed <= MAX_JOINT_SPEED:
            return f"arm {k}'s joint speed reached {speed:.3g} rad/s (limit {MAX_JOINT_SPEED:g})"
    magnitude = float(np.abs(wrenches[:, :3]).max())
    if not magnitude <= limit:
        return f"a wrist force reached {magnitude:.3g} N (limit {limit:.3g} N)"
    return None
