"""θ* and the energy saving over two arms' placements, from batched ``optimal_theta``.

The ``[sweep.placement]`` table of a sweep file::

    [sweep.placement]
    model = "panda"                      # a catalogue arm (tandem.robots.load)
    object_mass = 5.0                    # [kg], held still: F_o = m g (eq 21–23)
    grasps = [[0.5, -0.15, 0.4], [0.5, 0.15, 0.4]]   # world grasp points [m], leader first
    leader_base = [0.0, 0.0, 0.0]        # [m]
    follower_x = { start = 0.8, stop = 1.2, num = 9 }   # follower base positions [m]
    follower_y = { start = -0.3, stop = 0.3, num = 9 }  # (it faces the leader)
    internal = [0.0, 20.0, 0.0, 0.0, 0.0, 0.0]          # optional F_i [N, N m] (eq 31)

For each follower base the arms hold the object still at their grasps (inverse
kinematics; B_k = G_k(q_k)), and eq 37 gives θ* for the whole grid in one batched
:func:`tandem.load.optimal_theta` call; the saving is ``1 − E(θ*)/E(½)`` with
``E = Σ_k |τ_k|²`` (eq 34) and τ_k of eqs 32, 33.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray
from tandem.errors import InputError, ScenarioError
from tandem.load import optimal_theta
from tandem.load.split import joint_torques, split
from tandem.sweep.axes import spaced

if TYPE_CHECKING:
    from tandem.robots import ArmModel

__all__ = ["MAX_PLACEMENT_POINTS", "MAX_VALUE", "PlacementMap", "placement_map", "read_placement"]

MAX_PLACEMENT_POINTS = 1000
"""The most follower positions along one axis (each is an inverse-kinematics solve)."""
MAX_VALUE = 1e30
"""The largest magnitude of the table's numbers: the torques square products of them."""

GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s²]
_FACING = np.diag([-1.0, -1.0, 1.0])  # the follower turned π about z (tandem.sim.common.joint)


@dataclass(frozen=True)
class PlacementMap:
    """θ* and the saving over the follower's base positions (NaN: a grasp out of reach).

    Attributes:
        x, y: the follower base positions [m], ``(nx,)`` and ``(ny,)``.
        theta: θ* (eq 37, clamped) ``(ny, nx)``.
        saving: ``1 − E(θ*)/E(½)`` ``(ny, nx)`` [-].
        internal: whether an internal wrench F_i was given.
    """

    x: FloatArray
    y: FloatArray
    theta: FloatArray
    saving: FloatArray
    internal: bool


def _axis(table: dict[str, Any], name: str) -> FloatArray:
    spec = table.get(name)
    key = f"sweep.placement.{name}"
    if not isinstance(spec, dict):
        raise ScenarioError(f"{key}: must be {{ start, stop, num }} [m]", key=key)
    values = spaced(spec, key, most=MAX_PLACEMENT_POINTS, log_ok=False)
    if not values:
        raise ScenarioError(f"{key}.num: is an empty grid: give num ≥ 1", key=key + ".num")
    return np.array(values)


def _vector(
    table: dict[str, Any], name: str, shape: tuple[int, ...], default: ArrayLike | None
) -> FloatArray:
    key = f"sweep.placement.{name}"
    try:
        value = np.asarray(table.get(name, default), dtype=float)
    except (TypeError, ValueError):
        value = np.empty(0)
    if value.shape != shape or not np.isfinite(value).all() or np.abs(value).max() > MAX_VALUE:
        raise ScenarioError(
            f"{key}: must be finite numbers of shape {shape}, at most {MAX_VALUE:g} in magnitude",
            key=key,
        )
    return value


def _reach(arm: ArmModel, target: FloatArray, seeds: list[FloatArray | None]) -> FloatArray | None:
    """A configuration reaching ``target`` (base frame) [rad], trying each seed in turn."""
    for seed in seeds:
        try:
            return np.asarray(arm.inverse_kinematics(target, seed, max_iterations=500))
        except InputError:
            continue
    return None


@dataclass(frozen=True)
class _Table:
    model: str
    mass: float
    grasps: FloatArray
    leader_base: FloatArray
    internal: FloatArray | None
    xs: FloatArray
    ys: FloatArray


