"""Figures of a ``mujoco`` carry run (matplotlib, imported lazily; Agg backend).

They take the run's columns (as :func:`tandem.sim.mujoco.run.carry_columns` writes them)
and compute no physics.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tandem._checks import FloatArray

__all__ = ["save_carry_figures"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_carry_figures(columns: Mapping[str, FloatArray], folder: Path) -> list[Path]:
    """Write ``object.png``, ``forces.png``, ``energy.png`` and ``lyapunov.png``."""
    plt = _pyplot()
    t = columns["t"]
    paths = []

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for axis, style in zip("xyz", ("-", "--", ":"), strict=True):
        ax.plot(t, columns[f"obj_{axis}"], style, label=f"object {axis} (true)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("the object's centre of mass")
    ax.legend()
    paths.append(_save(fig, folder / "object.png", plt))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, columns["F1_2"], "-", label="F1 z (leader, read)")
    ax.plot(t, columns["F2_2"], "-", label="F2 z (follower, read)")
    ax.plot(t, columns["Fd2_2"], "--", label="F_d,2 z (follower's desired)")
    ax.plot(t, columns["F1_2"] + columns["F2_2"], ":", label="sum")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    ax.set_title("wrist forces (object on end-effector, world z)")
    ax.legend(fontsize=8)
    paths.append(_save(fig, folder / "forces.png", plt))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    top.plot(t, columns["energy"], "-", label="θ* (eq 37)")
    top.plot(t, columns["energy_even"], "--", label="θ = ½")
    top.set_ylabel("Σ|τ|² [N² m²]")
    top.legend()
    top.set_title("joint-torque energy of the split (eqs 32–33)")
    bottom.plot(t, columns["theta"], "-")
    bottom.set_ylabel("θ* (leader's share)")
    bottom.set_xlabel("t [s]")
    paths.append(_save(fig, folder / "energy.png", plt))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    values = np.asarray(columns["V"])
    finite = np.isfinite(values) & (values > 0)
    if finite.any():
        ax.semilogy(t[finite], values[finite])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V [J]")
    ax.set_title("V of eq 14 with the object (during the carry)")
    paths.append(_save(fig, folder / "lyapunov.png", plt))
    return paths


def _save(fig: object, path: Path, plt: object) -> Path:
    fig.tight_layout()  # type: ignore[attr-defined]
    fig.savefig(path, dpi=100)  # type: ignore[attr-defined]
    plt.close(fig)  # type: ignore[attr-defined]
    return path
