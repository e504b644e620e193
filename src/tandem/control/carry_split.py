"""The carry's split with friction grasps: the grip, the friction margins, and the
constrained distribution that keeps every grasp inside its friction cone.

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

:class:`CarrySplit` serves the controller: the grip command, the margins of every step's
desired wrenches, and, with ``distribution = "constrained"``, the desired wrenches
themselves: the energy-optimal distribution of eq 32–33 (``min Σ|τ_k|²``) subject to
``W F = F̂_o`` (eq 28/29), the arms' torque limits, and every grasp's margin at least
``margin`` (the three rows above at ``1 − margin``, the friction norm replaced by the
inscribed polygon of ``facets`` sides, so the linearisation never allows more than the
model). It is the QP of :func:`tandem.load.build_distribution` in the coordinates
``y = F_1 − P_1`` with the pinch's rows added (a push contact's
:class:`~tandem.load.limits.FrictionCone` bounds the normal force by the grasp's own ``f_n``;
a pinch's comes from the grip), built without the library's checks for the 1 kHz loop and
solved by DAQP; :meth:`CarrySplit.problem` gives the same QP as a
:class:`~tandem.load.problem.DistributionProblem` (the tests hold the two to each other).
Where the QP has no solution the step keeps the paper's split (eq 31), and its margin
says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import daqp
import numpy as np

from tandem._checks import FloatArray
from tandem.errors import InputError
from tandem.load.limits import NO_BOUND

__all__ = [
    "DISTRIBUTIONS",
    "CarrySplit",
    "PinchGrasps",
    "contact_bases",
    "friction_margins",
    "pinch_rows",
]

DISTRIBUTIONS = ("paper", "constrained")
"""``[load] distribution``: eq 31/37's split with the fixed F_i, or the constrained one."""
_daqp_solve = daqp.solve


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
    """

    friction: float
    grip: float
    pad_size: float
    normals: FloatArray
    margin: float = 0.2
    facets: int = 8
    open_force: float = 1.0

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
        if not 0.0 <= self.margin < 1.0:
            raise InputError(f"PinchGrasps.margin must be in [0, 1), got {self.margin}")
        if type(self.facets) is not int or not 4 <= self.facets <= 64:
            raise InputError(
                f"PinchGrasps.facets must be a whole number 4 to 64, got {self.facets}"
            )


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` of two 3-vectors (NumPy's ``cross`` costs microseconds at this size)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def _tangents(normal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit tangents ``t1, t2`` with ``t1 × t2 = n``: ``t1 = n × e_x / |n × e_x|``
    (``e_y`` instead of ``e_x`` when ``|n_x| ≥ 0.9``), ``t2 = n × t1``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = _cross(normal, helper)
    t1 /= math.sqrt(float(t1 @ t1))
    return t1, _cross(normal, t1)


def contact_bases(normals: FloatArray) -> FloatArray:
    """``(N, 3, 3)``: per grasp the rows ``n, t1, t2`` (:func:`_tangents`)."""
    normals = np.asarray(normals, dtype=float)
    return np.stack([np.vstack((n, *_tangents(n))) for n in normals])


def _margins(
    wrenches: FloatArray, bases: FloatArray, friction: float, grip: FloatArray | float,
    pad_size: float,
) -> FloatArray:  # fmt: skip
    """:func:`friction_margins` with the grasps' bases given."""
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
    return _margins(wrenches, contact_bases(normals), friction, grip, pad_size)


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


