"""The arms of an N-arm ``paper`` run: points of eq 2 or Pinocchio arms of eq 1, and
where each starts (at its grasp point unless told otherwise). Part of
:mod:`tandem.sim.star.setup`; every problem names its key."""

from __future__ import annotations

from typing import Any

import numpy as np

from tandem import _checks
from tandem._checks import FloatArray
from tandem.control.object_team import AXES, ObjectTeam
from tandem.scenario.base import bad_key, keyed, keyed_urdf
from tandem.scenario.paper import MODELS, TeamArmSection, TeamScenario
from tandem.sim.common.joint import JointArm
from tandem.sim.common.point import ConstantMass, PointArm
from tandem.sim.star.loop import ObjectBody

__all__ = ["arm_bodies"]


def _base_pose(arm: TeamArmSection, key: str) -> FloatArray:
    pose = np.eye(4)
    with keyed(f"{key}.base"):
        pose[:3, 3] = _checks.vector(arm.base or [0.0, 0.0, 0.0], 3, f"{key}.base")
    c, s = np.cos(arm.yaw), np.sin(arm.yaw)
    pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    return pose


def _load(scenario: TeamScenario, arm: TeamArmSection, key: str, base: FloatArray) -> Any:
    from tandem import robots

    with keyed(f"{key}.model"):
        if arm.model in MODELS:
            if arm.ee_frame is not None or arm.locked_joints is not None:
                raise bad_key(f"{key}.ee_frame", "only applies to a URDF path")
            return robots.load(arm.model, base=base)
        path = scenario.file_path(arm.model)
        if not path.is_file():
            raise bad_key(f"{key}.model", f"no such URDF file: {arm.model}")
        if arm.ee_frame is None:
            raise bad_key(f"{key}.ee_frame", "missing: a URDF model needs its end-effector frame")
    with keyed_urdf(f"{key}.model", f"{key}.ee_frame"):
        return robots.from_urdf(
            path, arm.ee_frame, locked_joints=arm.locked_joints or (), base=base
        )


def arm_bodies(
    scenario: TeamScenario,
    order: list[int],
    axes: tuple[str, ...],
    team: ObjectTeam,
    body: ObjectBody,
    object_state: FloatArray,
) -> tuple[list[Any], list[FloatArray]]:
    """One body per arm (leader first) and its initial state ``[q, q̇]`` at rest."""
    n = len(axes)
    y0 = object_state[:n]
    grasps = np.einsum("kji,j->ki", team.grasp, y0) + body.rest  # G_kᵀ y + ℓ_k
    bodies: list[Any] = []
    states: list[FloatArray] = []
    poses: dict[bytes, int] = {}
    for slot, k in enumerate(order):
        arm, key = scenario.arms[k], f"arms[{k}]"
        start = grasps[slot]
        if arm.initial is not None:
            with keyed(f"{key}.initial"):
                start = _checks.vector(arm.initial, n, f"{key}.initial")
        if arm.model == "point":
            for name in ("base", "q", "ee_frame", "locked_joints"):
                if getattr(arm, name) is not None:
                    raise bad_key(f"{key}.{name}", 'only applies to joint-space arms, not "point"')
            if arm.mass is None:
                raise bad_key(f"{key}.mass", 'missing: model = "point" needs its mass D_k [kg]')
            with keyed(f"{key}.mass"):
                point = PointArm(ConstantMass(_checks.spd(arm.mass, n, f"{key}.mass"), n))
            bodies.append(point)
            states.append(point.initial_state(start))
            continue
        if arm.mass is not None:
            raise bad_key(f"{key}.mass", f'only applies to model = "point", not {arm.model!r}')
        pose = _base_pose(arm, key)
        seen = poses.setdefault(np.round(pose, 9).tobytes(), k)
        if seen != k:
            raise bad_key(
                f"{key}.base",
                f"arms[{seen}] and arms[{k}] stand at the same base pose "
                f"({pose[:3, 3].tolist()} m, yaw {arm.yaw} rad)",
            )
        rows = tuple(AXES.index(a) for a in axes)
        with keyed(f"{key}.model"):
            joint = JointArm(_load(scenario, arm, key, pose), rows)
        q = None
        if arm.q is not None:
            with keyed(f"{key}.q"):
                q = _checks.vector(arm.q, joint.nv, f"{key}.q")
        with keyed(f"{key}.q" if q is not None else f"{key}.initial"):
            states.append(joint.initial_state(q, position=start if q is None else None))
        bodies.append(joint)
    return bodies, states
