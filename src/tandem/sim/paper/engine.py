"""The two-arm ``paper`` engine behind :class:`tandem.sim.engine.Engine`."""

from __future__ import annotations

from collections.abc import Callable

from tandem.results import Results
from tandem.scenario import Scenario
from tandem.sim.paper.run import run_setup
from tandem.sim.paper.setup import Setup, build_setup

__all__ = ["PaperEngine"]


class PaperEngine:
    """Two arms joined by the sensor spring (eqs 7, 8), integrated with scipy."""

    name = "paper"

    def build(self, scenario: Scenario) -> Setup:
        return build_setup(scenario)

    def run(self, setup: Setup, *, progress: Callable[[float], None] | None = None) -> Results:
        return run_setup(setup, progress=progress)
