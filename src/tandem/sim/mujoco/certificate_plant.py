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
from tandem.sim.mujoco.certificate_terms import ArmRows, rate_on_rows

if TYPE_CHECKING:
    from tandem.sim.mujoco.loop import CarryLog
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = ["compiled_object", "compiled_work"]


def compiled_object(setup: CarrySetup) -> tuple[float, FloatArray]:
    """The object's mass [kg] and inertia about its centre (world axes at the start)
    [kg m²] as the plant has them: the compiled scene's object body and grippers (its XML
    keeps six significant digits, so the core's mass is the scenario's less the grippers'
    to within 5e-6 of it), each gripper at its grasp point with its own (isotropic)
    inertia: welded, they are the object's once closed."""
    import mujoco

    scene, body = setup.scene, setup.scene.body
    model, core = scene.model, scene.object_body
    axes = np.empty(9)
    mujoco.mju_quat2Mat(axes, model.body_iquat[core])
    inertia = axes.reshape(3, 3) @ np.diag(model.body_inertia[core]) @ axes.reshape(3, 3).T
    parts = [(float(model.body_mass[core]), np.asarray(model.body_ipos[core]))]
    for handle, grasp in zip(scene.handle_body, scene.grasps, strict=True):
        inertia = inertia + np.diag(model.body_inertia[handle])
        parts.append((float(model.body_mass[handle]), np.asarray(grasp.offset_object)))
    for m, r in parts:  # parallel axes, to the object's origin (its centre of mass)
        inertia = inertia + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return sum(m for m, _ in parts), body.rotation_world @ inertia @ body.rotation_world.T


def compiled_work(
    setup: CarrySetup, log: CarryLog, arms: list[ArmRows], weights: FloatArray, rows: np.ndarray
) -> FloatArray:
    """The compiled plant's share of W [W] on the carry's rows: ``Σ_k w_k ξ_kᵀ Δτ_k`` with
    ``Δτ_k = (M_k q̈_k + b_k) − (M̃_k q̈_k + b̃_k)``, the arm's model (M with its armature,
    ``b = C q̇ + G``: what V and the laws are written in) less MuJoCo's own on the scene
    it runs (M̃, b̃ by MuJoCo's RNE on ``setup.scene.model``, the grippers massless: their
    weight and inertia are the object's, in the true wrench). The scene is compiled from
    its XML, which keeps six significant digits of each link's mass, centre of mass and
    inertia and of each base's placement; the plant is then the model with the extra
    generalised force Δτ_k (docs/stability.md, *The certificate on a sampled plant*). q̈
    is the rows' central difference of q̇."""
    import mujoco

    scene, t = setup.scene, log.t
    out = np.full(t.shape, np.nan)
    out[rows] = 0.0
    if not rows.size:
        return out
    model = copy.copy(scene.model)
    for body in (*scene.handle_body, *(b for pads in scene.pad_bodies for b in pads)):
        model.body_mass[body], model.body_inertia[body] = 0.0, 0.0
    data = mujoco.MjData(model)
    qpos, dof = (np.concatenate([np.asarray(i, dtype=int) for i in index])
                 for index in (scene.qpos_arm, scene.dof_arm))  # fmt: skip
    q, qd = np.concatenate(log.q, axis=1), np.concatenate(log.qd, axis=1)
    qdd = rate_on_rows(qd, t, rows)
    plant = np.empty((rows.size, model.nv))
    for i, j in enumerate(rows):
        data.qpos[qpos], data.qvel[dof], data.qacc[dof] = q[j], qd[j], qdd[j]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 1, plant[i])
    plant = plant[:, dof] + model.dof_armature[dof] * qdd[rows]  # RNE leaves out the armature
    start = 0
    for w, arm in zip(weights, arms, strict=True):
        own = slice(start, start + arm.xi.shape[1])
        start = own.stop
        terms = [arm.terms[j] for j in rows]
        model_torques = np.array([c.mass @ a + c.bias for c, a in  # type: ignore[union-attr]
                                  zip(terms, qdd[rows, own], strict=True)])  # fmt: skip
        out[rows] += w * np.einsum("ri,ri->r", arm.xi[rows], model_torques - plant[:, own])
    return out
