"""Figures of an N-arm run with an object (the star team): V term by term, and the shares θ_k.

They take :class:`~tandem.results.Results` of the star engine
(:func:`tandem.sim.star.run.run_star`, columns ``V_leader``, ``V_follower{k}``,
``V_object``, ``V_spring{k}``, ``Vdot_*`` and ``theta_{k}``) and ``ax=None``; they compute no
physics. :func:`team_figures` draws both, for the CLI to save beside the others.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tandem import _mpl

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from tandem.results import Results

__all__ = ["plot_shares", "plot_v_terms", "team_figures"]


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    return _mpl.pyplot().subplots(figsize=(7.5, 4.0), layout="constrained")[1]


def _count(results: Results, prefix: str) -> int:
    """How many signals ``prefix1, prefix2, ...`` (or from ``prefix2`` for followers)."""
    first = 2 if prefix == "V_follower" else 1
    count = 0
    while f"{prefix}{first + count}" in results.signals:
        count += 1
    return count


def plot_v_terms(results: Results, ax: Axes | None = None) -> Axes:
    """The terms of V (eq 14, star) over time [J]: the leader's, each follower's, the
    object's kinetic energy and each sensor's spring, and their sum V."""
    ax = _axes(ax)
    t = results.t
    ax.plot(t, results["V"], color="k", lw=2.0, label="V")
    ax.plot(t, results["V_leader"], lw=1.4, label="leader: ½q̇ᵀDq̇ + ½e1ᵀkp e1")
    for k in range(2, _count(results, "V_follower") + 2):
        ax.plot(t, results[f"V_follower{k}"], lw=1.2, label=f"follower {k}: ½q̇ᵀDq̇/(1+kf)")
    ax.plot(t, results["V_object"], lw=1.2, ls="--", label="object: ½ẏᵀDo ẏ")
    for k in range(1, _count(results, "V_spring") + 1):
        ax.plot(t, results[f"V_spring{k}"], lw=1.0, ls=":", label=f"sensor {k}: ½e_fᵀks⁻¹e_f")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("energy [J]")
    ax.set_title("V term by term (N arms and the object)")
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_shares(results: Results, ax: Axes | None = None) -> Axes:
    """The shares θ_k of the load over time (θ* for two arms, the N-arm shares otherwise);
    a note where the desired wrenches were given by hand."""
    ax = _axes(ax)
    t = results.t
    count = _count(results, "theta_")
    for k in range(1, count + 1):
        ax.plot(t, results[f"theta_{k}"], lw=1.6, label=f"θ_{k}" + (" (leader)" if k == 1 else ""))
    if count and not np.isfinite(results["theta_1"]).any():
        ax.text(0.5, 0.5, "desired wrenches given by hand", transform=ax.transAxes,
                ha="center", va="center")  # fmt: skip
    ax.set_xlabel("t [s]")
    ax.set_ylabel("share θ_k [-]")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("Load shares")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def team_figures(results: Results, *, headless: bool | None = None) -> dict[str, Figure]:
    """``{"v_terms": ..., "shares": ...}`` for an N-arm run (empty for other results)."""
    if "theta_1" not in results.signals:
        return {}
    plt = _mpl.pyplot(headless=headless)
    out: dict[str, Figure] = {}
    if "V_leader" in results.signals:
        fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
        plot_v_terms(results, ax)
        out["v_terms"] = fig
    fig, ax = plt.subplots(figsize=(7.5, 3.5), layout="constrained")
    plot_shares(results, ax)
    out["shares"] = fig
    return out
