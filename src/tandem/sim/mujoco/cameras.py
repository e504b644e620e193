"""What a MuJoCo scene needs only to be looked at: a floor, a light and two cameras.

``overview`` looks at the cell from a three-quarter view (the video's camera), ``top``
from above. None of them takes part in the physics (the floor has no contacts).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from tandem._checks import FloatArray
from tandem.robots.mjcf import mat_to_quat

if TYPE_CHECKING:
    from mujoco import MjSpec

__all__ = ["decorate"]


def decorate(spec: MjSpec, object_world: FloatArray, bases_world: Sequence[FloatArray]) -> None:
    """Floor, light and cameras (rendering only)."""
    import mujoco

    world = spec.worldbody
    floor = world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3.0, 3.0, 0.1],
        rgba=[0.8, 0.82, 0.85, 1],
    )
    floor.contype, floor.conaffinity = 0, 0
    bases = np.array(bases_world)
    centre = 0.5 * (bases.min(axis=0) + bases.max(axis=0))
    centre[2] = max(float(object_world[2]), 0.3)
    world.add_light(pos=[centre[0], centre[1], 3.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    span = float(np.ptp(bases[:, :2], axis=0).max()) + 1.0
    eye = centre + np.array([0.55 * span, -0.95 * span, 0.5 * span])  # a three-quarter view
    forward = centre - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    world.add_camera(
        name="overview", pos=eye, quat=mat_to_quat(np.column_stack([right, up, -forward]))
    )
    top = centre + np.array([0.0, 0.0, 1.5 * span])
    world.add_camera(name="top", pos=top, quat=[1.0, 0.0, 0.0, 0.0])
