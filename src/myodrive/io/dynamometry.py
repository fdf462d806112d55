"""Loader for the elderly isometric dynamometry workbooks (Silva et al. 2024, CC0 1.0).

D. A. Silva et al., "Electromyography and dynamometry in the prediction of risk of falls
in the elderly using machine learning tools", Biomed. Signal Process. Control 88 (2024)
105635, doi:10.1016/j.bspc.2023.105635.

One workbook per subject (``ID k.xlsx``, no header rows). Sheet ``DNM`` holds the load-cell
force of the four trials (columns VL, BF, TA, GL); sheets ``EMG_VL``, ``EMG_BF``,
``EMG_TA``, ``EMG_LG`` hold the four EMG channels (VL, BF, TA, GL) recorded during that
trial, synchronised with the force, at 2000 Hz (EMG System SAS1000 V8, 20-500 Hz,
12 bit; load cell 200 kgf range).

Units are *not stated* by the authors. myodrive labels force ``kgf`` and EMG ``uV``: an
inference from the magnitudes (forces of 2-30 fit kgf for a 200 kgf cell; EMG of a few
hundred fits microvolts at the electrode) recorded in ``metadata["units_inferred"]``.

Trials shorter than others are padded with NaN by the authors; the loader keeps the
padding visible (NaN, ``missing_allowed``) and reports the valid length of every channel
in ``metadata["valid_samples"]``; ``trim_missing=True`` cuts each trial to the samples
where every channel is valid and records what was cut.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from myodrive.errors import FileFormatError
from myodrive.io._common import existing_file
from myodrive.recording import Recording

RATE_HZ = 2000.0
SOURCE = "Silva et al. 2024, doi:10.1016/j.bspc.2023.105635, CC0 1.0"
EMG_LABELS = ("VL", "BF", "TA", "GL")
TRIALS = {
    # trial name: (EMG sheet, force column, task as the authors describe it)
    "VL": ("EMG_VL", 0, "seated, knee at 90 deg, strap at the ankle: knee extension hold 10 s"),
    "BF": ("EMG_BF", 1, "seated, load cell in front: knee flexion hold 10 s"),
    "TA": ("EMG_TA", 2, "supine: ankle dorsiflexion hold 10 s"),
    "GL": ("EMG_LG", 3, "supine: ankle plantar flexion hold 10 s"),
}
UNITS_INFERRED = (
    "units not stated by the authors; force read as kgf (magnitudes fit a 200 kgf load "
    "cell), EMG read as uV (magnitudes fit microvolts)"
)


def looks_like_dynamometry(path: Path) -> bool:
    """True when the workbook has the ``DNM`` sheet of this data set."""
    try:
        return "DNM" in pd.ExcelFile(path).sheet_names
    except (ValueError, OSError):
        return False


def _sheet(book: dict[str, pd.DataFrame], name: str, path: Path) -> np.ndarray:
    if name not in book:
        raise FileFormatError(path, f"sheet {name!r} is missing; found {sorted(book)}")
    try:
        values: np.ndarray = book[name].to_numpy(dtype=np.float64)
    except (ValueError, TypeError) as exc:
        raise FileFormatError(path, f"sheet {name!r} holds non-numeric cells ({exc})") from exc
    if values.ndim != 2 or values.shape[1] != 4 or values.shape[0] == 0:
        raise FileFormatError(path, f"sheet {name!r} has shape {values.shape}, expected (n, 4)")
    return values


def _pad(values: np.ndarray, length: int) -> np.ndarray:
    missing = length - values.shape[0]
    if missing == 0:
        return values
    widths = ((0, missing),) + ((0, 0),) * (values.ndim - 1)
    return np.pad(values, widths, constant_values=np.nan)


def _valid_length(column: np.ndarray) -> int:
    finite = np.flatnonzero(~np.isnan(column))
    return int(finite[-1] + 1) if finite.size else 0


def load_dynamometry_workbook(path: str | Path, *, trim_missing: bool = False) -> list[Recording]:
    """Read one subject's workbook into one Recording per trial (VL, BF, TA, GL).

    Each Recording holds ``force`` [kgf] and the EMG channels VL, BF, TA, GL [uV] at
    2000 Hz, named by the trial.

    Raises
    ------
    FileFormatError
        Not an xlsx workbook, a sheet missing or of the wrong shape, non-numeric cells,
        or NaN inside (not at the end of) a channel.

    Notes
    -----
    A sheet shorter than the others (its last rows empty) is padded with NaN to the same
    length: the padding is then visible in ``nan_counts`` and ``metadata["valid_samples"]``.
    """
    file = existing_file(path)
    try:
        book = pd.read_excel(file, sheet_name=None, header=None)
    except (ValueError, OSError, KeyError) as exc:
        raise FileFormatError(file, f"not a readable xlsx workbook ({exc})") from exc
    force = _sheet(book, "DNM", file)
    subject = file.stem
    recordings = []
    for trial, (sheet, column, task) in TRIALS.items():
        emg = _sheet(book, sheet, file)
        # Empty cells at the end of a sheet are NaN padding; the spreadsheet reader drops
        # trailing rows that are empty throughout, so pad every sheet back to one length.
        length = max(force.shape[0], emg.shape[0])
        data = np.vstack([_pad(force[:, column], length), _pad(emg, length).T])
        labels = ("force", *EMG_LABELS)
        valid = {label: _valid_length(row) for label, row in zip(labels, data, strict=True)}
        for label, row in zip(labels, data, strict=True):
            if np.isnan(row[: valid[label]]).any():
                raise FileFormatError(file, f"trial {trial}, {label}: NaN inside the trial")
        metadata: dict[str, object] = {
            "source": SOURCE,
            "subject": subject,
            "trial": trial,
            "task": task,
            "units_inferred": UNITS_INFERRED,
            "valid_samples": valid,
        }
        common = min(valid.values())
        if trim_missing and common < data.shape[1]:
            metadata["trimmed_padding_samples"] = int(data.shape[1] - common)
            data = data[:, :common]
        recordings.append(
            Recording(
                data=data,
                fs=RATE_HZ,
                labels=labels,
                units=("kgf", "uV", "uV", "uV", "uV"),
                name=trial,
                metadata=metadata,
                missing_allowed=bool(np.isnan(data).any()),
            )
        )
    return recordings


def read_demographics(path: str | Path) -> list[dict[str, float | str]]:
    """``Demographics.xlsx``: age [years], weight [kg], height [cm], Berg balance score.

    Row k (1-based) belongs to workbook ``ID k.xlsx``.
    """
    file = existing_file(path)
    table = pd.read_excel(file, header=0)
    expected = ["Age", "Weight", "Height", "BBS Score"]
    if list(table.columns) != expected:
        raise FileFormatError(file, f"columns {list(table.columns)}, expected {expected}")
    return [
        {
            "subject": f"ID {i + 1}",
            "age_years": float(r[0]),
            "weight_kg": float(r[1]),
            "height_cm": float(r[2]),
            "berg_balance_score": float(r[3]),
        }
        for i, r in enumerate(table.to_numpy(dtype=np.float64))
    ]
