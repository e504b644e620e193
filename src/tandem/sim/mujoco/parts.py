"""What a MuJoCo scene is made of, checked where it is built: the wrist compliance, the
grasps (a weld, or friction pads: :class:`Pads`), the object (shape, size, mass, inertia,
pose) and the compiled scene itself, and the shapes' inertias.
:mod:`tandem.sim.mujoco.scene` assembles them into one model (the pads' bodies, joints,
grip actuator and contact pairs come from :mod:`tandem.sim.mujoco.pads`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal, TypeVar, get_args

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, matrix, pose, positive, read_only, shown, vector
from tandem.errors import InputError
from tandem.robots.model import ArmModel
from tandem.scenario.base import magnitude_problem

if TYPE_CHECKING:
    from mujoco import MjModel

__all__ = [
    "HANDLE_INERTIA",
    "HANDLE_MASS",
    "SIZE_ENTRIES",
    "STABILITY_MARGIN",
    "Compliance",
    "Grasp",
    "ObjectBody",
    "Pads",
    "Scene",
    "default_inertia",
    "max_stable_timestep",
    "triangle_vertices",
]

HANDLE_MASS = 0.1
"""[kg] the moving part of each wrist sensor and gripper (part of the object once closed)."""
HANDLE_INERTIA = 1e-3
"""[kg m²] its rotational inertia about each axis."""
STABILITY_MARGIN = 0.5
"""The largest ω·dt the semi-implicit integrator is allowed for a compliance mode."""

_T = TypeVar("_T")
Shape = Literal["box", "cylinder", "triangle"]
SIZE_ENTRIES = {"box": 3, "cylinder": 2, "triangle": 2}
"""The numbers of ``ObjectBody.size`` per shape."""


def _rotation(value: ArrayLike, name: str) -> FloatArray:
    """A 3×3 rotation matrix (finite, orthonormal, right-handed), read-only."""
    rotation = matrix(value, 3, 3, name)
    transform = np.eye(4)
    transform[:3, :3] = rotation
    pose(transform, name)
    return read_only(rotation)


def _in_float_range(owner: str, fields: dict[str, object]) -> None:
    """Raise an InputError naming ``owner.<field>`` for a number outside the float range
    tandem computes in (the scenario files' rule, :func:`magnitude_problem`)."""
    edge = magnitude_problem(
        {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in fields.items()}
    )
    if edge is not None:
        key, message = edge
        raise InputError(f"{owner}.{key}: {message}")


@dataclass(frozen=True)
class Compliance:
    """A wrist sensor's compliance (section 2's sensor, one per arm).

    Attributes:
        stiffness: ``k_s`` [N/m], translational, > 0.
        torsional_stiffness: ``k_r`` [N m/rad], rotational, > 0.
        damping: ``b_s`` [N s/m] ≥ 0.
        torsional_damping: ``b_r`` [N m s/rad] ≥ 0.
    """

    stiffness: float
    torsional_stiffness: float
    damping: float
    torsional_damping: float

    def __post_init__(self) -> None:
        for name in ("stiffness", "torsional_stiffness", "damping", "torsional_damping"):
            value = positive(getattr(self, name), f"Compliance.{name}", allow_zero="damp" in name)
            object.__setattr__(self, name, value)
        _in_float_range("Compliance", vars(self))


@dataclass(frozen=True)
class Pads:
    """A friction grasp: two pads on a parallel gripper squeeze the object's two faces
    normal to its y axis, with a grip force the controller commands.

    Attributes:
        friction: the pads' sliding friction coefficient μ (> 0, at most 10).
        grip: ``G`` [N] (> 0), the force the gripper's actuator presses each pad on the
            object with (the pads' normal forces sum to 2 G).
        pad_size: the side of each square pad [m] (> 0).
        torsional_friction: MuJoCo's torsional friction coefficient [m] (≥ 0; used with
            ``condim`` 4 and 6).
        condim: MuJoCo's contact dimensionality: 3 (point friction), 4 (with torsional
            friction) or 6 (with rolling friction too).
        cone: MuJoCo's friction cone, ``"elliptic"`` or ``"pyramidal"``.
    """

    friction: float
    grip: float
    pad_size: float = 0.02
    torsional_friction: float = 0.001
    condim: int = 4
    cone: str = "elliptic"

    def __post_init__(self) -> None:
        mu = positive(self.friction, "Pads.friction")
        if mu > 10.0:
            raise InputError(f"Pads.friction must be at most 10, got {mu:g}")
        object.__setattr__(self, "friction", mu)
        object.__setattr__(self, "grip", positive(self.grip, "Pads.grip"))
        object.__setattr__(self, "pad_size", positive(self.pad_size, "Pads.pad_size"))
        torsion = positive(self.torsional_friction, "Pads.torsional_friction", allow_zero=True)
        object.__setattr__(self, "torsional_friction", torsion)
        if type(self.condim) is not int or self.condim not in (3, 4, 6):
            raise InputError(f"Pads.condim must be 3, 4 or 6, got {shown(self.condim, 60)}")
        if self.cone not in ("elliptic", "pyramidal"):
            raise InputError(
                f'Pads.cone must be "elliptic" or "pyramidal", got {shown(self.cone, 60)}'
            )
        _in_float_range("Pads", {"grip": self.grip, "pad_size": self.pad_size})


@dataclass(frozen=True)
class Grasp:
    """Where arm k holds the object.

    Attributes:
        offset_object: the grasp point in the object frame [m].
        rotation_object: the end-effector frame's orientation in the object frame (3×3).
        compliance: the wrist sensor between the end-effector and the object.
        pads: None for a weld grasp (rigid once closed), else the friction pads.
    """

    offset_object: FloatArray
    rotation_object: FloatArray
    compliance: Compliance
    pads: Pads | None = None

    def __post_init__(self) -> None:
        offset = read_only(vector(self.offset_object, 3, "Grasp.offset_object"))
        object.__setattr__(self, "offset_object", offset)
        object.__setattr__(
            self, "rotation_object", _rotation(self.rotation_object, "Grasp.rotation_object")
        )
        if not isinstance(self.compliance, Compliance):
            raise InputError(
                f"Grasp.compliance must be a Compliance, got {shown(self.compliance, 60)}"
            )
        if self.pads is not None and not isinstance(self.pads, Pads):
            raise InputError(f"Grasp.pads must be None or Pads, got {shown(self.pads, 60)}")
        _in_float_range("Grasp", {"offset_object": offset})


@dataclass(frozen=True)
class ObjectBody:
    """The carried object, a rigid body.

    Attributes:
        shape: ``"box"`` (a beam is a long box), ``"cylinder"`` (axis along object x) or
            ``"triangle"`` (an equilateral plate in the object's x–y plane, a vertex on +x).
        size: box: full extents (x, y, z) [m]; cylinder: (radius, length) [m];
            triangle: (side, thickness) [m].
        mass: the total mass [kg] (handles included once the grasp closes).
        inertia: principal moments about the centre of mass, object axes [kg m²].
        position_world: the initial position of its centre of mass [m].
        rotation_world: its initial orientation (3×3).
    """

    shape: Shape
    size: FloatArray
    mass: float
    inertia: FloatArray
    position_world: FloatArray
    rotation_world: FloatArray
    mesh: str | None = None  # a mesh file drawn instead of the shape (no physics)

    def __post_init__(self) -> None:
        if not isinstance(self.shape, str) or self.shape not in SIZE_ENTRIES:
            raise InputError(
                f"ObjectBody.shape must be one of {', '.join(get_args(Shape))}, "
                f"got {shown(self.shape, 60)}"
            )
        size = vector(self.size, SIZE_ENTRIES[self.shape], f"ObjectBody.size (a {self.shape})")
        for i, value in enumerate(size):
            positive(value, f"ObjectBody.size[{i}]")
        inertia = vector(self.inertia, 3, "ObjectBody.inertia")
        for i, value in enumerate(inertia):
            positive(value, f"ObjectBody.inertia[{i}]")
        checked = {
            "size": read_only(size),
            "mass": positive(self.mass, "ObjectBody.mass"),
            "inertia": read_only(inertia),
            "position_world": read_only(
                vector(self.position_world, 3, "ObjectBody.position_world")
            ),
            "rotation_world": _rotation(self.rotation_world, "ObjectBody.rotation_world"),
        }
        _in_float_range("ObjectBody", checked)
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        if self.mesh is not None and not (isinstance(self.mesh, str) and Path(self.mesh).is_file()):
            raise InputError(
                f"ObjectBody.mesh must be None or a mesh file, got {shown(self.mesh, 60)}"
            )


@dataclass(frozen=True)
class Scene:
    """A compiled scene and the names of its parts (see the module docstring).

    Attributes:
        model: the compiled ``mujoco.MjModel``.
        xml: the MJCF text the model was compiled from (saved as ``scene.xml``).
        arms: the controllers' arm models, in scene order.
        grasps: one :class:`Grasp` per arm.
        body: the object.
        qpos_arm, dof_arm: per arm, the ``qpos`` and ``qvel`` addresses of its joints.
        actuator_arm: per arm, the actuator indices of its joints.
        sensor_arm: per arm, the ``sensordata`` addresses of ``[force(3), torque(3)]``.
        grasp_eq: per arm, the index of its grasp weld (friction grasps have none:
            empty); ``fixture_eq`` the fixture's.
        object_body: the object's body index; ``qpos_object``/``dof_object`` its free joint.
        handle_body: per arm, the handle's body index.
        physics_dt: the physics time step [s].
        pad_geoms: per arm (friction grasps), its two pads' geom indices; empty for welds.
        pad_bodies: per arm (friction grasps), its two pads' body indices.
        grip_actuator: per arm (friction grasps), the grip actuator's index.
        object_geom: the object's geom index.
    """

    model: MjModel
    xml: str
    arms: tuple[ArmModel, ...]
    grasps: tuple[Grasp, ...]
    body: ObjectBody
    qpos_arm: tuple[np.ndarray, ...]
    dof_arm: tuple[np.ndarray, ...]
    actuator_arm: tuple[np.ndarray, ...]
    sensor_arm: tuple[np.ndarray, ...]
    grasp_eq: tuple[int, ...]
    fixture_eq: int
    object_body: int
    qpos_object: int
    dof_object: int
    handle_body: tuple[int, ...]
    physics_dt: float
    pad_geoms: tuple[tuple[int, int], ...] = ()
    pad_bodies: tuple[tuple[int, int], ...] = ()
    grip_actuator: tuple[int, ...] = ()
    object_geom: int = -1

    @property
    def friction(self) -> bool:
        """Whether the grasps are friction grasps (pads) rather than welds."""
        return bool(self.pad_geoms)


def max_stable_timestep(compliance: Compliance) -> float:
    """The largest physics step [s] that integrates this wrist compliance stably.

    The stiffest modes are the handle oscillating on the sensor's springs,
    ``ω_t = √(k_s / m_h)`` and ``ω_r = √(k_r / I_h)``; MuJoCo's joint springs are explicit,
    so the step must keep ``ω dt ≤ 0.5`` for both.
    """
    omega = max(
        np.sqrt(compliance.stiffness / HANDLE_MASS),
        np.sqrt(compliance.torsional_stiffness / HANDLE_INERTIA),
    )
    return float(STABILITY_MARGIN / omega)


def _shape_inertia(shape: Shape, size: FloatArray, mass: float) -> FloatArray:
    """Principal moments of a uniform box or cylinder (axis along x) [kg m²]."""
    if shape == "box":
        x, y, z = size
        return mass / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])
    if shape == "triangle":  # equilateral plate of side a, thickness h
        side, thickness = size
        in_plane = mass * side * side / 24.0 + mass * thickness * thickness / 12.0
        return np.array([in_plane, in_plane, mass * side * side / 12.0])
    radius, length = size
    axial = 0.5 * mass * radius * radius
    transverse = mass * (3.0 * radius * radius + length * length) / 12.0
    return np.array([axial, transverse, transverse])


def triangle_vertices(side: float, thickness: float) -> FloatArray:
    """The six corners (6, 3) of an equilateral plate centred at the origin, in the x–y
    plane, one vertex on +x [m]."""
    radius = side / np.sqrt(3.0)
    angles = 2.0 * np.pi * np.arange(3) / 3.0
    ring = np.column_stack((radius * np.cos(angles), radius * np.sin(angles)))
    return np.vstack(
        [np.column_stack((ring, np.full(3, z))) for z in (-0.5 * thickness, 0.5 * thickness)]
    )


def default_inertia(shape: Shape, size: Sequence[float], mass: float) -> FloatArray:
    """The inertia of a uniform solid of this shape and mass [kg m²]."""
    return _shape_inertia(shape, np.asarray(size, dtype=float), float(mass))
