"""The ``tandem`` command line (:mod:`tandem.cli.app`): a thin layer over scenarios, the
engines, results and load distribution."""

from __future__ import annotations

from tandem.cli.app import app, demo_scenario_text, main

__all__ = ["app", "demo_scenario_text", "main"]
