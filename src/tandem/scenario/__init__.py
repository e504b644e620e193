"""Scenario files: what a run is, as validated data.

* :mod:`tandem.scenario.paper`: the ``paper`` engine's schemas (:class:`Scenario` for two
  arms, :class:`TeamScenario` for N arms and an object);
* :mod:`tandem.scenario.mujoco`: the ``mujoco`` engine's (:class:`MujocoScenario`);
* :mod:`tandem.scenario.read`: TOML to validated data, errors naming their key;
* :mod:`tandem.scenario.overrides`: ``--set key=value`` on a file's data.

This package is the schema only: keys, types, shapes and units, each problem a
:class:`~tandem.errors.ScenarioError` naming its key. It imports no engine. The checks
that need a built run (an unreachable grasp, a gain outside the proof for that model)
are the engine's, made when :func:`tandem.sim.build` builds the scenario;
:func:`tandem.load_scenario` and :func:`tandem.parse_scenario` read a file and do both.
"""

from __future__ import annotations

from tandem.scenario.mujoco import MujocoScenario
from tandem.scenario.paper import MODELS, Scenario, TeamScenario
from tandem.scenario.read import read_scenario, read_scenario_file

__all__ = [
    "ENGINES",
    "MODELS",
    "MujocoScenario",
    "Scenario",
    "TeamScenario",
    "read_scenario",
    "read_scenario_file",
]

ENGINES = ("paper", "mujoco")
"""The engines a scenario's ``engine`` key can name."""