def read_placement(table: dict[str, Any]) -> _Table:
    """The ``[sweep.placement]`` table checked (no inverse kinematics yet): what
    :func:`~tandem.sweep.spec.parse_sweep` runs, so that a bad table is refused before
    the sweep's runs, not at its end.

    Raises:
        ScenarioError: a bad key of the table (its ``key`` names it).
    """
    allowed = {
        "model",
        "object_mass",
        "grasps",
        "leader_base",
        "follower_x",
        "follower_y",
        "internal",
    }
    for name in table:
        if name not in allowed:
            key = f"sweep.placement.{name}"
            raise ScenarioError(f"{key}: unknown key; valid: {', '.join(sorted(allowed))}", key=key)
    mass = table.get("object_mass", 5.0)
    if isinstance(mass, bool) or not isinstance(mass, int | float) or not 0 < mass <= MAX_VALUE:
        raise ScenarioError(
            f"sweep.placement.object_mass: must be > 0 and ≤ {MAX_VALUE:g} [kg]",
            key="sweep.placement.object_mass",
        )
    return _Table(
        model=str(table.get("model", "panda")),
        mass=float(mass),
        grasps=_vector(table, "grasps", (2, 3), [[0.5, -0.15, 0.4], [0.5, 0.15, 0.4]]),
        leader_base=_vector(table, "leader_base", (3,), [0.0, 0.0, 0.0]),
        internal=None if "internal" not in table else _vector(table, "internal", (6,), None),
        xs=_axis(table, "follower_x"),
        ys=_axis(table, "follower_y"),
    )


def placement_map(table: dict[str, Any]) -> PlacementMap:
    """The map of a ``[sweep.placement]`` table (see the module docstring).

    Raises:
        ScenarioError: a bad key of the table (its ``key`` names it).
    """
    from tandem.robots import load

    read = read_placement(table)
    mass, grasps, leader_base, internal = read.mass, read.grasps, read.leader_base, read.internal
    xs, ys = read.xs, read.ys
    try:
        arm = load(read.model)
    except Exception as exc:  # the catalogue's own error says which names exist
        raise ScenarioError(f"sweep.placement.model: {exc}", key="sweep.placement.model") from None
    rng = np.random.default_rng(0)
    starts: list[FloatArray | None] = [None, *(arm.random_configuration(rng) for _ in range(6))]
    q1 = _reach(arm, grasps[0] - leader_base, starts)
    if q1 is None:
        key = "sweep.placement.grasps"
        raise ScenarioError(f"{key}: the leader cannot reach {grasps[0].tolist()}", key=key)
    b1, j1 = arm.gravity(q1), arm.jacobian(q1)
    count = xs.size * ys.size
    b2 = np.full((count, arm.nv), np.nan)
    j2 = np.full((count, 6, arm.nv), np.nan)
    rotation = np.kron(np.eye(2), _FACING)  # world-aligned Jacobian of the turned base
    seed: FloatArray | None = None
    for i, (y, x) in enumerate((y, x) for y in ys for x in xs):
        local = _FACING.T @ (grasps[1] - np.array([x, y, leader_base[2]]))
        q = _reach(arm, local, [seed, *starts])
        if q is None:
            continue
        seed = q
        b2[i], j2[i] = arm.gravity(q), rotation @ arm.jacobian(q)
    reached = np.isfinite(b2[:, 0])
    theta = np.full(count, np.nan)
    saving = np.full(count, np.nan)
    wrench = np.concatenate([float(mass) * GRAVITY, np.zeros(3)])
    if reached.any():
        bs = (np.broadcast_to(b1, b2[reached].shape), b2[reached])
        js = (np.broadcast_to(j1, j2[reached].shape), j2[reached])
        best = np.asarray(optimal_theta(bs, js, wrench, internal))
        energies = []
        for share in (best, np.full(best.shape, 0.5)):
            taus = joint_torques(bs, js, split(wrench, share, internal))
            energies.append(sum((t**2).sum(axis=-1) for t in taus))
        theta[reached] = best
        saving[reached] = 1.0 - energies[0] / energies[1]
    shape = (ys.size, xs.size)
    return PlacementMap(xs, ys, theta.reshape(shape), saving.reshape(shape), internal is not None)
