"""tandem: two or more robot arms holding one object together.

Implements Kim, Jeon and Kim, *Position and Force Control for Two Robots with
Application to Load Distribution*: leader/follower position-force control with its
Lyapunov certificate (eqs 1–20) and energy-optimal load distribution (eqs 21–39).

The facade below is the public API. Names are imported on first use, so that
``import tandem`` (and the ``tandem`` command) start fast. ``tandem.load`` is the load
distribution subpackage; the robot loader is ``tandem.robots.load``. The subpackages are
``tandem.robots``, ``tandem.load``, ``tandem.control``, ``tandem.stability``,
``tandem.sim``, ``tandem.scenario``, ``tandem.results`` and ``tandem.present``.
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any

from tandem import errors
from tandem._version import __version__
from tandem.errors import TandemError

if TYPE_CHECKING:
    from tandem.control import Follower, Leader, Sensor, Team
    from tandem.load import (
        Distribution,
        grasp_matrix,
        identify_load,
        internal_basis,
        joint_torques,
        optimal_shares,
        optimal_split,
        optimal_theta,
    )
    from tandem.load.distribute import distribute
    from tandem.load.split import split
    from tandem.results import Results
    from tandem.robots import ArmDynamics, ArmModel, OpSpace, from_urdf
    from tandem.scenario import Scenario
    from tandem.sim import load_scenario, parse_scenario, run_scenario, simulate
    from tandem.stability import Certificate, certify, prove
    from tandem.stability.lyapunov import lyapunov

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    # MuJoCo picks its GL platform when first imported: without a display, offscreen EGL
    os.environ["MUJOCO_GL"] = "egl"

_LAZY = {
    "ArmDynamics": "tandem.robots",
    "ArmModel": "tandem.robots",
    "OpSpace": "tandem.robots",
    "from_urdf": "tandem.robots",
    "Distribution": "tandem.load",
    "distribute": "tandem.load",
    "grasp_matrix": "tandem.load",
    "identify_load": "tandem.load",
    "internal_basis": "tandem.load",
    "joint_torques": "tandem.load",
    "optimal_shares": "tandem.load",
    "optimal_split": "tandem.load",
    "optimal_theta": "tandem.load",
    "split": "tandem.load",
    "Follower": "tandem.control",
    "Leader": "tandem.control",
    "Sensor": "tandem.control",
    "Team": "tandem.control",
    "Certificate": "tandem.stability",
    "certify": "tandem.stability",
    "lyapunov": "tandem.stability",
    "prove": "tandem.stability",
    "run_scenario": "tandem.sim",
    "simulate": "tandem.sim",
    "Scenario": "tandem.scenario",
    "load_scenario": "tandem.sim",
    "parse_scenario": "tandem.sim",
    "Results": "tandem.results",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tandem' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "ArmDynamics",
    "ArmModel",
    "Certificate",
    "Distribution",
    "Follower",
    "Leader",
    "OpSpace",
    "Results",
    "Scenario",
    "Sensor",
    "TandemError",
    "Team",
    "__version__",
    "certify",
    "distribute",
    "errors",
    "from_urdf",
    "grasp_matrix",
    "identify_load",
    "internal_basis",
    "joint_torques",
    "load_scenario",
    "lyapunov",
    "optimal_shares",
    "optimal_split",
    "optimal_theta",
    "parse_scenario",
    "prove",
    "run_scenario",
    "simulate",
    "split",
]
