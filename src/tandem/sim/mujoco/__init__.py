"""The ``mujoco`` engine: real arms and a real object on an independent physics engine.

* :mod:`~tandem.sim.mujoco.scene` builds the scene (arms from their URDF, the object,
  one wrist compliance and force/torque sensor per grasp) through MjSpec;
* :mod:`~tandem.sim.mujoco.plant` is what the controller may read, and what only a
  monitor may (``true_...``);
* :mod:`~tandem.sim.mujoco.loop` steps the controller at the control rate and the
  physics at its own;
* :mod:`~tandem.sim.mujoco.setup` turns a :class:`~tandem.scenario.mujoco.MujocoScenario`
  into all of these, and :mod:`~tandem.sim.mujoco.run` runs it into results.
"""

from __future__ import annotations

from tandem.sim.mujoco.loop import CarryLog, run_loop
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.scene import Compliance, Grasp, ObjectBody, Scene, build_scene

__all__ = [
    "CarryLog",
    "Compliance",
    "Grasp",
    "ObjectBody",
    "Plant",
    "Scene",
    "build_scene",
    "run_loop",
]
