"""Simulation engines, behind one interface (:mod:`tandem.sim.engine`).

* the ``paper`` engine (:mod:`tandem.sim.paper`, :func:`simulate`) integrates the paper's
  closed loop with scipy: point masses of eq 2 (:class:`PointArm` with a
  :class:`ConstantMass`, :class:`VaryingMass` or :class:`OperationalMass`) or real arms in
  joint space (:class:`JointArm`);
* the N-arm star (:mod:`tandem.sim.star`): N arms around one object;
* the ``mujoco`` engine (:mod:`tandem.sim.mujoco`): real arms carrying a free object.

:func:`build` checks a scenario into its engine's setup, :func:`run_setup` runs it and
:func:`run_scenario` does both; each returns :class:`~tandem.results.Results`.
"""

from __future__ import annotations

from tandem.sim.common.joint import JointArm, facing_base
from tandem.sim.common.point import ConstantMass, OperationalMass, PointArm, TaskMass, VaryingMass
from tandem.sim.common.timing import sample_times
from tandem.sim.engine import (
    ENGINES,
    Engine,
    build,
    engine_for,
    load_scenario,
    parse_scenario,
    run_scenario,
    run_setup,
)
from tandem.sim.paper.log import Recorder, Trajectory
from tandem.sim.paper.loop import Body, Disturbance, Solver, simulate
from tandem.sim.paper.run import trajectory_columns

__all__ = [
    "ENGINES",
    "Body",
    "ConstantMass",
    "Disturbance",
    "Engine",
    "JointArm",
    "OperationalMass",
    "PointArm",
    "Recorder",
    "Solver",
    "TaskMass",
    "Trajectory",
    "VaryingMass",
    "build",
    "engine_for",
    "facing_base",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "run_setup",
    "sample_times",
    "simulate",
    "trajectory_columns",
]
