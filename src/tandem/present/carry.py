"""Figures of a ``mujoco`` carry run (matplotlib through :func:`tandem._mpl.pyplot`).

They take the run's columns (as :func:`tandem.sim.mujoco.run.carry_columns` writes them)
and compute no physics. Each ``plot_carry_*`` function draws on an ``Axes`` (a new
figure when ``ax`` is None) and returns it; :func:`carry_figures` draws them all
(:meth:`tandem.results.Results.plot` writes them).
The grasp closing (``grasp_closed``) is marked on every time axis.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from tandem import _mpl
from tandem._checks import FloatArray
from tandem.present.plots import axes_or_new

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "CARRY_FIGURES",
    "carry_figures",
    "plot_carry_energy",
    "plot_carry_errors",
    "plot_carry_forces",
    "plot_carry_lyapunov",
    "plot_carry_object",
    "plot_carry_theta",
]

Columns = Mapping[str, FloatArray]
CARRY_FIGURES = ("object", "forces", "energy", "lyapunov", "errors")
"""The figures of a carry (``figures/<name>.png`` in a results folder)."""


def _mark_grasp(ax: Axes, columns: Columns) -> None:
    """A vertical line where the grasp closes (the load is held from there on)."""
    closed = np.flatnonzero(np.asarray(columns.get("grasp_closed", [])) > 0.5)
    if closed.size:
        ax.axvline(columns["t"][closed[0]], color="0.4", ls="-.", lw=0.9, label="grasp closes")


def _finish(ax: Axes, ylabel: str, title: str, *, log: bool = False) -> Axes:
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, which="both" if log else "major", alpha=0.3)
    return ax


def plot_carry_object(columns: Columns, ax: Axes | None = None) -> Axes:
    """The object's true centre of mass, x, y, z [m] (privileged: the controller never
    sees it)."""
    ax = axes_or_new(ax)
    for axis, style in zip("xyz", ("-", "--", ":"), strict=True):
        ax.plot(columns["t"], columns[f"obj_{axis}"], style, lw=1.8, label=f"object {axis}")
    _mark_grasp(ax, columns)
    return _finish(ax, "position [m]", "the object's centre of mass (true, world frame)")


def plot_carry_forces(columns: Columns, ax: Axes | None = None) -> Axes:
    """The wrist sensors' vertical forces F1 z, F2 z as read, the follower's desired force
    (eq 31 with eq 37's θ*) and their sum against the weight [N]."""
    ax = axes_or_new(ax)
    t = columns["t"]
    ax.plot(t, columns["F1_2"], "-", lw=2.0, label="F1 z, leader (read)")
    ax.plot(t, columns["F2_2"], "--", lw=1.6, label="F2 z, follower (read)")
    ax.plot(t, columns["Fd2_2"], ":", lw=1.6, label="F_d,2 z, follower's desired (eq 31)")
    ax.plot(t, columns["F1_2"] + columns["F2_2"], "-.", lw=1.2, label="F1 z + F2 z")
    _mark_grasp(ax, columns)
    return _finish(ax, "force [N]", "wrist forces: the object on each end-effector, world z")


def _arm_count(columns: Columns) -> int:
    count = 0
    while f"shares_{count}" in columns:
        count += 1
    return max(count, 2)


def plot_carry_energy(
    columns: Columns, ax: Axes | None = None, *, energy_ratio: float | None = None
) -> Axes:
    """Σ_k |τ_k|² of eqs 32–33 at the optimal shares (θ* of eq 37 for two arms, the
    simplex optimum for N) and at the even split θ_k = 1/N [N² m²]; with the run's
    ``energy_ratio`` (summary ``energy_ratio_optimal_vs_even``) the saving is written on
    the figure."""
    ax = axes_or_new(ax)
    t = columns["t"]
    count = _arm_count(columns)
    optimal = "θ* of eq 37" if count == 2 else "the optimal shares θ_k (on the simplex)"
    even = "even split, θ = ½" if count == 2 else f"even split, θ_k = 1/{count}"
    ax.plot(t, columns["energy"], "-", lw=2.0, label=optimal)
    ax.plot(t, columns["energy_even"], "--", lw=1.4, label=even)
    _mark_grasp(ax, columns)
    if energy_ratio is not None and math.isfinite(energy_ratio):
        ax.text(
            0.35, 0.45,
            f"over the carry the optimal split needs {energy_ratio:.3g}\nof the even "
            f"split's energy: {100.0 * (1.0 - energy_ratio):.1f} % less",
            transform=ax.transAxes, va="top", fontsize="small",
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.8},
        )  # fmt: skip
    return _finish(ax, "Σ|τ|² [N² m²]", "joint-torque energy of the load split (eqs 32–33)")


