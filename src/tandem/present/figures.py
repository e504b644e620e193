"""The figures of any run's :class:`~tandem.results.Results`, chosen by what it holds.

A MuJoCo carry (its ``grasp_closed`` signal) gets :mod:`tandem.present.carry`'s figures
(and, with friction grasps, :mod:`tandem.present.slip`'s);
a ``paper`` run (``V_pred``, the certificate's bound) gets :mod:`tandem.present.plots`'s,
plus :mod:`tandem.present.team`'s when it has N arms. Results with neither have no
figures: :func:`figures` says which signals it looked for.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from tandem import _mpl
from tandem.errors import ResultsError
from tandem.present.carry import carry_figures
from tandem.present.plots import paper_figures
from tandem.present.slip import slip_figure
from tandem.present.team import team_figures

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from tandem.results import Results

__all__ = ["figures", "save_figures"]

DPI = 110


def figures(results: Results, *, headless: bool | None = None) -> dict[str, Figure]:
    """The run's figures by name (matplotlib Figures). Raises ResultsError for results
    that are neither a carry nor a ``paper`` run."""
    if "grasp_closed" in results.signals:
        ratio = results.summary.get("energy_ratio_optimal_vs_even")
        saving = float(ratio) if isinstance(ratio, int | float) else None
        out = carry_figures(results.columns, headless=headless, energy_ratio=saving)
        if "true_slip1" in results.signals:  # friction grasps: the slip and the margins
            out["slip"] = slip_figure(results.columns, headless=headless)
        return out
    if "V_pred" in results.signals:
        out = paper_figures(results, headless=headless)
        out.update(team_figures(results, headless=headless))
        return out
    raise ResultsError(
        "these results have no figures: a MuJoCo carry has the signal 'grasp_closed', a "
        f"paper run 'V_pred'; the signals are {sorted(results.signals)}"
    )


def save_figures(results: Results, directory: str | Path) -> list[Path]:
    """Write the run's figures as ``<name>.png`` into ``directory``; returns their paths."""
    plt = _mpl.pyplot(headless=True)
    folder = Path(directory)
    paths = []
    for name, fig in figures(results, headless=True).items():
        path = folder / f"{name}.png"
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        paths.append(path)
    return paths
