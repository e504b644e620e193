"""Scenario files: what a run is, as validated data, and the one way to read them.

* :mod:`tandem.scenario.paper`: the ``paper`` engine's schema (:class:`Scenario`);
* :mod:`tandem.scenario.mujoco`: the ``mujoco`` engine's (:class:`MujocoScenario`);
* :mod:`tandem.scenario.read`: TOML to validated data, errors naming their key.

:func:`load_scenario` and :func:`parse_scenario` read a file and then have its engine
check it (``tandem.sim.paper.setup`` or ``tandem.sim.mujoco.setup``, which build the run
and so find every inconsistency, an unreachable grasp among them, before a run starts).
Data flows one way: the schema modules import no engine; only these two functions call
into the engines, lazily. A new engine adds its schema module here and its check to
:data:`_CHECKS`; nothing else of the schema changes.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from tandem.scenario.mujoco import MujocoScenario
from tandem.scenario.paper import MODELS, Scenario, TeamScenario
from tandem.scenario.read import read_scenario, read_scenario_file

__all__ = [
    "ENGINES",
    "MODELS",
    "MujocoScenario",
    "Scenario",
    "Setup",
    "TeamScenario",
    "load_scenario",
    "parse_scenario",
]

ENGINES = ("paper", "mujoco")
"""The engines a scenario can name."""

_CHECKS = {
    "paper": ("tandem.sim.paper.setup", "build_setup"),
    "mujoco": ("tandem.sim.mujoco.setup", "check_scenario"),
}


def load_scenario(path: str | Path) -> Scenario | TeamScenario | MujocoScenario:
    """Read, parse and check a scenario file. Raises :class:`~tandem.errors.ScenarioError`."""
    text, folder = read_scenario_file(path)
    return parse_scenario(text, source=folder, filename=str(path))


def parse_scenario(
    text: str, *, source: str | Path | None = None, filename: str = "<scenario>"
) -> Scenario | TeamScenario | MujocoScenario:
    """Parse and check a scenario from TOML text. Raises :class:`~tandem.errors.ScenarioError`.

    Args:
        text: the TOML text.
        source: the folder a relative URDF or mesh path is resolved against (default: cwd).
        filename: the name used in messages about the file as a whole.

    Returns:
        a :class:`Scenario` for the ``paper`` engine, a :class:`MujocoScenario` for
        ``mujoco``, checked by its engine (and built once: the run reuses it).
    """
    scenario = read_scenario(text, source=source, filename=filename)
    module, name = _CHECKS[scenario.engine]
    getattr(importlib.import_module(module), name)(scenario)
    return scenario


def __getattr__(name: str) -> Any:
    if name == "Setup":  # the paper engine's built run (kept here for older imports)
        from tandem.sim.paper.setup import Setup

        return Setup
    raise AttributeError(f"module 'tandem.scenario' has no attribute {name!r}")
