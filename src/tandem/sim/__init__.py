"""Simulation engines. The ``paper`` engine integrates the paper's closed loop with scipy."""

from __future__ import annotations

from tandem.sim.log import Recorder, Trajectory
from tandem.sim.paper import Body, Disturbance, Solver, sample_times, simulate
from tandem.sim.point import ConstantMass, OperationalMass, PointArm, TaskMass, VaryingMass

__all__ = [
    "Body",
    "ConstantMass",
    "Disturbance",
    "OperationalMass",
    "PointArm",
    "Recorder",
    "Solver",
    "TaskMass",
    "Trajectory",
    "VaryingMass",
    "sample_times",
    "simulate",
]
