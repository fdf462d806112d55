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

import importlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from myodrive.errors import FileFormatError, UnknownFormatError
from myodrive.io._common import existing_file

if TYPE_CHECKING:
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

Reader = Callable[..., "list[Recording]"]
Writer = Callable[["list[Recording]", Path], Path]

# format -> (module, reader, writer or None, writer keywords). A format's module (and its
# library: h5py, ezc3d, pyedflib, pandas) is imported only when a file of it is used.
FORMATS: dict[str, tuple[str, str, str | None, dict[str, Any]]] = {
    "csv": ("csv_format", "read_csv", "write_csv", {}),
    "myo": ("myo", "load_myo_csv", None, {}),
    "hdf5": ("hdf5_format", "read_hdf5", "write_hdf5", {}),
    "c3d": ("c3d_format", "read_c3d", "write_c3d", {}),
    "edf": ("edf_format", "read_edf", "write_edf", {"kind": "edf"}),
    "bdf": ("edf_format", "read_edf", "write_edf", {"kind": "bdf"}),
    "uci": ("uci_lower_limb", "load_uci_txt", None, {}),
    "dynamometry": ("dynamometry", "load_dynamometry_workbook", None, {}),
}
_PUBLIC = {
    "load_dynamometry_workbook": "dynamometry",
    "read_demographics": "dynamometry",
    "load_myo_csv": "myo",
    "load_myo_dataset": "myo",
    "load_uci_txt": "uci_lower_limb",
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


def _module(name: str) -> Any:
    return importlib.import_module(f"myodrive.io.{name}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'myodrive.io' has no attribute {name!r}")


def _reader(format: str) -> Reader:
    module, reader, _, _ = FORMATS[format]
    function: Reader = getattr(_module(module), reader)
    return function


def _writer(format: str) -> Writer | None:
    module, _, writer, keywords = FORMATS[format]
    if writer is None:
        return None
    function = getattr(_module(module), writer)
    return lambda recordings, path: function(recordings, path, **keywords)


def _looks_like(module: str, test: str, path: Path) -> bool:
    return bool(getattr(_module(module), test)(path))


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
    if reading and name == "csv" and _looks_like("myo", "looks_like_myo", path):
        return "myo"
    if reading and name == "uci" and not _looks_like("uci_lower_limb", "looks_like_uci", path):
        raise UnknownFormatError(path, "a .txt file that is not a DataLOG export ('File Name:')")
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
        myo = _module("myo")
        if format in (None, "myo") and any(myo.looks_like_myo(p) for p in folder.iterdir()):
            recordings: list[Recording] = myo.load_myo_dataset(folder)
            return recordings
        raise UnknownFormatError(
            folder, "a folder; only a folder of Myo gesture files is read whole"
        )
    file = existing_file(path)
    reader = _reader(_format_for(file, format, reading=True))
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
    from myodrive.recording import Recording

    file = Path(path)
    items = [recordings] if isinstance(recordings, Recording) else list(recordings)
    if not items:
        raise FileFormatError(file, "nothing to write")
    name = _format_for(file, format, reading=False)
    writer = _writer(name)
    if writer is None:
        raise UnknownFormatError(file, f"the {name} format is read only")
    if not file.parent.exists():
        raise FileNotFoundError(f"{file.parent}: no such folder")
    return writer(items, file)
