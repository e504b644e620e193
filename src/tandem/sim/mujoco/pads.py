"""Friction grasps in MuJoCo: two pads per gripper, a commanded grip, contacts, slip.

A friction grasp (:class:`~tandem.sim.mujoco.parts.Pads`) gives arm k's gripper (the
handle ``arm{k}/tandem_handle``) two pads instead of the grasp weld:

* bodies ``arm{k}/tandem_pad0`` and ``arm{k}/tandem_pad1``, children of the handle, their
  frames aligned with the object's axes, outside the object's two faces normal to its y
  axis (pad0 on the +y face, pad1 on the −y face), each with a box geom of the same name
  (``pad_size`` square, :data:`PAD_THICKNESS` thick, :data:`PAD_MASS` each) that starts
  :data:`PAD_GAP` from its face;
* slide joints ``arm{k}/tandem_pad0`` and ``arm{k}/tandem_pad1`` (0 open, positive
  closing, range ``[0, PAD_GAP + PAD_TRAVEL]``), coupled by a joint equality
  ``arm{k}/tandem_pads`` (``q_pad0 = q_pad1``: a parallel gripper's linkage, which also
  carries the net force along the closing axis to the handle);
* a fixed tendon ``arm{k}/tandem_grip`` (``q_pad0 + q_pad1``) driven by a motor of the
  same name, gear 1: its ``ctrl`` is the grip ``G`` [N] that presses *each* pad on the
  object (the pads' normal forces sum to 2 G; a negative ``ctrl`` holds them open on
  their stops);
* explicit contact pairs ``arm{k}/tandem_contact0`` and ``arm{k}/tandem_contact1``
  (pad j with the object's geom ``object``), the only contacts in the scene: ``condim``
  3, 4 or 6, ``friction = [μ, μ, torsional_friction, 1e-4, 1e-4]``,
  ``solref = [2 physics_dt, 1]`` (the welds' time constant, the shortest MuJoCo
  integrates stably), ``solimp = [0.99, 0.999, 0.001, 0.5, 2]``.

With friction grasps the scene's options set the friction cone (``cone``, elliptic by
default) and :data:`NOSLIP_ITERATIONS` of MuJoCo's no-slip solver, which removes the
creep that soft friction constraints otherwise allow inside the cone (a held 1 kg bar
creeps millimetres per second without it); weld scenes keep MuJoCo's defaults.

Measured here (privileged): the wrench the object exerts on each gripper through its
pads, the pads' normal force and their slip on the object. The loop logs, per control
step, MuJoCo's rows behind them (:data:`PAD_RAW_WIDTH`: each pad's ``cfrc_ext``, which
``mj_rnePostConstraint`` sums from ``mj_contactForce`` of the pads' contacts, the only
forces on a pad from outside its gripper, and the pads' and the object's poses), and
:func:`pad_truth` turns a run's rows into the figures at once; :func:`pad_wrenches`
sums ``mj_contactForce`` itself (the check of those rows), :class:`SlipMeter` measures
slip on a live ``MjData``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tandem._checks import FloatArray
from tandem.errors import InputError
from tandem.robots.mjcf import mat_to_quat

if TYPE_CHECKING:
    from mujoco import MjData, MjModel, MjSpec

    from tandem.sim.mujoco.parts import Grasp, ObjectBody, Pads

__all__ = [
    "NOSLIP_ITERATIONS",
    "OPEN_FORCE",
    "PAD_GAP",
    "PAD_MASS",
    "PAD_RAW_WIDTH",
    "PAD_THICKNESS",
    "PAD_TRAVEL",
    "PAD_WIDTH",
    "SOLIMP",
    "SlipMeter",
    "add_pads",
    "check_pads",
    "contact_wrench",
    "grasp_corners",
    "pad_corners",
    "pad_truth",
    "pad_wrenches",
    "set_contact_options",
]

PAD_MASS = 0.02
"""[kg] each pad."""
PAD_THICKNESS = 0.005
"""[m] each pad's thickness along the closing axis."""
PAD_GAP = 0.002
"""[m] between each open pad and its face of the object."""
PAD_TRAVEL = 0.004
"""[m] how far a pad may close past the face (its stop, should the object be lost)."""
OPEN_FORCE = 1.0
"""[N] the opening force the grip motor holds the pads open with before the grasp closes."""
NOSLIP_ITERATIONS = 10
"""MuJoCo's ``noslip_iterations`` in scenes with friction grasps."""
SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
"""The pads' contact impedance (MuJoCo's ``solimp``)."""
PAD_WIDTH = 8
"""Numbers per grasp of :func:`pad_truth`: the contact wrench (6), the slip [m] and the
pads' total normal force [N]."""
PAD_RAW_WIDTH = 48
"""Numbers per grasp of :meth:`Plant.true_pads_raw`: each pad's ``cfrc_ext`` (6, pad0
then pad1; ``[torque, force]`` about the arm's tree's ``subtree_com``), ``xpos`` (3 each),
``xmat`` (9 each), then the object's ``xpos`` (3) and ``xmat`` (9)."""
_PAD_INERTIA = 2e-6  # [kg m²] about each axis
_SIDES = (1.0, -1.0)  # pad0 on the object's +y face, pad1 on its −y face


