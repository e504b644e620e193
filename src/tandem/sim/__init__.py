"""Simulation engines.

The ``paper`` engine (:func:`simulate`) integrates the paper's closed loop with scipy:
point masses of eq 2 (:class:`PointArm` with a :class:`ConstantMass`, :class:`VaryingMass`
or :class:`OperationalMass`) or real arms in joint space (:class:`JointArm`).
:func:`run_scenario` runs a scenario file's setup and certifies it.
"""

from __future__ import annotations

from tandem.sim.common.joint import JointArm, facing_base
from tandem.sim.common.point import ConstantMass, OperationalMass, PointArm, TaskMass, VaryingMass
from tandem.sim.common.timing import sample_times
from tandem.sim.paper.log import Recorder, Trajectory
from tandem.sim.paper.loop import Body, Disturbance, Solver, simulate
from tandem.sim.paper.run import run_scenario, run_setup, trajectory_columns

__all__ = [
    "Body",
    "ConstantMass",
    "Disturbance",
    "JointArm",
    "OperationalMass",
    "PointArm",
    "Recorder",
    "Solver",
    "TaskMass",
    "Trajectory",
    "VaryingMass",
    "facing_base",
    "run_scenario",
    "run_setup",
    "sample_times",
    "simulate",
    "trajectory_columns",
]
