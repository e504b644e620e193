"""A run's results: the sampled time series, a summary with the certificate, save/load.

A :class:`Results` holds one labelled array per signal (``V`` over the samples, ``x1``
as samples × task dimensions, ...) and a JSON-able summary (as in ``summary.json``).
The arrays become the flat columns of ``timeseries.csv`` only when written. Results are
built by the engine's runner (:func:`tandem.sim.run_scenario`) and read back with
:meth:`Results.load`. They are data: figures are drawn by :mod:`tandem.present.plots`, which
:meth:`Results.plot` calls.

Signals and their CSV columns (``i`` indexes the task dimensions from 0, ``j`` the
joints; a vector signal ``x1`` is written as the columns ``x1_0, x1_1, …``):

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
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import FloatArray, shown
from tandem.errors import ResultsError
from tandem.results.arguments import as_folder, as_mapping, check_recording, digit_count
from tandem.results.columns import (
    check_label,
    checked_files,
    column,
    labels_of,
    signal,
    split_label,
)
from tandem.results.folder import (
    FIGURES_DIR,
    INCOMPLETE_FILE,
    SCENE_FILE,
    SUMMARY_FILE,
    TIMESERIES_FILE,
    write_atomically,
)
from tandem.results.reading import (
    MAX_SUMMARY_BYTES,
    MAX_TIMESERIES_BYTES,
    json_object,
    one_line,
    opened,
)
from tandem.results.summary import Summary, model_for, parse_summary
from tandem.results.summary import units as summary_units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["CSV_DIGITS", "EXACT_PREFIXES", "Recording", "Results", "json_value"]

CSV_DIGITS = 10
"""Significant digits of the numbers in ``timeseries.csv``."""
ARM_VECTORS = ("shares",)
"""Signals that are one column per arm already, from arm 0 (see :meth:`Results.per_arm`)."""
EXACT_PREFIXES = ("tau",)
"""Signals written with 17 digits (exactly): the joint torques, the input a replay of
the run through ``scene.xml`` needs bit for bit."""


def json_value(value: object) -> Any:
    """``value`` with numpy types turned into Python ones and non-finite floats into None
    (what ``summary.json`` holds)."""
    if isinstance(value, Mapping):
        return {str(k): json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_value(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_value(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        return number if math.isfinite(number) else None
    if value is None or isinstance(value, str | int):
        return value
    raise ResultsError(
        f"a summary holds numbers, strings, booleans, None, lists and mappings of them, "
        f"got {shown(value, 60)} ({type(value).__name__})"
    )


@dataclass(frozen=True)
class Recording:
    """What a video of the run is drawn from (a MuJoCo carry): the compiled model, the
    logged ``qpos`` of each frame and the frame rate [1/s]. Kept in memory only."""

    model: object
    frames: Sequence[FloatArray]
    fps: float

    def __post_init__(self) -> None:
        check_recording(self.model, self.frames, self.fps)


class Results:
    """The results of one run: labelled arrays per signal, and a summary.

    Each signal is one array over the samples: ``(T,)`` for a scalar such as ``V``, or
    ``(T, n)`` for a vector such as ``x1``. Its labels are its CSV column names
    (``x1_0, x1_1, …``, see the module docstring); the arrays are flattened to columns
    only when written (:meth:`write`) and stacked back when read (:meth:`load`).

    Build one from flat columns, ``Results(columns, summary)`` (columns ``p_0, p_1, …``
    with consecutive indices from 0 become the vector ``p``), or from arrays,
    :meth:`from_signals`.

    Attributes:
        signals: the arrays by signal name, ``"t"`` (the sample times [s]) first.
        labels: the CSV column names of each signal.
        summary: the verdict and its numbers, the keys of ``summary.json`` (see
            ``docs/summary.md``): at least ``passed`` and ``failures``.
        files: text files of the run written beside the CSV, by name (a MuJoCo run's
            ``scene.xml``, the scene as run).
        recording: what a video is drawn from (a MuJoCo run), or None; not written.
    """

    signals: dict[str, FloatArray]
    labels: dict[str, tuple[str, ...]]
    summary: dict[str, Any]
    files: dict[str, str]
    recording: Recording | None

    def __init__(
        self,
        columns: Mapping[str, ArrayLike],
        summary: Mapping[str, Any] | None = None,
        *,
        files: Mapping[str, str] | None = None,
        recording: Recording | None = None,
    ) -> None:
        signals: dict[str, ArrayLike] = {}
        grouped: set[str] = set()
        for name in as_mapping(columns, "columns"):
            check_label(name)
            if name in grouped:
                continue
            prefix, index = split_label(name)
            if prefix is None or index != 0 or prefix in columns or prefix == "t":
                signals[name] = columns[name]
                continue
            labels: list[str] = []
            while f"{prefix}_{len(labels)}" in columns:
                labels.append(f"{prefix}_{len(labels)}")
            parts = [column(columns[label], label) for label in labels]
            if len({part.shape for part in parts}) != 1:
                raise ResultsError(f"the columns {labels} must have one length, the length of 't'")
            signals[prefix] = np.stack(parts, axis=1)
            grouped.update(labels)
        self._set(signals, summary, files, recording)

    @classmethod
    def from_signals(
        cls,
        signals: Mapping[str, ArrayLike],
        summary: Mapping[str, Any] | None = None,
        *,
        files: Mapping[str, str] | None = None,
        recording: Recording | None = None,
    ) -> Results:
        """Results from arrays: ``"t"`` (T,) [s] and each signal ``(T,)`` or ``(T, n)``."""
        results = cls.__new__(cls)
        results._set(signals, summary, files, recording)
        return results

    def _set(
        self,
        signals: Mapping[str, ArrayLike],
        summary: Mapping[str, Any] | None,
        files: Mapping[str, str] | None,
        recording: Recording | None,
    ) -> None:
        if "t" not in as_mapping(signals, "signals"):
            raise ResultsError("results need a time signal 't'")
        arrays = {"t": column(signals["t"], "t")}
        for name, value in signals.items():
            if name != "t":
                arrays[name] = signal(value, name, arrays["t"].shape[0])
        labels = {name: labels_of(name, array) for name, array in arrays.items()}
        flat = [label for names in labels.values() for label in names]
        repeated = sorted(label for label, n in Counter(flat).items() if n > 1)
        if repeated:
            raise ResultsError(f"two signals would write the same CSV columns {repeated}")
        for label in flat:
            check_label(label)
        if summary is not None and not isinstance(summary, Mapping):
            raise ResultsError(f"summary must be a mapping (a dict), got {shown(summary, 60)}")
        self.signals, self.labels = arrays, labels
        self.summary = json_value(dict(summary or {}))
        self.files = checked_files(None if files is None else as_mapping(files, "files"))
        if recording is not None and not isinstance(recording, Recording):
            raise ResultsError(f"recording must be a Recording, got {shown(recording, 60)}")
        self.recording = recording

    def __repr__(self) -> str:
        shapes = ", ".join(f"{name}{array.shape}" for name, array in self.signals.items())
        return f"Results({shapes}; passed={self.passed})"

    # --- access --------------------------------------------------------------------------

    @property
    def passed(self) -> bool:
        """The certificate's verdict."""
        return bool(self.summary.get("passed", False))

    @property
    def typed_summary(self) -> Summary:
        """:attr:`summary` validated as its engine's model (:mod:`tandem.results.summary`:
        a field per key of docs/summary.md, with its unit). Raises ResultsError."""
        return parse_summary(self.summary)

    @property
    def units(self) -> dict[str, str]:
        """Each summary key (nested ones dotted) → its unit, from its engine's typed model
        ('' for what is not a number; empty for a summary of no engine)."""
        try:
            return summary_units(model_for(self.summary))
        except ResultsError:
            return {}

    @property
    def t(self) -> FloatArray:
        """Sample times [s]."""
        return self.signals["t"]

    @property
    def columns(self) -> dict[str, FloatArray]:
        """The flat columns of ``timeseries.csv``, in order (views into the signals)."""
        out: dict[str, FloatArray] = {}
        for name, array in self.signals.items():
            if array.ndim == 1:
                out[name] = array
            else:
                out.update(zip(self.labels[name], array.T, strict=True))
        return out

    def __getitem__(self, name: str) -> FloatArray:
        """A signal (``results["V"]``, ``results["x1"]`` (T, n)) or one CSV column
        (``results["x1_0"]``)."""
        if not isinstance(name, str):
            raise KeyError(f"a signal's or column's name is a string, got {shown(name, 60)}")
        if name in self.signals:
            return self.signals[name]
        prefix, index = split_label(name)
        vector = self.signals.get(prefix or "")
        if vector is not None and vector.ndim == 2 and index < vector.shape[1]:
            return vector[:, index]
        raise KeyError(f"no signal or column {name!r}; the signals are {list(self.signals)}")

    def has(self, prefix: str) -> bool:
        """Whether the vector signal ``prefix`` (e.g. ``"q1"``) is there."""
        return isinstance(prefix, str) and prefix in self.signals and self.signals[prefix].ndim == 2

    def vector(self, prefix: str) -> FloatArray:
        """The vector signal ``prefix`` as a (samples, n) array."""
        if not self.has(prefix):
            raise KeyError(
                f"no vector signal {prefix!r}; the vector signals are "
                f"{[name for name, array in self.signals.items() if array.ndim == 2]}"
            )
        return self.signals[prefix]

    def per_arm(self, name: str) -> FloatArray:
        """Signal ``name`` of every arm, stacked as ``(samples, arms, ...)`` with the arms
        in code order (0 = the leader, as everywhere in code).

        The CSV names each arm's signal from 1, as the paper numbers the arms (``F1``,
        ``tau2``; ``theta_1``, ``V_spring3`` in an N-arm run); a share vector is already
        one signal over the arms (``shares``: columns ``shares_0, shares_1, …``). This reads
        either form. Raises KeyError when no arm has the signal."""
        if name in ARM_VECTORS and self.has(name):
            return self.signals[name]
        for form in ("{}{}", "{}_{}"):
            arms: list[FloatArray] = []
            while form.format(name, len(arms) + 1) in self.signals:
                arms.append(self.signals[form.format(name, len(arms) + 1)])
            if arms:
                return np.stack(arms, axis=1)
        raise KeyError(f"no arm has the signal {name!r}; the signals are {list(self.signals)}")

    # --- files ---------------------------------------------------------------------------

    def write(self, directory: str | Path, *, digits: int = CSV_DIGITS) -> None:
        """Write ``timeseries.csv``, the :attr:`files`, then ``summary.json``, into an
        existing folder (not atomic; see :meth:`save`).

        Numbers get ``digits`` significant digits (at most 17, which is exact), except the
        signals of :data:`EXACT_PREFIXES` (the joint torques), which are always exact.
        """
        digits, folder = digit_count(digits), as_folder(directory)
        columns = self.columns
        table = np.column_stack(list(columns.values())) if columns else np.zeros((0, 0))
        formats = [
            "%.17g" if name.startswith(EXACT_PREFIXES) else f"%.{digits}g" for name in columns
        ]
        np.savetxt(
            folder / TIMESERIES_FILE, table, delimiter=",", header=",".join(columns),
            comments="", fmt=formats or "%.17g", encoding="utf-8",
        )  # fmt: skip
        for name, text in self.files.items():
            (folder / name).write_text(text, encoding="utf-8")
        text = json.dumps(json_value(self.summary), indent=2, allow_nan=False)
        (folder / SUMMARY_FILE).write_text(text + "\n", encoding="utf-8")

    def save(
        self,
        directory: str | Path,
        *,
        figures: bool = False,
        video: bool = False,
        digits: int = CSV_DIGITS,
    ) -> Path:
        """Write the results (and, if asked, the figures into ``figures/`` and the video of
        :attr:`recording`, named in the summary's ``video``) into ``directory`` atomically,
        ``summary.json`` last (:func:`write_atomically`).

        Returns the folder. Raises :class:`ResultsError` when it cannot be written.
        """

        def writer(folder: Path) -> None:
            if figures:
                (folder / FIGURES_DIR).mkdir()
                self.plot(folder / FIGURES_DIR)
            if video and self.recording is not None and self.recording.frames:
                self.summary["video"] = self.write_video(folder).name
            self.write(folder, digits=digits)

        digit_count(digits)
        return write_atomically(as_folder(directory), writer)

    def every(self, stride: int) -> Results:
        """These results with every ``stride``-th sample (the last one always kept), for a
        smaller ``timeseries.csv``; the summary is the full run's."""
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
            raise ResultsError(f"stride must be a whole number ≥ 1, got {shown(stride)}")
        rows = np.arange(0, self.t.shape[0], min(stride, self.t.shape[0] or 1))
        if self.t.shape[0] and rows[-1] != self.t.shape[0] - 1:
            rows = np.append(rows, self.t.shape[0] - 1)
        return Results.from_signals(
            {name: array[rows] for name, array in self.signals.items()},
            self.summary,
            files=self.files,
            recording=self.recording,
        )

    @classmethod
    def load(cls, directory: str | Path) -> Results:
        """Read the results of a folder that :meth:`save` or ``tandem simulate`` wrote (with
        its ``scene.xml``, if any). Raises :class:`ResultsError`, also for a folder marked
        incomplete (a run that failed or was interrupted while it was written)."""
        folder = as_folder(directory)
        if (folder / INCOMPLETE_FILE).exists():
            raise ResultsError(
                f"{folder} is marked incomplete ({INCOMPLETE_FILE}): its run did not finish"
            )
        summary = json_object(folder / SUMMARY_FILE)
        path = folder / TIMESERIES_FILE
        try:
            with opened(path, MAX_TIMESERIES_BYTES) as handle:
                names = handle.readline().rstrip("\r\n").split(",")
                with warnings.catch_warnings():  # no rows: an empty table, not a warning
                    warnings.simplefilter("ignore", UserWarning)
                    table = np.loadtxt(handle, delimiter=",", ndmin=2, comments=None)
        except (OSError, ValueError, MemoryError) as exc:
            raise ResultsError(f"{path}: cannot read it: {one_line(exc)}") from None
        if table.size == 0:
            table = np.zeros((0, len(names)))
        if table.shape[1] != len(names):
            raise ResultsError(f"{path}: {len(names)} column names, {table.shape[1]} columns")
        if len(set(names)) != len(names):
            twice = sorted(name for name, n in Counter(names).items() if n > 1)
            raise ResultsError(f"{path}: the columns {shown(twice, 60)} appear more than once")
        files = {}
        if (folder / SCENE_FILE).is_file():
            try:
                with opened(folder / SCENE_FILE, MAX_SUMMARY_BYTES) as handle:
                    files[SCENE_FILE] = handle.read()
            except (OSError, ValueError) as exc:
                raise ResultsError(
                    f"{folder / SCENE_FILE}: cannot read it: {one_line(exc)}"
                ) from None
        columns = {name: table[:, k].copy() for k, name in enumerate(names)}
        return cls(columns, summary, files=files)

    # --- figures -------------------------------------------------------------------------

    def plot(self, directory: str | Path | None = None) -> list[Path] | dict[str, Figure]:
        """The run's figures (drawn by :mod:`tandem.present.figures`, which picks them by
        the signals): written as PNGs into ``directory`` (returns their paths), or, without
        a folder, returned as matplotlib figures by name. Raises ResultsError for results
        that no figure draws."""
        from tandem.present import figures  # drawing is imported only when asked for

        if directory is None:
            return figures.figures(self)
        return figures.save_figures(self, as_folder(directory))

    def write_video(self, directory: str | Path, *, deadline: float = math.inf) -> Path:
        """Render :attr:`recording` into ``directory`` (``video.mp4``, or ``video.gif``
        without an encoder) and return its path. Raises ResultsError without one, and
        :class:`~tandem.errors.OutOfTimeError` past ``deadline`` (``time.perf_counter()``)."""
        if self.recording is None or not self.recording.frames:
            raise ResultsError("these results hold no recording to make a video of")
        from tandem.present.video import write_video

        rec = self.recording
        return write_video(rec.model, rec.frames, Path(directory), rec.fps, deadline=deadline)
