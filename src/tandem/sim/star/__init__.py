"""The N-arm ``paper`` engine: a star of arms around a carried object (a file with
``[[arms]]``, :class:`~tandem.scenario.TeamScenario`). :mod:`.setup` and :mod:`.bodies`
build the checked run, :mod:`.loop` integrates it, and :mod:`.run` certifies it into
:class:`~tandem.results.Results`."""
