"""The same arm as a MuJoCo model, built from the very URDF text Pinocchio reads.

MuJoCo is tandem's independent physics engine. Building its model from the prepared
URDF (paths resolved, locked joints fixed, base placed; see :mod:`tandem.robots._urdf`)
means the plant and the controller's model can differ only where the engines do.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tandem.errors import ModelNotFoundError

if TYPE_CHECKING:
    import mujoco

    from tandem.robots.model import ArmModel

EE_SITE = "tandem_ee"
"""The name of the site placed at the end-effector frame."""

_COMPILER = (
    '<mujoco><compiler strippath="false" discardvisual="true" fusestatic="true" '
    'balanceinertia="false" angle="radian"/></mujoco>'
)


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """MuJoCo's quaternion (w, x, y, z) of a rotation matrix."""
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).reshape(-1))
    return quat


def mujoco_spec(arm: ArmModel, *, geometry: bool = True) -> mujoco.MjSpec:
    """A MuJoCo ``MjSpec`` of ``arm``, with a site ``tandem_ee`` at the end-effector.

    Every joint gets the arm's ``armature`` [kg m² or kg] and its linear ``damping``
    [N m s/rad or N s/m], so that MuJoCo's mass matrix is the controller's D(q) and its
    passive force is ``−damping · q̇``.

    Args:
        arm: the arm.
        geometry: keep the URDF's collision geometry. Without it the model holds only
            the kinematics and the inertias (enough for dynamics cross-checks, and it
            needs no mesh files).
    """
    import mujoco

    xml = re.sub(r"<visual\b.*?</visual>", "", arm.urdf_xml, flags=re.DOTALL)  # not simulated
    if not geometry:
        xml = re.sub(r"<collision\b.*?</collision>", "", xml, flags=re.DOTALL)
    missing = sorted(
        {f for f in re.findall(r'<mesh[^>]*filename="([^"]+)"', xml) if not Path(f).is_file()}
    )
    if missing:
        raise ModelNotFoundError(
            f"the collision mesh files {missing} of {arm.name!r} do not exist; "
            "use geometry=False for a model without collision geometry"
        )
    xml = re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + _COMPILER, xml, count=1)
    spec = mujoco.MjSpec.from_string(xml)
    for name, armature, damping in zip(arm.joint_names, arm.armature, arm.damping, strict=True):
        joint = spec.joint(name)
        joint.armature = float(armature)
        joint.damping = np.array([damping, 0.0, 0.0])  # MuJoCo 4: linear, then higher orders
    model = arm.pinocchio_model
    frame = model.frames[arm._frame_id]
    if frame.parentJoint == 0:  # a frame fixed to the world
        body = spec.worldbody
    else:
        body = spec.body(arm.prepared_urdf.child_link[model.names[frame.parentJoint]])
    placement = frame.placement
    body.add_site(
        name=EE_SITE,
        pos=np.array(placement.translation),
        quat=mat_to_quat(np.array(placement.rotation)),
    )
    return spec


def mujoco_model(arm: ArmModel, *, geometry: bool = True) -> mujoco.MjModel:
    """The compiled MuJoCo model of :func:`mujoco_spec`."""
    return mujoco_spec(arm, geometry=geometry).compile()
