"""Reference paths: minimum-jerk segments in position, and pose interpolation.

A minimum-jerk segment from ``a`` to ``b`` in time ``T`` is ``a + (b − a) s(τ)`` with
``τ = t / T`` and ``s = 10τ³ − 15τ⁴ + 6τ⁵``: zero velocity and acceleration at both ends
(Flash and Hogan's profile). A :class:`MinJerkPath` chains such segments through
waypoints and holds the last one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, positive
from tandem._so3 import rotation_exp, rotation_log
from tandem.errors import InputError

__all__ = [
    "MinJerkPath",
    "interpolate_pose",
    "min_jerk",
    "rotation_exp",
    "rotation_log",
    "waypoints_from",
]


def min_jerk(tau: float) -> tuple[float, float, float]:
    """``(s, ds/dτ, d²s/dτ²)`` of the minimum-jerk profile at ``τ`` (clamped to [0, 1])."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    s = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)
    return s, ds, dds


@dataclass(frozen=True)
class MinJerkPath:
    """Positions through ``waypoints`` [m], one minimum-jerk segment of ``durations[i]``
    [s] between consecutive waypoints, starting at ``start_time`` [s]; held at the ends.
    """

    waypoints: FloatArray  # (K + 1, 3) [m]
    durations: FloatArray  # (K,) [s]
    start_time: float = 0.0  # [s]

    @classmethod
    def through(
        cls, waypoints: ArrayLike, durations: ArrayLike, start_time: float = 0.0
    ) -> MinJerkPath:
        """A checked path: ``K + 1`` points in 3-D and ``K`` positive durations."""
        points = np.array(waypoints, dtype=float)
        times = np.atleast_1d(np.array(durations, dtype=float))
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 1:
            raise InputError(f"waypoints must have shape (K + 1, 3), got {points.shape}")
        if times.shape != (points.shape[0] - 1,):
            raise InputError(
                f"durations must have one entry per segment ({points.shape[0] - 1}), "
                f"got {times.shape[0]}"
            )
        if not (np.isfinite(points).all() and np.isfinite(times).all()):
            raise InputError("waypoints and durations must be finite")
        for i, value in enumerate(times):
            positive(float(value), f"durations[{i}]")
        return cls(points, times, float(start_time))

    @property
    def end_time(self) -> float:
        """When the last segment ends [s]."""
        return self.start_time + float(self.durations.sum())

    @cached_property
    def _segments(self) -> tuple[tuple[float, float, FloatArray, FloatArray], ...]:
        """``(start [s], duration [s], start point, displacement)`` per segment, in floats
        (the 1 kHz loop calls :meth:`at` every step)."""
        out, start = [], float(self.start_time)
        for i, duration in enumerate(self.durations.tolist()):
            a = self.waypoints[i]
            out.append((start, duration, a, self.waypoints[i + 1] - a))
            start += duration
        return tuple(out)

    def at(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position [m], velocity [m/s] and acceleration [m/s²] at time ``t`` [s]."""
        for start, duration, a, delta in self._segments:
            local = t - start
            if local < duration:
                s, ds, dds = min_jerk(local / duration)
                return a + s * delta, (ds / duration) * delta, (dds / (duration * duration)) * delta
        zero = np.zeros(3)
        return self.waypoints[-1].copy(), zero, zero.copy()


def interpolate_pose(
    start: FloatArray,
    end: FloatArray,
    s: float,
    ds: float,
    *,
    rotation: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The pose (4×4) and twist ``[v, ω]`` at phase ``s`` ∈ [0, 1] with rate ``ds`` [1/s]
    of the straight line and the geodesic rotation from ``start`` to ``end``.

    ``rotation`` is ``log(R_end R_startᵀ)`` (world frame) when the caller has it already.
    """
    if rotation is None:
        rotation = rotation_log(end[:3, :3] @ start[:3, :3].T)
    delta = end[:3, 3] - start[:3, 3]
    pose = np.eye(4)
    pose[:3, :3] = rotation_exp(s * rotation) @ start[:3, :3]
    pose[:3, 3] = start[:3, 3] + s * delta
    twist = np.empty(6)
    twist[:3], twist[3:] = ds * delta, ds * rotation
    return pose, twist


def waypoints_from(
    start_world: Sequence[float], displacements_world: Sequence[Sequence[float]]
) -> FloatArray:
    """Waypoints from a start point and cumulative displacements from it [m]."""
    start = np.asarray(start_world, dtype=float)
    return np.vstack([start, start + np.asarray(displacements_world, dtype=float).reshape(-1, 3)])
