"""A run's verdict in one word, from its summary (``summary.json``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

__all__ = ["Verdict", "verdict_of"]

Verdict = Literal["passed", "failed", "diverged", "stopped"]


def verdict_of(summary: Mapping[str, Any]) -> Verdict:
    """The run's verdict in one word: ``passed`` (completed and met its criteria),
    ``diverged`` (the state or the forces blew up and the run stopped), ``stopped`` (it
    stopped early for another reason, such as a wall-clock budget) or ``failed``."""
    if summary.get("diverged"):
        return "diverged"
    if summary.get("incomplete"):
        return "diverged" if "diverged" in str(summary.get("stop_reason")) else "stopped"
    return "passed" if summary.get("passed") is True else "failed"
