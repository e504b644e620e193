"""An arm as an imperfect model knows it: its links' inertial parameters and its joints'
armature off by given fractions, drawn from a seeded generator.

The kinematics (joints, frames, axes) are the arm's own: a controller built on the
perturbed model computes the same Jacobians and poses, and wrong inertial terms of eq 1
(D, C, G). The plant keeps the true arm.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np

from tandem.errors import InputError
from tandem.robots.model import ArmModel

__all__ = ["InertiaErrors", "with_inertia_errors"]


@dataclasses.dataclass(frozen=True)
class InertiaErrors:
    """What :func:`with_inertia_errors` drew, per link (by name) and per joint.

    Attributes:
        mass_factor: each link's mass (and rotational inertia) factor, 1 ± the fraction.
        com_shift: each link's centre-of-mass shift in its link frame [m].
        armature_factor: each moving joint's armature factor, 1 ± the fraction.
    """

    mass_factor: dict[str, float]
    com_shift: dict[str, tuple[float, float, float]]
    armature_factor: tuple[float, ...]


def _fraction(value: float, name: str) -> float:
    if not (isinstance(value, int | float) and 0.0 <= value <= 0.9):
        raise InputError(f"{name} must be a fraction from 0 to 0.9, got {value!r}")
    return float(value)


def with_inertia_errors(
    arm: ArmModel,
    *,
    mass: float = 0.0,
    com: float = 0.0,
    armature: float = 0.0,
    rng: np.random.Generator,
) -> tuple[ArmModel, InertiaErrors]:
    """``arm`` with wrong inertial parameters, and what was drawn.

    Each link with an ``<inertial>`` gets its mass and its rotational inertia multiplied
    by ``1 + s·mass`` (the sign s = ±1 drawn), its centre of mass moved by
    ``com · |c|`` along a drawn unit direction (c: its offset from the link's origin; a
    link whose centre of mass is at its origin keeps it), and each moving joint's
    armature is multiplied by ``1 ± armature`` (the sign drawn). The draws, link by link
    in file order then joint by joint, come from ``rng``.

    Raises:
        InputError: a fraction outside [0, 0.9].
    """
    mass, com, armature = (
        _fraction(mass, "mass"), _fraction(com, "com"), _fraction(armature, "armature")
    )  # fmt: skip
    root = ET.fromstring(arm.urdf_xml)
    factors: dict[str, float] = {}
    shifts: dict[str, tuple[float, float, float]] = {}
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "")
        factor = 1.0 + mass * float(rng.choice((-1.0, 1.0)))
        direction = rng.normal(size=3)
        factors[name] = factor
        element = inertial.find("mass")
        if element is not None:
            element.set("value", repr(float(element.get("value", "0")) * factor))
        tensor = inertial.find("inertia")
        if tensor is not None:
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                tensor.set(key, repr(float(tensor.get(key, "0")) * factor))
        origin = inertial.find("origin")
        if origin is None:
            origin = ET.SubElement(inertial, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
        offset = np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])
        shift = com * float(np.linalg.norm(offset)) * direction / np.linalg.norm(direction)
        shifts[name] = (float(shift[0]), float(shift[1]), float(shift[2]))
        origin.set("xyz", " ".join(repr(float(x)) for x in offset + shift))
    signs = rng.choice((-1.0, 1.0), size=arm.nv)
    armature_factor = tuple(float(f) for f in 1.0 + armature * signs)
    prepared = dataclasses.replace(arm.prepared_urdf, xml=ET.tostring(root, encoding="unicode"))
    model = ArmModel(
        prepared,
        arm.ee_frame,
        name=arm.name,
        urdf_path=arm.urdf_path,
        base_world=arm.base_world,
        locked_joints=arm.locked_joints,
        task_rows=arm.task_rows,
        armature=np.asarray(arm.armature) * np.array(armature_factor),
        damping=arm.damping,
    )
    return model, InertiaErrors(factors, shifts, armature_factor)
