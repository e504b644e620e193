"""The demo's scenario, shipped inside the package (``tandem/_demo/``)."""

from __future__ import annotations

import importlib.resources

__all__ = ["demo_scenario_text"]


def demo_scenario_text() -> str:
    """The text of the demo scenario (shipped in the package as
    ``tandem/_demo/offset_beam_carry.toml``, the same as
    ``scenarios/offset_beam_carry.toml``: a beam held off-centre)."""
    resource = importlib.resources.files("tandem") / "_demo" / "offset_beam_carry.toml"
    return resource.read_text(encoding="utf-8")
