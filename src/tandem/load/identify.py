"""Identifying an unknown load from static wrist readings (the paper's future work).

A rigid object of mass m held still by one end-effector exerts on it (on its wrist
sensor, world-aligned at the sensor point) the wrench

    f_j = m g,      n_j = (R_j p) × (m g) = −[g ×] R_j (m p)

where ``R_j`` is the end-effector's orientation at reading j and ``p`` the centre of mass
in the end-effector frame (constant, the object being rigidly held). Both rows are linear
in ``(m, c = m p)`` and decouple: m is the least-squares fit of the forces and c that of
the torques, ``p = c / m``. The torques only see the part of ``R_j p`` across gravity, so
p is determined only if gravity is seen from at least two directions in the end-effector
frame (the stacked ``[g ×] R_j`` has rank 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, as_array, check_finite, pose, vector
from tandem.errors import InputError, ShapeError, UnidentifiableLoadError
from tandem.load.grasp import cross_matrix

__all__ = ["LoadEstimate", "identify_load"]

# The torque rows must have σ_min > _RANK_TOL · σ_max (about 0.06 mrad of tilt).
_RANK_TOL = 1e-6
# The mass must exceed this many standard errors of its own estimate.
_SIGNIFICANCE = 3.0


@dataclass(frozen=True)
class LoadEstimate:
    """The least-squares load.

    Attributes:
        mass: m [kg].
        com: the centre of mass ``p`` in the end-effector frame [m].
        residual: RMS of all residuals (forces in N and torques in N m together).
        force_residual: RMS of the force residuals [N].
        torque_residual: RMS of the torque residuals [N m].
        readings: how many readings were used.
    """

    mass: float
    com: FloatArray
    residual: float
    force_residual: float
    torque_residual: float
    readings: int

    def com_world(self, ee_pose: ArrayLike) -> FloatArray:
        """The centre of mass in the world frame [m] for an end-effector pose (4×4)."""
        t = pose(ee_pose, "ee_pose")
        return t[:3, :3] @ self.com + t[:3, 3]


def identify_load(
    wrenches: ArrayLike,
    poses: ArrayLike,
    *,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
) -> LoadEstimate:
    """Mass and centre of mass from static readings, by linear least squares.

    Args:
        wrenches: ``(J, 6)`` [N, N m], what the held object exerts on the wrist sensor at
            each reading, world-aligned at the sensor (end-effector) point.
        poses: ``(J, 4, 4)``, the end-effector pose in the world at each reading.
        gravity: ``g`` [m/s²], world frame.

    Raises:
        UnidentifiableLoadError: fewer than two readings, all readings seeing gravity from
            the same direction in the end-effector frame (the COM component along it is
            then undetermined), or no significant positive mass.
        ShapeError, NonFiniteError: bad inputs.
    """
    w = check_finite(as_array(wrenches, "wrenches"), "wrenches")
    t = as_array(poses, "poses")
    if w.ndim != 2 or w.shape[1] != 6:
        raise ShapeError(f"wrenches must have shape (J, 6), got {w.shape}")
    if t.shape != (w.shape[0], 4, 4):
        raise ShapeError(
            f"poses must have shape ({w.shape[0]}, 4, 4), one per reading, got {t.shape}"
        )
    g = vector(gravity, 3, "gravity")
    g_peak = float(np.abs(g).max())
    if g_peak == 0.0:
        raise UnidentifiableLoadError("gravity must not be zero: a static load is then invisible")
    count = w.shape[0]
    if count < 2:
        raise UnidentifiableLoadError(
            "at least two readings with different end-effector orientations are needed, "
            f"got {count}"
        )
    rotations = np.stack([pose(t[j], f"poses[{j}]")[:3, :3] for j in range(count)])
    # Work in units where the largest reading and the largest gravity component are 1, so
    # that no square over- or underflows for any finite input: with w = scale · ŵ and
    # g = g_peak · ĝ, the fits give m = m̂ · scale / g_peak and m p = (m p)^ · scale / g_peak.
    scale = float(np.abs(w).max()) or 1.0
    w_unit = w / scale
    g_unit = g / g_peak
    g_norm2 = float(g_unit @ g_unit)

    forces = w_unit[:, :3]
    mass_unit = float((forces @ g_unit).sum() / (count * g_norm2))
    force_res = forces - mass_unit * g_unit
    # Standard error of m: the force residual along g per reading, over √J readings.
    dof = max(3 * count - 1, 1)
    sigma_unit = math.sqrt(float(np.sum(force_res * force_res)) / dof)
    to_kg = scale / g_peak
    if not mass_unit > _SIGNIFICANCE * sigma_unit / math.sqrt(count * g_norm2):
        raise UnidentifiableLoadError(
            f"the readings show no significant load: mass estimate {mass_unit * to_kg:.3g} kg "
            f"with force residual {sigma_unit * scale:.3g} N (the forces must point along "
            "gravity)"
        )

    rows = -cross_matrix(g_unit) @ rotations  # (J, 3, 3): n_j / g_peak = rows_j @ (m p)
    stacked = rows.reshape(3 * count, 3)
    sv = np.linalg.svd(stacked, compute_uv=False)
    if sv[-1] <= _RANK_TOL * sv[0]:
        raise UnidentifiableLoadError(
            "the centre of mass is undetermined: every reading sees gravity from the same "
            "direction in the end-effector frame, which leaves the COM component along it "
            "free; add readings at other orientations (tilt the end-effector)"
        )
    torques = w_unit[:, 3:].reshape(-1)
    moment, *_ = np.linalg.lstsq(stacked, torques, rcond=None)
    torque_res = stacked @ moment - torques
    f2 = float(np.sum(force_res * force_res))
    n2 = float(torque_res @ torque_res)
    mass = mass_unit * to_kg
    if not math.isfinite(mass) or mass == 0.0:
        raise InputError(
            f"wrenches (up to {scale:.3g}) and gravity (up to {g_peak:.3g} m/s²) give a mass "
            "outside the floating-point range; rescale the units"
        )
    residuals = [math.sqrt(x) * scale for x in ((f2 + n2) / 6, f2 / 3, n2 / 3)]
    residuals = [x / math.sqrt(count) for x in residuals]
    if not all(math.isfinite(x) for x in residuals):  # readings within a factor 2 of overflow
        raise InputError(
            f"wrenches are too large (entries up to {scale:.3g}): the residuals overflow; "
            "rescale the units"
        )
    return LoadEstimate(
        mass=mass,
        com=np.asarray(moment / mass_unit, dtype=np.float64),
        residual=residuals[0],
        force_residual=residuals[1],
        torque_residual=residuals[2],
        readings=count,
    )
