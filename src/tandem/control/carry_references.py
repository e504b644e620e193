"""The carry's law references on many instants at once, for a monitor: what
:meth:`~tandem.control.carry_motion.CarryMotion.references` gives at one instant, on a
stack of times, held wrenches and grasp offsets (the tracking certificate of
:mod:`tandem.sim.mujoco.certificate` reads every row of a run; one call per row costs
seconds). The formulas are the motion steps' own (the module docstring of
:mod:`tandem.control.carry_motion`): the path's minimum-jerk segments, the blend of F_d
and the leader's pose blend at the phase switch, each sensor's deflection rate. Not a
law: nothing here changes the controller's state."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_motion import LawReferences

if TYPE_CHECKING:
    from tandem.control.carry_motion import CarryMotion
    from tandem.control.path import MinJerkPath

__all__ = ["min_jerk_many", "path_many", "references_many", "rotation_exps"]


def min_jerk_many(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(s, ds/dτ, d²s/dτ²)`` of the minimum-jerk profile at each ``τ`` (clamped to
    [0, 1]; the ends give ``(0, 0, 0)`` and ``(1, 0, 0)`` as the scalar one does)."""
    x = np.clip(tau, 0.0, 1.0)
    x2 = x * x
    return (
        x2 * x * (10.0 - 15.0 * x + 6.0 * x2),
        30.0 * x2 * (1.0 - 2.0 * x + x2),
        60.0 * x * (1.0 - 3.0 * x + 2.0 * x2),
    )


def path_many(path: MinJerkPath, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:meth:`MinJerkPath.at` on each time of ``t`` (R,) [s]: positions [m], velocities
    [m/s], accelerations [m/s²] (R, 3) each; the first segment whose end is still ahead
    holds a time, the last waypoint after the path."""
    position = np.broadcast_to(path.waypoints[-1], (t.size, 3)).copy()
    velocity, acceleration = np.zeros((t.size, 3)), np.zeros((t.size, 3))
    done = np.zeros(t.size, dtype=bool)
    start = float(path.start_time)
    for i, duration in enumerate(path.durations.tolist()):
        a = path.waypoints[i]
        delta = path.waypoints[i + 1] - a
        mine = ~done & (t - start < duration)
        s, ds, dds = min_jerk_many((t[mine] - start) / duration)
        position[mine] = a + s[:, None] * delta
        velocity[mine] = (ds / duration)[:, None] * delta
        acceleration[mine] = (dds / (duration * duration))[:, None] * delta
        done |= mine
        start += duration
    return position, velocity, acceleration


def rotation_exps(vectors: FloatArray) -> FloatArray:
    """Rodrigues' formula on a stack of rotation vectors (R, 3) → (R, 3, 3) (the identity
    below an angle of 1e-12, as :func:`~tandem.control.path.rotation_exp`)."""
    angle = np.linalg.norm(vectors, axis=1)
    small = angle < 1e-12
    axis = vectors / np.where(small, 1.0, angle)[:, None]
    s, c = np.sin(angle), np.cos(angle)
    cross = np.zeros((vectors.shape[0], 3, 3))
    cross[:, 0, 1], cross[:, 0, 2], cross[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    cross -= np.swapaxes(cross, 1, 2)
    out = np.eye(3) + s[:, None, None] * cross + (1.0 - c)[:, None, None] * (cross @ cross)
    out[small] = np.eye(3)
    return out


def references_many(
    motion: CarryMotion, t: FloatArray, held: FloatArray, offsets: FloatArray
) -> LawReferences:
    """:meth:`~tandem.control.carry_motion.CarryMotion.references` at each time of ``t``
    (R,) [s] with the held wrenches ``held`` (R, N, 6) and grasp offsets ``offsets``
    (R, N, 3) [m]: each field of the result gains a leading axis of R."""
    rows, count, gains = t.size, motion.count, motion.gains
    position, velocity, acceleration = path_many(motion.plan.path, t)
    blend = motion._blend if gains.feedforward else None
    pose_offset, pose_rate, pose_alpha = (np.zeros((rows, 6)) for _ in range(3))
    rates = np.zeros((rows, count, 6))
    if blend is not None:
        start, duration, delta, pose_time, offset = blend
        if duration > 0.0:
            ds = min_jerk_many((t - start) / duration)[1]
            rates = -(ds / duration)[:, None, None] * delta[None]
        if pose_time > 0.0:
            s, ds, dds = min_jerk_many((t - start) / pose_time)
            pose_offset = (1.0 - s)[:, None] * offset
            pose_rate = -(ds / pose_time)[:, None] * offset
            pose_alpha = -(dds / pose_time**2)[:, None] * offset
    deflection = -np.concatenate(
        (rates[..., :3] * motion._ks_lin_inv, rates[..., 3:] * motion._kr_inv), axis=2
    )
    target = np.zeros((rows, 4, 4))
    target[:, 3, 3] = 1.0
    target[:, :3, 3] = position + motion._grasp_offset_world - held[:, 0, :3] * motion._ks_lin_inv
    target[:, :3, 3] += pose_offset[:, :3]
    grasp = rotation_exps(pose_offset[:, 3:]) @ motion._grasp_rotation_world
    target[:, :3, :3] = rotation_exps(held[:, 0, 3:] * -motion._kr_inv) @ grasp
    levers = offsets - offsets[:, :1]  # from the leader's grasp
    twists = deflection.copy()
    twists[..., :3] += (velocity + pose_rate[:, :3])[:, None]
    twists[..., :3] += np.cross(pose_rate[:, None, 3:], levers)
    twists[..., 3:] += pose_rate[:, None, 3:]
    if motion._blend is None:  # the leader's target moves with its deflection only then
        twists[:, 0] -= deflection[:, 0]
    accelerations = np.zeros((rows, count, 6))
    if gains.feedforward:
        accelerations[..., :3] = (acceleration + pose_alpha[:, :3])[:, None]
        accelerations[..., :3] += np.cross(pose_alpha[:, None, 3:], levers)
        accelerations[..., 3:] = pose_alpha[:, None, 3:]
    return LawReferences(
        target, twists, accelerations, velocity + pose_rate[:, :3], pose_rate[:, 3:].copy(),
        np.c_[acceleration + pose_alpha[:, :3], pose_alpha[:, 3:]], rates,
    )  # fmt: skip
