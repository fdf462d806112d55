"""Reading and writing recordings, the format chosen by the file's extension.

===============  ==========================================  ============================
extension        format                                      round trip
===============  ==========================================  ============================
``.csv``         myodrive CSV with a header row              exact (17 digits)
``.csv``         Myo gestures ``R_<r>_C_<c>_EMG.csv``        read only
``.h5 .hdf5``    myodrive HDF5 (h5py), all metadata          exact
``.c3d``         C3D analog channels (ezc3d)                 float32 resolution
``.edf``         EDF+ (pyedflib), 16 bit                     channel resolution
``.bdf``         BDF+ (pyedflib), 24 bit                     channel resolution
``.txt``         UCI lower-limb DataLOG export               read only
``.xlsx``        elderly dynamometry workbook                read only
===============  ==========================================  ============================

:func:`read` returns a list of recordings: one per rate group (EMG and goniometer) or per
trial (a workbook). :func:`read_one` returns a single one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from myodrive.errors import FileFormatError, UnknownFormatError
from myodrive.io._common import existing_file
from myodrive.io.c3d_format import read_c3d, write_c3d
from myodrive.io.csv_format import read_csv, write_csv
from myodrive.io.dynamometry import (
    load_dynamometry_workbook,
    looks_like_dynamometry,
    read_demographics,
)
from myodrive.io.edf_format import read_edf, write_edf
from myodrive.io.hdf5_format import read_hdf5, write_hdf5
from myodrive.io.myo import load_myo_csv, load_myo_dataset, looks_like_myo
from myodrive.io.uci_lower_limb import load_uci_txt, looks_like_uci
from myodrive.recording import Recording

__all__ = [
    "FORMATS",
    "load_dynamometry_workbook",
    "load_myo_csv",
    "load_myo_dataset",
    "load_uci_txt",
    "read",
    "read_demographics",
    "read_one",
    "write",
]

Reader = Callable[..., list[Recording]]
Writer = Callable[[list[Recording], Path], Path]

FORMATS: dict[str, tuple[Reader, Writer | None]] = {
    "csv": (read_csv, write_csv),
    "myo": (load_myo_csv, None),
    "hdf5": (read_hdf5, write_hdf5),
    "c3d": (read_c3d, write_c3d),
    "edf": (read_edf, lambda recs, path: write_edf(recs, path, kind="edf")),
    "bdf": (read_edf, lambda recs, path: write_edf(recs, path, kind="bdf")),
    "uci": (load_uci_txt, None),
    "dynamometry": (load_dynamometry_workbook, None),
}
_EXTENSIONS = {
    ".csv": "csv",
    ".h5": "hdf5",
    ".hdf5": "hdf5",
    ".c3d": "c3d",
    ".edf": "edf",
    ".bdf": "bdf",
    ".txt": "uci",
    ".xlsx": "dynamometry",
}


def _format_for(path: Path, format: str | None, reading: bool) -> str:
    if format is not None:
        if format not in FORMATS:
            raise UnknownFormatError(path, f"unknown format {format!r}; known: {sorted(FORMATS)}")
        return format
    name = _EXTENSIONS.get(path.suffix.lower())
    if name is None:
        raise UnknownFormatError(
            path,
            f"unknown extension {path.suffix or '(none)'!r}; known: {sorted(_EXTENSIONS)}",
        )
    if reading and name == "csv" and looks_like_myo(path):
        return "myo"
    if reading and name == "uci" and not looks_like_uci(path):
        raise UnknownFormatError(path, "a .txt file that is not a DataLOG export ('File Name:')")
    if reading and name == "dynamometry" and not looks_like_dynamometry(path):
        raise UnknownFormatError(
            path, "an .xlsx file without the DNM sheet of a dynamometry workbook"
        )
    return name


def read(path: str | Path, *, format: str | None = None, **options: Any) -> list[Recording]:
    """Read every recording in a file.

    Parameters
    ----------
    path
        The file; its extension (or ``format``) selects the reader. A folder of Myo
        gesture files (``R_<r>_C_<c>_EMG.csv``) is read whole, sorted by class and
        repetition.
    format
        Force a reader by name (a key of :data:`FORMATS`).
    **options
        Passed to the reader (``fs`` and ``allow_missing`` for CSV, ``goniometer`` for the
        UCI files, ``trim_missing`` for workbooks).

    Raises
    ------
    FileNotFoundError, UnknownFormatError, FileFormatError
        A missing file, an unknown format, malformed content.
    """
    folder = Path(path)
    if folder.is_dir():
        if format in (None, "myo") and any(looks_like_myo(p) for p in folder.iterdir()):
            return load_myo_dataset(folder)
        raise UnknownFormatError(
            folder, "a folder; only a folder of Myo gesture files is read whole"
        )
    file = existing_file(path)
    reader, _ = FORMATS[_format_for(file, format, reading=True)]
    try:
        return reader(file, **options)
    except TypeError as exc:
        if "unexpected keyword" in str(exc):
            raise FileFormatError(file, f"option not understood by this reader: {exc}") from exc
        raise


def read_one(path: str | Path, name: str | None = None, **options: Any) -> Recording:
    """The only recording in ``path``, or the one called ``name``."""
    recordings = read(path, **options)
    if name is None:
        if len(recordings) != 1:
            names = [r.name for r in recordings]
            raise FileFormatError(path, f"holds {len(recordings)} recordings {names}; name one")
        return recordings[0]
    for rec in recordings:
        if rec.name == name:
            return rec
    raise FileFormatError(path, f"no recording {name!r}; found {[r.name for r in recordings]}")


def write(
    recordings: Recording | Sequence[Recording], path: str | Path, *, format: str | None = None
) -> Path:
    """Write one recording (or several, to HDF5) to ``path``; returns the path written.

    Raises
    ------
    UnknownFormatError
        The extension has no writer (the UCI, Myo and workbook formats are read only).
    FileFormatError
        The format cannot hold what is asked (several rates in one CSV, NaN in EDF, ...).
    """
    file = Path(path)
    items = [recordings] if isinstance(recordings, Recording) else list(recordings)
    if not items:
        raise FileFormatError(file, "nothing to write")
    name = _format_for(file, format, reading=False)
    writer = FORMATS[name][1]
    if writer is None:
        raise UnknownFormatError(file, f"the {name} format is read only")
    if not file.parent.exists():
        raise FileNotFoundError(f"{file.parent}: no such folder")
    return writer(items, file)
