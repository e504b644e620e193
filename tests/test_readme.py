"""The README's promises: its commands are the ones CI runs, and its example runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_the_quick_start_has_exactly_two_commands() -> None:
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"^    \$ (.+)$", section, flags=re.MULTILINE)
    assert commands == [
        "pip install -e . && tandem demo",
        'pip install -e ".[test]" && python -m pytest -q',
    ]


def test_ci_runs_the_readmes_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    assert "README.md" in ci and "pytest" in ci
    assert "exit 1" in ci  # pytest's exit 5 (no tests) is turned into a failure


def test_the_python_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the example names scenarios/ as a user in the checkout would
    block = README.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict[str, object] = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert 0.0 <= float(namespace["theta"]) <= 1.0  # type: ignore[arg-type]
    assert namespace["best"].found  # type: ignore[attr-defined]
    assert namespace["results"].summary["passed"] is True  # type: ignore[attr-defined]
    assert set(namespace["figures"]) >= {"lyapunov", "errors"}  # type: ignore[arg-type]


def test_every_figure_the_readme_shows_exists() -> None:
    for path in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README):
        assert (ROOT / path).is_file(), path
