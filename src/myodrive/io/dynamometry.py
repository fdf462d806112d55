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

import warnings
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from myodrive.errors import FileFormatError
from myodrive.io._common import existing_file
from myodrive.io.labels import LabelMatcher, LabelWarning, matcher
from myodrive.recording import Recording

RATE_HZ = 2000.0
SOURCE = "Silva et al. 2024, doi:10.1016/j.bspc.2023.105635, CC0 1.0"
EMG_LABELS = ("VL", "BF", "TA", "GL")
FORCE = "force"
TRIALS = {
    # trial name: (force column in DNM, task as the authors describe it); the trial's EMG
    # sheet is the one whose name matches the trial's muscle (EMG_VL, ..., EMG_LG)
    "VL": (0, "seated, knee at 90 deg, strap at the ankle: knee extension hold 10 s"),
    "BF": (1, "seated, load cell in front: knee flexion hold 10 s"),
    "TA": (2, "supine: ankle dorsiflexion hold 10 s"),
    "GL": (3, "supine: ankle plantar flexion hold 10 s"),
}
UNITS_INFERRED = (
    "units not stated by the authors; force read as kgf (magnitudes fit a 200 kgf load "
    "cell), EMG read as uV (magnitudes fit microvolts)"
)
_MAX_UNZIPPED_BYTES = 2 * 1024**3  # a 2-channel-minute workbook unzips to a few MB


def _sheet_roles(names: list[str], labels: LabelMatcher, path: Path) -> dict[str, str]:
    """Canonical role (``force`` or a trial's muscle) -> the sheet's written name."""
    roles: dict[str, str] = {}
    for match in labels.match_all(names, [FORCE, *EMG_LABELS], source=path.name, warn=False):
        if match.canonical is None:
            warnings.warn(
                f"{path.name}: sheet {match.written!r} matches no trial; ignored",
                LabelWarning,
                stacklevel=3,
            )
            continue
        if match.how == "near":
            warnings.warn(
                f"{path.name}: sheet {match.written!r} read as the {match.canonical!r} sheet "
                f"(near {match.via!r})",
                LabelWarning,
                stacklevel=3,
            )
        roles[match.canonical] = match.written
    return roles


def _check_zip(path: Path) -> None:
    """Refuse what is not a zip archive, or one that would unzip to an absurd size,
    before the spreadsheet library sees it."""
    if not zipfile.is_zipfile(path):
        raise FileFormatError(path, "not an xlsx workbook (not a zip archive)")
    try:
        with zipfile.ZipFile(path) as archive:
            total = sum(info.file_size for info in archive.infolist())
    except (zipfile.BadZipFile, OSError, ValueError, NotImplementedError) as exc:
        # NotImplementedError: a zip feature or version the zipfile module does not read
        raise FileFormatError(path, f"not a readable xlsx workbook ({exc})") from exc
    if total > _MAX_UNZIPPED_BYTES:
        raise FileFormatError(path, f"the workbook declares {total} unzipped bytes: refused")


def _read_excel(path: Path, **options: Any) -> Any:
    """``pandas.read_excel`` on a file first checked by :func:`_check_zip`; every failure
    of the spreadsheet library becomes a :class:`FileFormatError`."""
    _check_zip(path)
    try:
        return pd.read_excel(path, **options)
    except Exception as exc:  # openpyxl and zipfile raise dozens of kinds on a bad file
        raise FileFormatError(
            path, f"not a readable xlsx workbook ({type(exc).__name__}: {exc})"
        ) from exc


def _read_book(path: Path) -> dict[str, pd.DataFrame]:
    book = _read_excel(path, sheet_name=None, header=None)
    return {str(name): frame for name, frame in book.items()}


def _sheet(frame: pd.DataFrame, name: str, path: Path) -> np.ndarray:
    try:
        values: np.ndarray = frame.to_numpy(dtype=np.float64)
    except (ValueError, TypeError) as exc:
        raise FileFormatError(path, f"sheet {name!r} holds non-numeric cells ({exc})") from exc
    if values.ndim == 2 and 0 < values.shape[1] < 4:
        # the spreadsheet reader drops trailing columns that are empty throughout: pad them
        # back, so an empty channel is reported as such by its trial
        values = np.pad(values, ((0, 0), (0, 4 - values.shape[1])), constant_values=np.nan)
    if values.ndim != 2 or values.shape[1] != 4 or values.shape[0] == 0:
        raise FileFormatError(
            path,
            f"sheet {name!r} has shape {values.shape}, expected (samples, 4) with no "
            "empty or extra column",
        )
    if np.isinf(values).any():
        raise FileFormatError(path, f"sheet {name!r} holds inf")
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


