"""The figure of the limits study and ``python -m tandem.stability`` (its CLI).

:func:`plot_limits` draws (a)–(d) of :mod:`tandem.stability.limits`; :func:`main` prints
:func:`~tandem.stability.limits.margins` as JSON and optionally writes the figure.
matplotlib is imported only when a figure is drawn, through :mod:`tandem._mpl`.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tandem import _mpl
from tandem.errors import InputError
from tandem.stability.limits import (
    delay_margin,
    discrete_stiffness_margin,
    margins,
    payload_offset,
    wrong_payload_forces,
)
from tandem.stability.loop import LinearLoop, spectral_abscissa, spectral_radius

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["main", "plot_limits"]


def plot_limits(
    loop: LinearLoop,
    path: str | Path | None = None,
    *,
    control_dt: float,
    kf_values: Sequence[float] | None = None,
    payload_mass_errors: Sequence[float] | None = None,
    leader_share: float = 0.5,
    gravity: float = -9.81,
    ax: Sequence[Axes] | np.ndarray | None = None,
) -> Figure:
    """A 2×2 figure of (a)–(d); writes a PNG to ``path`` when given.

    Panels: (a) the spectral abscissa against kf, with the boundary; (b) the delay margin
    against kf (infinite where the loop tolerates any delay); (c) the spectral radius of
    the sampled loop against ks·dt²/μ; (d) the steady errors against the payload mass
    error. matplotlib is imported here (:func:`tandem._mpl.pyplot`: files only when it draws
    its own figure), not at module import.

    Args:
        ax: an array of four matplotlib Axes to draw into (``None``: a new figure).

    Returns:
        The matplotlib Figure.
    """
    plt = _mpl.pyplot(headless=True if ax is None else None)

    if ax is None:
        fig, axes_grid = plt.subplots(2, 2, figsize=(11, 8))
        axes = list(np.asarray(axes_grid).reshape(-1))
    else:
        axes = list(np.asarray(ax).reshape(-1))
        if len(axes) != 4:
            raise InputError(f"ax must hold four Axes, got {len(axes)}")
        fig = axes[0].figure
    kfs = np.asarray(kf_values if kf_values is not None else np.linspace(-2.0, 3.0, 501), float)

    abscissa = [spectral_abscissa(loop.replace(kf=float(k))) for k in kfs]
    axes[0].plot(kfs, abscissa, color="C0")
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].axvline(-1.0, color="C3", ls="--", label="kf = −1")
    axes[0].set(xlabel="kf [-]", ylabel="max Re λ [1/s]", title="(a) eigenvalues vs kf")
    axes[0].legend()

    margin_kfs = kfs[kfs > -1.0 + 1e-6]
    margin = [delay_margin(loop.replace(kf=float(k))).delay for k in margin_kfs]
    axes[1].semilogy(margin_kfs, margin, color="C1")
    axes[1].axvline(loop.kf, color="C2", ls=":", label=f"kf = {loop.kf:g}")
    independent = delay_margin(loop).kf_delay_independent
    axes[1].axvspan(-independent, independent, color="C2", alpha=0.1, label="any delay is stable")
    axes[1].set(xlabel="kf [-]", ylabel="delay margin τ* [s]", title="(b) force-measurement delay")
    axes[1].legend()

    kappas = np.geomspace(1e-5, 1e1, 300)
    scale = loop.reduced_mass / control_dt**2
    rate = [
        math.log(spectral_radius(loop.replace(ks=float(k) * scale), control_dt)) / control_dt
        for k in kappas
    ]
    stiff = discrete_stiffness_margin(loop, control_dt)
    axes[2].semilogx(kappas, rate, color="C4")
    axes[2].axhline(0.0, color="k", lw=0.8)
    axes[2].axvline(loop.ks / scale, color="C2", ls=":", label=f"ks = {loop.ks:g} N/m")
    if math.isfinite(stiff.dimensionless) and stiff.dimensionless > 0.0:
        axes[2].axvline(stiff.dimensionless, color="C3", ls="--", label=f"ks* = {stiff.ks:.3g} N/m")
    axes[2].set(
        xlabel="ks·dt²/μ [-]",
        ylabel="ln(spectral radius)/dt [1/s]",
        title=f"(c) sampled controller, dt = {control_dt:g} s",
    )
    axes[2].legend()

    errors = np.asarray(
        payload_mass_errors if payload_mass_errors is not None else np.linspace(-1, 1, 21), float
    )
    e1s, efs = [], []
    for error in errors:
        w1, w2 = wrong_payload_forces(max(error, 0.0), max(-error, 0.0), leader_share, (gravity,))
        offset = payload_offset(loop.kp, loop.kf, loop.ks, w1, w2)
        e1s.append(float(offset.e1[0]))
        efs.append(float(offset.ef[0]))
    axes[3].plot(errors, np.asarray(e1s) * 1e3, color="C0", label="e1 [mm]")
    axes[3].plot(errors, efs, color="C3", label="e_f [N]")
    axes[3].set(
        xlabel="payload mass error m − m̂ [kg]", ylabel="steady error", title="(d) wrong payload"
    )
    axes[3].legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(Path(path), dpi=120)
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tandem.stability",
        description="Print the margins of the 1-D point model as JSON (and draw them).",
    )
    parser.add_argument("--mass-leader", type=float, default=2.0)
    parser.add_argument("--mass-follower", type=float, default=3.0)
    parser.add_argument("--kp", type=float, default=100.0)
    parser.add_argument("--kv", type=float, default=20.0)
    parser.add_argument("--kf", type=float, default=0.5)
    parser.add_argument("--ks", type=float, default=1000.0)
    parser.add_argument("--follower-damping", type=float, default=0.0)
    parser.add_argument("--control-dt", type=float, default=0.001)
    parser.add_argument("--payload-mass-error", type=float, default=0.5)
    parser.add_argument("--plot", type=Path, default=None, help="write the figure to this PNG")
    args = parser.parse_args(argv)
    loop = LinearLoop(
        args.mass_leader,
        args.mass_follower,
        args.kp,
        args.kv,
        args.kf,
        args.ks,
        args.follower_damping,
    )
    print(
        json.dumps(
            margins(loop, control_dt=args.control_dt, payload_mass_error=args.payload_mass_error),
            indent=2,
        )
    )
    if args.plot is not None:
        plot_limits(loop, args.plot, control_dt=args.control_dt)
    return 0
