"""Figures of a fitting run rebuilt from its saved files alone (``evaluations.csv``,
``trajectories.h5``): the search trace with restarts (Fig. 5a / 6a), animal vs robot for
the first and best parameters (Fig. 5b / 6b), the transform's signals (Fig. 4) and the
depressor's duty against its EMG (Fig. 7)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from myodrive.errors import FileFormatError
from myodrive.insect import figures
from myodrive.insect.data import InsectData
from myodrive.insect.plant import Evaluation


def _read_errors(path: Path) -> tuple[list[float], list[str]]:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    at_error, at_phase = header.index("error_deg2"), header.index("phase")
    errors, phases = [], []
    for line in lines[1:]:
        cells = line.split(",")
        if len(cells) == len(header):
            errors.append(float(cells[at_error]))
            phases.append(cells[at_phase])
    return errors, phases


def write_report(run: Path) -> list[Path]:
    """Write the run's figures into ``run``; returns their paths."""
    log, traces = run / "evaluations.csv", run / "trajectories.h5"
    for needed in (log, traces):
        if not needed.exists():
            raise FileNotFoundError(f"{needed}: missing; is {run} a finished fitting run?")
    errors, phases = _read_errors(log)
    summary_path = run / "summary.json"
    restarts = (
        json.loads(summary_path.read_text()).get("restarts_at", []) if summary_path.exists() else []
    )
    try:
        with h5py.File(traces, "r") as handle:
            rate = float(handle.attrs["control_rate_hz"])
            reference_name = str(handle.attrs["reference"])
            emg = handle["emg_mV"][()]
            reference = handle["reference_deg"][()]
            fields = {
                name: np.vstack([handle["first"][name][()], handle["best"][name][()]])
                for name in handle["best"]
            }
    except (OSError, KeyError) as exc:
        raise FileFormatError(traces, f"unreadable trajectories ({exc})") from exc
    data = InsectData.from_arrays(emg, reference, rate)
    evaluation = Evaluation(
        errors=np.zeros(2), rms_deg=np.zeros(2), n_samples=reference.size, trajectories=fields
    )
    written = [
        figures.figure_search(
            errors,
            run / "search.png",
            restarts,
            f"{reference_name} reference: every evaluation "
            f"({phases.count('search')} in the search)",
        ),
        figures.figure_angles(
            data,
            reference,
            {
                "robot, first": fields["angle_measured_deg"][0],
                "robot, best": fields["angle_measured_deg"][1],
            },
            run / "angles.png",
            f"animal vs robot, {reference_name} reference",
        ),
        figures.figure_transform(data, evaluation, reference, run / "transform.png", index=1),
        figures.figure_duty(data, evaluation, reference, run / "duty_vs_emg.png", index=1),
    ]
    return written
