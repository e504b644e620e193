"""The MuJoCo scene: N arms, one free object, and a 6-axis wrist compliance per grasp.

Each arm comes from the very URDF text its controller's :class:`~tandem.robots.ArmModel`
reads (:func:`tandem.robots.mjcf.mujoco_spec`, with the same joint armature and damping),
attached to one world spec under the prefix ``arm{k}/``. The scene adds, per arm k:

* a *handle* body ``arm{k}/tandem_handle`` at the end-effector frame, joined to the
  end-effector link by three slide joints and one ball joint: the wrist force/torque
  sensor's compliance. Their MuJoCo joint stiffness is the scenario's ``k_s`` [N/m] and
  ``k_r`` [N m/rad] (the ball joint's spring is MuJoCo's rotation-vector spring, so its
  potential ``½ k_r |r|²`` is exact on SO(3)), their damping ``b_s`` [N s/m] and
  ``b_r`` [N m s/rad];
* a site ``arm{k}/tandem_ft`` on the handle with MuJoCo ``force`` and ``torque`` sensors
  ``arm{k}/force`` and ``arm{k}/torque``: what the flange applies to the handle, in the
  sensor (end-effector) frame;
* a weld ``arm{k}/grasp`` between the handle and the object, inactive until the grasp
  closes (the handle is the gripper: rigid with the object once closed);
* a motor per arm joint, ``arm{k}/<joint>``, gear 1: ``ctrl`` is the joint torque [N m].

The object is a free body ``object`` (box, beam or cylinder). The handles' mass belongs to
the object once the grasp closes, so the object body carries the scenario's mass minus the
handles', and its inertia likewise: the rigid assembly has exactly the scenario's mass and
inertia. Until the grasp closes a weld ``fixture`` holds the object in the world (the
object waits in a fixture that lets go when the grippers close). Contacts are off: the
arms, the object and the floor never collide (a carrying study, not a grasping one).

Friction grasps (each :class:`Grasp` with ``pads``) replace the grasp welds by two pads
per gripper, a grip motor and explicit contact pairs, the scene's only contacts
(:mod:`tandem.sim.mujoco.pads`); the gripper (handle and pads) then belongs to the arm's
side of the contacts, and the object body carries the scenario's mass less the grippers'.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from tandem._checks import FloatArray, flag, positive, shown, vector
from tandem.errors import InputError, ShapeError
from tandem.robots.mjcf import EE_SITE, mat_to_quat, mujoco_spec
from tandem.robots.model import ArmModel
from tandem.sim.mujoco.cameras import decorate
from tandem.sim.mujoco.pads import PAD_MASS, add_pads, set_contact_options
from tandem.sim.mujoco.parts import (
    HANDLE_INERTIA,
    HANDLE_MASS,
    STABILITY_MARGIN,
    Compliance,
    Grasp,
    ObjectBody,
    Scene,
    default_inertia,
    max_stable_timestep,
    triangle_vertices,
)

_T = TypeVar("_T")

if TYPE_CHECKING:
    from mujoco import MjModel, MjSpec

__all__ = [
    "HANDLE_INERTIA",
    "HANDLE_MASS",
    "STABILITY_MARGIN",
    "Compliance",
    "Grasp",
    "ObjectBody",
    "Scene",
    "build_scene",
    "default_inertia",
    "max_stable_timestep",
]


def _object_core(body: ObjectBody, grasps: Sequence[Grasp]) -> tuple[float, FloatArray, FloatArray]:
    """Mass, centre of mass (object frame) and inertia about it of the object without its
    grippers, so that with them it has the scenario's mass, centre of mass at the object
    origin, and the scenario's inertia plus each gripper's own ``HANDLE_INERTIA``."""
    gripper = HANDLE_MASS + (2.0 * PAD_MASS if grasps[0].pads is not None else 0.0)
    handles = gripper * len(grasps)
    mass = body.mass - handles
    if mass <= 0.0:
        raise InputError(
            f"object.mass: must exceed the {len(grasps)} grippers' {handles} kg, got {body.mass}"
        )
    offsets = np.array([g.offset_object for g in grasps])
    com = -gripper * offsets.sum(axis=0) / mass
    inertia = np.diag(body.inertia).astype(float)
    for r in offsets:  # the grippers' share, about the object origin (parallel axes)
        inertia -= gripper * (float(r @ r) * np.eye(3) - np.outer(r, r))
    inertia -= mass * (float(com @ com) * np.eye(3) - np.outer(com, com))  # to the core's COM
    if np.linalg.eigvalsh(inertia).min() <= 0.0:
        raise InputError(
            "object.inertia: too small for an object with grippers at these grasp points "
            f"(each {HANDLE_MASS} kg); give a larger inertia"
        )
    return mass, com, inertia


def _add_object(spec: MjSpec, body: ObjectBody, grasps: Sequence[Grasp]) -> None:
    import mujoco

    mass, com, inertia = _object_core(body, grasps)
    obj = spec.worldbody.add_body(
        name="object", pos=body.position_world, quat=mat_to_quat(body.rotation_world)
    )
    obj.add_freejoint(name="object")
    values, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    obj.explicitinertial = True
    obj.mass = mass
    obj.inertia = values
    obj.iquat = mat_to_quat(axes)
    obj.ipos = com
    if body.mesh is not None:
        spec.add_mesh(name="object_shape", file=body.mesh)
        geom_type, size = mujoco.mjtGeom.mjGEOM_MESH, np.zeros(3)
    elif body.shape == "triangle":
        spec.add_mesh(name="object_shape", uservert=triangle_vertices(*body.size).reshape(-1))
        geom_type, size = mujoco.mjtGeom.mjGEOM_MESH, np.zeros(3)
    elif body.shape == "box":
        geom_type, size = mujoco.mjtGeom.mjGEOM_BOX, 0.5 * body.size
    else:
        geom_type = mujoco.mjtGeom.mjGEOM_CYLINDER
        size = np.array([body.size[0], 0.5 * body.size[1], 0.0])
    geom = obj.add_geom(
        name="object", type=geom_type, size=size, rgba=[0.85, 0.55, 0.2, 1.0], mass=0.0
    )
    if geom_type == mujoco.mjtGeom.mjGEOM_MESH:
        geom.meshname = "object_shape"
    if body.shape == "cylinder" and body.mesh is None:  # MuJoCo's cylinder axis is z
        geom.quat = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0])
    geom.contype, geom.conaffinity = 0, 0


def _add_handle(spec: MjSpec, k: int, grasp: Grasp) -> None:
    import mujoco

    site = spec.site(f"arm{k}/{EE_SITE}")
    c = grasp.compliance
    handle = site.parent.add_body(
        name=f"arm{k}/tandem_handle",
        pos=site.pos,
        quat=site.quat,
        mass=HANDLE_MASS,
        inertia=[HANDLE_INERTIA] * 3,
    )
    # explicit, with its frame set, so that scene.xml writes it (else MuJoCo's XML writer
    # leaves the inertial out and a reader infers it from the massless geom)
    handle.explicitinertial = True
    handle.ipos, handle.iquat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    for axis, name in zip(np.eye(3), "xyz", strict=True):
        handle.add_joint(
            name=f"arm{k}/tandem_sensor_{name}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            stiffness=c.stiffness,
            damping=[c.damping, 0.0, 0.0],
        )
    handle.add_joint(
        name=f"arm{k}/tandem_sensor_rot",
        type=mujoco.mjtJoint.mjJNT_BALL,
        stiffness=c.torsional_stiffness,
        damping=[c.torsional_damping, 0.0, 0.0],
    )
    geom = handle.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.03, 0.02, 0.0],
        rgba=[0.2, 0.2, 0.25, 1.0],
        mass=0.0,
    )
    geom.contype, geom.conaffinity = 0, 0
    handle.add_site(name=f"arm{k}/tandem_ft")
    for kind, sensor_type in (
        ("force", mujoco.mjtSensor.mjSENS_FORCE),
        ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
    ):
        spec.add_sensor(
            name=f"arm{k}/{kind}",
            type=sensor_type,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"arm{k}/tandem_ft",
        )


def _weld(
    spec: MjSpec,
    name: str,
    body1: str,
    body2: str,
    pose12: FloatArray,
    timeconst: float,
    active: bool,
) -> None:
    """A weld keeping ``body2`` at ``pose12`` (4×4) in ``body1``'s frame (stiff, critically
    damped)."""
    import mujoco

    eq = spec.add_equality(
        name=name,
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1=body1,
        name2=body2,
    )
    # data: anchor (3), pose of body2 in body1 (3 + quaternion 4), torque scale, unused
    eq.data = np.array([0.0, 0.0, 0.0, *pose12[:3, 3], *mat_to_quat(pose12[:3, :3]), 1.0, 0.0])
    eq.solref = [timeconst, 1.0]
    eq.solimp = [0.9999, 0.9999, 0.001, 0.5, 2.0]
    eq.active = active


def build_scene(
    arms: Sequence[ArmModel],
    grasps: Sequence[Grasp],
    body: ObjectBody,
    *,
    physics_dt: float,
    initial_q: Sequence[FloatArray] | None = None,
    geometry: bool = True,
    joint_friction: tuple[float, float] = (0.0, 0.0),
) -> Scene:
    """Compile the scene (see the module docstring).

    The model is compiled from the scene's own XML text (``Scene.xml``, with the
    keyframe ``initial`` holding ``initial_q``), so that the saved ``scene.xml`` is
    exactly the model that runs.

    Args:
        arms: the controllers' arm models with their bases placed.
        grasps: one grasp per arm.
        body: the object, at its initial pose.
        physics_dt: the physics step [s].
        geometry: keep the arms' collision meshes (for rendering; never for contacts).
        joint_friction: the plant's own joint friction, beyond the models': viscous
            [N m s/rad] (added to each joint's damping) and Coulomb [N m] (MuJoCo's
            ``frictionloss``).
    """
    import mujoco

    arms, grasps = _items(arms, ArmModel, "arms"), _items(grasps, Grasp, "grasps")
    if len(arms) != len(grasps):
        raise InputError(f"one grasp per arm: {len(arms)} arms, {len(grasps)} grasps")
    if not isinstance(body, ObjectBody):
        raise InputError(f"body must be an ObjectBody, got {shown(body, 60)}")
    physics_dt = positive(physics_dt, "physics_dt")
    geometry = flag(geometry, "geometry")
    friction = vector(joint_friction, 2, "joint_friction")
    viscous, coulomb = (positive(float(f), "joint_friction", allow_zero=True) for f in friction)
    if initial_q is not None:
        initial_q = _joint_vectors(initial_q, arms)
    spec = mujoco.MjSpec()
    spec.modelname = "tandem"
    spec.option.timestep = physics_dt
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.compiler.degree = False
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    for k, arm in enumerate(arms):
        spec.attach(
            mujoco_spec(arm, geometry=geometry), prefix=f"arm{k}/", frame=spec.worldbody.add_frame()
        )
        for joint in arm.joint_names:
            if viscous or coulomb:
                dof = spec.joint(f"arm{k}/{joint}")
                damping = np.array(dof.damping, dtype=float, ndmin=1)
                damping[0] += viscous  # the linear coefficient (MuJoCo 4 keeps more)
                dof.damping = damping if damping.size > 1 else float(damping[0])
                dof.frictionloss = coulomb
            spec.add_actuator(
                name=f"arm{k}/{joint}",
                target=f"arm{k}/{joint}",
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gear=[1.0, 0, 0, 0, 0, 0],
            )
        _add_handle(spec, k, grasps[k])
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
    _add_object(spec, body, grasps)
    timeconst = 2.0 * physics_dt
    by_pads = grasps[0].pads is not None
    if any((g.pads is not None) != by_pads for g in grasps):
        raise InputError("grasps: every grasp must be a weld, or every grasp friction pads")
    for k, grasp in enumerate(grasps):
        if by_pads:
            add_pads(spec, k, grasp, body, timeconst)
            continue
        pose = np.eye(4)  # the object in the handle (= grasp) frame
        pose[:3, :3] = grasp.rotation_object.T
        pose[:3, 3] = -grasp.rotation_object.T @ grasp.offset_object
        _weld(spec, f"arm{k}/grasp", f"arm{k}/tandem_handle", "object", pose, timeconst, False)
    if by_pads:
        set_contact_options(spec, grasps[0].pads.cone)  # type: ignore[union-attr]
    world_pose = np.eye(4)
    world_pose[:3, :3], world_pose[:3, 3] = body.rotation_world, body.position_world
    _weld(spec, "fixture", "world", "object", world_pose, timeconst, True)
    decorate(spec, body.position_world, [arm.base_world[:3, 3] for arm in arms])
    compiled = _compiled(spec.compile)
    qpos = np.array(compiled.qpos0, dtype=float)
    if initial_q is not None:
        for k, (arm, q) in enumerate(zip(arms, initial_q, strict=True)):
            for name, value in zip(arm.joint_names, q, strict=True):
                qpos[compiled.joint(f"arm{k}/{name}").qposadr[0]] = value
    spec.add_key(name="initial", time=0.0, qpos=qpos, qvel=np.zeros(compiled.nv))
    xml = str(spec.to_xml())
    model = _compiled(lambda: mujoco.MjModel.from_xml_string(xml))
    return _index(model, xml, arms, grasps, body, physics_dt)


def _items(value: object, kind: type[_T], name: str) -> tuple[_T, ...]:
    """``value`` as a tuple of ``kind`` (a list or tuple of them), else an InputError."""
    if not isinstance(value, Sequence) or isinstance(value, str | bytes):
        raise InputError(f"{name} must be a sequence of {kind.__name__}, got {shown(value, 60)}")
    for k, item in enumerate(value):
        if not isinstance(item, kind):
            article = "an" if kind.__name__[0] in "AEIOU" else "a"
            raise InputError(
                f"{name}[{k}] must be {article} {kind.__name__}, got {shown(item, 60)}"
            )
    return tuple(value)


def _joint_vectors(initial_q: object, arms: Sequence[ArmModel]) -> list[FloatArray]:
    """One finite joint vector per arm, of its joints' length."""
    if isinstance(initial_q, str | bytes) or not isinstance(initial_q, Sequence | np.ndarray):
        raise ShapeError(f"initial_q must be one joint vector per arm, got {shown(initial_q, 60)}")
    if len(initial_q) != len(arms):
        raise ShapeError(
            f"initial_q must be one joint vector per arm ({len(arms)}), got {len(initial_q)}"
        )
    return [
        vector(q, len(arm.joint_names), f"initial_q[{k}]")
        for k, (arm, q) in enumerate(zip(arms, initial_q, strict=True))
    ]


