"""The plant's own share of the tracking certificate along a MuJoCo carry: the scene as
MuJoCo compiled it. Its XML keeps six significant digits of every mass, inertia, centre of
mass and placement, so the plant is the arms' and the object's models only to within
those digits (docs/stability.md, *The certificate on a sampled plant*). Privileged: a
monitor's, from the plant's truth."""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from tandem._checks import FloatArray
from tandem.sim.mujoco.certificate_terms import ArmRows, arm_terms, rate_on_rows

if TYPE_CHECKING:
    from tandem.sim.mujoco.loop import CarryLog
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = [
    "compiled_centre",
    "compiled_grippers",
    "compiled_object",
    "compiled_torques",
    "compiled_work",
]


def compiled_object(setup: CarrySetup) -> tuple[float, FloatArray]:
    """The object's mass [kg] and inertia about its centre of mass (world axes at the
    start) [kg m²] as the plant has them: the compiled scene's object body and grippers
    (its XML keeps six significant digits, so the core's mass is the scenario's less the
    grippers' to within 5e-6 of it), each gripper where the compiled scene holds it
    (:func:`compiled_grippers`) with its own (isotropic) inertia: welded, they are the
    object's once closed. The centre is :func:`compiled_centre`'s, not the body's origin
    (the digits move it by up to about 1e-7 m)."""
    import mujoco

    scene, body = setup.scene, setup.scene.body
    model, core = scene.model, scene.object_body
    axes = np.empty(9)
    mujoco.mju_quat2Mat(axes, model.body_iquat[core])
    inertia = axes.reshape(3, 3) @ np.diag(model.body_inertia[core]) @ axes.reshape(3, 3).T
    parts = [(float(model.body_mass[core]), np.asarray(model.body_ipos[core]))]
    for handle, at in zip(scene.handle_body, compiled_grippers(setup), strict=True):
        inertia = inertia + np.diag(model.body_inertia[handle])
        parts.append((float(model.body_mass[handle]), at))
    mass = sum(m for m, _ in parts)
    centre = sum(m * r for m, r in parts) / mass
    for m, r in parts:  # parallel axes, to the compiled centre of mass
        r = r - centre
        inertia = inertia + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return mass, body.rotation_world @ inertia @ body.rotation_world.T


def compiled_grippers(setup: CarrySetup) -> list[FloatArray]:
    """Each gripper's place in the object's frame [m] (3,) as the compiled scene holds it:
    its grasp weld's pose (the XML's six digits of the object's place in the handle's
    frame, which put the handle up to a few 1e-7 m off the scenario's grasp point; a
    friction grasp, which has no weld: the grasp point)."""
    import mujoco

    scene, model = setup.scene, setup.scene.model
    out = []
    for k, grasp in enumerate(scene.grasps):
        if grasp.pads is not None or k >= len(scene.grasp_eq):
            out.append(np.asarray(grasp.offset_object, dtype=float))
            continue
        data = model.eq_data[scene.grasp_eq[k]]  # the object's pose in the handle's frame
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, data[6:10])
        out.append(-rotation.reshape(3, 3).T @ data[3:6])
    return out


def compiled_centre(setup: CarrySetup) -> FloatArray:
    """The plant's centre of mass of the object and its grippers less the object body's
    origin (``true_object_position``), world axes at the start [m] (3,): the scenario puts
    the two together, and the compiled scene's digits (the core's centre, the grippers'
    welds, :func:`compiled_grippers`) move the centre off the origin by up to about
    1e-7 m, a lever on which the object's weight has a constant moment about the origin."""
    scene = setup.scene
    model, core = scene.model, scene.object_body
    parts = [(float(model.body_mass[core]), np.asarray(model.body_ipos[core]))]
    for handle, at in zip(scene.handle_body, compiled_grippers(setup), strict=True):
        parts.append((float(model.body_mass[handle]), at))
    centre = sum(m * r for m, r in parts) / sum(m for m, _ in parts)
    return scene.body.rotation_world @ centre


def compiled_work(
    setup: CarrySetup, log: CarryLog, arms: list[ArmRows], weights: FloatArray, rows: np.ndarray
) -> FloatArray:
    """The compiled plant's share of W [W] on the carry's rows: ``Σ_k w_k ξ_kᵀ Δτ_k`` with
    ``Δτ_k`` of :func:`compiled_torques` (docs/stability.md, *The compiled plant*)."""
    out = np.full(log.t.shape, np.nan)
    out[rows] = 0.0
    for w, arm, torque in zip(weights, arms, compiled_torques(setup, log, rows, arms), strict=True):
        out[rows] += w * np.einsum("ri,ri->r", arm.xi[rows], torque)
    return out


def compiled_torques(
    setup: CarrySetup, log: CarryLog, rows: np.ndarray, arms: list[ArmRows] | None = None
) -> list[FloatArray]:
    """Per arm, on the carry's rows (R, n) [N m]: ``Δτ_k = (M_k q̈_k + b_k) − (M̃_k q̈_k +
    b̃_k)``, the arm's model (``setup.scene.arms``: M with its armature, ``b = C q̇ + G``,
    what V and the laws are written in) less MuJoCo's own on the scene it runs (M̃, b̃ by
    MuJoCo's RNE on ``setup.scene.model``, its armature added, the grippers massless:
    their weight and inertia are the object's, in the true wrench). The plant is the
    model with the extra generalised force Δτ_k; q̈ is the rows' central difference of q̇
    (``arms``: the rows' model terms where computed already)."""
    import mujoco

    scene, t = setup.scene, log.t
    if not rows.size:
        return [np.empty((0, q.shape[1])) for q in log.q]
    model = copy.copy(scene.model)
    for body in (*scene.handle_body, *(b for pads in scene.pad_bodies for b in pads)):
        model.body_mass[body], model.body_inertia[body] = 0.0, 0.0
    data = mujoco.MjData(model)
    qpos, dof = (np.concatenate([np.asarray(i, dtype=int) for i in index])
                 for index in (scene.qpos_arm, scene.dof_arm))  # fmt: skip
    q, qd = np.concatenate(log.q, axis=1), np.concatenate(log.qd, axis=1)
    qdd = rate_on_rows(qd, t, rows)[rows]
    plant = np.empty((rows.size, model.nv))
    for i, j in enumerate(rows):
        data.qpos[qpos], data.qvel[dof], data.qacc[dof] = q[j], qd[j], qdd[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 1, plant[i])
    plant = plant[:, dof] + model.dof_armature[dof] * qdd  # RNE leaves out the armature
    out, start = [], 0
    for k, arm in enumerate(scene.arms):
        own = slice(start, start + int(arm.nv))
        start = own.stop
        chain, known = arm.chain_terms(), None if arms is None else arms[k].terms
        terms = [
            arm_terms(arm, chain, log.q[k][j], log.qd[k][j]) if known is None or known[j] is None
            else known[j] for j in rows
        ]  # fmt: skip
        mass = np.stack([c.mass for c in terms])  # type: ignore[union-attr]
        bias = np.stack([c.bias for c in terms])  # type: ignore[union-attr]
        out.append(np.einsum("rij,rj->ri", mass, qdd[:, own]) + bias - plant[:, own])
    return out
