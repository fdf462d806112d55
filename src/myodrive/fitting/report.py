"""A finished fitting run read back from its files alone (``evaluations.csv``,
``trajectories.h5``, ``summary.json``), and the figure every run has: the error of every
evaluation with the best so far and the optimiser's restarts (the insect paper's Fig. 5a /
6a). An objective's own figures are drawn from the same :class:`RunRecord` (the insect's
and the knee gains' reports do so).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from myodrive.errors import FileFormatError
from myodrive.figure import subplots
from myodrive.fitting.protocol import LOG_FILE, SUMMARY_FILE, TRAJECTORIES_FILE
from myodrive.recording import FloatArray


@dataclass(frozen=True)
class RunRecord:
    """What a finished run saved.

    Attributes
    ----------
    errors, phases
        Error and phase of every intact line of the log, in order.
    error_name
        The error's column in the log (with its unit, e.g. ``error_deg2``).
    summary
        ``summary.json``.
    attrs, datasets
        The top-level attributes and datasets of ``trajectories.h5`` (the objective's).
    first, best
        Trajectories of the first and the best evaluation, name -> (ticks,).
    """

    errors: list[float]
    phases: list[str]
    error_name: str
    summary: dict[str, Any]
    attrs: dict[str, Any]
    datasets: dict[str, FloatArray]
    first: dict[str, FloatArray]
    best: dict[str, FloatArray]


def read_run(run: Path) -> RunRecord:
    """Read the files of the finished run in folder ``run``."""
    log, traces, summary_path = run / LOG_FILE, run / TRAJECTORIES_FILE, run / SUMMARY_FILE
    for needed in (log, traces, summary_path):
        if not needed.exists():
            raise FileNotFoundError(f"{needed}: missing; is {run} a finished fitting run?")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
        at_error = 3 + len(summary["params_best"])
    except (UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise FileFormatError(summary_path, f"not a run's summary ({exc})") from exc
    lines = log.read_text(encoding="utf-8", errors="replace").splitlines()
    header = lines[0].split(",") if lines else []
    if len(header) <= at_error or header[1] != "phase":
        raise FileFormatError(log, "not the evaluation log of this run's summary")
    errors, phases = [], []
    for line in lines[1:]:
        cells = line.split(",")
        if len(cells) == len(header):  # a line cut by a crash is left out
            errors.append(float(cells[at_error]))
            phases.append(cells[1])
    try:
        with h5py.File(traces, "r") as handle:
            attrs = dict(handle.attrs)
            datasets = {k: v[()] for k, v in handle.items() if isinstance(v, h5py.Dataset)}
            first, best = ({k: v[()] for k, v in handle[g].items()} for g in ("first", "best"))
    except (OSError, KeyError) as exc:
        raise FileFormatError(traces, f"unreadable trajectories ({exc})") from exc
    return RunRecord(errors, phases, header[at_error], summary, attrs, datasets, first, best)


def figure_search(
    errors: Sequence[float],
    out: Path,
    restarts: Sequence[int] = (),
    title: str = "search",
    ylabel: str = "error",
) -> Path:
    """Error of every evaluation and the best so far (log scale); restarts marked."""
    values = np.asarray(errors, dtype=float)
    fig, axis = subplots(figsize=(8, 4))
    axis.plot(np.arange(values.size), values, ".", ms=3, label="evaluation")
    axis.plot(np.arange(values.size), np.minimum.accumulate(values), lw=1.2, label="best so far")
    for r in restarts:
        axis.axvline(r, color="0.5", ls="--", lw=0.8)
    axis.set_yscale("log")
    axis.set_xlabel("evaluation")
    axis.set_ylabel(ylabel)
    axis.grid(alpha=0.3, which="both")
    axis.legend(fontsize=8)
    axis.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return out


def search_figure(record: RunRecord, out: Path, label: str = "", ylabel: str = "") -> Path:
    """:func:`figure_search` of a run, titled ``label: every evaluation (n in the
    search)``; the y label defaults to the log's error column."""
    count = record.phases.count("search")
    title = f"every evaluation ({count} in the search)"
    return figure_search(
        record.errors,
        out,
        record.summary.get("restarts_at", []),
        f"{label}: {title}" if label else title,
        ylabel or record.error_name,
    )


def write_report(run: Path) -> list[Path]:
    """The figure of any run (``search.png``) into ``run``; returns its path in a list."""
    return [search_figure(read_run(run), run / "search.png")]
