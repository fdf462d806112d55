"""myodrive's own lossless HDF5 layout (h5py).

Layout::

    /                      attrs: format = "myodrive", format_version = 1
    /recordings/000        one group per recording, in order
        data               float64 (channels x samples), gzip-compressed, lossless
        attrs              name, fs_hz, t0_s, labels, units, metadata_json, missing_allowed
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from myodrive.errors import FileFormatError, UnknownFormatError
from myodrive.io._common import existing_file
from myodrive.recording import Recording

FORMAT_NAME = "myodrive"
FORMAT_VERSION = 1


def write_hdf5(recordings: list[Recording], path: str | Path) -> Path:
    """Write recordings with all metadata to an HDF5 file; returns the path."""
    file = Path(path)
    with h5py.File(file, "w") as handle:
        handle.attrs["format"] = FORMAT_NAME
        handle.attrs["format_version"] = FORMAT_VERSION
        group = handle.create_group("recordings")
        for index, rec in enumerate(recordings):
            sub = group.create_group(f"{index:03d}")
            sub.create_dataset(
                "data",
                data=rec.data,
                dtype="f8",
                compression="gzip" if rec.data.size > 1024 else None,
                shuffle=rec.data.size > 1024,
            )
            sub.attrs["name"] = rec.name
            sub.attrs["fs_hz"] = rec.fs
            sub.attrs["t0_s"] = rec.t0
            sub.attrs["labels"] = json.dumps(list(rec.labels))
            sub.attrs["units"] = json.dumps(list(rec.units))
            sub.attrs["metadata_json"] = json.dumps(dict(rec.metadata), default=str)
            sub.attrs["missing_allowed"] = bool(rec.missing_allowed)
    return file


def read_hdf5(path: str | Path) -> list[Recording]:
    """Read every recording of a myodrive HDF5 file.

    Raises
    ------
    UnknownFormatError
        The file is HDF5 but not written by myodrive.
    FileFormatError
        The file is not HDF5, is truncated, or misses a required attribute.
    """
    file = existing_file(path)
    try:
        handle = h5py.File(file, "r")
    except OSError as exc:
        raise FileFormatError(file, f"not a readable HDF5 file ({exc})") from exc
    with handle:
        if handle.attrs.get("format") != FORMAT_NAME or "recordings" not in handle:
            raise UnknownFormatError(
                file, "an HDF5 file, but not in myodrive's layout (no /recordings group)"
            )
        version = int(handle.attrs.get("format_version", 0))
        if version > FORMAT_VERSION:
            raise FileFormatError(
                file, f"format version {version} is newer than this myodrive reads"
            )
        recordings = []
        for key in sorted(handle["recordings"].keys()):
            sub = handle["recordings"][key]
            try:
                attrs = sub.attrs
                recordings.append(
                    Recording(
                        data=np.asarray(sub["data"][()], dtype=np.float64),
                        fs=float(attrs["fs_hz"]),
                        labels=tuple(json.loads(attrs["labels"])),
                        units=tuple(json.loads(attrs["units"])),
                        t0=float(attrs["t0_s"]),
                        name=str(attrs["name"]),
                        metadata=json.loads(attrs["metadata_json"]),
                        missing_allowed=bool(attrs["missing_allowed"]),
                    )
                )
            except KeyError as exc:
                raise FileFormatError(file, f"recording {key} misses {exc}") from exc
            except OSError as exc:
                raise FileFormatError(file, f"recording {key} is unreadable ({exc})") from exc
    if not recordings:
        raise FileFormatError(file, "the file holds no recording")
    return recordings
