"""Small rotation and cross-product kernels on float (3,) vectors and 3×3 matrices.

The one home of these helpers (the controllers, the load distribution's fast pair form and
the inverse kinematics share them); they take trusted float arrays and check nothing.
"""

from __future__ import annotations

import math

import numpy as np

from tandem._checks import FloatArray

__all__ = ["cross3", "rotation_exp", "rotation_log"]


def cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` for two float (3,) arrays (``np.cross`` costs ten times more)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def rotation_log(rotation: FloatArray) -> FloatArray:
    """The rotation vector ``r`` (axis · angle, |r| ≤ π) of a rotation matrix."""
    r = rotation
    cos_angle = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    axis2 = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])  # 2 sin θ n
    if cos_angle > 1.0 - 1e-12:
        return 0.5 * axis2
    if cos_angle > -0.99:
        angle = math.acos(cos_angle)
        return (angle / (2.0 * math.sin(angle))) * axis2
    # near π: the axis from the symmetric part
    angle = math.acos(max(cos_angle, -1.0))
    sym = 0.5 * (r + r.T) - cos_angle * np.eye(3)
    column = int(np.argmax(np.diag(sym)))
    # sym = (1 − cos θ) n nᵀ: a column over √(its diagonal · (1 − cos θ)) is ±n
    n = sym[:, column] / math.sqrt(max(sym[column, column] * (1.0 - cos_angle), 1e-300))
    if n @ axis2 < 0.0:
        n = -n
    return angle * n


def rotation_exp(rotation_vector: FloatArray) -> FloatArray:
    """The rotation matrix of a rotation vector (a float (3,) array; Rodrigues' formula)."""
    x, y, z = rotation_vector.tolist()
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    x, y, z = x / angle, y / angle, z / angle
    s, c = math.sin(angle), math.cos(angle)
    v = 1.0 - c
    return np.array(
        (
            (c + x * x * v, x * y * v - z * s, x * z * v + y * s),
            (y * x * v + z * s, c + y * y * v, y * z * v - x * s),
            (z * x * v - y * s, z * y * v + x * s, c + z * z * v),
        )
    )