def check_pads(pads: Pads, grasp: Grasp, body: ObjectBody, k: int) -> None:
    """Refuse pads that cannot hold this object here: the object must be a box, thicker
    along y than the pads' travel, and the pad must fit on its face at the grasp point."""
    if body.shape != "box" or body.mesh is not None:
        raise InputError(
            f"grasp.kind: friction grasps squeeze a box's y faces; the object is a {body.shape}"
            + (" drawn as a mesh" if body.mesh is not None else "")
        )
    half = 0.5 * np.asarray(body.size, dtype=float)
    if half[1] <= PAD_TRAVEL:
        raise InputError(
            f"object.size: a friction grasp needs the box thicker than {2 * PAD_TRAVEL:g} m "
            f"along y, got {body.size[1]:g} m"
        )
    point = grasp.offset_object
    for axis, name in ((0, "x"), (2, "z")):
        if abs(point[axis]) + 0.5 * pads.pad_size > half[axis] * (1.0 + 1e-12):
            raise InputError(
                f"grasp.pad_size: a {pads.pad_size:g} m pad at arms[{k}].grasp does not fit on "
                f"the object's face (it crosses the edge along {name})"
            )


def pad_corners(pads: Pads, side: float) -> FloatArray:
    """The four corners (4, 3) of a pad's contact face, in the pad's frame [m]."""
    a = 0.5 * pads.pad_size
    face = -side * 0.5 * PAD_THICKNESS
    return np.array([[x, face, z] for x in (-a, a) for z in (-a, a)])


def grasp_corners(grasps: tuple[Grasp, ...]) -> FloatArray:
    """Every friction grasp's pads' face corners (N, 2, 4, 3), each pad's frame [m]."""
    return np.array(
        [[pad_corners(g.pads, side) for side in _SIDES] for g in grasps if g.pads is not None]
    )


def add_pads(spec: MjSpec, k: int, grasp: Grasp, body: ObjectBody, timeconst: float) -> None:
    """Add arm k's pads, their joints, coupling, grip motor and contact pairs (see the
    module docstring) to ``spec``, whose handle ``arm{k}/tandem_handle`` exists."""
    import mujoco

    pads = grasp.pads
    assert pads is not None
    check_pads(pads, grasp, body, k)
    handle = spec.body(f"arm{k}/tandem_handle")
    to_handle = grasp.rotation_object.T  # object axes in the handle frame
    half_y = 0.5 * float(body.size[1])
    joints = []
    for j, side in enumerate(_SIDES):
        centre = grasp.offset_object.copy()
        centre[1] = side * (half_y + PAD_GAP + 0.5 * PAD_THICKNESS)
        name = f"arm{k}/tandem_pad{j}"
        pad = handle.add_body(
            name=name,
            pos=to_handle @ (centre - grasp.offset_object),
            quat=mat_to_quat(to_handle),
            mass=PAD_MASS,
            inertia=[_PAD_INERTIA] * 3,
        )
        pad.explicitinertial = True
        pad.ipos, pad.iquat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        pad.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, -side, 0.0],
            range=[0.0, PAD_GAP + PAD_TRAVEL],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
        geom = pad.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * pads.pad_size, 0.5 * PAD_THICKNESS, 0.5 * pads.pad_size],
            rgba=[0.15, 0.5, 0.8, 1.0],
            mass=0.0,
        )
        geom.contype, geom.conaffinity = 0, 0
        joints.append(name)
        pair = spec.add_pair(name=f"arm{k}/tandem_contact{j}", geomname1=name, geomname2="object")
        pair.condim = pads.condim
        pair.friction = [pads.friction, pads.friction, pads.torsional_friction, 1e-4, 1e-4]
        pair.solref = [timeconst, 1.0]
        pair.solimp = list(SOLIMP)
    link = spec.add_equality(
        name=f"arm{k}/tandem_pads",
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=joints[0],
        name2=joints[1],
    )
    link.data = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    link.solref = [timeconst, 1.0]
    tendon = spec.add_tendon(name=f"arm{k}/tandem_grip")
    for joint in joints:
        tendon.wrap_joint(joint, 1.0)
    spec.add_actuator(
        name=f"arm{k}/tandem_grip",
        target=f"arm{k}/tandem_grip",
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        gear=[1.0, 0, 0, 0, 0, 0],
    )


