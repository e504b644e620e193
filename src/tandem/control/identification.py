"""The identification hold of a carry: both arms still, the load read and estimated.

Both wrists are read as one virtual sensor at the leader's grasp; :func:`tandem.load.identify_load`
gives the mass and the centre of mass. The hold has one orientation, so the centre of
mass along gravity is not observable: it is taken at the object origin's height (its
nominal), and only the horizontal components are estimated; when even those are not,
ĉ is the origin and m̂ the force balance along gravity.

What the estimate depends on: the wrist readings (the springs between the flanges and the
object) and the leader's grasp pose, from the joint angles through the kinematics. The
controller's dynamic model (link masses, centres of mass, armature) is not among them: a
wrong model changes the joint torques, hence where the arms settle and how hard they
squeeze the object, but at rest the readings summed at one grasp are the weight of what
lies beyond the sensors, and the squeeze is an internal wrench (eq 31's F_i), which
cancels in that sum. Only motion in the reading window (the second half of the hold)
enters, as ``m a``: with the links' masses 10 % off, m̂ is within 0.1 % of the mass after
a 1 s hold and 1e-4 after 2.4 s; a hold of 0.3 s or less, with or without a model error,
leaves the object settling and m̂ off by up to 5 % for 5–8 kg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tandem._checks import FloatArray, positive, vector
from tandem.errors import InputError, UnidentifiableLoadError

__all__ = ["GRAVITY_WORLD", "LoadHold"]

GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])  # [m/s²]
MAX_MASS = 1e30
"""The largest load mass [kg] (and centre-of-mass offset [m]) a hold takes as known."""


@dataclass
class LoadHold:
    """Readings of the hold and, once :meth:`finish` ran, the estimate.

    Attributes:
        leader_in_object: the leader's grasp frame in the object frame (4×4).
        readings: the wrenches at the leader's grasp, world-aligned [N, N m].
        poses: the leader's grasp pose at each reading (4×4).
        mass: m̂ [kg] (0 until finished).
        com_object: ĉ in the object frame [m].
        com_leader: ĉ in the leader's grasp frame [m].
        done: whether the estimate is in.
    """

    leader_in_object: FloatArray
    readings: list[FloatArray] = field(default_factory=list)
    poses: list[FloatArray] = field(default_factory=list)
    mass: float = 0.0
    com_object: FloatArray = field(default_factory=lambda: np.zeros(3))
    com_leader: FloatArray = field(default_factory=lambda: np.zeros(3))
    done: bool = False

    def __post_init__(self) -> None:
        self.com_leader = self.origin_leader.copy()
        self.com_object = (
            self.leader_in_object[:3, :3] @ self.com_leader + self.leader_in_object[:3, 3]
        )

    @property
    def origin_leader(self) -> FloatArray:
        """The object's origin in the leader's grasp frame [m]."""
        rotation, offset = self.leader_in_object[:3, :3], self.leader_in_object[:3, 3]
        return -rotation.T @ offset

    def add(self, wrench_world: FloatArray, grasp_pose: FloatArray) -> None:
        """One reading: the wrench at the leader's grasp and that grasp's pose."""
        self.readings.append(wrench_world)
        self.poses.append(grasp_pose)

    def assume(self, mass: float, com_leader: FloatArray) -> None:
        """Take a known load instead of identifying it (m̂ [kg], ĉ in the leader frame)."""
        checked = positive(mass, "mass [kg]", allow_zero=True)
        com = vector(com_leader, 3, "com_leader [m]")
        if not (checked <= MAX_MASS and np.abs(com).max() <= MAX_MASS):
            raise InputError(f"mass, com_leader must be at most {MAX_MASS:g} kg, m in size")
        self.mass, self.com_leader = checked, com
        self.com_object = (
            self.leader_in_object[:3, :3] @ self.com_leader + self.leader_in_object[:3, 3]
        )
        self.done = True

    def finish(self) -> None:
        """m̂ and ĉ from the readings (see the module docstring)."""
        from tandem.load import identify_load

        if not self.readings:  # a step at the carry's time with no identification hold before
            raise UnidentifiableLoadError("no readings of the load: the carry came before its hold")
        wrenches, poses = np.array(self.readings), np.array(self.poses)
        up_leader = poses[-1][:3, :3].T @ -GRAVITY_WORLD / 9.81  # gravity's axis, leader frame
        try:
            estimate = identify_load(wrenches, poses)
            mass = estimate.mass
            com_leader = estimate.com - float(estimate.com @ up_leader) * up_leader
        except UnidentifiableLoadError as exc:
            if "centre of mass" not in str(exc):
                raise
            g = GRAVITY_WORLD
            mass = float((wrenches[:, :3] @ g).sum() / (len(wrenches) * float(g @ g)))
            com_leader = self.origin_leader.copy()
            com_leader -= float(com_leader @ up_leader) * up_leader
        # the COM along gravity at the object origin's height
        com_leader += float(self.origin_leader @ up_leader) * up_leader
        self.assume(mass, com_leader)