def load_dynamometry_workbook(
    path: str | Path,
    *,
    trim_missing: bool = False,
    aliases: Mapping[str, Iterable[str]] | str | Path | None = None,
) -> list[Recording]:
    """Read one subject's workbook into one Recording per trial (VL, BF, TA, GL).

    Each Recording holds ``force`` [kgf] and the EMG channels VL, BF, TA, GL [uV] at
    2000 Hz, named by the trial. Sheets are found by name with the rule of
    :mod:`myodrive.io.labels` (``"EMG_VL"``, ``"emg vl"``, ``"EMG-Vasto lateral"`` all
    give the VL trial; ``"DNM"``, ``"Force"`` the force sheet), in any order. A trial
    whose EMG sheet is missing, misnamed beyond recognition or malformed is left out with
    a :class:`~myodrive.io.labels.LabelWarning`, and named with its reason in every other
    trial's ``metadata["skipped_trials"]``: one bad sheet never blocks the rest.

    Parameters
    ----------
    path
        An ``ID k.xlsx`` workbook.
    trim_missing
        Cut each trial to the samples where every channel is valid.
    aliases
        Extra sheet-name aliases: a mapping canonical -> names (``force``, ``VL``, ...),
        or a TOML file.

    Raises
    ------
    FileFormatError
        Not an xlsx workbook, no force sheet, the force sheet malformed, or no trial
        readable (the reasons listed).

    Notes
    -----
    A sheet shorter than the others (its last rows empty) is padded with NaN to the same
    length: the padding is then visible in ``nan_counts`` and ``metadata["valid_samples"]``.
    NaN inside a channel, or a channel with no sample at all (a column moved or emptied),
    makes its trial unreadable.
    """
    file = existing_file(path)
    book = _read_book(file)
    roles = _sheet_roles(list(book), matcher(aliases), file)
    if FORCE not in roles:
        raise FileFormatError(
            file, f"no force sheet ('DNM') among the sheets {list(book)}; add an alias for it"
        )
    force = _sheet(book[roles[FORCE]], roles[FORCE], file)
    recordings, skipped = [], {}
    for trial, (column, task) in TRIALS.items():
        try:
            if trial not in roles:
                raise FileFormatError(file, f"no EMG sheet for the {trial} trial")
            recordings.append(
                _trial(file, trial, task, force[:, column], book[roles[trial]], roles[trial])
            )
        except FileFormatError as exc:
            skipped[trial] = exc.problem
            warnings.warn(f"{exc}; trial {trial} skipped", LabelWarning, stacklevel=2)
    if not recordings:
        raise FileFormatError(file, f"no readable trial: {skipped}")
    result = []
    for rec in recordings:
        metadata = {**rec.metadata, "sheets": dict(roles), "skipped_trials": skipped}
        common = min(metadata["valid_samples"].values())
        data = rec.data
        if trim_missing and common < data.shape[1]:
            metadata["trimmed_padding_samples"] = int(data.shape[1] - common)
            data = data[:, :common]
        result.append(rec.replace(data=data, metadata=metadata))
    return result


def _trial(
    file: Path, trial: str, task: str, force: np.ndarray, frame: pd.DataFrame, sheet: str
) -> Recording:
    emg = _sheet(frame, sheet, file)
    # Empty cells at the end of a sheet are NaN padding; the spreadsheet reader drops
    # trailing rows that are empty throughout, so pad every sheet back to one length.
    length = max(force.shape[0], emg.shape[0])
    data = np.vstack([_pad(force, length), _pad(emg, length).T])
    labels = (FORCE, *EMG_LABELS)
    valid = {label: _valid_length(row) for label, row in zip(labels, data, strict=True)}
    for label, row in zip(labels, data, strict=True):
        if valid[label] == 0:
            raise FileFormatError(file, f"trial {trial}, {label}: the channel holds no sample")
        if np.isnan(row[: valid[label]]).any():
            raise FileFormatError(file, f"trial {trial}, {label}: NaN inside the trial")
    metadata: dict[str, object] = {
        "source": SOURCE,
        "subject": file.stem,
        "trial": trial,
        "task": task,
        "units_inferred": UNITS_INFERRED,
        "valid_samples": valid,
    }
    return Recording(
        data=data,
        fs=RATE_HZ,
        labels=labels,
        units=("kgf", "uV", "uV", "uV", "uV"),
        name=trial,
        metadata=metadata,
        missing_allowed=bool(np.isnan(data).any()),
    )


def read_demographics(path: str | Path) -> list[dict[str, float | str]]:
    """``Demographics.xlsx``: age [years], weight [kg], height [cm], Berg balance score.

    Row k (1-based) belongs to workbook ``ID k.xlsx``.

    Raises
    ------
    FileFormatError
        Not a readable workbook, other columns, or cells that are not numbers.
    """
    file = existing_file(path)
    table = _read_excel(file, header=0)
    expected = ["Age", "Weight", "Height", "BBS Score"]
    if list(table.columns) != expected:
        raise FileFormatError(file, f"columns {list(table.columns)}, expected {expected}")
    try:
        rows = table.to_numpy(dtype=np.float64)
    except (ValueError, TypeError) as exc:
        raise FileFormatError(file, f"a cell is not a number ({exc})") from exc
    return [
        {
            "subject": f"ID {i + 1}",
            "age_years": float(r[0]),
            "weight_kg": float(r[1]),
            "height_cm": float(r[2]),
            "berg_balance_score": float(r[3]),
        }
        for i, r in enumerate(rows)
    ]
