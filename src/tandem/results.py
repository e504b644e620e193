"""A run's results: the sampled time series, a summary with the certificate, save/load.

A :class:`Results` holds flat named columns (as in ``timeseries.csv``) and a JSON-able
summary (as in ``summary.json``). It is built by the engine's runner
(:func:`tandem.sim.run_scenario`) and read back with :meth:`Results.load`. Figures are
drawn by :mod:`tandem.plots` (:meth:`Results.plot`).

Columns (``i`` indexes the task dimensions from 0, ``j`` the joints):

========================  ==========================================================
``t``                     sample time [s]
``V``                     eq 14 [J]
``Vdot``                  numeric dV/dt along the samples [W]
``Vdot_pred``             eq 20 plus the extra dissipation terms [W]
``V_pred``                ``V(0) + ∫ Vdot_pred dt``: V as eq 20 predicts it [J]
``x1_i``, ``x2_i``        leader / follower end-effector positions [m]
``v1_i``, ``v2_i``        their velocities [m/s]
``Fc_i``                  the sensor force ``k_s(x2 − x1 − L)`` [N], tension positive
``Fc_read_i``             the reading the follower used (only with a sensor delay)
``e1_i``, ``e2_i``        position errors of eqs 9, 10 [m] (x2d from eq 16)
``ef_i``                  force error ``F_c − F_d`` of eq 11 [N]
``f1_i``, ``f2_i``        commands of the point model: operational-space forces [N]
``q1_j``, ``q2_j``        joint angles of real arms [rad]
``tau1_j``, ``tau2_j``    their joint torques [N·m]
========================  ==========================================================
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.errors import ResultsError

__all__ = ["SUMMARY_FILE", "TIMESERIES_FILE", "Results", "unwritable", "write_atomically"]

TIMESERIES_FILE = "timeseries.csv"
SUMMARY_FILE = "summary.json"


def _json_value(value: Any) -> Any:
    """``value`` with numpy types turned into Python ones and non-finite floats into None."""
    if isinstance(value, Mapping):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_value(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_value(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        return number if math.isfinite(number) else None
    return value


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def unwritable(directory: str | Path) -> str | None:
    """Why results cannot be written to ``directory``, or None when they can."""
    target = Path(directory)
    if target.exists() and not target.is_dir():
        return "exists and is not a folder"
    parent = target
    while not parent.exists():  # the nearest folder that exists must take new entries
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a folder"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{parent} is not writable"
    return None


def write_atomically(directory: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp)`` on a fresh temporary folder, then move its files to ``directory``.

    A writer that fails leaves ``directory`` as it was. A new ``directory`` appears in one
    rename; into an existing one each file is moved with an atomic replace.

    Raises:
        ResultsError: the folder cannot be created or written.
    """
    target = Path(directory)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists() and not target.is_dir():
            raise ResultsError(f"{target} exists and is not a directory")
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes 0700; the results are for everyone
    except OSError as exc:
        raise ResultsError(f"cannot write results to {target}: {exc}") from exc
    try:
        writer(tmp)
        if not target.exists():
            tmp.rename(target)
            return target
        for item in tmp.iterdir():
            os.replace(item, target / item.name)
    except OSError as exc:
        raise ResultsError(f"cannot write results to {target}: {exc}") from exc
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return target


@dataclass
class Results:
    """The results of one run.

    Attributes:
        columns: the time series, one 1-D array per column name (see the module docstring).
        summary: the verdict and its numbers: at least ``passed``, ``V0``, ``V_final``,
            ``max_Vdot``, ``final_position_error`` [m] and ``final_force_error`` [N], plus
            the certificate's fields, the failures and the scenario's description.
    """

    columns: dict[str, FloatArray]
    summary: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.summary = _json_value(self.summary)
        self.columns = {name: np.asarray(col, dtype=float) for name, col in self.columns.items()}
        lengths = {name: np.asarray(col).shape for name, col in self.columns.items()}
        if "t" not in self.columns:
            raise ResultsError("results need a time column 't'")
        bad = {name: shape for name, shape in lengths.items() if shape != lengths["t"]}
        if bad or len(lengths["t"]) != 1:
            raise ResultsError(
                f"every column must be 1-D with the length of 't'; got {bad or lengths}"
            )

    # --- access --------------------------------------------------------------------------

    @property
    def passed(self) -> bool:
        """The certificate's verdict."""
        return bool(self.summary.get("passed", False))

    @property
    def t(self) -> FloatArray:
        """Sample times [s]."""
        return self.columns["t"]

    def __getitem__(self, name: str) -> FloatArray:
        """One column, e.g. ``results["V"]``."""
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; the columns are {list(self.columns)}") from None

    def has(self, prefix: str) -> bool:
        """Whether the vector ``prefix`` (e.g. ``"q1"``) has columns."""
        return f"{prefix}_0" in self.columns

    def vector(self, prefix: str) -> FloatArray:
        """The columns ``prefix_0, prefix_1, …`` stacked as a (samples, n) array."""
        cols: list[FloatArray] = []
        while f"{prefix}_{len(cols)}" in self.columns:
            cols.append(self.columns[f"{prefix}_{len(cols)}"])
        if not cols:
            raise KeyError(f"no columns {prefix}_0, …; the columns are {list(self.columns)}")
        return np.stack(cols, axis=1)

    # --- files ---------------------------------------------------------------------------

    def write(self, directory: str | Path) -> None:
        """Write ``timeseries.csv`` and ``summary.json`` into an existing folder (not atomic;
        see :meth:`save`)."""
        folder = Path(directory)
        names = list(self.columns)
        table = np.column_stack([self.columns[name] for name in names])
        np.savetxt(
            folder / TIMESERIES_FILE, table, delimiter=",", header=",".join(names),
            comments="", fmt="%.17g",
        )  # fmt: skip
        text = json.dumps(_json_value(self.summary), indent=2, allow_nan=False)
        (folder / SUMMARY_FILE).write_text(text + "\n", encoding="utf-8")

    def save(self, directory: str | Path, *, figures: bool = False) -> Path:
        """Write the results (and the figures, if asked) into ``directory`` atomically.

        Returns the folder. Raises :class:`ResultsError` when it cannot be written.
        """

        def writer(folder: Path) -> None:
            self.write(folder)
            if figures:
                self.plot(folder)

        return write_atomically(directory, writer)

    @classmethod
    def load(cls, directory: str | Path) -> Results:
        """Read results written by :meth:`save`. Raises :class:`ResultsError`."""
        folder = Path(directory)
        try:
            summary = json.loads((folder / SUMMARY_FILE).read_text(encoding="utf-8"))
            with (folder / TIMESERIES_FILE).open(encoding="utf-8") as handle:
                names = handle.readline().strip().split(",")
                table = np.loadtxt(handle, delimiter=",", ndmin=2)
        except (OSError, ValueError) as exc:
            raise ResultsError(f"cannot read results from {folder}: {exc}") from exc
        if table.shape[1] != len(names):
            raise ResultsError(
                f"{folder / TIMESERIES_FILE}: {len(names)} column names, {table.shape[1]} columns"
            )
        return cls({name: table[:, k].copy() for k, name in enumerate(names)}, summary)

    # --- figures -------------------------------------------------------------------------

    def plot(self, directory: str | Path | None = None) -> list[Path] | Any:
        """The figures (:mod:`tandem.plots`): written as PNGs into ``directory`` (returns
        their paths), or, without a folder, returned as matplotlib figures."""
        from tandem import plots

        if directory is None:
            return plots.figures(self)
        return plots.save_figures(self, directory)
