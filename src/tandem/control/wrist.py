"""The wrist force/torque sensor as a controller reads it (section 2's sensor, in 6-D).

The sensor reports what the flange applies to the gripper, in its own frame; DESIGN's
``F_k`` is the wrench the object exerts on the end-effector, world-aligned at the grasp
point: its negative, turned into the world. A compliant sensor also deflects, which moves
both its frame and the grasp point (:func:`sensor_grasp`).
"""

from __future__ import annotations

import numpy as np

from tandem._checks import FloatArray
from tandem._so3 import cross3, rotation_exp

__all__ = ["sensor_grasp", "sensor_wrench", "shift_wrench"]


def sensor_wrench(reading: FloatArray, rotation_world: FloatArray) -> FloatArray:
    """``F_k``, the wrench the object exerts on the end-effector, world-aligned [N, N m],
    from the sensor's reading of what the flange applies to the gripper, in a sensor frame
    of orientation ``rotation_world``."""
    out = np.empty(6)
    out[:3] = rotation_world @ -reading[:3]
    out[3:] = rotation_world @ -reading[3:6]
    return out


def sensor_grasp(
    reading: FloatArray, ee_pose: FloatArray, stiffness_inv: float, torsional_inv: float
) -> tuple[FloatArray, FloatArray]:
    """``(F_k, the grasp pose)``: the wrench at the gripper and the gripper's pose (4×4).

    The sensor's compliance deflects: its spring holds the gripper at ``r = −k_r⁻¹ n_read``
    (rotation, sensor frame) and ``F_k/k_s`` (translation, world) from the flange, so the
    gripper's frame is ``R_ee exp(r)``, the reading's frame, and the wrench is the reading
    turned by it, at the gripper's origin (the grasp point).
    """
    grasp = np.empty((4, 4))
    grasp[3] = (0.0, 0.0, 0.0, 1.0)
    grasp[:3, :3] = ee_pose[:3, :3] @ rotation_exp(reading[3:6] * -torsional_inv)
    wrench = sensor_wrench(reading, grasp[:3, :3])
    grasp[:3, 3] = ee_pose[:3, 3] + wrench[:3] * stiffness_inv
    return wrench, grasp


def shift_wrench(wrench: FloatArray, offset_world: FloatArray) -> FloatArray:
    """The wrench at a point ``offset_world`` away from its own: the moment gains
    ``offset × force`` (used to add a wrench read at grasp 2 to one read at grasp 1)."""
    out = wrench.copy()
    out[3:] += cross3(offset_world, wrench[:3])
    return out
