"""Figures of a run: V with its predicted bound, the errors, the forces.

Each ``plot_*`` function draws one quantity of a :class:`~tandem.results.Results` on a
matplotlib ``Axes`` (a new figure when ``ax`` is None) and returns that axes. matplotlib
is imported only when a figure is drawn, through :func:`tandem._mpl.pyplot` (the Agg
backend where there is no display; always for files). Plots compute no physics: they
draw the results' signals. The results never import this module at load time: this
module imports them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tandem import _mpl

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from tandem.results import Results

__all__ = [
    "FIGURES",
    "axes_or_new",
    "paper_figures",
    "plot_force_errors",
    "plot_forces",
    "plot_lyapunov",
    "plot_position_errors",
    "plot_positions",
    "plot_vdot",
]

FIGURES = ("lyapunov", "errors", "forces", "positions")
"""The figures of a two-arm ``paper`` run (an N-arm run adds :mod:`tandem.present.team`'s)."""


def axes_or_new(ax: Axes | None) -> Axes:
    """``ax``, or the axes of a new figure when it is None (the ``ax=None`` convention)."""
    if ax is not None:
        return ax
    _, new = _mpl.pyplot().subplots(figsize=(7.0, 3.5), layout="constrained")
    axes: Axes = new
    return axes


def _axis_names(results: Results, count: int) -> list[str]:
    axes = list(results.summary.get("axes") or [])
    return axes if len(axes) == count else [str(i) for i in range(count)]


def _label(prefix: str, axis: str, count: int) -> str:
    """``"x1 z"``; a 1-D task's index adds nothing, so ``"x1"`` rather than ``"x1 0"``."""
    return prefix if count == 1 and axis.isdigit() else f"{prefix} {axis}"


def _spans_decades(values: np.ndarray, decades: float = 2.0) -> bool:
    """Whether the positive finite values span more than ``decades`` powers of ten."""
    positive = values[np.isfinite(values) & (values > 0.0)]
    return positive.size > 1 and bool(positive.max() > 10.0**decades * positive.min())


def _mark_rise(ax: Axes, t: np.ndarray, v: np.ndarray) -> None:
    """Shade the largest rise of V above its running minimum (what fails eq 20's V̇ ≤ 0)."""
    rise = v - np.fmin.accumulate(v)
    end = int(np.nanargmax(rise))
    start = int(np.nanargmin(v[: end + 1]))
    ax.axvspan(t[start], t[end], color="C3", alpha=0.15, lw=0)
    ax.plot(t[end], v[end], "v", color="C3", ms=8, label=f"V rose {rise[end]:.3g} J")


def plot_lyapunov(results: Results, ax: Axes | None = None) -> Axes:
    """V(t) of eq 14, the V that eq 20 predicts (``V0 + ∫ V̇_pred``), and the bound V ≤ V0.

    V is drawn on a log scale when it spans more than two decades (the prediction then
    only where it is positive), and a failed "V never rises" check shades the largest
    rise of V."""
    ax = axes_or_new(ax)
    t, v, v_pred = results.t, results["V"], results["V_pred"]
    log = _spans_decades(v)
    ax.plot(t, v, label="V (eq 14)", lw=2.0)
    if log and (v_pred <= 0.0).any():
        ax.plot(t, np.where(v_pred > 0.0, v_pred, np.nan), "--", lw=1.2,
                label="V0 + ∫ V̇ of eq 20 (where > 0)")  # fmt: skip
    else:
        ax.plot(t, v_pred, "--", label="V0 + ∫ V̇ of eq 20", lw=1.2)
    v0 = v[0] if v.size else np.nan
    if np.isfinite(v0):
        ax.axhline(v0, color="0.5", ls=":", lw=1.0, label="bound V ≤ V0")
        if results.summary.get("V_nonincreasing") is False and np.isfinite(v).all():
            _mark_rise(ax, t, v)
    else:
        if t.size:
            _mpl.set_span(ax, t[0], t[-1])
        ax.text(
            0.5, 0.5, "no Lyapunov function:\nk_f is outside the proof (eq 14)",
            transform=ax.transAxes, ha="center", va="center",
        )  # fmt: skip
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V [J]" + (" (log scale)" if log else ""))
    verdict = results.summary.get("passed")
    ax.set_title(f"Lyapunov function: certificate {'passed' if verdict else 'failed'}")
    ax.legend(loc="upper right")
    ax.grid(True, which="both" if log else "major", alpha=0.3)
    return ax


def plot_vdot(results: Results, ax: Axes | None = None) -> Axes:
    """The numeric dV/dt along the run and the V̇ eq 20 predicts."""
    ax = axes_or_new(ax)
    t = results.t
    ax.plot(t, results["Vdot"], label="numeric dV/dt", lw=1.6)
    ax.plot(t, results["Vdot_pred"], "--", label="eq 20 (+ extra dissipation)", lw=1.2)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V̇ [W]")
    ax.legend(loc="lower right")
    ax.grid(True, alpha=0.3)
    return ax


def plot_position_errors(results: Results, ax: Axes | None = None) -> Axes:
    """|e1| and |e2| of eqs 9, 10 [m] on a log scale."""
    ax = axes_or_new(ax)
    t = results.t
    for prefix, label, style, width in (
        ("e1", "|e1| leader", "-", 2.0),
        ("e2", "|e2| follower (x2d of eq 16)", "--", 1.3),
    ):  # distinct styles: the two errors often coincide
        norm = np.linalg.norm(results.vector(prefix), axis=1)
        ax.semilogy(t, np.maximum(norm, 1e-16), style, lw=width, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position error [m]")
    ax.legend(loc="upper right")
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_force_errors(results: Results, ax: Axes | None = None) -> Axes:
    """|e_f| = |F_c − F_d| of eq 11 [N] on a log scale."""
    ax = axes_or_new(ax)
    norm = np.linalg.norm(results.vector("ef"), axis=1)
    ax.semilogy(results.t, np.maximum(norm, 1e-16), color="C3", label="|e_f| = |F_c − F_d|")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force error [N]")
    ax.legend(loc="upper right")
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_forces(results: Results, ax: Axes | None = None) -> Axes:
    """The sensor force F_c per task axis and the desired F_d (dashed) [N]."""
    ax = axes_or_new(ax)
    fc = results.vector("Fc")
    desired = results.summary.get("desired_force")
    desired = np.full(fc.shape[1], np.nan) if desired is None else np.asarray(desired, dtype=float)
    count = fc.shape[1]
    names = _axis_names(results, count)
    for i, name in enumerate(names):
        (line,) = ax.plot(results.t, fc[:, i], lw=1.8, label=_label("F_c", name, count))
        ax.axhline(
            desired[i], color=line.get_color(), ls="--", lw=1.0, label=_label("F_d", name, count)
        )
    if results.has("Fc_read"):
        read = results.vector("Fc_read")
        for i in range(read.shape[1]):
            ax.plot(results.t, read[:, i], ":", lw=1.2, label=_label("reading", names[i], count))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("sensor force [N]")
    ax.set_title("Internal force (tension positive)")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_positions(results: Results, ax: Axes | None = None) -> Axes:
    """The end-effector positions per task axis with their targets (dashed) [m]."""
    ax = axes_or_new(ax)
    targets = [
        np.asarray(results.summary.get(key, []), dtype=float)
        for key in ("leader_target", "follower_target")
    ]
    for arm, (prefix, style, width) in enumerate((("x1", "-", 2.2), ("x2", "--", 1.4))):
        x = results.vector(prefix)
        count = x.shape[1]
        for i, name in enumerate(_axis_names(results, count)):
            # one colour per axis, one line style per arm: coinciding curves stay visible
            color = f"C{i}"
            label = _label(prefix, name, count)
            ax.plot(results.t, x[:, i], style, color=color, lw=width, label=label)
            if targets[arm].shape == (count,):
                ax.axhline(targets[arm][i], color=color, ls=":", lw=1.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("End-effectors: leader solid, follower dashed, targets dotted")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def paper_figures(results: Results, *, headless: bool | None = None) -> dict[str, Figure]:
    """The figures of :data:`FIGURES` of a ``paper`` run, by name (matplotlib Figures).

    ``headless`` picks the backend as :func:`tandem._mpl.pyplot` does."""
    plt = _mpl.pyplot(headless=headless)
    out: dict[str, Figure] = {}
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True, layout="constrained")
    plot_lyapunov(results, top)
    plot_vdot(results, bottom)
    out["lyapunov"] = fig
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True, layout="constrained")
    plot_position_errors(results, top)
    plot_force_errors(results, bottom)
    out["errors"] = fig
    fig, ax = plt.subplots(figsize=(7.5, 4.0), layout="constrained")
    plot_forces(results, ax)
    out["forces"] = fig
    fig, ax = plt.subplots(figsize=(7.5, 4.0), layout="constrained")
    plot_positions(results, ax)
    out["positions"] = fig
    return out
