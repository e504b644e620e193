"""The maps of a sweep (matplotlib imported lazily through :mod:`tandem._mpl`).

The numbers come from :mod:`tandem.sweep.report`; these functions only draw them and
write a PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tandem import _mpl
from tandem._checks import FloatArray

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from tandem.sweep.placement import PlacementMap
    from tandem.sweep.success import SuccessMap

__all__ = [
    "plot_convergence_map",
    "plot_placement_map",
    "plot_stability_map",
    "plot_success_map",
]


def _axis_scale(ax: Axes, values: FloatArray, axis: str) -> None:
    """A log axis for positive values spanning more than a decade."""
    if values.size > 2 and values.min() > 0 and values.max() / values.min() > 10:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")


def _save(fig: Figure, path: Path) -> None:
    plt = _mpl.pyplot(headless=True)
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


Marks = dict[str, tuple[list[tuple[float, float]], int]]
"""The runs to mark on a map's cells: for each kind (``"did not pass"``, ``"failed"``,
``"invalid"``), the cells ``(x, y)`` and how many runs (:func:`tandem.sweep.report.run_marks`)."""
_MARK_STYLE = {
    "did not pass": {"marker": "o", "facecolors": "none", "edgecolors": "#d81b60", "s": 50},
    "failed": {"marker": "X", "color": "#e53935", "edgecolors": "black", "s": 60},
    "invalid": {"marker": "x", "color": "black", "s": 40},
}


def _draw_marks(ax: Axes, marks: Marks | None, y_scale: float = 1.0) -> list[Artist]:
    """Every marked run drawn on its cell, each kind in the legend with its count."""
    handles: list[Artist] = []
    for name, (cells, count) in (marks or {}).items():
        if not cells:
            continue
        xs, ys = zip(*cells, strict=True)
        label = f"{name} ({count} run{'s' if count != 1 else ''})"
        style: dict[str, Any] = dict(_MARK_STYLE[name])
        ys_drawn = np.array(ys) * y_scale
        handles.append(ax.scatter(xs, ys_drawn, label=label, zorder=3, linewidths=1.2, **style))
    return handles


def plot_convergence_map(
    kp: FloatArray, kf: FloatArray, times: FloatArray, path: Path, *, marks: Marks | None = None
) -> None:
    """Convergence time [s] over k_p [N/m] × k_f [-] (grey: not converged in the run), with
    every run that did not pass, failed or was invalid marked on its cell."""
    plt = _mpl.pyplot(headless=True)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    ax.set_facecolor("0.8")
    mesh = ax.pcolormesh(kp, kf, np.ma.masked_invalid(times), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="convergence time [s]")
    handles = _draw_marks(ax, marks)
    if handles:
        ax.legend(
            handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8
        )
    _axis_scale(ax, kp, "x")
    _axis_scale(ax, kf, "y")
    ax.set_xlabel("leader.kp  k_p [N/m]")
    ax.set_ylabel("follower.kf  k_f [-]")
    ax.set_title("time until |e1|, |e2|, |e_f| stay within tolerance (grey: never)")
    _save(fig, path)


def plot_stability_map(
    stiffness: FloatArray,
    delay: FloatArray,
    classes: FloatArray,
    path: Path,
    *,
    margin: tuple[FloatArray, FloatArray] | None = None,
    marks: Marks | None = None,
) -> None:
    """Converged / bounded / grew over k_s [N/m] × delay [s], with the analytic margin
    τ*(k_s) drawn where it is finite and every run that did not pass, failed or was
    invalid marked on its cell."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = _mpl.pyplot(headless=True)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    colours = ["#4caf50", "#ffc107", "#e53935"]
    ax.pcolormesh(
        stiffness,
        delay * 1e3,
        classes,
        shading="nearest",
        cmap=ListedColormap(colours),
        vmin=-0.5,
        vmax=2.5,
    )
    handles: list[Artist] = [
        Patch(color=c, label=n)
        for c, n in zip(colours, ("converged", "bounded", "grew"), strict=True)
    ]
    if margin is not None:
        ks, tau = margin
        finite = np.isfinite(tau)
        (line,) = ax.plot(ks[finite], tau[finite] * 1e3, "k-", lw=2, label="delay margin τ*(k_s)")
        handles.append(line)
    handles += _draw_marks(ax, marks, y_scale=1e3)
    _axis_scale(ax, stiffness, "x")
    if delay.size:
        _mpl.set_span(ax, delay.min() * 1e3, delay.max() * 1e3, axis="y")
    ax.set_xlabel("sensor.stiffness  k_s [N/m]")
    ax.set_ylabel("sensor_delay  τ [ms]")
    ax.set_title("stable and unstable runs, and the analytic delay margin")
    ax.legend(handles=handles, loc="best", fontsize=8)
    _save(fig, path)


