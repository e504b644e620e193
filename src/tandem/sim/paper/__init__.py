"""The ``paper`` engine: two arms joined by the sensor spring (eqs 7, 8), integrated with
scipy. :mod:`.setup` builds a checked run from a :class:`~tandem.scenario.Scenario`,
:mod:`.loop` integrates it, :mod:`.log` records it, :mod:`.run` certifies it into
:class:`~tandem.results.Results`, and :mod:`.batch` runs many points of a sweep at once."""

from __future__ import annotations

from tandem.sim.paper.loop import Body, Disturbance, Solver, simulate

__all__ = ["Body", "Disturbance", "Solver", "simulate"]
