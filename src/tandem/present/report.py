"""``report.html``: one self-contained page per results folder.

The page holds, in this order: the verdict (:func:`tandem.results.verdict_of`) with its
reasons; the certificate's steps (:func:`certificate_steps`, each check the run's
verdict rests on, with its numbers); the figures of ``figures/`` and the video, embedded
as ``data:`` URLs (the page needs no other file and no network); the scenario's keys by
dotted name; and every key of ``summary.json`` (documented in docs/summary.md).
"""

from __future__ import annotations

import base64
import html
import json
import math
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tandem.present.numbers import quantity

if TYPE_CHECKING:
    from tandem.results import Results

__all__ = ["REPORT_FILE", "CertificateStep", "certificate_steps", "report_html", "write_report"]

REPORT_FILE = "report.html"
_MIME = {".mp4": "video/mp4", ".webm": "video/webm", ".gif": "image/gif"}


@dataclass(frozen=True)
class CertificateStep:
    """One check of a run's certificate: what it asks, whether it held, and its numbers."""

    name: str
    passed: bool
    detail: str


def _num(value: object, unit: str = "") -> str:
    return quantity(value, unit)


def _paper_steps(s: Mapping[str, Any]) -> list[CertificateStep]:
    steps = [
        CertificateStep(
            "the run completed (no divergence)",
            not s.get("diverged"),
            f"simulated to t = {_num(s.get('t_end'), 's')}",
        ),
        CertificateStep(
            "eq 14 is a Lyapunov function for these gains",
            bool(s.get("certificate_checked")),
            "k_f inside the proof (k_f > −1)"
            if s.get("certificate_checked")
            else "k_f is outside the proof: nothing to certify",
        ),
    ]
    if not s.get("certificate_checked"):
        return steps
    settle = _num(s.get("settle_time"), "s")
    return [
        *steps,
        CertificateStep(
            "V never rises (eq 20: V̇ = −ė1ᵀ k_v ė1 ≤ 0)",
            bool(s.get("V_nonincreasing")),
            f"largest rise {_num(s.get('max_rise'), 'J')}, tolerance "
            f"{_num(s.get('rise_tolerance'), 'J')}; V from {_num(s.get('V0'), 'J')} to "
            f"{_num(s.get('V_final'), 'J')}",
        ),
        CertificateStep(
            "the predicted V̇ of eq 20 is ≤ 0",
            bool(s.get("vdot_nonpositive")),
            f"largest predicted V̇ {_num(s.get('max_Vdot_predicted'), 'W')}",
        ),
        *(
            CertificateStep(
                f"{what} converged ({eq})",
                bool(s.get(f"converged_{name}")),
                f"|{label}| ≤ {_num(s.get(f'tail_{name}'), unit)} after t = {settle}, "
                f"tolerance {_num(s.get(tol), unit)}",
            )
            for name, label, what, eq, tol, unit in (
                ("e1", "e1", "the leader's error e1", "eq 9; LaSalle", "position_tol", "m"),
                ("e2", "e2", "the follower's error e2", "eq 10, x2d of eq 16", "position_tol", "m"),
                ("ef", "e_f", "the force error e_f", "eq 11", "force_tol", "N"),
            )
        ),
        CertificateStep(
            "V fell to rest",
            bool(s.get("converged_energy")),
            f"V ≤ {_num(s.get('tail_energy'), 'J')} after t = {settle}, tolerance "
            f"{_num(s.get('energy_tolerance'), 'J')}",
        ),
    ]


def _carry_steps(s: Mapping[str, Any]) -> list[CertificateStep]:
    failures = [str(f) for f in s.get("failures") or []]

    def held(prefix: str) -> bool:
        return not any(f.startswith(prefix) for f in failures)

    return [
        CertificateStep(
            "the run completed (no divergence)",
            not s.get("incomplete"),
            s.get("stop_reason") or f"simulated to t = {_num(s.get('t_end'), 's')}",
        ),
        CertificateStep(
            "the load was identified",
            True,
            f"mass estimate {_num(s.get('mass_estimate'), 'kg')} (true "
            f"{_num(s.get('true_object_mass'), 'kg')})",
        ),
        CertificateStep(
            "the object reached its target (< 5 mm)",
            held("final object error"),
            f"final object error {_num(s.get('final_object_error'), 'm')}",
        ),
        CertificateStep(
            "the follower's force settled (< 1 N)",
            held("force error after settling"),
            f"force error after settling {_num(s.get('final_force_error'), 'N')}",
        ),
        CertificateStep(
            "V did not rise during the final hold (eq 20)",
            bool(s.get("V_nonincreasing_in_hold")),
            f"largest rise {_num(s.get('max_V_rise_in_hold'), 'J')}; V from "
            f"{_num(s.get('V0'), 'J')} to {_num(s.get('V_final'), 'J')}",
        ),
        CertificateStep(
            "the optimal split never cost more than the even one (eq 37)",
            held("the optimal split"),
            f"energy ratio over the carry {_num(s.get('energy_ratio_optimal_vs_even'))}, "
            f"largest at one step {_num(s.get('max_energy_ratio_step'))}",
        ),
    ]


def certificate_steps(summary: Mapping[str, Any]) -> list[CertificateStep]:
    """The checks that a run's verdict (``passed``) rests on, read from its summary."""
    engine = (summary.get("scenario") or {}).get("engine")
    return _carry_steps(summary) if engine == "mujoco" else _paper_steps(summary)


