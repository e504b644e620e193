"""Robot arms over Pinocchio: the terms of the paper's eq 1 and eq 2.

>>> from tandem.robots import load
>>> arm = load("panda")
>>> dyn = arm.dynamics(arm.neutral(), [0.0] * arm.nv)
>>> dyn.mass.shape, dyn.jacobian.shape
((7, 7), (6, 7))
"""

from tandem.robots.catalog import ROBOTS, from_urdf, load
from tandem.robots.model import ArmDynamics, ArmModel, ControlTerms, opspace
from tandem.robots.opspace import OpSpace

__all__ = [
    "ROBOTS",
    "ArmDynamics",
    "ArmModel",
    "ControlTerms",
    "OpSpace",
    "from_urdf",
    "load",
    "opspace",
]
