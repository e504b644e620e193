"""The ``[grasp]`` table of a ``mujoco`` scenario: the scene's friction pads and the
pinch grasps the controller plans with (:mod:`tandem.sim.mujoco.pads`,
:mod:`tandem.control.carry_split`), each problem a ScenarioError naming its key; and a
friction run's columns and summary (:func:`friction_log`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_split import CarrySplit, PinchGrasps
from tandem.errors import TandemError
from tandem.scenario.base import bad_key
from tandem.scenario.mujoco import MujocoScenario
from tandem.sim.mujoco.pads import OPEN_FORCE, PAD_WIDTH, check_pads
from tandem.sim.mujoco.parts import Grasp, ObjectBody, Pads

__all__ = ["friction_log", "grasp_pads", "pinch_grasps"]


def grasp_pads(s: MujocoScenario) -> Pads | None:
    """The ``[grasp]`` table's pads (None: welds); a constrained split needs them."""
    g = s.grasp
    if s.load.distribution == "constrained" and g.kind != "friction":
        raise bad_key(
            "load.distribution",
            'a constrained split needs friction grasps ([grasp] kind = "friction")',
        )
    if s.load.distribution == "constrained" and len(s.arms) != 2:
        raise bad_key(
            "load.distribution", f"the constrained split takes two arms, got {len(s.arms)}"
        )
    if g.kind != "friction":
        return None
    return Pads(g.friction, g.grip, g.pad_size, g.torsional_friction, g.condim, g.cone)


def pinch_grasps(s: MujocoScenario, grasps: list[Grasp], body: ObjectBody) -> PinchGrasps | None:
    """What the controller plans friction grasps with; each pad checked on its face."""
    if grasps[0].pads is None:
        return None
    for k, grasp in enumerate(grasps):
        try:
            check_pads(grasp.pads, grasp, body, k)  # type: ignore[arg-type]
        except TandemError as exc:
            key, _, message = str(exc).partition(": ")
            raise bad_key(key, message) from None
    axis = body.rotation_world[:, 1]  # the pads close along the object's y axis
    g = s.grasp
    return PinchGrasps(
        g.friction, g.grip, g.pad_size, np.tile(axis, (len(grasps), 1)),
        margin=s.load.friction_margin, open_force=OPEN_FORCE,
    )  # fmt: skip


def friction_log(
    pad_log: FloatArray, split: CarrySplit, steps: int, control_dt: float
) -> tuple[dict[str, FloatArray], dict[str, Any]]:
    """A friction run's columns and its summary's ``friction`` table, from its pads'
    figures ``pad_log`` (T, N, 8: :attr:`~tandem.sim.mujoco.loop.CarryLog.true_pads`).

    Columns, per arm a (1 the leader): ``grip{a}`` [N] the grip commanded (negative:
    held open), ``friction_margin{a}`` [-] the margin planned for the step's desired
    wrench ``Fd{a}_*`` (:func:`~tandem.control.carry_split.friction_margins`; NaN before
    the carry), and the privileged ``true_slip{a}`` [m], ``true_slip_rate{a}`` [m/s] (its
    central difference over the control period), ``true_normal{a}`` [N] (the pads'
    total normal force, each pad's contact force against its closing axis) and
    ``true_contact{a}_j`` [N, N m] (the wrench the object exerts on the gripper through
    its pads' contacts alone, world-aligned at the grasp point: ``true_F{a}_j`` less the
    gripper's own weight and inertia). Rows the loop did not reach are NaN.
    """
    count = split.grasps.normals.shape[0]

    def rows(values: list[FloatArray] | FloatArray, width: int) -> FloatArray:
        out = np.full((steps, width), np.nan)
        used = min(steps, len(values))
        if used:
            out[:used] = np.asarray(values[:used], dtype=float).reshape(used, width)
        return out

    pads = rows(pad_log, count * PAD_WIDTH).reshape(steps, count, PAD_WIDTH)
    grips, margins = rows(split.grips, count), rows(split.margins, count)
    slip = pads[:, :, 6]
    rate = np.gradient(slip, control_dt, axis=0) if steps > 1 else np.zeros_like(slip)
    columns: dict[str, FloatArray] = {}
    for k in range(count):
        columns[f"grip{k + 1}"] = grips[:, k]
        columns[f"friction_margin{k + 1}"] = margins[:, k]
        columns[f"true_slip{k + 1}"] = slip[:, k]
        columns[f"true_slip_rate{k + 1}"] = rate[:, k]
        columns[f"true_normal{k + 1}"] = pads[:, k, 7]
        for j in range(6):
            columns[f"true_contact{k + 1}_{j}"] = pads[:, k, j]
    t = control_dt * np.arange(steps)
    summary: dict[str, Any] = {
        "distribution": split.distribution,
        "friction": split.grasps.friction,
        "grip": split.grasps.grip,
        "required_margin": split.grasps.margin if split.constrained else None,
    }
    for name, values, worst in (
        ("max_slip", slip, np.nanargmax),
        ("max_slip_rate", np.abs(rate), np.nanargmax),
        ("min_friction_margin", margins, np.nanargmin),
    ):
        if np.isfinite(values).any():
            flat = int(worst(np.where(np.isfinite(values), values, np.nan)))
            step, arm = divmod(flat, count)
            summary.update({name: float(values[step, arm]), f"{name}_t": float(t[step])})
            summary[f"{name}_arm"] = arm
        else:
            summary.update({name: None, f"{name}_t": None, f"{name}_arm": None})
    carrying = np.asarray(np.isfinite(margins).all(axis=1), dtype=bool)
    solved = np.asarray(split.solved[:steps], dtype=bool)
    fallback = carrying[: solved.size] & ~solved
    summary["fallback_steps"] = int(fallback.sum()) if split.constrained else 0
    return columns, summary
