"""Figures of friction grasps: the pads' slip and the friction margin the split planned.

They take a run's columns (``true_slip{a}``, ``friction_margin{a}``, ``t``: docs/mujoco.md)
and compute no physics. :func:`slip_figure` draws one run (a results folder's
``figures/slip.png``); :func:`compare_slip_figure` draws runs of the same cell under
different splits on one figure (the README's, made by ``benchmarks/friction.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from tandem import _mpl
from tandem._checks import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["compare_slip_figure", "slip_figure"]

Columns = Mapping[str, FloatArray]
SLIP_LIMIT = 5e-4
"""[m] the slip the figures mark: half a millimetre."""


def _arms(columns: Columns) -> list[int]:
    return [a for a in range(1, 100) if f"true_slip{a}" in columns]


def _draw(slip_ax: Axes, margin_ax: Axes, columns: Columns, label: str, color: str | None) -> None:
    """One run's slip [mm] per arm and its planned margin, the worse arm's."""
    t = np.asarray(columns["t"])
    styles = ("-", "--", ":", "-.")
    for i, a in enumerate(_arms(columns)):
        name = "leader" if a == 1 else f"follower {a - 1}"
        slip_ax.plot(
            t, 1e3 * np.asarray(columns[f"true_slip{a}"]), styles[i % 4], color=color,
            label=f"{label}: {name}",
        )  # fmt: skip
    margins = np.vstack([columns[f"friction_margin{a}"] for a in _arms(columns)])
    finite = np.isfinite(margins).any(axis=0)
    worst = np.full(t.shape, np.nan)
    worst[finite] = np.nanmin(margins[:, finite], axis=0)
    margin_ax.plot(t, worst, color=color, label=f"{label}: the worse grasp")


def _finish(slip_ax: Axes, margin_ax: Axes, required: float | None) -> None:
    slip_ax.axhline(1e3 * SLIP_LIMIT, color="0.3", ls="-.", lw=0.9, label="0.5 mm")
    slip_ax.set_yscale("symlog", linthresh=0.1)
    slip_ax.set_ylim(bottom=0.0)
    slip_ax.set_ylabel("slip of the pads on the object [mm]")
    slip_ax.set_title("the pads' slip since the grasp closed (privileged)")
    margin_ax.axhline(0.0, color="0.3", lw=0.9, label="the cone's edge")
    if required is not None:
        margin_ax.axhline(required, color="0.5", ls=":", lw=0.9, label="required margin")
    margin_ax.set_yscale("symlog", linthresh=1.0)
    margin_ax.set_ylabel("friction margin planned [-]")
    margin_ax.set_xlabel("t [s]")
    margin_ax.set_title("1 − the largest usage of the grasp's friction (planned wrench)")
    for ax in (slip_ax, margin_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")


def slip_figure(
    columns: Columns, *, required: float | None = None, headless: bool | None = None
) -> Figure:
    """One friction run: each gripper's slip [mm] and the worse grasp's planned friction
    margin over time (``required``: the constrained split's least margin, marked)."""
    plt = _mpl.pyplot(headless=headless)
    fig, (slip_ax, margin_ax) = plt.subplots(2, 1, figsize=(8.0, 6.5), sharex=True)
    _draw(slip_ax, margin_ax, columns, "this run", None)
    _finish(slip_ax, margin_ax, required)
    fig.tight_layout()
    return fig


def compare_slip_figure(
    runs: Sequence[tuple[str, Columns]],
    *,
    required: float | None = None,
    title: str | None = None,
    headless: bool | None = None,
) -> Figure:
    """Runs of one cell under different splits, ``(label, columns)`` each, on one figure:
    slip over time above, the planned friction margin below."""
    plt = _mpl.pyplot(headless=headless)
    fig, (slip_ax, margin_ax) = plt.subplots(2, 1, figsize=(9.0, 7.0), sharex=True)
    colors = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for i, (label, columns) in enumerate(runs):
        _draw(slip_ax, margin_ax, columns, label, colors[i % len(colors)])
    _finish(slip_ax, margin_ax, required)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
