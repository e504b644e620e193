"""Leader/follower position-force control (Kim, Jeon, Kim, eqs 3–8).

* :class:`Controller` — the protocol a loop or a team calls on one arm's controller:
  ``dof``, ``feedforward``, ``task_force`` (task space), ``torque`` (joint space).
* :class:`Leader` — PD position control with gravity compensation (eq 3) and the
  desired-force feed-forward ``−F_d``.
* :class:`Follower` — force control on the sensor reading (eq 4) with the feed-forward
  ``+F_d`` and an optional damping (off by default; not in the paper).
* :class:`Sensor` — ``F_c = k_s (x2 − x1 − L)``, tension positive.
* :class:`Team` — the three together; maps two arm states to joint torques or, for the
  reduced model, to operational-space forces.
* :class:`ObjectTeam` — N arms around one object, each on its own wrist sensor, the desired
  wrenches from θ* or the N-arm shares at every step (``Team`` stays the paper's two arms).
* :class:`ArmFeedback` — what a controller reads from one arm; :func:`task_torque` is the
  Jacobian-transpose map with null-space damping for redundant arms.
* :mod:`tandem.control.gains` — the gain rules (eq 14's conditions on k_f), in one place.
"""

from __future__ import annotations

from tandem.control.feedback import (
    ArmFeedback,
    null_damping_torque,
    nullspace_projector,
    self_motion,
    task_torque,
)
from tandem.control.follower import Follower
from tandem.control.gains import FOLLOWER_GAIN_RULE
from tandem.control.leader import Leader
from tandem.control.object_team import ObjectTeam
from tandem.control.protocol import Controller
from tandem.control.sensor import Sensor
from tandem.control.team import Team

__all__ = [
    "FOLLOWER_GAIN_RULE",
    "ArmFeedback",
    "Controller",
    "Follower",
    "Leader",
    "ObjectTeam",
    "Sensor",
    "Team",
    "null_damping_torque",
    "nullspace_projector",
    "self_motion",
    "task_torque",
]
