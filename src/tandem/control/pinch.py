"""Friction grasps as the controller plans with them: the pinch grasps, their friction
margins and the margin's rows of the constrained split (:mod:`tandem.control.carry_split`).

A friction grasp here is a pinch: a parallel gripper presses two pads with a grip ``G``
[N] each on two opposite faces of the object, closing along the unit axis ``n`` (world).
Of the wrench ``F = [f, m]`` the object exerts on the end-effector at the grasp point
(tandem's ``F_k``), with ``f_n = n·f``, ``f_t = f − f_n n``, ``m_n = n·m`` and
``m_t1, m_t2`` its moment about two tangents ``t1, t2`` (``t1 × t2 = n``), the pads hold
it while (the planning model, conservative for square pads of side ``a``)::

    normal      u_n = |f_n| / (2 G)                      each pad keeps contact
    friction    u_f = (|f_t| + |m_n| / ρ) / (2 μ G)       ρ = a / 2, the torsion radius
    tipping     u_m = max(|m_t1|, |m_t2|) / (G a)        each pad's pressure within its face

and the grasp's **friction margin** is ``1 − max(u_n, u_f, u_m)`` (:func:`friction_margins`):
1 with no load, 0 on the edge of the cone, negative outside it (the planned wrench would
slip). The pads' normal forces sum to 2 G whatever ``f_n`` (the gripper's linkage takes the
difference), so the friction budget is ``2 μ G``.

"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tandem._checks import FloatArray
from tandem.errors import InputError
from tandem.load.limits import NO_BOUND

__all__ = [
    "KernelArrays",
    "PinchGrasps",
    "QPBuffers",
    "contact_bases",
    "cross3",
    "friction_margins",
    "margins",
    "pinch_rows",
]


@dataclass(frozen=True)
class PinchGrasps:
    """Every arm's pinch grasp, as the controller plans with it (see the module docstring).

    Attributes:
        friction: μ > 0.
        grip: ``G`` [N] > 0 per pad.
        pad_size: ``a`` [m] > 0.
        normals: ``(N, 3)`` each grasp's closing axis ``n_k``, world (normalised here).
        margin: the least friction margin the constrained split keeps, in [0, 1).
        facets: sides of the polygon inscribed in the friction norm (4 to 64).
        open_force: [N] the opening force commanded before the grasp closes.
        internal_weight: ``w`` of the constrained split's ``w |y|²`` next to ``Σ|τ_k|²``,
            ``y`` the internal wrench [N, N m] (≥ 0; 1 N of internal force, or 1 N m of
            internal moment, weighs as 1 N m of joint torque).
    """

    friction: float
    grip: float
    pad_size: float
    normals: FloatArray
    margin: float = 0.2
    facets: int = 8
    open_force: float = 1.0
    internal_weight: float = 1.0

    def __post_init__(self) -> None:
        normals = np.array(self.normals, dtype=float, ndmin=2)
        lengths = np.linalg.norm(normals, axis=1)
        if normals.shape[1:] != (3,) or not np.all(lengths > 0.0):
            raise InputError("PinchGrasps.normals must be non-zero 3-vectors, one per arm")
        object.__setattr__(self, "normals", normals / lengths[:, None])
        for name in ("friction", "grip", "pad_size"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"PinchGrasps.{name} must be a finite number > 0, got {value}")
        weight = self.internal_weight
        if not (math.isfinite(weight) and weight >= 0.0):
            raise InputError(
                f"PinchGrasps.internal_weight must be a finite number ≥ 0, got {weight}"
            )
        if not 0.0 <= self.margin < 1.0:
            raise InputError(f"PinchGrasps.margin must be in [0, 1), got {self.margin}")
        if type(self.facets) is not int or not 4 <= self.facets <= 64:
            raise InputError(
                f"PinchGrasps.facets must be a whole number 4 to 64, got {self.facets}"
            )


def cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` of two 3-vectors (NumPy's ``cross`` costs microseconds at this size)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def _tangents(normal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit tangents ``t1, t2`` with ``t1 × t2 = n``: ``t1 = n × e_x / |n × e_x|``
    (``e_y`` instead of ``e_x`` when ``|n_x| ≥ 0.9``), ``t2 = n × t1``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = cross3(normal, helper)
    t1 /= math.sqrt(float(t1 @ t1))
    return t1, cross3(normal, t1)


def contact_bases(normals: FloatArray) -> FloatArray:
    """``(N, 3, 3)``: per grasp the rows ``n, t1, t2`` (:func:`_tangents`)."""
    normals = np.asarray(normals, dtype=float)
    return np.stack([np.vstack((n, *_tangents(n))) for n in normals])


def margins(
    wrenches: FloatArray, bases: FloatArray, friction: float, grip: FloatArray | float,
    pad_size: float,
) -> FloatArray:  # fmt: skip
    """:func:`friction_margins` with the grasps' bases given (:func:`contact_bases`)."""
    force = np.einsum("nij,...nj->...ni", bases, wrenches[..., :3])
    moment = np.einsum("nij,...nj->...ni", bases, wrenches[..., 3:])
    fn, ft = np.abs(force[..., 0]), np.hypot(force[..., 1], force[..., 2])
    mn, tips = np.abs(moment[..., 0]), np.maximum(np.abs(moment[..., 1]), np.abs(moment[..., 2]))
    grip = np.asarray(grip, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        usage = np.maximum(
            np.maximum(fn / (2.0 * grip), (ft + mn / (0.5 * pad_size)) / (2.0 * friction * grip)),
            tips / (grip * pad_size),
        )
    return np.where(np.isnan(usage), -np.inf, 1.0 - usage)


def friction_margins(
    wrenches: FloatArray, normals: FloatArray, friction: float, grip: FloatArray | float,
    pad_size: float,
) -> FloatArray:  # fmt: skip
    """Each grasp's friction margin ``1 − max(u_n, u_f, u_m)`` (the module docstring),
    with the tangents ``t1, t2`` of :func:`_tangents`.

    Args:
        wrenches: ``(…, N, 6)`` [N, N m], what the object exerts on each end-effector,
            world-aligned at the grasp points.
        normals: ``(N, 3)`` the closing axes, world (unit).
        friction: μ.
        grip: ``G`` [N], a number or broadcastable to ``(…, N)`` (≤ 0: no grip, margin
            −inf under any load).
        pad_size: ``a`` [m].
    """
    wrenches = np.asarray(wrenches, dtype=float)
    return margins(wrenches, contact_bases(normals), friction, grip, pad_size)


def pinch_rows(grasps: PinchGrasps, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, lower, upper)``: grasp k's margin rows on its wrench, ``lower ≤ A F ≤ upper``
    with ``A`` ``(3 + 2 facets, 6)``: the normal row, the tipping rows, then the friction
    polygon's faces with the torsion of either sign, each at ``1 − margin``."""
    n = grasps.normals[k]
    t1, t2 = _tangents(n)
    kappa, grip, a = 1.0 - grasps.margin, grasps.grip, grasps.pad_size
    faces = grasps.facets
    rows = np.zeros((3 + 2 * faces, 6))
    rows[0, :3] = n
    rows[1, 3:], rows[2, 3:] = t1, t2
    angles = 2.0 * np.pi * np.arange(faces) / faces
    directions = np.cos(angles)[:, None] * t1 + np.sin(angles)[:, None] * t2
    for sign, at in ((1.0, 3), (-1.0, 3 + faces)):
        rows[at : at + faces, :3] = directions
        rows[at : at + faces, 3:] = sign * n / (0.5 * a)
    upper = np.empty(rows.shape[0])
    upper[0] = kappa * 2.0 * grip
    upper[1:3] = kappa * grip * a
    upper[3:] = kappa * 2.0 * grasps.friction * grip * math.cos(math.pi / faces)
    lower = -upper
    lower[3:] = -NO_BOUND
    return rows, lower, upper


class KernelArrays:
    """The arrays of the C kernels ``pinch_split``, ``pinch_step`` and ``pinch_carry``
    (:meth:`tandem.control.carry_split.CarrySplit.distribute`)."""

    def __init__(
        self, rows: list[tuple[FloatArray, FloatArray, FloatArray]], lower: FloatArray,
        upper: FloatArray, joints: int,
    ) -> None:  # fmt: skip
        self.rows = np.ascontiguousarray(np.vstack([r[0] for r in rows]))
        self.bounds = np.ascontiguousarray(np.vstack((lower, upper)))
        m = joints + self.rows.shape[0]
        self.active = np.zeros(m)  # the last active set: −1 lower, +1 upper, 0 not
        self.qp = (
            np.empty((m, 6)), np.empty(m), np.empty(m), np.empty(joints), np.empty((joints, 6)),
            np.empty((2, 6)), np.empty((6, 6)), np.empty(6),
        )  # fmt: skip
        self.out = np.empty(19)  # F* (2 × 6), Σ|τ|², y = F*_1 − P_1


class QPBuffers:
    """The QP's arrays of :meth:`tandem.control.carry_split.CarrySplit._matrices`, made
    once and filled every step (grasp 1's rows ``rows1`` are constant)."""

    def __init__(self, rows1: FloatArray, rows2: int, sizes: list[int]) -> None:
        joints = sum(sizes)
        self.n1, self.rows1 = sizes[0], rows1
        self.at2 = joints + rows1.shape[0]
        self.particular, self.shift = np.empty((2, 6)), np.eye(6)
        self.g_map, self.c = np.empty((joints, 6)), np.empty(joints)
        self.constraints = np.empty((self.at2 + rows2, 6))
        self.constraints[joints : self.at2] = rows1
        self.rows2, self.moved = np.empty((rows2, 6)), np.empty(rows1.shape[0] + rows2)
        self.lower, self.upper = np.empty(self.at2 + rows2), np.empty(self.at2 + rows2)
