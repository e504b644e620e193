"""The engines behind one interface, and the one place that picks an engine for a scenario.

An engine turns a checked scenario into a run in two steps, as qpsolvers turns a
``Problem`` into a ``Solution``::

    setup = engine.build(scenario)             # every consistency check; ScenarioError
    results = engine.run(setup, progress=...)  # the loop, its monitors, a Results

:data:`ENGINES` maps each scenario schema (:mod:`tandem.scenario`) to its engine: the two-arm
``paper`` loop (:mod:`tandem.sim.paper`), the N-arm star (:mod:`tandem.sim.star`) and the
MuJoCo carry (:mod:`tandem.sim.mujoco`). Nothing else in tandem asks which engine a
scenario belongs to: :func:`engine_for`, :func:`build`, :func:`run_scenario`,
:func:`load_scenario` and :func:`parse_scenario` are the whole dispatch. A new engine is a
schema module, a package with an ``engine.py`` and one line in :data:`ENGINES`.

A setup is the scenario as its engine will run it; it holds the scenario (``setup.scenario``)
and is built anew from each scenario object. Nothing is cached on the (frozen) schema:
a scenario changed with ``model_copy`` or ``--set`` is checked again when it is built.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

from tandem.errors import ScenarioError
from tandem.results import Results
from tandem.scenario import MujocoScenario, Scenario, TeamScenario
from tandem.scenario.base import ScenarioFile
from tandem.scenario.read import read_scenario, read_scenario_file
from tandem.sim.mujoco.engine import MujocoEngine
from tandem.sim.paper.engine import PaperEngine
from tandem.sim.star.engine import StarEngine

__all__ = [
    "ENGINES",
    "Engine",
    "Progress",
    "build",
    "engine_for",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "run_setup",
]

Progress = Callable[[float], None]
"""Called with the simulated time [s] as a run goes."""


class Engine(Protocol):
    """What every engine offers (see the module docstring)."""

    name: str
    """The engine's name in messages (``"paper"``, ``"paper, N arms"``, ``"mujoco"``)."""

    def build(self, scenario: Any) -> Any:
        """The checked setup of ``scenario``; every problem a ScenarioError naming its key."""
        ...

    def run(self, setup: Any, *, progress: Progress | None = None) -> Results:
        """Run a built setup; the results carry the engine's signals and summary."""
        ...


ENGINES: dict[type[ScenarioFile], Engine] = {
    Scenario: PaperEngine(),
    TeamScenario: StarEngine(),
    MujocoScenario: MujocoEngine(),
}
"""Each scenario schema's engine."""


def engine_for(scenario: ScenarioFile) -> Engine:
    """The engine of ``scenario`` (by its schema). Raises ScenarioError for anything else."""
    engine = ENGINES.get(type(scenario))
    if engine is None:
        known = ", ".join(kind.__name__ for kind in ENGINES)
        raise ScenarioError(
            f"no engine runs a {type(scenario).__name__}; a scenario is one of {known} "
            "(read it with tandem.load_scenario)"
        )
    return engine


def build(scenario: ScenarioFile) -> Any:
    """The checked setup of ``scenario``, built by its engine."""
    return engine_for(scenario).build(scenario)


def run_setup(setup: Any, *, progress: Progress | None = None) -> Results:
    """Run a setup that :func:`build` returned, with its scenario's engine."""
    return engine_for(setup.scenario).run(setup, progress=progress)


def run_scenario(scenario: ScenarioFile, *, progress: Progress | None = None) -> Results:
    """Build and run ``scenario`` with its engine (``progress`` gets the simulated time)."""
    engine = engine_for(scenario)
    return engine.run(engine.build(scenario), progress=progress)


def parse_scenario(
    text: str, *, source: str | Path | None = None, filename: str = "<scenario>"
) -> Scenario | TeamScenario | MujocoScenario:
    """A scenario from TOML text, read against its schema and then checked by its engine
    (which builds it, so that an unreachable grasp is refused before any run). Raises
    :class:`~tandem.errors.ScenarioError` naming the key.

    Args:
        text: the TOML text.
        source: the folder a relative URDF or mesh path is resolved against (default: cwd).
        filename: the name used in messages about the file as a whole.
    """
    scenario = read_scenario(text, source=source, filename=filename)
    build(scenario)
    return scenario


def load_scenario(path: str | Path) -> Scenario | TeamScenario | MujocoScenario:
    """Read a scenario file and check it (:func:`parse_scenario`)."""
    text, folder = read_scenario_file(path)
    return parse_scenario(text, source=folder, filename=str(path))