def set_contact_options(spec: MjSpec, cone: str) -> None:
    """The friction cone and the no-slip solver of a scene with friction grasps."""
    import mujoco

    spec.option.cone = (
        mujoco.mjtCone.mjCONE_ELLIPTIC if cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    )
    spec.option.noslip_iterations = NOSLIP_ITERATIONS


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise ``a × b`` of (…, 3) arrays."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def pad_wrenches(
    model: MjModel,
    data: MjData,
    pad_geoms: tuple[tuple[int, int], ...],
    object_geom: int,
    points: FloatArray,
    scratch: FloatArray,
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Per gripper k, the wrench the object exerts on it through its pads, world-aligned
    at ``points[k]`` (its grasp point) [N, N m] (N, 6); the pads' total normal force [N]
    (N,); and whether both its pads touch the object (N,).

    Sums ``mj_contactForce`` over the contacts between a pad and the object (MuJoCo gives
    each contact's force in its contact frame, normal first, as geom1 pushes geom2; the
    pads are geom1 of their pairs), turned into the world by the contact frame, negated
    (the object on the pad, not the pad on the object) and moved from each contact point
    to the grasp point. ``scratch`` is a (6,) work array.
    """
    import mujoco

    count = len(pad_geoms)
    wrenches, normals = np.zeros((count, 6)), np.zeros(count)
    touching = np.zeros(count, dtype=bool)
    contacts = data.contact  # each attribute read copies every contact's: read once
    geoms = contacts.geom
    if geoms.shape[0] == 0:
        return wrenches, normals, touching
    pads = np.asarray(pad_geoms, dtype=np.int64)  # (N, 2)
    other = np.where(geoms[:, 0] == object_geom, geoms[:, 1], geoms[:, 0])
    with_object = (geoms == object_geom).any(axis=1)
    match = (other[:, None, None] == pads[None]) & with_object[:, None, None]  # (c, N, 2)
    ours = np.flatnonzero(match.any(axis=(1, 2)))
    if ours.size == 0:
        return wrenches, normals, touching
    touching[:] = match[ours].any(axis=0).all(axis=1)
    arm = match[ours].any(axis=2).argmax(axis=1)
    local = np.empty((ours.size, 6))
    for row, i in enumerate(ours.tolist()):
        mujoco.mj_contactForce(model, data, i, scratch)
        local[row] = scratch
    frames = contacts.frame[ours].reshape(-1, 3, 3)  # rows: normal, tangent 1, tangent 2
    signs = np.where(geoms[ours, 0] == object_geom, 1.0, -1.0)[:, None]
    forces = signs * np.einsum("cji,cj->ci", frames, local[:, :3])
    moments = signs * np.einsum("cji,cj->ci", frames, local[:, 3:])
    moments += _cross(contacts.pos[ours] - points[arm], forces)
    np.add.at(wrenches[:, :3], arm, forces)
    np.add.at(wrenches[:, 3:], arm, moments)
    np.add.at(normals, arm, local[:, 0])
    return wrenches, normals, touching


def contact_wrench(
    model: MjModel,
    data: MjData,
    pad_geoms: tuple[int, int],
    object_geom: int,
    point: FloatArray,
    scratch: FloatArray,
) -> tuple[FloatArray, float]:
    """One gripper's :func:`pad_wrenches`: its wrench at ``point`` [N, N m] and its pads'
    total normal force [N]."""
    wrenches, normals, _ = pad_wrenches(
        model, data, (pad_geoms,), object_geom, np.asarray(point)[None], scratch
    )
    return wrenches[0], float(normals[0])


def _in_object(
    positions: FloatArray, frames: FloatArray, corners: FloatArray, origin: FloatArray,
    rotation: FloatArray,
) -> FloatArray:  # fmt: skip
    """The pads' corners (…, N, 2, 4, 3) in the object's frame [m]: pads at ``positions``
    (…, N, 2, 3) turned by ``frames`` (…, N, 2, 3, 3), the corners (N, 2, 4, 3) in each
    pad's frame, the object at ``origin`` (…, 3) turned by ``rotation`` (…, 3, 3)."""
    world = positions[..., None, :] + np.einsum("...npij,npcj->...npci", frames, corners)
    moved = world - origin[..., None, None, None, :]
    return np.einsum("...npci,...ij->...npcj", moved, rotation)


def _slip_from(now: FloatArray, reference: FloatArray) -> FloatArray:
    """Each arm's slip [m]: its pads' corners' largest displacement from ``reference``
    within the face's plane (the object's x–z plane), (…, N, 2, 4, 3) → (…, N)."""
    moved = now - reference
    moved[..., 1] = 0.0  # within the face's plane
    return np.sqrt((moved * moved).sum(axis=-1)).max(axis=(-2, -1))


