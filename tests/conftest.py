"""Test-wide settings: MuJoCo renders offscreen (EGL) unless told otherwise.

MuJoCo picks its GL platform when it is first imported, so this is set before any test
module imports it (``tandem`` sets the same default when there is no display).

The fixtures here are the expensive runs that several test files only read: each runs
once per session (nothing imports ``tandem`` before the environment above is set).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """``tandem demo --out DIR`` once for the session (the MuJoCo carry of
    scenarios/offset_beam_carry.toml, with its video and report.html): the CliRunner result and
    DIR. Tests must only read the folder; a test about a fresh run makes its own."""
    from typer.testing import CliRunner

    from tandem.cli import app

    out = tmp_path_factory.mktemp("demo") / "demo"
    result = CliRunner().invoke(app, ["demo", "--out", str(out)])
    return result, out