class CarrySplit:
    """The controller's friction-grasp part (see the module docstring).

    Args:
        grasps: the pinch grasps.
        distribution: ``"paper"`` (eq 31/37, the margins only logged) or
            ``"constrained"``.
        torque_limits: per arm ``|τ_k| ≤ limit`` (n_k,) [N m] (the constrained split's).
    """

    def __init__(
        self, grasps: PinchGrasps, distribution: str, torque_limits: Sequence[FloatArray]
    ) -> None:
        if distribution not in DISTRIBUTIONS:
            raise InputError(f'distribution must be "paper" or "constrained", got {distribution!r}')
        self.grasps = grasps
        self.constrained = distribution == "constrained"
        self.distribution = distribution
        self._limits = np.concatenate([np.asarray(t, dtype=float) for t in torque_limits])
        rows = [pinch_rows(grasps, k) for k in range(grasps.normals.shape[0])]
        self._rows = rows
        self._lower_rows = np.concatenate([r[1] for r in rows])
        self._upper_rows = np.concatenate([r[2] for r in rows])
        self.margins: list[FloatArray] = []
        """The planned margins of every control step (per arm), NaN before the carry."""
        self.grips: list[FloatArray] = []
        """The grip commanded at every control step (per arm) [N]."""
        self.solved: list[bool] = []
        """Per step: whether the constrained QP gave the step's desired wrenches."""
        self._nan = np.full(grasps.normals.shape[0], np.nan)
        self._solved = False
        self._bases = contact_bases(grasps.normals)

    def grip_command(self, closed: bool) -> FloatArray:
        """Each gripper's grip [N]: ``G`` once the grasp closed, else the opening force."""
        count = self.grasps.normals.shape[0]
        value = self.grasps.grip if closed else -self.grasps.open_force
        return np.full(count, value)

    def annotate(self, command: Any, closed: bool) -> None:
        """A control step's command (a :class:`~tandem.control.carry_plan.CarryCommand`)
        gets its grip, and the step is logged (:meth:`record`)."""
        command.grip = self.grip_command(closed)
        carrying = command.phase == "carry"
        self.record(command.desired_wrenches if carrying else None, command.grip)

    def cones(
        self, desired: FloatArray, energy: float, blend: FloatArray | None, dyns: Sequence[Any],
        load: FloatArray, offsets: FloatArray,
    ) -> tuple[FloatArray, float, FloatArray]:  # fmt: skip
        """The constrained split (:meth:`distribute`) from the arms' terms ``dyns`` (their
        ``bias`` and ``jacobian``), or ``(desired, energy)``, the paper's, where the QP has
        no solution; and the wrenches held, with the phase switch's ``blend`` (None: none)."""
        found = self.distribute(
            (dyns[0].bias, dyns[1].bias), (dyns[0].jacobian, dyns[1].jacobian), load, offsets
        )
        if found is not None:
            desired, energy = found
        return desired, energy, desired if blend is None else desired + blend

    def record(self, desired: FloatArray | None, grip: FloatArray) -> None:
        """Log one control step: the margins of its desired wrenches (None: not carrying),
        the grip and whether the constrained QP gave them."""
        solved, self._solved = self._solved, False
        g = self.grasps
        if desired is None:
            self.margins.append(self._nan)
        else:
            self.margins.append(_margins(desired, self._bases, g.friction, g.grip, g.pad_size))
        self.grips.append(grip)
        self.solved.append(solved)

    def _matrices(
        self, biases: Sequence[FloatArray], jacobians: Sequence[FloatArray], load: FloatArray,
        offsets: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
               FloatArray, FloatArray]:  # fmt: skip
        """The QP in ``y = F_1 − P_1``: ``H, g, A, lower, upper``, ``τ = c − G y``, and the
        particular ``P`` (2, 6) with ``F_2 = P_2 − M y``; see the module docstring."""
        r1, r2 = offsets[0], offsets[1]
        f_o, m_o = load[:3], load[3:]
        particular = np.empty((2, 6))
        particular[:, :3] = 0.5 * f_o  # P_1 = ½ W_1⁻¹ F_o; then F_2 = W_2⁻¹ (F_o − W_1 F_1)
        particular[0, 3:] = 0.5 * (m_o - _cross(r1, f_o))
        particular[1, 3:] = 0.5 * (m_o - _cross(r2, f_o))
        d = r1 - r2
        cross = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        shift = np.eye(6)  # M = W_2⁻¹ W_1
        shift[3:, :3] = cross
        j1, j2 = jacobians
        n1 = j1.shape[1]
        g_map = np.empty((n1 + j2.shape[1], 6))
        g_map[:n1] = j1.T
        g_map[n1:] = -(j2.T @ shift)
        c = np.concatenate((biases[0] - j1.T @ particular[0], biases[1] - j2.T @ particular[1]))
        (a1, _, _), (a2, _, _) = self._rows
        constraints = np.vstack((g_map, a1, -(a2 @ shift)))
        lower = np.concatenate((c - self._limits, self._lower_rows))
        upper = np.concatenate((c + self._limits, self._upper_rows))
        at = a1.shape[0]
        moved = np.concatenate((a1 @ particular[0], a2 @ particular[1]))
        lower[c.size :] -= moved
        upper[c.size :] -= moved
        lower[c.size : c.size + at][self._lower_rows[:at] <= -NO_BOUND] = -NO_BOUND
        lower[c.size + at :][self._lower_rows[at:] <= -NO_BOUND] = -NO_BOUND
        hessian = g_map.T @ g_map
        gradient = -(g_map.T @ c)
        return hessian, gradient, constraints, lower, upper, c, g_map, particular

    def distribute(
        self, biases: Sequence[FloatArray], jacobians: Sequence[FloatArray], load: FloatArray,
        offsets: FloatArray,
    ) -> tuple[FloatArray, float] | None:  # fmt: skip
        """The constrained desired wrenches ``(2, 6)`` [N, N m] and their energy
        ``Σ|τ_k|²`` [N² m²], or None where the QP has no solution."""
        hessian, gradient, constraints, lower, upper, c, g_map, particular = self._matrices(
            biases, jacobians, load, offsets
        )
        y, _, exitflag, _ = _daqp_solve(hessian, gradient, constraints, upper, lower, eps_prox=0)
        if exitflag <= 0 or not np.isfinite(y).all():
            return None
        self._solved = True
        desired = particular.copy()
        desired[0] += y
        desired[1, :3] -= y[:3]
        desired[1, 3:] -= y[3:] + _cross(offsets[0] - offsets[1], y[:3])
        tau = c - g_map @ y
        return desired, float(tau @ tau)

    def problem(
        self, biases: Sequence[FloatArray], jacobians: Sequence[FloatArray], load: FloatArray,
        offsets: FloatArray,
    ) -> object:  # fmt: skip
        """The same QP as a :class:`~tandem.load.problem.DistributionProblem` (its
        ``y`` is this split's ``F_1 − P_1``), for :func:`tandem.load.solve_distribution`."""
        from tandem.load.problem import DistributionProblem

        hessian, gradient, constraints, lower, upper, c, g_map, particular = self._matrices(
            biases, jacobians, load, offsets
        )
        d = offsets[0] - offsets[1]
        basis = np.zeros((12, 6))  # F = P + Z y: F_1 = P_1 + y, F_2 = P_2 − M y
        basis[:6] = np.eye(6)
        basis[6:9, :3] = -np.eye(3)
        basis[9:, :3] = -np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        basis[9:, 3:] = -np.eye(3)
        sizes = tuple(j.shape[1] for j in jacobians)
        rows = constraints.shape[0] - c.size
        return DistributionProblem(  # its "wrench" is the particular P itself (W⁺ = I)
            hessian=hessian, gradient=gradient, constraints=constraints, lower=lower,
            upper=upper, wrench=particular.reshape(-1).copy(), pseudo_inverse=np.eye(12),
            basis=basis, energy_offset=float(c @ c), torques_at_zero=c, torque_map=g_map,
            sizes=sizes,
            segments=(("torque", 0, sizes[0]), ("torque", 1, sizes[1]), ("friction", 0, rows)),
        )  # fmt: skip
