"""Loader for the Myo armband gesture CSVs of LibEMG's test data (MIT licence).

Files ``R_<r>_C_<c>_EMG.csv``: repetition r of gesture class c, about 600 rows x 8
channels (the eight electrodes around the forearm), comma separated, no header, raw
int8-range values (no physical unit: ``"a.u."``) at 200 Hz. The classes' meanings are
not documented, so they are kept as numbers.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from myodrive.errors import FileFormatError, ParameterError
from myodrive.io._common import existing_file, parse_float, read_text_lines
from myodrive.io.folders import SkippedFileWarning, run_over_files
from myodrive.recording import Recording

RATE_HZ = 200.0
N_CHANNELS = 8
LABELS = tuple(f"EMG{k}" for k in range(1, N_CHANNELS + 1))
SOURCE = "LibEMG test data (Eddy, Campbell, Phinyomark, Bateman, Scheme), MIT licence"
_NAME = re.compile(r"^R_(?P<rep>\d+)_C_(?P<cls>\d+)_EMG\.csv$")


def looks_like_myo(path: Path) -> bool:
    """True for file names of the form ``R_<r>_C_<c>_EMG.csv``."""
    return _NAME.match(path.name) is not None


def load_myo_csv(path: str | Path) -> list[Recording]:
    """One gesture repetition: 8 channels [a.u.] at 200 Hz, labels in the metadata.

    ``metadata["repetition"]`` and ``metadata["gesture_class"]`` come from the file name.
    """
    file = existing_file(path)
    match = _NAME.match(file.name)
    if match is None:
        raise FileFormatError(file, "a Myo gesture file must be named R_<r>_C_<c>_EMG.csv")
    rows = []
    for number, line in enumerate(read_text_lines(file), start=1):
        cells = line.split(",")
        if len(cells) != N_CHANNELS:
            raise FileFormatError(file, f"line {number} has {len(cells)} fields, expected 8")
        rows.append([parse_float(c, file, number, i + 1) for i, c in enumerate(cells)])
    data = np.asarray(rows, dtype=np.float64).T
    if not np.isfinite(data).all():
        raise FileFormatError(file, "NaN or inf among the samples")
    return [
        Recording(
            data=data,
            fs=RATE_HZ,
            labels=LABELS,
            units=("a.u.",) * N_CHANNELS,
            name=f"R{match.group('rep')}_C{match.group('cls')}",
            metadata={
                "source": SOURCE,
                "repetition": int(match.group("rep")),
                "gesture_class": int(match.group("cls")),
            },
        )
    ]


def load_myo_dataset(folder: str | Path) -> list[Recording]:
    """Every ``R_*_C_*_EMG.csv`` in ``folder``, sorted by class then repetition.

    A file that cannot be read is skipped with a :class:`~myodrive.io.folders.SkippedFileWarning`
    naming it and the reason, and listed in every recording's ``metadata["skipped_files"]``;
    the others load.

    Raises
    ------
    ParameterError
        The folder holds no such file, or none of them could be read (the reasons listed).
    """
    directory = Path(folder)
    if not directory.is_dir():
        raise FileNotFoundError(f"{directory}: no such folder")
    files = sorted(p for p in directory.iterdir() if looks_like_myo(p))
    if not files:
        raise ParameterError(f"{directory}: no R_<r>_C_<c>_EMG.csv files")
    run = run_over_files(files, load_myo_csv)
    skipped = [s.as_dict() for s in run.skipped]
    for name, messages in run.warnings.items():
        for message in messages:
            warnings.warn(f"{name}: {message}", UserWarning, stacklevel=2)
    for entry in skipped:
        warnings.warn(
            f"skipped {entry['file']}: {entry['reason']}", SkippedFileWarning, stacklevel=2
        )
    if not run.results:
        raise ParameterError(f"{directory}: no Myo file could be read: {skipped}")
    recordings = [
        rec.replace(metadata={**rec.metadata, "skipped_files": skipped})
        for _, recs in run.results
        for rec in recs
    ]
    return sorted(recordings, key=lambda r: (r.metadata["gesture_class"], r.metadata["repetition"]))