def _compiled(compile_: Callable[[], _T]) -> _T:
    """MuJoCo's compile of the scene, its error (a mesh file it cannot read, named in the
    message) one line of an InputError."""
    try:
        return compile_()
    except ValueError as exc:
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        raise InputError(f"MuJoCo cannot compile the scene: {'; '.join(lines)}") from None


def _index(
    model: MjModel,
    xml: str,
    arms: Sequence[ArmModel],
    grasps: Sequence[Grasp],
    body: ObjectBody,
    physics_dt: float,
) -> Scene:
    m = model
    qpos, dof, act, sensors, handles, welds = [], [], [], [], [], []
    for k, arm in enumerate(arms):
        joints = [m.joint(f"arm{k}/{j}") for j in arm.joint_names]
        qpos.append(np.array([int(j.qposadr[0]) for j in joints]))
        dof.append(np.array([int(j.dofadr[0]) for j in joints]))
        act.append(np.array([m.actuator(f"arm{k}/{j}").id for j in arm.joint_names]))
        force = m.sensor(f"arm{k}/force")
        torque = m.sensor(f"arm{k}/torque")
        sensors.append(np.r_[np.arange(3) + int(force.adr[0]), np.arange(3) + int(torque.adr[0])])
        handles.append(int(m.body(f"arm{k}/tandem_handle").id))
        if grasps[k].pads is None:
            welds.append(int(m.equality(f"arm{k}/grasp").id))
    pads = [
        tuple(f"arm{k}/tandem_pad{j}" for j in range(2))
        for k, g in enumerate(grasps)
        if g.pads is not None
    ]
    free = m.joint("object")
    return Scene(
        model=model,
        xml=xml,
        arms=tuple(arms),
        grasps=tuple(grasps),
        body=body,
        qpos_arm=tuple(qpos),
        dof_arm=tuple(dof),
        actuator_arm=tuple(act),
        sensor_arm=tuple(sensors),
        grasp_eq=tuple(welds),
        fixture_eq=int(m.equality("fixture").id),
        object_body=int(m.body("object").id),
        qpos_object=int(free.qposadr[0]),
        dof_object=int(free.dofadr[0]),
        handle_body=tuple(handles),
        physics_dt=float(physics_dt),
        pad_geoms=tuple((m.geom(a).id, m.geom(b).id) for a, b in pads),
        pad_bodies=tuple((m.body(a).id, m.body(b).id) for a, b in pads),
        grip_actuator=tuple(m.actuator(f"arm{k}/tandem_grip").id for k in range(len(pads))),
        object_geom=int(m.geom("object").id),
    )
