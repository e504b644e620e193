"""report.html: its content, and the page in a real headless Chromium (images and video
decode, a screenshot). The browser test skips only where no Chromium is installed, and
fails instead under CI (.ci/run installs Debian's chromium)."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from chromium import Browser, find_browser
from tandem.cli import app
from tandem.present.report import certificate_steps, dotted_items

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()

_DECODE_IMAGES = """Promise.all([...document.images].map(
  img => img.decode().then(() => ({alt: img.alt, w: img.naturalWidth, h: img.naturalHeight}))))"""
_DECODE_VIDEO = """(async () => {
  const v = document.querySelector('video');
  if (!v) return null;
  await new Promise((ok, bad) => {
    if (v.readyState >= 2) return ok();
    v.addEventListener('loadeddata', ok);
    v.addEventListener('error', () => bad(new Error('video error ' + (v.error && v.error.code))));
  });
  v.currentTime = v.duration / 2;
  await new Promise(ok => v.addEventListener('seeked', ok, {once: true}));
  const c = document.createElement('canvas');
  c.width = v.videoWidth; c.height = v.videoHeight;
  const g = c.getContext('2d');
  g.drawImage(v, 0, 0);
  const px = g.getImageData(0, 0, c.width, c.height).data;
  let lo = 255, hi = 0;
  for (let i = 0; i < px.length; i += 4) { lo = Math.min(lo, px[i]); hi = Math.max(hi, px[i]); }
  return {w: v.videoWidth, h: v.videoHeight, duration: v.duration, lo, hi};
})()"""


@pytest.fixture(scope="module")
def carry_folder(demo_run: tuple[Any, Path]) -> Path:
    """The MuJoCo beam carry with its video: the folder of `tandem demo`, which runs
    scenarios/beam_carry.toml through the same writer as `tandem simulate` (run once for
    the session, tests/conftest.py; these tests only read it)."""
    result, out = demo_run
    assert result.exit_code in (0, 1), result.output
    return out


@pytest.fixture(scope="module")
def paper_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report") / "sensor_delay"
    result = runner.invoke(
        app, ["simulate", str(ROOT / "scenarios" / "sensor_delay.toml"), "-o", str(out), "-q"]
    )
    assert result.exit_code == 1, result.output  # its certificate fails: V rises
    return out


def test_the_report_says_the_verdict_first(paper_folder: Path) -> None:
    page = (paper_folder / "report.html").read_text()
    body = page.split("<body>", 1)[1]
    assert body.startswith("<header class=failed><h1>FAILED")
    assert "V rose" in body.split("</header>", 1)[0]


def test_the_report_holds_every_part(paper_folder: Path) -> None:
    page = (paper_folder / "report.html").read_text()
    summary = json.loads((paper_folder / "summary.json").read_text())
    for heading in ("Certificate", "Figures", "Scenario", "Summary"):
        assert f"<h2>{heading}</h2>" in page
    for key, _ in dotted_items(summary):
        assert f"<code>{key}</code>" in page, key
    for key in ("leader.kp", "sensor.stiffness", "sensor_delay"):
        assert f"<code>{key}</code>" in page
    assert page.count('src="data:image/png;base64,') == len(
        list((paper_folder / "figures").iterdir())
    )
    assert not re.search(r'src="(?!data:)', page)  # nothing outside the page
    steps = certificate_steps(summary)
    assert any(not step.passed and step.name.startswith("V never rises") for step in steps)
    for step in steps:
        assert step.name in page.replace("&#x27;", "'")


def test_the_carry_report_embeds_its_video(carry_folder: Path) -> None:
    page = (carry_folder / "report.html").read_text()
    summary = json.loads((carry_folder / "summary.json").read_text())
    assert summary["video"] in ("video.mp4", "video.gif")
    assert "<h2>Video</h2>" in page and "base64," in page.split("<h2>Video</h2>", 1)[1]
    first = certificate_steps(summary)[0]
    assert first.name == "the run completed (no divergence)"


def _browser() -> str:
    executable = find_browser()
    if executable is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have chromium: .ci/run installs Debian's chromium package")
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    return executable


def test_the_report_renders_in_chromium(carry_folder: Path, tmp_path: Path) -> None:
    """The page loads; every figure and the video decode; a screenshot is taken."""
    from PIL import Image

    figures = sorted(p.stem for p in (carry_folder / "figures").glob("*.png"))
    with Browser(_browser()) as browser:
        browser.open(carry_folder / "report.html")
        assert browser.evaluate("document.querySelector('header h1').textContent").startswith(
            ("PASSED", "FAILED")
        )
        images = browser.evaluate(_DECODE_IMAGES)
        assert sorted(i["alt"] for i in images) == figures
        assert all(i["w"] > 300 and i["h"] > 200 for i in images), images
        video = browser.evaluate(_DECODE_VIDEO)
        if (carry_folder / "video.mp4").is_file():
            assert video is not None and (video["w"], video["h"]) == (640, 360)
            assert video["duration"] > 1.0 and video["hi"] - video["lo"] > 50  # a real frame
        shot = browser.screenshot(tmp_path / "report.png")
    with Image.open(shot) as picture:
        assert picture.width >= 800 and picture.height > 2000
        assert len(picture.convert("L").getcolors(1 << 16) or []) > 50  # not a blank page


def _documented_keys() -> set[str]:
    """The keys in the first column of docs/summary.md's table."""
    keys: set[str] = set()
    for line in (ROOT / "docs" / "summary.md").read_text().splitlines():
        if line.startswith("| `"):
            keys |= set(re.findall(r"`([^`]+)`", line.split("|")[1]))
    return keys


@pytest.mark.parametrize("which", ["paper_folder", "carry_folder"])
def test_every_summary_key_is_documented(which: str, request: pytest.FixtureRequest) -> None:
    folder: Path = request.getfixturevalue(which)
    summary = json.loads((folder / "summary.json").read_text())
    documented = _documented_keys()
    missing = [key for key, _ in dotted_items(summary) if key not in documented]
    assert not missing, f"docs/summary.md does not explain {missing}"
    assert "certified" not in summary  # renamed: it read as a second verdict
