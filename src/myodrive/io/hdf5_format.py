"""myodrive's own lossless HDF5 layout (h5py).

Layout::

    /                      attrs: format = "myodrive", format_version = 1
    /recordings/000        one group per recording, in order
        data               float64 (channels x samples), gzip-compressed, lossless
        attrs              name, fs_hz, t0_s, labels, units, metadata_json, missing_allowed

Text attributes are fixed-length UTF-8 strings and the file format is that of HDF5 1.8
(metadata with checksums). Reading never leaves the file: external links, datasets with
external storage and virtual datasets drawing on other files are refused, and so is a
dataset whose declared size the file cannot hold (:mod:`myodrive.io.hdf5_check`), before
anything is allocated.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from myodrive.errors import EmptyFileError, FileFormatError, MyodriveError, UnknownFormatError
from myodrive.io._common import existing_file
from myodrive.io.hdf5_check import check_dataset, check_global_heaps, check_superblock, hard_link
from myodrive.recording import Recording

FORMAT_NAME = "myodrive"
FORMAT_VERSION = 1


def _fixed(text: str) -> np.bytes_:
    """UTF-8 text as a fixed-length string: kept in the object header, no global heap."""
    return np.bytes_(text.encode("utf-8"))


def write_hdf5(recordings: list[Recording], path: str | Path) -> Path:
    """Write recordings with all metadata to an HDF5 file; returns the path."""
    file = Path(path)
    with h5py.File(file, "w", libver=("v108", "v108")) as handle:
        handle.attrs["format"] = _fixed(FORMAT_NAME)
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
            sub.attrs["name"] = _fixed(rec.name)
            sub.attrs["fs_hz"] = rec.fs
            sub.attrs["t0_s"] = rec.t0
            sub.attrs["labels"] = _fixed(json.dumps(list(rec.labels)))
            sub.attrs["units"] = _fixed(json.dumps(list(rec.units)))
            sub.attrs["metadata_json"] = _fixed(json.dumps(dict(rec.metadata), default=str))
            sub.attrs["missing_allowed"] = bool(rec.missing_allowed)
    return file


def _text(attrs: Any, key: str) -> str:
    value = attrs[key]
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if not isinstance(value, str):
        raise TypeError(f"attribute {key!r} is {type(value).__name__}, not text")
    return value


def _number(attrs: Any, key: str) -> float:
    value = np.asarray(attrs[key])
    if value.shape != () or value.dtype.kind not in "biuf":
        raise TypeError(f"attribute {key!r} is not one number")
    return float(value)


def _json_list(attrs: Any, key: str) -> tuple[str, ...]:
    value = json.loads(_text(attrs, key))
    if not isinstance(value, list):
        raise TypeError(f"attribute {key!r} is not a JSON list")
    return tuple(str(item) for item in value)


def _recording(file: Path, group: h5py.Group, key: str) -> Recording:
    sub = hard_link(file, group, key, h5py.Group)
    data = hard_link(file, sub, "data", h5py.Dataset)
    check_dataset(file, data, f"recording {key}")
    attrs = sub.attrs
    metadata = json.loads(_text(attrs, "metadata_json"))
    if not isinstance(metadata, dict):
        raise TypeError("attribute 'metadata_json' is not a JSON object")
    flag = np.asarray(attrs["missing_allowed"])
    if flag.shape != () or flag.dtype.kind not in "biu":
        raise TypeError("attribute 'missing_allowed' is not a boolean")
    return Recording(
        data=np.asarray(data[()], dtype=np.float64),
        fs=_number(attrs, "fs_hz"),
        labels=_json_list(attrs, "labels"),
        units=_json_list(attrs, "units"),
        t0=_number(attrs, "t0_s"),
        name=_text(attrs, "name"),
        metadata=metadata,
        missing_allowed=bool(flag),
    )


def _read_open(file: Path, handle: h5py.File) -> list[Recording]:
    if "format" not in handle.attrs or _text(handle.attrs, "format") != FORMAT_NAME:
        raise UnknownFormatError(file, "an HDF5 file, but not written by myodrive")
    if "recordings" not in handle:
        raise UnknownFormatError(
            file, "an HDF5 file, but not in myodrive's layout (no /recordings group)"
        )
    version = _number(handle.attrs, "format_version") if "format_version" in handle.attrs else 0
    if version > FORMAT_VERSION:
        raise FileFormatError(file, f"format version {version:g} is newer than this myodrive reads")
    group = hard_link(file, handle, "recordings", h5py.Group)
    recordings = []
    for key in sorted(group.keys()):
        try:
            recordings.append(_recording(file, group, key))
        except KeyError as exc:
            raise FileFormatError(file, f"recording {key} misses {exc}") from exc
        except (TypeError, ValueError) as exc:
            if isinstance(exc, MyodriveError):
                raise
            raise FileFormatError(file, f"recording {key}: {exc}") from exc
    return recordings


def read_hdf5(path: str | Path) -> list[Recording]:
    """Read every recording of a myodrive HDF5 file.

    Raises
    ------
    UnknownFormatError
        The file is HDF5 but not written by myodrive.
    TruncatedFileError
        The file is shorter than its superblock declares.
    FileFormatError
        The file is not HDF5, is damaged, misses a required attribute, or points outside
        itself (external links or storage, virtual datasets on other files).
    EmptyFileError
        The file holds no recording.
    """
    file = existing_file(path)
    check_superblock(file)
    check_global_heaps(file)
    try:
        with h5py.File(file, "r") as handle:
            recordings = _read_open(file, handle)
    except MyodriveError:
        raise
    except (OSError, RuntimeError, ValueError, TypeError, KeyError) as exc:
        raise FileFormatError(file, f"not a readable myodrive HDF5 file ({exc})") from exc
    if not recordings:
        raise EmptyFileError(file, "the file holds no recording")
    return recordings
