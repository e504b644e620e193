"""The demo's scenario, shipped inside the package (``tandem/_demo/``)."""

from __future__ import annotations

import importlib.resources

__all__ = ["demo_scenario_text"]


def demo_scenario_text() -> str:
    """The text of the demo scenario, the beam carry (shipped in the package as
    ``tandem/_demo/beam_carry.toml``)."""
    resource = importlib.resources.files("tandem") / "_demo" / "beam_carry.toml"
    return resource.read_text(encoding="utf-8")
