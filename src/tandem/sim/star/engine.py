"""The N-arm star engine behind :class:`tandem.sim.engine.Engine`."""

from __future__ import annotations

from collections.abc import Callable

from tandem.results import Results
from tandem.scenario import TeamScenario
from tandem.sim.star.run import run_star
from tandem.sim.star.setup import StarSetup, build_star

__all__ = ["StarEngine"]


class StarEngine:
    """N arms around one object (a ``paper`` file with ``[[arms]]``)."""

    name = "paper, N arms"

    def build(self, scenario: TeamScenario) -> StarSetup:
        return build_star(scenario)

    def run(self, setup: StarSetup, *, progress: Callable[[float], None] | None = None) -> Results:
        return run_star(setup, progress=progress)