def plot_placement_map(found: PlacementMap, path: Path) -> None:
    """θ* and the energy saving over the follower's base position [m]."""
    plt = _mpl.pyplot(headless=True)
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.2), layout="constrained")
    for ax, values, label in (
        (axes[0], found.theta, "θ* (leader's share, eq 37)"),
        (axes[1], 100 * found.saving, "energy saving vs θ = ½ [%]"),
    ):
        ax.set_facecolor("0.8")
        mesh = ax.pcolormesh(found.x, found.y, np.ma.masked_invalid(values), shading="nearest")
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel("follower base x [m]")
        ax.set_ylabel("follower base y [m]")
        ax.set_aspect("equal")
    fig.suptitle(
        "two arms' placement" + (" (with F_i)" if found.internal else "") + "; grey: out of reach"
    )
    _save(fig, path)


_KIND_MARKERS = (
    ("x", True), ("X", True), ("s", True), ("P", True), ("v", True), ("<", False),
    (">", True), ("*", True), ("o", True), ("^", True), ("D", False), (">", False),
    ("o", False), ("s", False), ("d", True), ("h", False),
)  # fmt: skip
"""Each failure kind's marker and whether it is filled, in the order of the map's kinds."""


def _kind_style(kind: int) -> dict[str, Any]:
    """The marker of failure kind ``kind`` (an index into the map's kinds)."""
    marker, filled = _KIND_MARKERS[kind % len(_KIND_MARKERS)]
    return {
        "marker": marker,
        "markerfacecolor": "black" if filled else "none",
        "markeredgecolor": "black",
        "markersize": 6.5,
        "markeredgewidth": 0.9,
        "linestyle": "none",
    }


def plot_success_map(found: SuccessMap, path: Path) -> None:
    """The success map (``SuccessMap`` of :mod:`tandem.sweep.success`): one panel per value
    of its panel key, a cell per (x, y) value with ``passed/runs`` written on it, coloured by
    the cell's worst tracking figure over its tolerance (log scale, red beyond 1, grey: no
    figure), and marked with the cell's failure kind (legend: runs with each kind)."""
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.lines import Line2D

    plt = _mpl.pyplot(headless=True)
    count = len(found.panels)
    fig, axes = plt.subplots(
        1, count, figsize=(1.2 + 3.1 * count, 4.4), layout="constrained", squeeze=False
    )
    decades = 1.5  # the colour scale: 10^-1.5 .. 10^1.5 of the tolerance
    norm = TwoSlopeNorm(vmin=-decades, vcenter=0.0, vmax=decades)
    with np.errstate(divide="ignore", invalid="ignore"):
        shown = np.clip(np.log10(found.worst_ratio), -decades, decades)
    mesh = None
    for p, ax in enumerate(axes[0]):
        ax.set_facecolor("0.8")
        cells = np.ma.masked_invalid(shown[p])
        grid = (np.arange(found.x.size), np.arange(found.y.size))
        mesh = ax.pcolormesh(*grid, cells, shading="nearest", cmap="RdYlGn_r", norm=norm)
        for i, j in zip(*np.nonzero(found.runs[p]), strict=True):
            text = f"{found.passed[p, i, j]}/{found.runs[p, i, j]}"
            ax.text(j, i + 0.22, text, ha="center", va="center", fontsize=7)
            if found.kind[p, i, j] >= 0:
                ax.plot([j], [i - 0.15], **_kind_style(int(found.kind[p, i, j])))
        ax.set_xticks(range(found.x.size), [f"{v:g}" for v in found.x])
        ax.set_yticks(range(found.y.size), [f"{v:g}" for v in found.y])
        ax.set_xlabel(found.x_key)
        if p == 0:
            ax.set_ylabel(found.y_key)
        if found.panel_key is not None:
            ax.set_title(f"{found.panel_key} = {found.panels[p]:g}", fontsize=9)
    if mesh is not None:
        ticks = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]
        bar = fig.colorbar(mesh, ax=axes[0].tolist(), ticks=ticks, shrink=0.9)
        bar.set_ticklabels([f"{10**t:.2g}" for t in ticks])
        bar.set_label("worst tracking figure / its tolerance")
    shown_kinds = sorted(set(found.kind[found.kind >= 0].tolist()))
    names = [found.kinds[i] for i in shown_kinds]
    handles = [
        Line2D([], [], label=f"{name} ({found.kind_counts[name]} runs)", **_kind_style(i))
        for i, name in zip(shown_kinds, names, strict=True)
    ]
    if handles:
        title = "a cell's most common failure (runs with it in the whole sweep)"
        fig.legend(
            handles=handles, loc="outside lower center", ncol=min(4, len(handles)),
            fontsize=8, title=title, title_fontsize=8,
        )  # fmt: skip
    total, ok = int(found.runs.sum()), int(found.passed.sum())
    fig.suptitle(f"carries passed per cell (passed/runs; {ok} of {total} in all)", fontsize=10)
    _save(fig, path)