def dotted_items(data: object, prefix: str = "") -> Iterator[tuple[str, object]]:
    """``(dotted key, value)`` of nested TOML/JSON data: ``leader.kp``, ``arms[1].model``."""
    if isinstance(data, Mapping):
        for key, value in data.items():
            yield from dotted_items(value, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(data, list) and data and all(isinstance(v, Mapping) for v in data):
        for index, value in enumerate(data):
            yield from dotted_items(value, f"{prefix}[{index}]")
    else:
        yield prefix, data


def _value(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    if isinstance(value, str):
        return value
    return json.dumps(value, ensure_ascii=False)


def _table(rows: Sequence[Sequence[str]], head: Sequence[str]) -> str:
    """An HTML table: the first column a key (code), the others text."""
    body = "".join(
        f"<tr><th scope=row><code>{html.escape(row[0])}</code></th>"
        + "".join(f"<td>{html.escape(cell)}</td>" for cell in row[1:])
        + "</tr>"
        for row in rows
    )
    heads = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    return f"<table><tr>{heads}</tr>{body}</table>"


def _data_url(path: Path, mime: str) -> str:
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


_STYLE = """
body{font:15px/1.45 system-ui,sans-serif;max-width:980px;margin:0 auto;padding:0 1em 3em;
color:#1d1d1f}
header{padding:1em 1.2em;margin:1em 0;border-radius:8px;color:#fff}
header h1{margin:0;font-size:1.6em} header p{margin:.3em 0 0}
.passed{background:#1e7b34} .failed,.diverged,.stopped{background:#b3261e}
table{border-collapse:collapse;width:100%;margin:.5em 0 1.5em}
td,th{border-bottom:1px solid #ddd;padding:.25em .5em;text-align:left;vertical-align:top}
th[scope=row]{font-weight:normal;width:40%} code{font-size:.92em}
.ok{color:#1e7b34;font-weight:bold} .no{color:#b3261e;font-weight:bold}
figure{margin:1em 0} img,video{max-width:100%;border:1px solid #ddd}
pre{background:#f5f5f7;padding:.8em;overflow:auto}
"""


def report_html(
    folder: str | Path,
    summary: Mapping[str, Any],
    scenario_text: str,
    *,
    verdict: str,
    units: Mapping[str, str] | None = None,
) -> str:
    """The page for the results in ``folder`` (its figures and video are embedded), under
    the run's ``verdict`` (:func:`tandem.results.verdict_of`), each summary key with its
    unit from ``units`` (:attr:`tandem.results.Results.units`)."""
    base = Path(folder)
    info = summary.get("scenario") or {}
    title = str(info.get("name") or info.get("description") or "tandem run")
    reasons = [str(f) for f in summary.get("failures") or []]
    words = {
        "passed": "the run completed and met its criteria",
        "failed": "the run completed but failed its criteria",
        "diverged": "the run diverged and stopped: it failed",
        "stopped": "the run stopped early: it failed",
    }
    parts = [
        f"<header class={verdict}><h1>{verdict.upper()}: {html.escape(title)}</h1>"
        f"<p>{words[verdict]}"
        + (": " + html.escape("; ".join(reasons)) if reasons else "")
        + f".</p><p>{html.escape(str(info.get('description') or ''))}</p></header>",
        "<h2>Certificate</h2><table><tr><th>check</th><th></th><th>numbers</th></tr>",
    ]
    for step in certificate_steps(summary):
        mark = "<td class=ok>✓ held</td>" if step.passed else "<td class=no>✗ failed</td>"
        parts.append(
            f"<tr><td>{html.escape(step.name)}</td>{mark}<td>{html.escape(step.detail)}</td></tr>"
        )
    parts.append("</table><h2>Figures</h2>")
    for path in sorted((base / "figures").glob("*.png")):
        parts.append(
            f'<figure><img alt="{html.escape(path.stem)}" src="{_data_url(path, "image/png")}">'
            f"<figcaption>figures/{html.escape(path.name)}</figcaption></figure>"
        )
    video = summary.get("video")
    if video and (base / str(video)).is_file():
        path = base / str(video)
        mime = _MIME.get(path.suffix, "video/mp4")
        url = _data_url(path, mime)
        tag = (
            f'<img alt="video" src="{url}">'
            if mime.startswith("image/")
            else f'<video controls muted playsinline preload=auto src="{url}"></video>'
        )
        parts.append(f"<h2>Video</h2>{tag}")
    try:
        scenario = tomllib.loads(scenario_text)
    except tomllib.TOMLDecodeError:
        scenario = {}
    rows = [(k, _value(v)) for k, v in dotted_items(scenario)]
    parts.append("<h2>Scenario</h2>" + _table(rows, ("key", "value")))
    parts.append(
        f"<details><summary>scenario.toml</summary><pre>{html.escape(scenario_text)}</pre>"
        "</details>"
    )
    unit = units or {}
    summary_rows = [
        (k, _value(v), unit.get(k, unit.get(k.split("[")[0], "")))
        for k, v in dotted_items(dict(summary))
    ]
    parts.append(
        "<h2>Summary</h2><p>Every key is explained in tandem's docs/summary.md.</p>"
        + _table(summary_rows, ("summary.json key", "value", "unit"))
    )
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>tandem report: {html.escape(title)} ({verdict})</title>"
        f"<style>{_STYLE}</style></head><body>" + "\n".join(parts) + "</body></html>\n"
    )


def write_report(folder: str | Path, results: Results, scenario_text: str, *, verdict: str) -> Path:
    """Write ``report.html`` of ``results`` into ``folder`` (after its figures and video,
    which it embeds); returns its path."""
    path = Path(folder) / REPORT_FILE
    page = report_html(folder, results.summary, scenario_text, verdict=verdict, units=results.units)
    path.write_text(page, encoding="utf-8")
    return path