def plot_carry_theta(columns: Columns, ax: Axes | None = None) -> Axes:
    """θ*, the leader's share of the load (eq 37), against the even split ½ [1]; for N
    arms every share θ_k against 1/N."""
    ax = axes_or_new(ax)
    count = _arm_count(columns)
    if count == 2:
        ax.plot(columns["t"], columns["theta"], "-", lw=1.8, label="θ* (eq 37)")
        title = "the leader's share of the load"
    else:
        styles = ("-", "--", ":", "-.")
        for k in range(count):
            role = "leader" if k == 0 else f"follower {k + 1}"
            ax.plot(columns["t"], columns[f"shares_{k}"], styles[k % 4], lw=1.8,
                    label=f"θ_{k + 1} ({role})")  # fmt: skip
        title = "each arm's share of the load (the simplex optimum)"
    ax.axhline(1.0 / count, color="0.5", ls=":", lw=1.0, label=f"even split 1/{count}")
    ax.set_ylim(-0.05, 1.05)
    return _finish(ax, "θ [1]", title)


def plot_carry_lyapunov(columns: Columns, ax: Axes | None = None) -> Axes:
    """V of eq 14 with the object [J], on a log scale, with the bound V ≤ V(grasp)."""
    ax = axes_or_new(ax)
    t, values = columns["t"], np.asarray(columns["V"], dtype=float)
    positive = np.isfinite(values) & (values > 0.0)
    if positive.any():
        ax.semilogy(t[positive], values[positive], lw=1.8, label="V (eq 14)")
        closed = np.flatnonzero(np.asarray(columns.get("grasp_closed", [])) > 0.5)
        start = int(closed[0]) if closed.size else int(np.flatnonzero(positive)[0])
        bound = values[start]
        if np.isfinite(bound) and bound > 0.0:
            ax.axhline(bound, color="0.5", ls=":", lw=1.0, label="V at the grasp")
    else:
        ax.text(0.5, 0.5, "V is not positive anywhere", transform=ax.transAxes, ha="center")
    _mark_grasp(ax, columns)
    return _finish(ax, "V [J] (log scale)", "V of eq 14 with the object", log=True)


def plot_carry_errors(columns: Columns, ax: Axes | None = None) -> Axes:
    """The leader's position error [m] and the follower's force error [N], log scales."""
    ax = axes_or_new(ax)
    t = columns["t"]
    ax.semilogy(t, np.maximum(columns["position_error"], 1e-12), "-", lw=1.8,
                label="leader position error [m]")  # fmt: skip
    ax.semilogy(t, np.maximum(columns["force_error"], 1e-12), "--", lw=1.4,
                label="follower force error [N]")  # fmt: skip
    _mark_grasp(ax, columns)
    return _finish(ax, "error [m] / [N] (log scale)", "tracking errors", log=True)


def carry_figures(
    columns: Columns, *, headless: bool | None = None, energy_ratio: float | None = None
) -> dict[str, Figure]:
    """The figures of :data:`CARRY_FIGURES`, by name, from a carry's columns (and its
    summary's ``energy_ratio_optimal_vs_even``, said on the energy figure)."""
    plt = _mpl.pyplot(headless=headless)

    def energy(columns: Columns, ax: Axes) -> Axes:
        return plot_carry_energy(columns, ax, energy_ratio=energy_ratio)

    drawings = {
        "object": (plot_carry_object,),
        "forces": (plot_carry_forces,),
        "energy": (energy, plot_carry_theta),
        "lyapunov": (plot_carry_lyapunov,),
        "errors": (plot_carry_errors,),
    }
    out: dict[str, Figure] = {}
    for name, draws in drawings.items():
        fig, axes = plt.subplots(
            len(draws), 1, figsize=(7.5, 3.6 * len(draws)), sharex=True, layout="constrained",
            squeeze=False,
        )  # fmt: skip
        for draw, ax in zip(draws, axes[:, 0], strict=True):
            draw(columns, ax)
        out[name] = fig
    return out