def pad_truth(
    raw: FloatArray, points: FloatArray, centres: FloatArray, closed: FloatArray,
    corners: FloatArray,
) -> FloatArray:  # fmt: skip
    """A run's friction-grasp figures (T, N, :data:`PAD_WIDTH`) from its logged rows
    ``raw`` (T, N, :data:`PAD_RAW_WIDTH`), the grasp points ``points`` (T, N, 3) and the
    centres ``centres`` (T, N, 3) the ``cfrc_ext`` torques are about, whether the grasp
    was closed ``closed`` (T,), and the pads' face corners ``corners`` (N, 2, 4, 3, each
    pad's frame: :func:`pad_corners`):

    * ``[0:6]`` the wrench the object exerts on gripper k through its pads' contacts,
      world-aligned at the grasp point [N, N m]: the pads' ``cfrc_ext`` summed, the
      torque moved from the centre to the point;
    * ``[6]`` the slip [m] (:class:`SlipMeter`'s: since the first row with the grasp
      closed and both pads touching, a pad touching when a force acts on it);
    * ``[7]`` the pads' total normal force [N]: each pad's force against its closing
      direction (its slide's axis), summed.
    """
    steps, count = raw.shape[:2]
    torques = raw[..., 0:3] + raw[..., 6:9]
    forces = raw[..., 3:6] + raw[..., 9:12]
    out = np.empty((steps, count, PAD_WIDTH))
    out[..., 0:3] = forces
    out[..., 3:6] = torques + _cross(centres - points, forces)
    frames = raw[..., 18:36].reshape(steps, count, 2, 3, 3)
    pad_forces = np.stack((raw[..., 3:6], raw[..., 9:12]), axis=2)  # (T, N, 2, 3)
    closing = -np.asarray(_SIDES)[:, None] * frames[..., :, 1]  # R e_y (−side): (T, N, 2, 3)
    out[..., 7] = -np.einsum("tnpi,tnpi->tn", pad_forces, closing)
    pushed = np.stack((raw[..., 0:6], raw[..., 6:12]), axis=2)
    acted = (np.abs(pushed) > 0.0).any(axis=-1)  # a force on the pad (NaN: a row not reached)
    touching = acted.all(axis=-1) & (np.asarray(closed) > 0.5)[:, None]
    now = _in_object(
        raw[..., 12:18].reshape(steps, count, 2, 3), frames, corners, raw[:, 0, 36:39],
        raw[:, 0, 39:48].reshape(steps, 3, 3),
    )  # fmt: skip
    started = touching.any(axis=0)
    first = np.argmax(touching, axis=0)  # (N,): the first row touching, where it does
    reference = now[first, np.arange(count)]  # (N, 2, 4, 3)
    slip = _slip_from(now, reference[None])
    out[..., 6] = np.where(started & (np.arange(steps)[:, None] >= first), slip, 0.0)
    return out


class SlipMeter:
    """The pads' slip on the object since the grasp closed, per arm [m] (privileged).

    A pad's slip is the largest displacement of one of its face's four corners in the
    object's frame, within the face's plane (the object's x–z plane: the normal part is
    the contact's compression, not slip), since the first control period after the grasp
    closed in which both of that arm's pads touch the object; an arm's slip is its pads'
    larger one (0 until then).
    """

    def __init__(self, grasps: tuple[Grasp, ...], pad_bodies: tuple[tuple[int, int], ...]):
        self._bodies = np.asarray(pad_bodies, dtype=np.int64)  # (N, 2)
        self._corners = grasp_corners(grasps)
        self._reference = np.full(self._corners.shape, np.nan)
        self._started = np.zeros(len(pad_bodies), dtype=bool)

    def slips(self, data: MjData, object_body: int, touching: FloatArray) -> FloatArray:
        """Every arm's slip [m] at the data's state (``touching``: per arm, both its pads
        in contact, which starts its measurement the first time it holds)."""
        bodies = self._bodies
        frames = data.xmat[bodies].reshape(*bodies.shape, 3, 3)
        now = _in_object(
            data.xpos[bodies], frames, self._corners, data.xpos[object_body],
            data.xmat[object_body].reshape(3, 3),
        )  # fmt: skip
        start = np.asarray(touching, dtype=bool) & ~self._started
        self._reference[start] = now[start]
        self._started |= start
        slip = _slip_from(now, self._reference)
        return np.where(self._started, slip, 0.0)

    def slip(self, data: MjData, k: int, object_body: int, touching: bool) -> float:
        """Arm k's slip [m] (:meth:`slips`, the other arms not touching)."""
        flags = np.zeros(self._bodies.shape[0], dtype=bool)
        flags[k] = touching
        return float(self.slips(data, object_body, flags)[k])
